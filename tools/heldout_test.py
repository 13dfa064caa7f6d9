#!/usr/bin/env python3
"""Held-out discriminator scores of an exported grid, method against
GAIL (issue #20's classification claim): per cell, the mean of
`heldout_acc` and `heldout_logloss` over the final-return window (the
evaluations after summary.json's `final_return.after_iteration`, as the
report's held-out tables), then per method and non-expert set the mean over seeds
and the exact two-sided permutation p of equal means against GAIL's
seeds (every relabelling; the report's test, here on these columns).

    python3 tools/heldout_test.py EXPORT
"""
import csv
import itertools
import json
import re
import statistics
import sys
from pathlib import Path


def window_means(cell):
    """The cell's held-out scores averaged over its final-return window,
    the evaluations after `final_return.after_iteration` of its
    summary.json (the rule the report uses; not recomputed here)."""
    rows = [r for r in csv.DictReader(open(cell / "progress.csv", newline="")) if r.get("heldout_acc")]
    if not rows:
        return None
    after = json.loads((cell / "summary.json").read_text())["final_return"]["after_iteration"]
    w = [r for r in rows if int(r["iteration"]) > after] or rows[-1:]
    return tuple(statistics.mean(float(r[c]) for r in w) for c in ("heldout_acc", "heldout_logloss"))


def permutation_p(a, b):
    pooled, n = a + b, len(a)
    obs = abs(statistics.mean(a) - statistics.mean(b))
    hits = total = 0
    for idx in itertools.combinations(range(len(pooled)), n):
        x = [pooled[i] for i in idx]
        y = [pooled[i] for i in range(len(pooled)) if i not in idx]
        total += 1
        hits += abs(statistics.mean(x) - statistics.mean(y)) >= obs - 1e-12
    return hits / total


def main():
    export = Path(sys.argv[1])
    cells = {}
    for cell in sorted((export / "cells").iterdir()):
        m = re.match(r".*_ne(\d+)_n\d+_k\d+_([a-z]+(?:_l[0-9.]+)?(?:_w[0-9.]+)?)_s(\d+)_", cell.name)
        scores = window_means(cell) if m and (cell / "summary.json").is_file() else None
        if scores:
            cells.setdefault((m.group(2), m.group(1)), []).append(scores)
    gail = next((v for (meth, _), v in cells.items() if meth == "gail"), None)
    if gail is None:
        sys.exit(f"heldout_test: no GAIL cell with held-out scores in {export}/cells")
    print("| method | D_N | seeds | accuracy | p vs GAIL | log-loss | p vs GAIL |")
    print("|---|---|---|---|---|---|---|")
    for (meth, ne), v in sorted(cells.items()):
        acc, ll = [s[0] for s in v], [s[1] for s in v]
        if meth == "gail":
            print(f"| {meth} | (all) | {len(v)} | {statistics.mean(acc):.3f} | – | {statistics.mean(ll):.3f} | – |")
            continue
        pa = permutation_p(acc, [s[0] for s in gail])
        pl = permutation_p(ll, [s[1] for s in gail])
        print(f"| {meth} | {ne} % | {len(v)} | {statistics.mean(acc):.3f} | {pa:.3f} | {statistics.mean(ll):.3f} | {pl:.3f} |")


if __name__ == "__main__":
    main()
