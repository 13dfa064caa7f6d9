#!/usr/bin/env python3
"""Plots deterministic evaluation returns of run directories' progress.csv.

    python3 tools/plot_progress.py OUT.png RUN_DIR[:LABEL] ...

A development tool for notes and docs (matplotlib); mgail's own reports
draw their figures in Rust.
"""
import csv
import sys
from collections import defaultdict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt


def main():
    out, runs = sys.argv[1], sys.argv[2:]
    by_env = defaultdict(list)
    for spec in runs:
        path, _, label = spec.partition(":")
        env = open(f"{path}/config.toml").read().split('env_id = "')[1].split('"')[0]
        xs, ys = [], []
        with open(f"{path}/progress.csv") as f:
            for row in csv.DictReader(f):
                if row["eval_return"]:
                    xs.append(int(row["total_samples"]) / 1e6)
                    ys.append(float(row["eval_return"]))
        by_env[env].append((label or path.rstrip("/").split("/")[-1], xs, ys))
    fig, axes = plt.subplots(1, len(by_env), figsize=(4.2 * len(by_env), 3.4), squeeze=False)
    for ax, (env, curves) in zip(axes[0], sorted(by_env.items())):
        for label, xs, ys in curves:
            ax.plot(xs, ys, label=label, linewidth=1.2)
        ax.set_title(env)
        ax.set_xlabel("samples (millions)")
        ax.set_ylabel("deterministic return (10 episodes)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out, dpi=110)


if __name__ == "__main__":
    main()
