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
# stop, a reboot or a new session): `grid run --jobs $JOBS` (default 2) at
# nice 19, which resumes every cell from its checkpoints. On a new machine, each task's
# data comes from a committed data build (DATA_FROM/data/ENV, default
# docs/results/NAME): recollected from its chosen policies (`mgail data
# recollect --train-expert`: minutes; where the folder kept only the
# summaries, the chosen expert is trained again first) instead of rebuilt
# (five experts, hours). Finished cells committed under CELLS_FROM/cells
# (space-separated folders, default docs/results/NAME) whose ids the plan
# has are copied in, so they count as done. E.g. the Ant grids on the
# reproduction's data:
#   DATA_FROM=docs/results/reproduction bash tools/long-grid.sh grids/ant-3m.toml /work/ant-3m
# JOBS=N runs N cells at a time (default 2; e.g. JOBS=1 beside the last cell
# of another grid).
# ONLY="PATTERN ..." restricts the run to the cells matching a pattern, e.g.
#   ONLY="*_bc_* *_bcall_* *_pugail_* *_dwbc_*" bash tools/long-grid.sh grids/baselines.toml /work/baselines
# and ";" separates phases run one after the other (each to its end; a
# failed or interrupted phase stops the script), e.g. the cheap methods,
# then ISW-BC, then the rest:
#   ONLY="*_bc_* *_bcall_* *_pugail_* *_dwbc_*; *_iswbc_*; *" bash tools/long-grid.sh …
# The commit used is in RUN_DIR/src (git -C RUN_DIR/src log -1); export with
#   RUN_DIR/src/target/release/mgail grid export RUN_DIR/grid --out docs/results/NAME
# (binaries from 0424b3b on take --final-policies, to keep each cell's last
# policy for later evaluations)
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
RESULTS=$ROOT/docs/results/$(basename "$GRID_FILE" .toml)
DATA_FROM=${DATA_FROM:-$RESULTS}
CELLS_FROM=${CELLS_FROM:-$RESULTS}
# Binaries older than 00c56ae have no --train-expert: they recollect only
# from folders that hold the chosen policies.
TRAIN=""
if "$BIN" data recollect --help | grep -q -- --train-expert; then TRAIN="--train-expert"; fi
for d in "$DATA_FROM"/data/*/; do
  [ -f "$d/summary.json" ] || continue
  env=$(basename "$d")
  # Only the tasks the plan has a data entry for.
  grep -q "\"$env\": {" "$RUN/grid/plan.json" || continue
  if [ ! -f "$RUN/grid/data/$env/summary.json" ]; then
    "$BIN" data recollect $TRAIN "$d" --out "$RUN/grid/data/$env" || echo "long-grid: cannot recollect $env; the grid builds it"
  fi
done
mkdir -p "$RUN/grid/cells"
for from in $CELLS_FROM; do
  for cell in "$from"/cells/*/; do
    [ -f "$cell/summary.json" ] || continue
    id=$(basename "$cell")
    if grep -q "\"id\": \"$id\"" "$RUN/grid/plan.json" && [ ! -e "$RUN/grid/cells/$id" ]; then
      cp -a "$cell" "$RUN/grid/cells/$id"
    fi
  done
done
# ONLY="PATTERN ...; PATTERN ...": phases, each running just the cells
# whose ids match one of its patterns (`grid run --only`), e.g. a grid's
# cheap methods first; no ONLY: one phase of every cell.
JOBS=${JOBS:-2}
IFS=';' read -ra PHASES <<< "${ONLY:-}"
[ ${#PHASES[@]} -gt 0 ] || PHASES=("")
for phase in "${PHASES[@]}"; do
  ONLY_ARGS=()
  read -ra PATTERNS <<< "$phase"  # split on spaces, no glob expansion
  for p in "${PATTERNS[@]}"; do ONLY_ARGS+=(--only "$p"); done
  [ ${#PHASES[@]} -eq 1 ] || echo "long-grid: phase ${ONLY_ARGS[*]:-(every cell)}"
  nice -n 19 "$BIN" grid run "$RUN/grid" --jobs "$JOBS" "${ONLY_ARGS[@]}"
done
