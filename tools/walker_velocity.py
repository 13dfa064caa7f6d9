#!/usr/bin/env python3
"""Return and forward velocity of Walker2d-v5 datasets (a development tool).

    .deps/reference-venv/bin/python tools/walker_velocity.py FILE.npz...
    .deps/reference-venv/bin/python tools/walker_velocity.py --pick 716.8 FILE.npz...

Prints, per file, the mean return of its complete episodes, the mean of
observation component 8 (`qvel[0]`, the root's forward velocity, clipped to
±10 by Walker2d-v5) and the fraction of transitions moving forward. With
`--pick TARGET`, prints last the file of negative mean velocity whose return
is nearest TARGET (tools/walker-backward.sh uses it to choose a backward
walker as good as the reproduction's 50 % set). Needs numpy (the reference
venv has it).
"""

import argparse
import sys

import numpy as np


def stats(path):
    d = np.load(path, allow_pickle=False)
    ends = d["terminated"] | d["truncated"]
    episodes = d["episode_id"]
    complete = set(episodes[ends].tolist())
    returns = [d["rewards"][episodes == e].sum() for e in sorted(complete)]
    v = d["observations"][:, 8]
    return (float(np.mean(returns)) if returns else float("nan")), float(v.mean()), float((v > 0).mean())


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--pick", type=float, help="choose the backward walker whose return is nearest this")
    p.add_argument("files", nargs="+")
    args = p.parse_args()
    rows = [(f, *stats(f)) for f in args.files]
    for f, ret, v, fwd in rows:
        print(f"{f}\treturn {ret:.1f}\tmean x-velocity {v:.3f}\tforward {100 * fwd:.0f} %")
    if args.pick is not None:
        backward = [r for r in rows if r[2] < 0]
        if not backward:
            sys.exit("no file has a negative mean velocity")
        print(min(backward, key=lambda r: abs(r[1] - args.pick))[0])


if __name__ == "__main__":
    main()
