#!/bin/bash
# CPU seconds of the offline baselines' training (issue #19) for two
# binaries side by side, e.g. before and after a change to their gradient
# penalties:
#
#   bash tools/bench_offline.sh OLD_BIN NEW_BIN DATA [ROUNDS] [STEPS]
#
# DATA is a data build (`mgail data build`) with expert-N100.npz and
# non-expert-50.npz. Each round runs every method with OLD_BIN, then with
# NEW_BIN (interleaved, so that drift of the machine's speed reaches both),
# STEPS gradient steps of minibatch 256 (default 5000) and two one-episode
# evaluations (before and after); prints each run's user+system CPU
# seconds, the best per binary and method, and NEW/OLD. The two binaries'
# progress.csv files are compared too: a change meant to keep every number
# must print "same" (on a difference the runs are kept and named).
set -euo pipefail
OLD=$1
NEW=$2
DATA=$3
ROUNDS=${4:-3}
STEPS=${5:-5000}
if ! [ "$ROUNDS" -ge 1 ] 2>/dev/null || ! [ "$STEPS" -ge 1 ] 2>/dev/null; then
  echo "bench_offline: ROUNDS and STEPS must be whole numbers of at least 1 (got '$ROUNDS', '$STEPS')" >&2
  exit 2
fi
ENV=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['env_id'])" "$DATA/summary.json")
TMP=$(mktemp -d)
KEEP=0
trap '[ "$KEEP" = 1 ] || rm -rf "$TMP"' EXIT
printf 'eval_episodes = 1\n' > "$TMP/offline.toml"
declare -A BEST
for round in $(seq 1 "$ROUNDS"); do
  for method in bc dwbc isw-bc demodice; do
    for which in old new; do
      bin=$OLD
      [ "$which" = new ] && bin=$NEW
      out=$TMP/$which-$method-$round
      /usr/bin/time -f '%U %S' -o "$TMP/time" "$bin" train --method "$method" --env "$ENV" \
        --expert "$DATA/expert-N100.npz" --non-expert "$DATA/non-expert-50.npz" \
        --iterations 1 --steps-per-iteration "$STEPS" --eval-every 1 --seed 0 \
        --config "$TMP/offline.toml" --out "$out" > "$out.log" 2>&1 || {
        echo "bench_offline: $bin train --method $method failed:" >&2
        tail -5 "$out.log" >&2
        exit 1
      }
      cpu=$(awk '{print $1 + $2}' "$TMP/time")
      echo "round $round $method $which: $cpu CPU-s"
      key=$which-$method
      if [ -z "${BEST[$key]:-}" ] || awk -v a="$cpu" -v b="${BEST[$key]}" 'BEGIN{exit !(a < b)}'; then BEST[$key]=$cpu; fi
    done
    # Everything but the timing columns must agree.
    cut_timing() { python3 - "$1" <<'PY'
import csv, sys
rows = list(csv.reader(open(sys.argv[1])))
keep = [i for i, h in enumerate(rows[0]) if h not in ("samples_per_sec", "wall_sec")]
for r in rows:
    print(",".join(r[i] for i in keep if i < len(r)))
PY
    }
    old_rows=$(cut_timing "$TMP/old-$method-$round/progress.csv")
    new_rows=$(cut_timing "$TMP/new-$method-$round/progress.csv")
    if [ -n "$old_rows" ] && [ "$old_rows" = "$new_rows" ]; then
      echo "round $round $method: progress.csv same"
    else
      KEEP=1
      echo "round $round $method: progress.csv DIFFERS (runs kept in $TMP)"
    fi
  done
done
echo
echo "best of $ROUNDS rounds, $STEPS gradient steps, $ENV:"
for method in bc dwbc isw-bc demodice; do
  o=${BEST[old-$method]}
  n=${BEST[new-$method]}
  awk -v m="$method" -v o="$o" -v n="$n" 'BEGIN{printf "%-9s old %7.2f CPU-s  new %7.2f CPU-s  new/old %.3f\n", m, o, n, n / o}'
done
