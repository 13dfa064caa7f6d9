"""Datasets from Python: numpy arrays in, the library's validation, the
same .npz files as the CLI's."""

from __future__ import annotations

import json

import numpy as np
import pytest

import mgail

FIELDS = ["observations", "actions", "rewards", "next_observations", "terminated", "truncated", "episode_id"]


def arrays(n: int = 6, d: int = 3, k: int = 1) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(0)
    obs = rng.standard_normal((n + 1, d))
    return {
        "observations": obs[:-1],
        "actions": rng.standard_normal((n, k)),
        "rewards": rng.standard_normal(n),
        "next_observations": obs[1:],
        "terminated": np.array([False] * (n - 1) + [True]),
        "truncated": np.zeros(n, bool),
        "episode_id": np.zeros(n, np.int64),
    }


def test_save_then_load_round_trips(tmp_path) -> None:
    a = arrays()
    mgail.save_dataset(tmp_path / "d.npz", env_id="Pendulum-v1", **a)
    d = mgail.load_dataset(tmp_path / "d.npz")
    assert len(d) == 6 and d.env_id == "Pendulum-v1"
    for f in FIELDS:
        got = getattr(d, f)
        assert got.dtype == np.asarray(a[f]).dtype and np.array_equal(got, a[f]), f
    assert d.metadata["env_id"] == "Pendulum-v1" and d.metadata["format"] == "mgail-dataset/1"
    # numpy alone reads the file, with the same arrays and metadata.
    raw = np.load(tmp_path / "d.npz")
    assert np.array_equal(raw["observations"], a["observations"])
    assert json.loads(raw["metadata"].tobytes()) == d.metadata
    # A Dataset saves as it was loaded (metadata kept).
    mgail.save_dataset(tmp_path / "e.npz", d)
    e = mgail.load_dataset(tmp_path / "e.npz")
    assert e.metadata == d.metadata and all(np.array_equal(getattr(e, f), getattr(d, f)) for f in FIELDS)


def test_collected_datasets_are_the_clis(pendulum) -> None:
    d = mgail.load_dataset(pendulum["expert"])
    assert d.metadata["role"] == "expert" and d.metadata["source"]["iteration"] == 4
    assert len(d) == 400 and np.all(np.diff(d.episode_id) >= 0)
    ne = mgail.load_dataset(pendulum["non_expert"])
    assert len(ne) == 600 and ne.metadata["role"] == "non-expert"


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda a: a["observations"].__setitem__((2, 1), np.nan), "observations"),
        (lambda a: a.__setitem__("actions", a["actions"][:-1]), "actions"),
        (lambda a: a["terminated"].__setitem__(2, True), "terminated"),
        (lambda a: a.__setitem__("next_observations", a["next_observations"][:, :2]), "next_observations"),
    ],
)
def test_invalid_arrays_are_refused_naming_the_array(tmp_path, change, message) -> None:
    a = arrays()
    change(a)
    with pytest.raises(ValueError, match=message):
        mgail.save_dataset(tmp_path / "bad.npz", env_id="Pendulum-v1", **a)
    assert not (tmp_path / "bad.npz").exists()


def test_missing_arrays_metadata_and_files_are_named(tmp_path) -> None:
    a = arrays()
    del a["episode_id"]
    with pytest.raises(ValueError, match="episode_id"):
        mgail.save_dataset(tmp_path / "x.npz", env_id="Pendulum-v1", **a)
    with pytest.raises(ValueError, match="env_id"):
        mgail.save_dataset(tmp_path / "x.npz", **arrays())
    with pytest.raises(ValueError, match="metadata.rol"):
        mgail.save_dataset(tmp_path / "x.npz", metadata={"rol": "x"}, **arrays())
    with pytest.raises(ValueError, match="nothing.npz"):
        mgail.load_dataset(tmp_path / "nothing.npz")


def test_minari_round_trip(tmp_path, pendulum) -> None:
    d = mgail.load_dataset(pendulum["expert"])
    mgail.export_minari(d, tmp_path / "minari")
    back = mgail.import_minari(tmp_path / "minari")
    for f in FIELDS:
        assert np.array_equal(getattr(back, f), getattr(d, f)), f
