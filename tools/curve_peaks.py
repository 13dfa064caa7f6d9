#!/usr/bin/env python3
"""Peak and end of each offline method's mean learning curve in a grid export.

    python3 tools/curve_peaks.py [EXPORT_DIR]     (default docs/results/baselines)

For every finished offline cell (ids `TASK_neSET_nN_METHOD_sSEED_HASH`, METHOD
one of bc, bcall, dwbc, iswbc, demodice), reads the evaluated rows of its
`progress.csv`, averages the evaluation return over the seeds of its row at
each gradient step they share, and prints the mean curve's highest point
(with its step) beside its last point. The peak is the best of the curve's
evaluations, so biased upward, and picking it would take environment
episodes an offline method does not have: a diagnostic of over-training,
not a result (docs/baselines.md, "Early peaks").
"""

import csv
import re
import sys
from collections import defaultdict
from pathlib import Path

CELL = re.compile(r"(?P<task>[a-z0-9]+)-v5_ne(?P<set>\d+)_n(?P<n>\d+)_(?P<method>bc|bcall|dwbc|iswbc|demodice)_s(?P<seed>\d+)_")


def curve(progress):
    """{gradient_steps: eval_return} of the evaluated rows."""
    out = {}
    with open(progress, newline="") as f:
        for row in csv.DictReader(f):
            if row.get("eval_return"):
                out[int(row["gradient_steps"])] = float(row["eval_return"])
    return out


def main():
    export = Path(sys.argv[1] if len(sys.argv) > 1 else "docs/results/baselines")
    cells = export / "cells"
    if not cells.is_dir():
        sys.exit(f"{cells}: no such folder (a `mgail grid export` folder has one)")
    rows = defaultdict(dict)
    for cell in sorted(cells.iterdir()):
        m = CELL.match(cell.name)
        if not m or not (cell / "summary.json").exists():
            continue
        key = (m["task"], m["set"], int(m["n"]), m["method"])
        rows[key][m["seed"]] = curve(cell / "progress.csv")
    print("| task | D_N | N | method | seeds | peak of the mean curve | at step | last point |")
    print("|---|---|---:|---|---:|---:|---:|---:|")
    for (task, dn, n, method), seeds in sorted(rows.items()):
        steps = sorted(set.intersection(*(set(c) for c in seeds.values())))
        if not steps:
            continue
        mean = {s: sum(c[s] for c in seeds.values()) / len(seeds) for s in steps}
        peak = max(steps, key=lambda s: mean[s])
        print(f"| {task} | {dn} % | {n} | {method} | {len(seeds)} | {mean[peak]:.0f} | {peak} | {mean[steps[-1]]:.0f} |")


if __name__ == "__main__":
    main()
