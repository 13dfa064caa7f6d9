#!/usr/bin/env python3
"""One environment step of every MuJoCo v5 task: mgail's (`mgail env bench`,
which times its step against `frame_skip × mj_step` on the same trajectory)
next to Gymnasium 1.4.0's `env.step`, in the same run.

Times are CPU time of the stepping thread (`CLOCK_THREAD_CPUTIME_ID` on
both sides), not wall time: on a loaded machine wall time mostly measures
how long other processes held the core. The machine may be shared: each round measures every task with mgail and
then with Gymnasium, one after the other, so that a busy neighbour hits a
pair alike; the table gives the median over rounds of each figure and of
each round's ratio, and the load average seen during the run.

    python tools/bench_env_suite.py [--mgail target/release/mgail] [--steps 20000] [--rounds 3] [--envs ID ...] > table.md

Gymnasium steps float64 actions drawn uniformly in the action box (as
mgail's bench does), resetting when an episode ends; its figure includes
its wrappers of `gym.make` (time limit, order enforcing, passive checker),
as a user would run it.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import time

import gymnasium as gym
import numpy as np

TASKS = [
    "InvertedPendulum-v5",
    "InvertedDoublePendulum-v5",
    "Reacher-v5",
    "Swimmer-v5",
    "Pusher-v5",
    "HalfCheetah-v5",
    "Hopper-v5",
    "Walker2d-v5",
    "Ant-v5",
    "Humanoid-v5",
    "HumanoidStandup-v5",
]

# Humanoid with every optional observation part off: what the parts cost.
BARE_HUMANOID = (
    "Humanoid-v5:include_cfrc_ext_in_observation=False,include_cinert_in_observation=False,"
    "include_cvel_in_observation=False,include_qfrc_actuator_in_observation=False"
)


def gym_call(env_id: str) -> tuple[str, dict]:
    """Gymnasium's id and keyword arguments of an mgail id (booleans only)."""
    if ":" not in env_id:
        return env_id, {}
    base, args = env_id.split(":", 1)
    kwargs = {}
    for pair in args.split(","):
        key, value = pair.split("=")
        kwargs[key] = {"True": True, "False": False}[value]
    return base, kwargs


def mgail_bench(binary: str, env_id: str, steps: int) -> tuple[int, float, float]:
    """(frame_skip, CPU µs per env step, CPU µs per frame_skip × mj_step):
    the last two columns of `mgail env bench`."""
    out = subprocess.run([binary, "env", "bench", "--env", env_id, "--steps", str(steps)], check=True, capture_output=True, text=True)
    row = out.stdout.strip().splitlines()[-1].split()
    return int(row[1]), float(row[-2]), float(row[-1])


def gym_bench(env_id: str, steps: int) -> float:
    """CPU µs (this thread's) per Gymnasium `env.step` on random actions."""
    base, kwargs = gym_call(env_id)
    env = gym.make(base, **kwargs)
    space = env.action_space
    rng = np.random.default_rng(0)
    actions = rng.uniform(space.low, space.high, size=(steps, space.shape[0]))
    env.reset(seed=0)
    for a in actions[:200]:  # warm-up
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    env.reset(seed=0)
    start = time.thread_time()
    for a in actions:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    secs = time.thread_time() - start
    env.close()
    return 1e6 * secs / steps


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--mgail", default="target/release/mgail")
    p.add_argument("--steps", type=int, default=20000)
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--envs", nargs="*", default=TASKS + [BARE_HUMANOID])
    a = p.parse_args()
    rows: dict[str, list[tuple[int, float, float, float]]] = {e: [] for e in a.envs}
    loads = [os.getloadavg()[0]]
    for r in range(a.rounds):
        for env_id in a.envs:
            skip, ours, mj = mgail_bench(a.mgail, env_id, a.steps)
            theirs = gym_bench(env_id, a.steps)
            rows[env_id].append((skip, ours, mj, theirs))
            loads.append(os.getloadavg()[0])
        # The table so far after every round: a run cut short still reports.
        print_table(rows, loads, r + 1, a.steps)


def print_table(rows: dict[str, list[tuple[int, float, float, float]]], loads: list[float], rounds: int, steps: int) -> None:
    """The Markdown table of the medians over the rounds so far."""
    print(f"\n{platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
          f"gymnasium {gym.__version__}; {rounds} round(s) of {steps} steps; 1-min load average "
          f"{min(loads):.1f}–{max(loads):.1f} during the run\n")
    print("| task | frame_skip | mgail step (µs) | frame_skip × mj_step (µs) | overhead (%) | overhead (ns) | Gymnasium step (µs) | Gymnasium / mgail |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    med = statistics.median
    for env_id, ms in rows.items():
        if not ms:
            continue
        skip = ms[0][0]
        ours, mj, theirs = med(m[1] for m in ms), med(m[2] for m in ms), med(m[3] for m in ms)
        overhead_pct = med((m[1] / m[2] - 1) * 100 for m in ms)
        overhead_ns = med((m[1] - m[2]) * 1000 for m in ms)
        ratio = med(m[3] / m[1] for m in ms)
        name = "Humanoid-v5, no cinert/cvel/qfrc_actuator/cfrc_ext in the observation" if env_id == BARE_HUMANOID else env_id
        print(f"| {name} | {skip} | {ours:.1f} | {mj:.1f} | {overhead_pct:+.1f} | {overhead_ns:+.0f} | {theirs:.1f} | {ratio:.1f}× |", flush=True)


if __name__ == "__main__":
    main()
