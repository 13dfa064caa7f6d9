#!/usr/bin/env python3
"""Two checks behind the Ant-v5 reading of docs/reproduction.md. A
development tool, not part of mgail.

    python3 tools/gail_diagnosis.py discriminator RUN_DIR...
        median discriminator loss and reward of each run's second half,
        from its progress.csv (every row, or the evaluated rows of an export)
    python3 tools/gail_diagnosis.py actions POLICY [--episodes 3]
        a policy checkpoint's deterministic return in Gymnasium's own
        environment, with its actions as given and clipped to the action box,
        and the mean |action|; the policy is read by the mgail package, so run
        it in a venv with `pip install ./python` and Gymnasium
"""

import argparse
import csv
import statistics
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


def actions(path, episodes):
    import numpy as np

    import mgail
    from gym_reference import make

    policy = mgail.load_policy(path)
    for clip in (False, True):
        env, returns, sizes = make(policy.env_id), [], []
        for ep in range(episodes):
            obs, _ = env.reset(seed=ep)
            total, done = 0.0, False
            while not done:
                a = policy.act(obs).astype(np.float64)
                sizes.append(float(np.abs(a).mean()))
                if clip:
                    a = np.clip(a, env.action_space.low, env.action_space.high)
                obs, r, term, trunc, _ = env.step(a)
                total += r
                done = term or trunc
            returns.append(float(total))
        label = "clipped" if clip else "as given"
        print(f"{policy.env_id}, actions {label}: returns {[round(x, 1) for x in returns]}, mean |a| {statistics.mean(sizes):.2f}")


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
