"""Share of a run's wall time spent on evaluation, per task and scenario.

    python3 tools/eval_share.py GRID_DIR

For every finished cell of a grid's plan (GRID_DIR/cells/*/ with summary.json and
a full progress.csv, i.e. the grid's own directory, not an export), the
extra wall time of an evaluated iteration over a plain one (medians of the
per-iteration wall_sec differences) times the evaluated iterations, over
the run's wall time. Prints the median and range per task and N/K.
"""
import csv
import glob
import os
import re
import statistics as st
import json
import sys


def share(progress):
    deltas, prev = [], None
    for row in csv.DictReader(open(progress)):
        if row["wall_sec"] == "":
            continue
        w = float(row["wall_sec"])
        if prev is not None and w > prev:
            deltas.append((w - prev, row["eval_return"] != ""))
        prev = w
    evals = [d for d, e in deltas if e]
    plain = [d for d, e in deltas if not e]
    if len(evals) < 5 or not plain:
        return None
    extra = st.median(evals) - st.median(plain)
    total = st.median(plain) * len(deltas) + extra * len(evals)
    return extra * len(evals) / total


planned = {c["id"] for c in json.load(open(os.path.join(sys.argv[1], "plan.json")))["cells"]}
groups = {}
for cell in sorted(glob.glob(os.path.join(sys.argv[1], "cells", "*"))):
    if os.path.basename(cell) not in planned:
        continue
    m = re.match(r"(.+?)_ne\d+_(n\d+_k\d+)_", os.path.basename(cell))
    if not m or not os.path.exists(os.path.join(cell, "summary.json")):
        continue
    s = share(os.path.join(cell, "progress.csv"))
    if s is not None:
        groups.setdefault((m.group(1), m.group(2)), []).append(s)
for (task, nk), xs in groups.items():
    print(f"{task} {nk}: {len(xs)} runs, evaluation {100 * st.median(xs):.0f} % of wall time (median; {100 * min(xs):.0f}-{100 * max(xs):.0f} %)")
