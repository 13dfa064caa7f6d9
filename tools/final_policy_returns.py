#!/usr/bin/env python3
"""Each exported cell's final policy, evaluated with and without action
clipping (issue #20's reading of below-random returns).

    python3 tools/final_policy_returns.py EXPORT [--episodes 20] [--seed 7]
        [--mgail target/release/mgail] [--csv OUT.csv]

EXPORT is a `mgail grid export --final-policies` folder. For every cell
that kept its last policy (`checkpoints.csv`), runs `mgail policy eval`
twice on the same trajectories' seeds: as trained (the environment's
reward on the policy's action, what the report's returns are) and with
`--clip-actions` (the control cost of the action clipped to the box; the
MuJoCo physics is the same, since MuJoCo clamps the controls). Prints a
table per method and non-expert set (mean over seeds of each), and writes
every cell's row to --csv. The gap between the two is what the policy's
actions outside the box cost it. All the evaluation is mgail's; this only
collects it.
"""
import argparse
import csv
import re
import statistics
import subprocess
import sys
import tomllib
from pathlib import Path

RETURN = re.compile(r"return (-?[0-9.]+(?:e[-+]?[0-9]+)?) ± ([0-9.]+(?:e[-+]?[0-9]+)?) over (\d+) episodes")


def evaluate(mgail, checkpoint, episodes, seed, clip):
    cmd = [mgail, "policy", "eval", "--checkpoint", str(checkpoint), "--episodes", str(episodes), "--seed", str(seed)]
    if clip:
        cmd.append("--clip-actions")
    out = subprocess.run(cmd, capture_output=True, text=True)
    if out.returncode != 0:
        sys.exit(f"final_policy_returns: `{' '.join(cmd)}` failed:\n{out.stderr}")
    m = RETURN.search(out.stdout)
    if not m:
        sys.exit(f"final_policy_returns: no return in the output of `{' '.join(cmd)}`: {out.stdout!r}")
    return float(m.group(1)), float(m.group(2))


def label(config):
    m = config["method"]
    name = {"gail": "GAIL", "u-gail": "U-GAIL", "v-gail": "V-GAIL", "m-gail": "M-GAIL", "mm-gail": "MM-GAIL", "pu-gail": "PU-GAIL"}.get(m["method"], m["method"])
    if m["method"] in ("u-gail", "v-gail", "m-gail", "mm-gail"):
        name += f" λ={m['lambda']:g}"
    if m["method"] == "mm-gail":
        name += f" ω={m['omega']:g}"
    return name


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("export", type=Path)
    p.add_argument("--episodes", type=int, default=20)
    p.add_argument("--seed", type=int, default=7)
    p.add_argument("--mgail", default="target/release/mgail")
    p.add_argument("--csv", type=Path)
    a = p.parse_args()
    cells = sorted(c for c in (a.export / "cells").iterdir() if (c / "checkpoints.csv").is_file())
    if not cells:
        sys.exit(f"final_policy_returns: no cell of {a.export}/cells kept its final policy (export with --final-policies)")
    rows = []
    for cell in cells:
        config = tomllib.loads((cell / "config.toml").read_text())
        with open(cell / "checkpoints.csv", newline="") as f:
            last = list(csv.DictReader(f))[-1]
        ne = re.search(r"_ne(\d+)_", cell.name)
        ret, ret_sd = evaluate(a.mgail, cell / last["path"], a.episodes, a.seed, False)
        clip, clip_sd = evaluate(a.mgail, cell / last["path"], a.episodes, a.seed, True)
        rows.append({
            "cell": cell.name, "env": config["env_id"], "method": label(config), "non_expert": ne.group(1) if ne else "",
            "seed": config["seed"], "iteration": int(last["iteration"]),
            "return": ret, "return_sd": ret_sd, "clipped": clip, "clipped_sd": clip_sd,
        })
    if a.csv:
        with open(a.csv, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
    print(f"{a.episodes} episodes per policy, reset seed {a.seed}; mean over seeds (min, max)\n")
    print("| task | D_N | method | seeds | return | clipped | clipped − return |")
    print("|---|---|---|---|---|---|---|")
    groups = {}
    for r in rows:
        groups.setdefault((r["env"], r["non_expert"], r["method"]), []).append(r)
    for (env, ne, method), g in groups.items():
        ret = [r["return"] for r in g]
        clip = [r["clipped"] for r in g]
        span = lambda xs: f"{statistics.mean(xs):.0f} ({min(xs):.0f}, {max(xs):.0f})"
        gap = statistics.mean(c - r for c, r in zip(clip, ret))
        print(f"| {env} | {ne} % | {method} | {len(g)} | {span(ret)} | {span(clip)} | {gap:.0f} |")


if __name__ == "__main__":
    main()
