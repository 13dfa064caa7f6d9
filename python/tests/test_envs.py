"""mgail.make against Gymnasium 1.4.0 itself (on MuJoCo 3.17.0): the same
seeds and actions give the same observations, rewards, flags and infos,
bit for bit; Gymnasium's checker passes for every id."""

from __future__ import annotations

import functools
import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import mgail

ALL_IDS = mgail.env_ids()
MUJOCO_IDS = [i for i in ALL_IDS if not i.startswith("Pendulum")]
SEEDS = [0, 7]
# Action dtypes: float64, and float32 as action_space.sample() gives.
DTYPES = ["float64", "float32"]
STEPS = 300


@functools.lru_cache(maxsize=None)
def numpy_norm_is_fused() -> bool:
    """Whether this machine's numpy computes a short vector's norm as
    mgail's tasks do: OpenBLAS's ddot with a fused multiply-add after the
    first square. numpy picks its BLAS kernel by CPU; where the kernel does
    not fuse, Gymnasium's norm-based terms differ from mgail's by one
    rounding now and then. On random 2-vectors, a fusing kernel differs
    from the unfused sqrt(x0² + x1²) somewhere."""
    rng = np.random.default_rng(0)
    return any(np.linalg.norm(x) != math.sqrt(x[0] * x[0] + x[1] * x[1]) for x in rng.standard_normal((2000, 2)))


# Where Gymnasium computes with np.linalg.norm: the rewards of Reacher and
# Pusher, the distance_from_origin info of Ant, Swimmer and Humanoid.
NORM_REWARD = ("Reacher", "Pusher")
NORM_INFO = ("Reacher", "Pusher", "Ant", "Swimmer", "Humanoid-v5")


def norm_gap(request: pytest.FixtureRequest, env_id: str, prefixes: tuple[str, ...]) -> None:
    """Marks the test as an expected failure where mgail's norm emulation
    and this machine's numpy differ (strict: it must fail, so a fix shows)."""
    if env_id.startswith(prefixes) and not numpy_norm_is_fused():
        request.applymarker(
            pytest.mark.xfail(
                strict=True,
                reason="numpy's BLAS on this CPU does not fuse the norm's multiply-add, mgail's tasks emulate the fused kernel",
            )
        )


def actions(env: gym.Env, seed: int, n: int, dtype: str = "float64") -> np.ndarray:
    """Actions a little beyond the action box (MuJoCo clamps ctrl, the
    control cost sees the raw action), in ``dtype``: Gymnasium computes a
    float32 action's control cost in float32, as ``action_space.sample()``
    gives them."""
    low = env.action_space.low.astype(np.float64)
    high = env.action_space.high.astype(np.float64)
    return np.random.default_rng(1000 + seed).uniform(1.2 * low, 1.2 * high, size=(n, low.size)).astype(dtype)


@functools.lru_cache(maxsize=None)
def trajectories(env_id: str, seed: int, dtype: str = "float64") -> tuple[list, list]:
    """The same script on mgail.make and gymnasium.make: reset(seed), steps,
    resets without a seed when an episode ends, a reseed half-way."""
    task, kwargs = mgail._mgail.gymnasium_call(env_id)
    out = []
    for env in (mgail.make(env_id), gym.make(task, **kwargs)):
        rows = []
        obs, info = env.reset(seed=seed)
        rows.append(("reset", obs, None, None, None, info))
        for t, a in enumerate(actions(env, seed, STEPS, dtype)):
            if t == STEPS // 2:
                obs, info = env.reset(seed=seed + 100)
                rows.append(("reseed", obs, None, None, None, info))
            obs, reward, terminated, truncated, info = env.step(a)
            rows.append(("step", obs, reward, terminated, truncated, info))
            if terminated or truncated:
                obs, info = env.reset()
                rows.append(("reset", obs, None, None, None, info))
        out.append(rows)
    return out[0], out[1]


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_gymnasium_checker_passes(env_id: str) -> None:
    env = mgail.make(env_id)
    check_env(env.unwrapped, skip_render_check=True)
    assert isinstance(env.unwrapped, mgail.Env)


@pytest.mark.parametrize("dtype", DTYPES)
@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("env_id", MUJOCO_IDS)
def test_same_observations_and_flags_as_gymnasium(env_id: str, seed: int, dtype: str) -> None:
    ours, theirs = trajectories(env_id, seed, dtype)
    assert len(ours) == len(theirs)
    for t, (a, b) in enumerate(zip(ours, theirs)):
        assert a[0] == b[0], f"{env_id} row {t}: {a[0]} vs {b[0]}"
        assert a[1].dtype == b[1].dtype and a[1].shape == b[1].shape
        assert np.array_equal(a[1], b[1]), f"{env_id} row {t}: max |Δobs| = {np.abs(a[1] - b[1]).max()}"
        assert (a[3], a[4]) == (b[3], b[4]), f"{env_id} row {t}: flags {a[3:5]} vs {b[3:5]}"


