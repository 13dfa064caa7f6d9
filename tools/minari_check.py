#!/usr/bin/env python3
"""Minari interoperability checks (development tool; needs the reference
environment plus `minari[create]==0.5.4`).

    python3 tools/minari_check.py make-fixture OUT_DIR
        writes a small Minari dataset made by Minari itself (Pendulum-v1,
        three episodes) and OUT_DIR/expected.json with facts to compare.
    python3 tools/minari_check.py load DATASET_DIR
        loads a dataset (e.g. one `mgail data export-minari` wrote) with
        Minari and prints what it sees.
"""
import json
import os
import shutil
import sys
import tempfile


def make_fixture(out):
    root = tempfile.mkdtemp()
    os.environ["MINARI_DATASETS_PATH"] = root
    import gymnasium as gym
    import minari

    env = minari.DataCollector(gym.make("Pendulum-v1"))
    for ep, steps in enumerate([30, 45, 200]):
        env.reset(seed=ep)
        env.action_space.seed(ep)
        for _ in range(steps):
            _, _, term, trunc, _ = env.step(env.action_space.sample())
            if term or trunc:
                break
    ds = env.create_dataset(dataset_id="pendulum/fixture-v0", algorithm_name="random", author="mgail tests",
                            author_email="none", code_permalink="none")
    shutil.rmtree(out, ignore_errors=True)
    shutil.copytree(os.path.join(root, "pendulum", "fixture-v0"), out)
    expected = []
    for e in ds.iterate_episodes():
        expected.append({
            "length": int(len(e.rewards)),
            "reward_sum": float(e.rewards.sum()),
            "first_obs": [float(x) for x in e.observations[0]],
            "last_obs": [float(x) for x in e.observations[-1]],
            "truncated_last": bool(e.truncations[-1]),
        })
    with open(os.path.join(out, "expected.json"), "w") as f:
        json.dump(expected, f)
    print(f"wrote {out}: {ds.total_episodes} episodes, {ds.total_steps} steps")


def load(path):
    import minari

    ds = minari.MinariDataset(os.path.join(path, "data"))
    eps = list(ds.iterate_episodes())
    print(f"{ds.spec.dataset_id}: {ds.total_episodes} episodes, {ds.total_steps} steps, env {ds.spec.env_spec.id}")
    print(f"observation space {ds.observation_space}, action space {ds.action_space}")
    print(f"first episode: {len(eps[0].rewards)} steps, return {eps[0].rewards.sum():.3f}")


if __name__ == "__main__":
    {"make-fixture": make_fixture, "load": load}[sys.argv[1]](sys.argv[2])
