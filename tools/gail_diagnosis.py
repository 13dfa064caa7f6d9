#!/usr/bin/env python3
"""Two checks behind the Ant-v5 reading of docs/reproduction.md. A
development tool, not part of mgail.

    python3 tools/gail_diagnosis.py discriminator RUN_DIR...
        median discriminator loss and reward of each run's second half,
        from its progress.csv (every row, or the evaluated rows of an export)
    .deps/reference-venv/bin/python tools/gail_diagnosis.py actions POLICY [--episodes 3]
        a policy checkpoint's deterministic return in Gymnasium's own
        environment, with its actions as given and clipped to the action box,
        and the mean |action| (the venv is made by tools/gym_reference.py)
"""

import argparse
import csv
import json
import statistics
import struct
from pathlib import Path


def discriminator(dirs):
    for d in dirs:
        with open(Path(d) / "progress.csv") as f:
            rows = list(csv.DictReader(f))
        last = max(int(r["iteration"]) for r in rows)
        half = [r for r in rows if r["disc_loss"] and int(r["iteration"]) > last / 2]
        loss = statistics.median(float(r["disc_loss"]) for r in half)
        reward = statistics.median(float(r["mean_reward"]) for r in half)
        print(f"{d}: median discriminator loss {loss:.4f}, median reward {reward:.4f} over {len(half)} rows")


def load_policy(path):
    """(env_id, layers, log_std) of an mgail policy file (safetensors)."""
    import numpy as np

    data = Path(path).read_bytes()
    n = struct.unpack("<Q", data[:8])[0]
    header = json.loads(data[8:8 + n])
    meta = header.pop("__metadata__")
    start, end = header["params"]["data_offsets"]
    params = np.frombuffer(data[8 + n + start:8 + n + end], dtype="<f4").astype(np.float64)
    sizes = json.loads(meta["sizes"])
    layers, i = [], 0
    for a, b in zip(sizes[:-1], sizes[1:]):
        w = params[i:i + a * b].reshape(a, b)  # n_in × n_out, row-major
        i += a * b
        layers.append((w, params[i:i + b]))
        i += b
    return json.loads(meta["env_id"]), layers, params[i:]


def actions(path, episodes):
    import numpy as np

    from gym_reference import make

    env_id, layers, _ = load_policy(path)

    def mean(obs):
        x = obs
        for j, (w, b) in enumerate(layers):
            x = x @ w + b
            if j < len(layers) - 1:
                x = np.tanh(x)
        return x

    for clip in (False, True):
        env, returns, sizes = make(env_id), [], []
        for ep in range(episodes):
            obs, _ = env.reset(seed=ep)
            total, done = 0.0, False
            while not done:
                a = mean(obs)
                sizes.append(float(np.abs(a).mean()))
                if clip:
                    a = np.clip(a, env.action_space.low, env.action_space.high)
                obs, r, term, trunc, _ = env.step(a)
                total += r
                done = term or trunc
            returns.append(float(total))
        label = "clipped" if clip else "as given"
        print(f"{env_id}, actions {label}: returns {[round(x, 1) for x in returns]}, mean |a| {statistics.mean(sizes):.2f}")


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)
    d = sub.add_parser("discriminator")
    d.add_argument("dirs", nargs="+")
    a = sub.add_parser("actions")
    a.add_argument("policy")
    a.add_argument("--episodes", type=int, default=3)
    args = p.parse_args()
    if args.cmd == "discriminator":
        discriminator(args.dirs)
    else:
        actions(args.policy, args.episodes)


if __name__ == "__main__":
    main()
