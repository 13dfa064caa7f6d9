#!/bin/bash
# An experiment beside the reproduction (docs/reproduction.md, claim C5):
# the paper explains why U-GAIL and MM-GAIL learn Walker2d more slowly than
# M-GAIL with D_N 50 % by its non-expert walking backward while the expert
# walks forward. The reproduction's 50 % set walks forward (slower than the
# expert), so this makes a non-expert set that walks backward and runs the
# three methods on it with the reproduction's Walker2d expert demonstrations
# (N = 100, K = 1000, 1M samples per run, seeds 0-4: the settings of the
# reproduction's cells; GAIL does not use the set, so the reproduction's GAIL
# cells are its GAIL runs).
#   1. A TRPO agent on Walker2d-v5:forward_reward_weight=W (Walker2d-v5 with
#      its forward reward times W: W = -1.0 rewards walking backward as much
#      as Walker2d-v5 rewards walking forward, W = -0.2 makes surviving worth
#      most and walking backward a little more), Walker2d's expert settings,
#      1M samples.
#   2. Each of its checkpoints rolled out in Walker2d-v5 (10 episodes with
#      exploration noise); the one that walks backward (mean forward velocity
#      below 0) with the return nearest the 50 % set's policy return (716.8,
#      its source checkpoint's 10-episode mean in the data summary) is the
#      non-expert: 100 000 transitions of it in Walker2d-v5, as the data
#      build collects its sets.
#   3. U-GAIL, M-GAIL and MM-GAIL at the paper's settings on that set.
# Needs the reproduction's Walker2d-v5 data in runs/reproduction/data
# (`mgail grid run runs/reproduction` builds it) and the reference venv's
# numpy (`python3 tools/gym_reference.py check` makes .deps/reference-venv).
#
#   bash tools/walker-backward.sh [MGAIL_BINARY [W [SEEDS]]]
#
# W is -1.0 (default; writes runs/walker-backward/) or -0.2 (writes
# runs/walker-slow-backward/); SEEDS defaults to "0 1 2 3 4". Rerunning
# resumes.
set -euo pipefail
B=${1:-target/release/mgail}
W=${2:--1.0}
SEEDS=${3:-0 1 2 3 4}
case "$W" in
  -1.0) D=runs/walker-backward ;;
  -0.2) D=runs/walker-slow-backward ;;
  *) echo "W must be -1.0 or -0.2 (the variants mgail has)" >&2; exit 2 ;;
esac
PY=.deps/reference-venv/bin/python
V="Walker2d-v5:forward_reward_weight=$W"
SRC=runs/reproduction/data/Walker2d-v5
mkdir -p "$D/measure" "$D/data"
"$B" expert train --env "$V" --seed 0 --out "$D/expert-s0"
for c in "$D"/expert-s0/checkpoints/policy-*.safetensors; do
  m="$D/measure/$(basename "$c" .safetensors).npz"
  [ -f "$m" ] || "$B" data collect --checkpoint "$c" --env Walker2d-v5 --episodes 10 --seed 1 --out "$m" > /dev/null
done
"$PY" tools/walker_velocity.py "$SRC/non-expert-50.npz" "$SRC/expert-trajectories.npz" | tee "$D/velocities.txt"
"$PY" tools/walker_velocity.py --pick 716.8 "$D"/measure/*.npz | tee -a "$D/velocities.txt"
chosen=$(tail -1 "$D/velocities.txt")
ckpt="$D/expert-s0/checkpoints/$(basename "$chosen" .npz).safetensors"
[ -f "$D/data/non-expert-backward.npz" ] || "$B" data collect --checkpoint "$ckpt" --env Walker2d-v5 \
  --transitions 100000 --seed 1 --out "$D/data/non-expert-backward.npz"
"$B" data info "$D/data/non-expert-backward.npz"
"$PY" tools/walker_velocity.py "$D/data/non-expert-backward.npz"
printf 'eval_episodes = 5\n' > "$D/imitation.toml"
for seed in $SEEDS; do
  for m in u-gail m-gail mm-gail; do
    "$B" train --method $m --env Walker2d-v5 --expert "$SRC/expert-N100.npz" --non-expert "$D/data/non-expert-backward.npz" \
      --seed $seed --iterations 1000 --samples-per-iteration 1000 --eval-every 25 --config "$D/imitation.toml" \
      --out "$D/runs/$m-s$seed"
  done
done
for m in u-gail m-gail mm-gail; do "$B" summarize "$D"/runs/$m-s*; done
