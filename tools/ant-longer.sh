#!/bin/bash
# A diagnostic beside the reproduction (docs/reproduction.md, Ant-v5): do
# GAIL's Ant-v5 runs with N = 1000 walk when given 3M samples instead of the
# grid's 1M? The settings are those of the reproduction's cells (their
# config.toml), with 1500 iterations of K = 2000, seeds 0 and 1, both at
# once. The first 500 iterations are the grid cells' own, row for row. Needs
# the reproduction's Ant-v5 data build and cells in runs/reproduction
# (`mgail grid run runs/reproduction` makes them).
#
#   bash tools/ant-longer.sh [MGAIL_BINARY]
#
# Writes runs/ant-longer/ (rerunning resumes the runs), then copies each
# run's config, summary and evaluated rows to docs/results/ant-longer/.
set -euo pipefail
B=${1:-target/release/mgail}
C=$(ls -d runs/reproduction/cells/ant-v5_ne50_n1000_k2000_gail_s0_*)/config.toml
D=runs/reproduction/data/Ant-v5
R=runs/ant-longer
OUT=docs/results/ant-longer
mkdir -p "$R"
pids=()
for s in 0 1; do
  "$B" train --method gail --env Ant-v5 --expert "$D/expert-N1000.npz" --config "$C" \
    --seed $s --iterations 1500 --out "$R/gail-s$s" > "$R/gail-s$s.log" 2>&1 &
  pids+=($!)
done
for p in "${pids[@]}"; do
  wait "$p" || { echo "a run failed: see $R/gail-s*.log" >&2; exit 1; }
done
for s in 0 1; do
  mkdir -p "$OUT/gail-s$s"
  cp "$R/gail-s$s/config.toml" "$R/gail-s$s/summary.json" "$OUT/gail-s$s/"
  awk -F, 'NR == 1 || $3 != ""' "$R/gail-s$s/progress.csv" > "$OUT/gail-s$s/progress.csv"
done
"$B" summarize "$R"/gail-s[0-9]
"$B" plot --out "$OUT/curves.svg" "GAIL, 3M samples=$R/gail-s[0-9]"
