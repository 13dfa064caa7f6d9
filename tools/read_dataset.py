#!/usr/bin/env python3
"""Reads an mgail dataset file with numpy alone and prints what is in it.

    python3 tools/read_dataset.py FILE.npz [--check]

With --check it also verifies the invariants mgail guarantees (shapes agree,
values finite, s' of a transition is the next s within an episode) and
exits non-zero if one fails. Needs only numpy.
"""
import json
import sys

import numpy as np


def main():
    path = sys.argv[1]
    check = "--check" in sys.argv[2:]
    with np.load(path) as d:
        arrays = {k: d[k] for k in d.files}
    meta = json.loads(arrays.pop("metadata").tobytes())
    for name, a in arrays.items():
        print(f"{name:<18} {str(a.dtype):<8} {a.shape}")
    print(f"env {meta['env_id']}, role {meta['role']}, seed {meta['seed']}, format {meta['format']}")
    if not check:
        return 0
    obs, nxt, ep = arrays["observations"], arrays["next_observations"], arrays["episode_id"]
    n = len(arrays["rewards"])
    assert obs.shape == nxt.shape and obs.shape[0] == n, "observation shapes"
    assert arrays["actions"].shape[0] == n and ep.shape == (n,), "row counts"
    for name in ("observations", "actions", "rewards", "next_observations"):
        assert np.isfinite(arrays[name]).all(), f"{name} not finite"
    same = ep[1:] == ep[:-1]
    assert (np.diff(ep) >= 0).all(), "episode ids decrease"
    assert (nxt[:-1][same] == obs[1:][same]).all(), "s' != next s within an episode"
    ends = arrays["terminated"] | arrays["truncated"]
    assert not ends[:-1][same].any(), "an episode goes on after its end"
    print(f"ok: {n} transitions, {len(np.unique(ep))} episodes")
    return 0


if __name__ == "__main__":
    sys.exit(main())
