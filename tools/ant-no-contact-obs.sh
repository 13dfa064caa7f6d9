#!/bin/bash
# A diagnostic beside the reproduction (docs/reproduction.md, Ant-v5): GAIL
# and M-GAIL on Ant-v5 observed without its 78 contact-force components
# (Ant-v5:include_cfrc_ext_in_observation=False), with the reproduction's
# Ant-v5 data cut to the first 27 observation components (same transitions),
# D_N 50 %, N = 100, K = 1000, 1M samples per run, seeds 0-2: the settings of
# the reproduction's cells. Needs the reproduction's Ant-v5 data build in
# runs/reproduction/data/Ant-v5 (`mgail grid run runs/reproduction` makes it).
#
#   bash tools/ant-no-contact-obs.sh [MGAIL_BINARY]
#
# Writes runs/ant-no-contact-obs/; rerunning resumes the runs.
set -euo pipefail
B=${1:-target/release/mgail}
V='Ant-v5:include_cfrc_ext_in_observation=False'
SRC=runs/reproduction/data/Ant-v5
D=runs/ant-no-contact-obs
mkdir -p "$D/data"
for f in expert-N100 non-expert-50; do
  [ -f "$D/data/$f.npz" ] || "$B" data convert "$SRC/$f.npz" --env "$V" --out "$D/data/$f.npz"
done
printf 'eval_episodes = 5\n' > "$D/imitation.toml"
for seed in 0 1 2; do
  for m in gail m-gail; do
    "$B" train --method $m --env "$V" --expert "$D/data/expert-N100.npz" --non-expert "$D/data/non-expert-50.npz" \
      --seed $seed --iterations 1000 --samples-per-iteration 1000 --eval-every 25 --config "$D/imitation.toml" \
      --out "$D/runs/$m-s$seed"
  done
done
"$B" summarize "$D"/runs/gail-s*
"$B" summarize "$D"/runs/m-gail-s*