@pytest.mark.parametrize("dtype", DTYPES)
@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("env_id", MUJOCO_IDS)
def test_same_rewards_as_gymnasium(request: pytest.FixtureRequest, env_id: str, seed: int, dtype: str) -> None:
    norm_gap(request, env_id, NORM_REWARD)
    ours, theirs = trajectories(env_id, seed, dtype)
    got = [r[2] for r in ours if r[0] == "step"]
    want = [float(r[2]) for r in theirs if r[0] == "step"]
    assert len(got) == len(want) == STEPS
    differ = [t for t, (g, w) in enumerate(zip(got, want)) if g != w]
    assert not differ, f"{env_id}: rewards differ at steps {differ[:5]}… ({len(differ)} of {STEPS})"


@pytest.mark.parametrize("dtype", DTYPES)
@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("env_id", MUJOCO_IDS)
def test_same_infos_as_gymnasium(request: pytest.FixtureRequest, env_id: str, seed: int, dtype: str) -> None:
    norm_gap(request, env_id, NORM_INFO)
    ours, theirs = trajectories(env_id, seed, dtype)
    for t, (a, b) in enumerate(zip(ours, theirs)):
        assert set(a[5]) == set(b[5]), f"{env_id} row {t} ({a[0]}): keys {sorted(a[5])} vs {sorted(b[5])}"
        for key, value in b[5].items():
            assert np.array_equal(a[5][key], value), f"{env_id} row {t}: info[{key!r}] {a[5][key]!r} vs {value!r}"


def test_pendulum_torque_arithmetic_follows_the_action_dtype() -> None:
    """Pendulum keeps a float32 torque in float32 in its cost and its
    acceleration (numpy casts the Python constants to float32), so float32
    actions change the trajectory itself, not only the reward."""
    runs = {}
    for dtype in DTYPES:
        for name, env in (("ours", mgail.make("Pendulum-v1")), ("theirs", gym.make("Pendulum-v1"))):
            obs, _ = env.reset(seed=3)
            rows = [obs]
            for a in np.random.default_rng(5).uniform(-2.4, 2.4, size=(400, 1)).astype(dtype):
                obs, reward, *_ = env.step(a)
                rows.append(np.append(obs, reward))
            runs[name, dtype] = rows[1:]
    for dtype in DTYPES:
        differ = [t for t, (a, b) in enumerate(zip(runs["ours", dtype], runs["theirs", dtype])) if not np.array_equal(a, b)]
        assert not differ, f"{dtype}: steps {differ[:5]} differ ({len(differ)} of 400)"
    # The two dtypes part ways: the test would not see a dtype ignored.
    assert not np.array_equal(runs["ours", "float32"][-1], runs["ours", "float64"][-1])


@pytest.mark.parametrize("env_id", MUJOCO_IDS)
def test_same_numbers_after_set_state(env_id: str) -> None:
    task, kwargs = mgail._mgail.gymnasium_call(env_id)
    ours, theirs = mgail.make(env_id), gym.make(task, **kwargs)
    ours.reset(seed=3)
    theirs.reset(seed=3)
    rng = np.random.default_rng(5)
    qpos = theirs.unwrapped.init_qpos + rng.uniform(-0.05, 0.05, theirs.unwrapped.model.nq)
    qvel = theirs.unwrapped.init_qvel + rng.uniform(-0.05, 0.05, theirs.unwrapped.model.nv)
    ours.unwrapped.set_state(qpos, qvel)
    theirs.unwrapped.set_state(qpos, qvel)
    assert np.array_equal(ours.unwrapped.state_vector(), theirs.unwrapped.state_vector())
    for a in actions(theirs, 3, 60):
        o1, r1, d1, c1, _ = ours.step(a)
        o2, r2, d2, c2, _ = theirs.step(a)
        assert np.array_equal(o1, o2)
        assert (d1, c1) == (d2, c2)
        if not env_id.startswith(NORM_REWARD) or numpy_norm_is_fused():
            assert r1 == r2
        assert np.array_equal(ours.unwrapped.state_vector(), theirs.unwrapped.state_vector())
        if d1:
            break


def test_a_mujoco_reset_goes_on_and_is_marked_in_info() -> None:
    """As Gymnasium, the step after a diverged state goes on from MuJoCo's
    reset; unlike it, its info says so (issue #16, item 10)."""
    env = mgail.make("Hopper-v5")
    env.reset(seed=0)
    qpos, qvel = env.unwrapped._raw.qpos_qvel()
    qvel = np.array(qvel)
    qvel[2] = 1e9  # below MuJoCo's bound: the accelerations diverge
    env.unwrapped.set_state(np.array(qpos), qvel)
    obs, reward, _, _, info = env.step(np.zeros(3))
    assert np.all(np.isfinite(obs)) and math.isfinite(reward)
    assert "qacc" in info["mujoco_unstable"] and "reset the simulation" in info["mujoco_unstable"]
    _, _, _, _, info = env.step(np.zeros(3))
    assert "mujoco_unstable" not in info


