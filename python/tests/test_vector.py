"""mgail.make_vec against a loop of mgail.make (Gymnasium's own
SyncVectorEnv over mgail's environments): the same observations, rewards,
flags and infos, with next-step autoreset and seeds seed + i."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import mgail


def loop_of_make(env_id: str, n: int) -> gym.vector.SyncVectorEnv:
    return gym.vector.SyncVectorEnv([lambda: mgail.make(env_id) for _ in range(n)])


def assert_same_step(a: tuple, b: tuple, where: str) -> None:
    for name, x, y in zip(["obs", "rewards", "terminated", "truncated"], a[:4], b[:4]):
        assert x.dtype == y.dtype, f"{where}: {name} dtype {x.dtype} vs {y.dtype}"
        assert np.array_equal(x, y), f"{where}: {name} {x} vs {y}"
    assert set(a[4]) == set(b[4]), f"{where}: info keys {sorted(a[4])} vs {sorted(b[4])}"
    for key in b[4]:
        assert np.array_equal(a[4][key], b[4][key]), f"{where}: info[{key!r}] {a[4][key]} vs {b[4][key]}"


@pytest.mark.parametrize(
    ("env_id", "n", "threads", "dtype"),
    [("Hopper-v5", 3, 1, "float64"), ("Hopper-v5", 3, 2, "float64"), ("Pendulum-v1", 4, 2, "float64"), ("Humanoid-v5", 2, 2, "float64"),
     ("Ant-v5", 2, 1, "float64"), ("Hopper-v5", 3, 2, "float32"), ("Pendulum-v1", 4, 2, "float32"), ("Ant-v5", 2, 2, "float32")],
)
def test_make_vec_matches_a_loop_of_make(env_id: str, n: int, threads: int, dtype: str) -> None:
    ours, loop = mgail.make_vec(env_id, n, threads=threads), loop_of_make(env_id, n)
    assert ours.threads == threads
    assert ours.single_observation_space == loop.single_observation_space
    assert ours.single_action_space == loop.single_action_space
    assert ours.observation_space == loop.observation_space
    o1, i1 = ours.reset(seed=5)
    o2, i2 = loop.reset(seed=5)
    assert_same_step((o1, np.zeros(n), np.zeros(n, bool), np.zeros(n, bool), i1), (o2, np.zeros(n), np.zeros(n, bool), np.zeros(n, bool), i2), "reset")
    rng = np.random.default_rng(3)
    low, high = loop.single_action_space.low, loop.single_action_space.high
    ends = 0
    for t in range(400):
        # float32 rows reach each mgail.make as float32 (SyncVectorEnv
        # passes them on), whose control costs are then float32's.
        a = rng.uniform(low, high, size=(n, low.size)).astype(dtype)
        r1, r2 = ours.step(a), loop.step(a)
        assert_same_step(r1, r2, f"{env_id} step {t}")
        ends += int(np.sum(r1[2] | r1[3]))
        if t == 200:
            # A reseed of some sub-environments only.
            mask = np.arange(n) % 2 == 0
            o1, i1 = ours.reset(seed=[None] * n, options={"reset_mask": mask})
            o2, i2 = loop.reset(seed=[None] * n, options={"reset_mask": mask})
            assert np.array_equal(o1, o2)
    # The run must have gone through autoresets for the test to mean anything.
    assert ends > 0, f"{env_id}: no episode ended in 400 steps"


def test_seeds_are_seed_plus_index_and_threads_change_nothing() -> None:
    vec = mgail.make_vec("Walker2d-v5", 3, threads=2)
    obs, _ = vec.reset(seed=40)
    for i in range(3):
        single, _ = mgail.make("Walker2d-v5").reset(seed=40 + i)
        assert np.array_equal(obs[i], single)
    one = mgail.make_vec("Walker2d-v5", 3, threads=1)
    one.reset(seed=40)
    rng = np.random.default_rng(0)
    for _ in range(100):
        a = rng.uniform(-1, 1, size=(3, 6))
        assert_same_step(vec.step(a), one.step(a), "threads")


def test_gymnasium_make_vec_uses_the_native_vector_env() -> None:
    vec = gym.make_vec("mgail/Hopper-v5", num_envs=2)
    assert isinstance(vec.unwrapped, mgail.VectorEnv)
    assert vec.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    sync = gym.make_vec("mgail/Hopper-v5", num_envs=2, vectorization_mode="sync")
    assert isinstance(sync, gym.vector.SyncVectorEnv)


def test_time_limit_and_errors() -> None:
    vec = mgail.make_vec("Pendulum-v1", 2, max_episode_steps=5)
    with pytest.raises(ValueError, match="call reset"):
        vec.step(np.zeros((2, 1)))
    vec.reset(seed=0)
    truncated = [vec.step(np.zeros((2, 1)))[3].tolist() for _ in range(6)]
    # Truncated at step 5, reset on step 6 (flags false again).
    assert truncated == [[False, False]] * 4 + [[True, True], [False, False]]
    with pytest.raises(ValueError, match=r"actions of shape \[2, 3\], expected \(2, 1\)"):
        vec.step(np.zeros((2, 3)))
    with pytest.raises(ValueError, match="num_envs must be at least 1"):
        mgail.make_vec("Pendulum-v1", 0)
    with pytest.raises(ValueError, match="autoreset"):
        mgail.make_vec("Pendulum-v1", 2, autoreset_mode=gym.vector.AutoresetMode.SAME_STEP)


def test_mujoco_resets_are_marked_per_sub_environment() -> None:
    """A sub-environment whose step diverged (MuJoCo reset it) carries
    ``mujoco_unstable`` in the vector info as ``mgail.make`` does in its own
    info, with the mask ``_mujoco_unstable``; Gymnasium's SyncVectorEnv over
    ``mgail.make`` gives the same arrays (issue #16). With this reset noise
    some of the six first steps diverge and some do not."""
    env_id = "Hopper-v5:reset_noise_scale=10000.0"
    ours, theirs = mgail.make_vec(env_id, num_envs=6), loop_of_make(env_id, 6)
    (o1, _), (o2, _) = ours.reset(seed=0), theirs.reset(seed=0)
    assert np.array_equal(o1, o2)
    actions = np.zeros((6, 3))
    a, b = ours.step(actions), theirs.step(actions)
    assert_same_step(a, b, "step 1")
    mask = a[4]["_mujoco_unstable"]
    assert mask.any() and not mask.all(), mask
    assert all(("reset the simulation" in m) == bool(k) for m, k in zip(map(str, a[4]["mujoco_unstable"]), mask))
    a, b = ours.step(actions), theirs.step(actions)
    assert_same_step(a, b, "step 2")
    assert "mujoco_unstable" not in a[4]
