#!/bin/bash
# Runs a long grid (issue #20's paper-budget grids) from a binary built at a
# fixed commit, so that development on main never changes the code under a
# run that must resume: a detached git worktree with its own target folder
# and its own copy of .deps (the binary's rpath points into it).
#
#   bash tools/long-grid.sh GRID.toml RUN_DIR [COMMIT]
#
# First call: makes the worktree at COMMIT (default HEAD) in RUN_DIR/src,
# builds it, plans the grid into RUN_DIR/grid. Every call (rerun it after a
# stop, a reboot or a new session): `grid run --jobs 2` at nice 19, which
# resumes every cell from its checkpoints. On a new machine, a task whose
# committed results (docs/results/NAME/data/ENV) hold the data build's
# chosen policies gets its datasets recollected from them (`mgail data
# recollect`, minutes) instead of rebuilt (experts retrained, hours). The commit used is in
# RUN_DIR/src (git -C RUN_DIR/src log -1); export with
#   RUN_DIR/src/target/release/mgail grid export RUN_DIR/grid --out docs/results/NAME
set -euo pipefail
GRID_FILE=$1
RUN=$2
COMMIT=${3:-HEAD}
ROOT=$(cd "$(dirname "$0")/.." && pwd)
mkdir -p "$RUN"
if [ ! -d "$RUN/src" ]; then
  git -C "$ROOT" worktree add --detach "$RUN/src" "$COMMIT"
fi
if [ ! -f "$RUN/src/.deps/READY" ]; then
  (cd "$RUN/src" && cargo xtask setup)
fi
(cd "$RUN/src" && cargo build --release)
BIN=$RUN/src/target/release/mgail
if [ ! -f "$RUN/grid/plan.json" ]; then
  "$BIN" grid plan "$RUN/src/$GRID_FILE" --out "$RUN/grid"
fi
RESULTS=${RESULTS:-$ROOT/docs/results/$(basename "$GRID_FILE" .toml)}
for d in "$RESULTS"/data/*/; do
  [ -f "$d/summary.json" ] || continue
  env=$(basename "$d")
  if [ ! -f "$RUN/grid/data/$env/summary.json" ]; then
    "$BIN" data recollect "$d" --out "$RUN/grid/data/$env" || echo "long-grid: cannot recollect $env; the grid builds it"
  fi
done
exec nice -n 19 "$BIN" grid run "$RUN/grid" --jobs 2