def test_spaces_are_gymnasiums() -> None:
    for env_id in ["Hopper-v5", "Ant-v5", "Humanoid-v5", "Reacher-v5"]:
        assert mgail.make(env_id).observation_space == gym.make(env_id).observation_space
        assert mgail.make(env_id).action_space == gym.make(env_id).action_space
    # Pendulum observes float32, as Gymnasium's classic-control task.
    ours, theirs = mgail.make("Pendulum-v1"), gym.make("Pendulum-v1")
    assert ours.observation_space == theirs.observation_space
    assert ours.action_space == theirs.action_space
    assert ours.reset(seed=1)[0].dtype == np.float32
    assert np.array_equal(ours.reset(seed=1)[0], theirs.reset(seed=1)[0])


def test_registered_ids_and_time_limits() -> None:
    for task in mgail.tasks():
        spec = gym.spec(f"mgail/{task}")
        assert spec.max_episode_steps == gym.spec(task).max_episode_steps, task
    env = gym.make("mgail/Hopper-v5", ctrl_cost_weight=0.01)
    assert env.unwrapped.env_id == "Hopper-v5:ctrl_cost_weight=0.01"
    # A time limit of one's own, as gymnasium.make's.
    env = mgail.make("Pendulum-v1", max_episode_steps=7)
    env.reset(seed=0)
    flags = [env.step(np.zeros(1))[3] for _ in range(7)]
    assert flags == [False] * 6 + [True]


def test_keyword_arguments_as_gymnasium() -> None:
    ours = mgail.make("Hopper-v5", ctrl_cost_weight=0.01, healthy_z_range=(0.5, 3.0))
    same = mgail.make("Hopper-v5:healthy_z_range=(0.5,3.0)", ctrl_cost_weight=0.01)
    theirs = gym.make("Hopper-v5", ctrl_cost_weight=0.01, healthy_z_range=(0.5, 3.0))
    assert ours.unwrapped.env_id == same.unwrapped.env_id == "Hopper-v5:ctrl_cost_weight=0.01,healthy_z_range=(0.5,3.0)"
    for env in (ours, same, theirs):
        env.reset(seed=2)
    for a in actions(theirs, 2, 50):
        r = [env.step(a) for env in (ours, same, theirs)]
        assert r[0][1] == r[1][1] == r[2][1]
        assert np.array_equal(r[0][0], r[2][0])


def test_bad_ids_arguments_and_actions_are_named() -> None:
    with pytest.raises(ValueError, match="Hopper-v3"):
        mgail.make("Hopper-v3")
    with pytest.raises(ValueError, match="ctrl_cost"):
        mgail.make("Hopper-v5", ctrl_cost=0.1)
    with pytest.raises(TypeError, match="healthy_z_range"):
        mgail.make("Hopper-v5", healthy_z_range={"a": 1})
    env = mgail.make("Hopper-v5")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="4 components, expected 3"):
        env.step(np.zeros(4))
    with pytest.raises(ValueError, match="component 1 is not finite"):
        env.step(np.array([0.0, np.nan, 0.0]))
    with pytest.raises(ValueError, match="qpos has 2 components, expected 6"):
        env.unwrapped.set_state(np.zeros(2), np.zeros(6))


def test_seeding_follows_gymnasium() -> None:
    env = mgail.make("Hopper-v5")
    first = env.reset(seed=11)[0]
    # No seed: the generator goes on; the same seed again: the same start.
    assert not np.array_equal(env.reset()[0], first)
    assert np.array_equal(env.reset(seed=11)[0], first)
    # The generator is Gymnasium's: np_random_seed as gymnasium reports it.
    assert env.unwrapped.np_random_seed == 11


def test_rendering_draws_the_state_as_gymnasium_does() -> None:
    """``render_mode="rgb_array"``: Gymnasium's renderer on mgail's state,
    headless (EGL): the frame of Gymnasium's own environment set to the
    same state, and frames that follow the motion. A few small frames."""
    size = dict(width=48, height=32)
    env = mgail.make("Hopper-v5", render_mode="rgb_array", **size)
    reference = gym.make("Hopper-v5", render_mode="rgb_array", **size)
    env.reset(seed=0)
    reference.reset(seed=0)
    first = env.render()
    assert first.shape == (32, 48, 3) and first.dtype == np.uint8 and first.std() > 0
    for _ in range(20):
        env.step(np.ones(3))
    frame = env.render()
    qpos, qvel = env.unwrapped._raw.qpos_qvel()
    reference.unwrapped.set_state(qpos, qvel)
    assert np.array_equal(frame, reference.render())
    assert not np.array_equal(frame, first), "the hopper moved"
    assert env.metadata["render_fps"] == reference.metadata["render_fps"] == 125
    check_env(mgail.make("Hopper-v5", render_mode="rgb_array", **size).unwrapped)
    depth = mgail.make("Hopper-v5", render_mode="depth_array", **size)
    depth.reset(seed=0)
    assert depth.render().shape == (32, 48)
    assert mgail.make("Hopper-v5").unwrapped.render() is None
    with pytest.raises(ValueError, match="Pendulum-v1 does not render"):
        mgail.make("Pendulum-v1", render_mode="rgb_array")
    for e in (env, reference, depth):
        e.close()
