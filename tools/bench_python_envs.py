#!/usr/bin/env python3
"""Vector-environment throughput from Python, side by side in one run:
mgail.make_vec (the loop in Rust threads), Gymnasium's SyncVectorEnv and
AsyncVectorEnv (gymnasium.make_vec), and EnvPool (envpool.make_gymnasium,
if installed), on the same tasks, numbers of environments and threads.

Every backend steps the same pre-drawn random actions (float32, as
action_space.sample() gives) with autoreset; the figure is environment
steps per second over the timed steps, after a warm-up, the median of
`--rounds` measurements taken in turn (backend after backend, so that a
shared machine's drift hits them alike). Prints a Markdown table with the
ratios, and the machine.

    python tools/bench_python_envs.py [--envs Hopper-v5 ...] [--num-envs 1 2 8 16] [--threads 2] [--seconds 1] [--rounds 3]
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import gymnasium as gym
import numpy as np

import mgail

try:
    import envpool
except ImportError:  # EnvPool is optional
    envpool = None


def make(backend: str, env_id: str, n: int, threads: int):
    if backend == "mgail":
        return mgail.make_vec(env_id, n, threads=min(threads, n))
    if backend in ("sync", "async"):
        return gym.make_vec(env_id, n, vectorization_mode=backend)
    if backend == "envpool":
        return envpool.make_gymnasium(env_id, num_envs=n, batch_size=n, num_threads=min(threads, n), seed=0)
    raise ValueError(backend)


def steps_per_second(backend: str, env_id: str, n: int, threads: int, seconds: float) -> float:
    envs = make(backend, env_id, n, threads)
    space = envs.single_action_space
    rng = np.random.default_rng(0)
    actions = rng.uniform(space.low, space.high, size=(512, n, space.shape[0])).astype(np.float32)
    if backend == "envpool":
        envs.reset()
    else:
        envs.reset(seed=0)
    for t in range(100):  # warm-up
        envs.step(actions[t % 512])
    steps, start = 0, time.perf_counter()
    while True:
        for t in range(50):
            envs.step(actions[(steps + t) % 512])
        steps += 50
        elapsed = time.perf_counter() - start
        if elapsed >= seconds:
            break
    envs.close()
    return steps * n / elapsed


def machine() -> str:
    cpu = "unknown CPU"
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    versions = f"mgail {mgail.__version__}, gymnasium {gym.__version__}, numpy {np.__version__}"
    if envpool is not None:
        versions += f", envpool {envpool.__version__}"
    return f"{cpu}, {os.cpu_count()} cores; Python {platform.python_version()}; {versions}"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--envs", nargs="+", default=["Hopper-v5", "HalfCheetah-v5", "Ant-v5"])
    p.add_argument("--num-envs", nargs="+", type=int, default=[1, 2, 8, 16])
    p.add_argument("--threads", type=int, default=os.cpu_count() or 1, help="threads of mgail and EnvPool (at most one per env)")
    p.add_argument("--seconds", type=float, default=1.0, help="timed seconds per measurement")
    p.add_argument("--rounds", type=int, default=3, help="measurements per backend, taken in turn; the median is shown")
    p.add_argument("--backends", nargs="+", default=["mgail", "envpool", "sync", "async"])
    args = p.parse_args()
    backends = [b for b in args.backends if b != "envpool" or envpool is not None]
    print(f"machine: {machine()}")
    print(f"threads (mgail, EnvPool): {args.threads}; median of {args.rounds} × {args.seconds:g} s per figure\n")
    header = ["task", "envs"] + [f"{b} steps/s" for b in backends]
    ratios = [b for b in ("envpool", "async", "sync") if b in backends and "mgail" in backends]
    header += [f"mgail / {b}" for b in ratios]
    print("| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    for env_id in args.envs:
        for n in args.num_envs:
            runs: dict[str, list[float]] = {b: [] for b in backends}
            for _ in range(args.rounds):
                for b in backends:
                    runs[b].append(steps_per_second(b, env_id, n, args.threads, args.seconds))
            rate = {b: float(np.median(r)) for b, r in runs.items()}
            cells = [env_id, str(n)] + [f"{rate[b]:,.0f}" for b in backends] + [f"{rate['mgail'] / rate[b]:.2f}×" for b in ratios]
            print("| " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
