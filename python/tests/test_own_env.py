"""Training on a Gymnasium environment of one's own: ``env=`` a
``gymnasium.Env`` or a factory, stepped by the Rust learner through Python."""

from __future__ import annotations

import csv
import json
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from gymnasium.wrappers import TimeLimit

import mgail

TIMINGS = {"samples_per_sec", "wall_sec"}
SMALL = dict(iterations=4, samples_per_iteration=200, workers=1, config={"eval_episodes": 2, "checkpoint_every": 2})


def rows(out) -> list[dict[str, str]]:
    with open(out / "progress.csv") as f:
        return [{k: v for k, v in r.items() if k not in TIMINGS} for r in csv.DictReader(f)]


class NumpyPendulum(gym.Env):
    """Gymnasium's Pendulum-v1 in numpy with mgail's arithmetic (the cost
    squares the state with ``x * x``; the torque stays in its float32, as
    Gymnasium's and mgail.make's do with the float32 actions that the
    learner hands over in the action space's dtype), so that it gives
    mgail.make's Pendulum-v1 numbers bit for bit. Records the seeds it is
    reset with."""

    def __init__(self) -> None:
        self.observation_space = spaces.Box(-np.array([1, 1, 8], np.float32), np.array([1, 1, 8], np.float32))
        self.action_space = spaces.Box(-2.0, 2.0, shape=(1,), dtype=np.float32)
        self.seeds: list[int | None] = []

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.seeds.append(seed)
        high = np.array([np.pi, 1.0])
        self.state = self.np_random.uniform(low=-high, high=high)
        return self._obs(), {}

    def _obs(self):
        th, thdot = self.state
        return np.array([np.cos(th), np.sin(th), thdot], dtype=np.float32)

    def step(self, action):
        th, thdot = self.state
        u = np.clip(action, -2.0, 2.0)[0]
        assert u.dtype == np.float32
        a = ((th + np.pi) % (2 * np.pi)) - np.pi
        costs = a * a + 0.1 * (thdot * thdot) + 0.001 * (u**2)
        thdot = thdot + (3.0 * 10.0 / 2.0 * np.sin(th) + 3.0 / 1.0 * u) * 0.05
        thdot = np.clip(thdot, -8.0, 8.0)
        self.state = np.array([th + thdot * 0.05, thdot])
        return self._obs(), -float(costs), False, False, {}


def numpy_pendulum() -> gym.Env:
    return TimeLimit(NumpyPendulum(), 200)


class Corridor(gym.Env):
    """A point on a line that must reach x ≥ 1 (terminated, reward 10) before
    20 steps (truncated); reward −0.1 a step."""

    def __init__(self, obs_shape=(2,), action_space=None, bad_obs=False) -> None:
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=obs_shape, dtype=np.float64)
        self.action_space = action_space or spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self.bad_obs = bad_obs

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.x, self.t = float(self.np_random.uniform(-0.5, 0.0)), 0
        return self._obs(), {}

    def _obs(self):
        obs = np.zeros(self.observation_space.shape[0] + self.bad_obs)
        obs[:2] = self.x, self.t / 20
        return obs

    def step(self, action):
        self.x += 0.2 * float(np.clip(action[0], -1, 1))
        self.t += 1
        terminated = self.x >= 1.0
        return self._obs(), 10.0 if terminated else -0.1, bool(terminated), self.t >= 20 and not terminated, {}


def test_a_python_pendulum_gives_the_numbers_of_mgails(tmp_path) -> None:
    """The same run on the pure-numpy Pendulum and on mgail's Rust Pendulum
    (mgail.make's, as a Python environment): identical progress.csv, so the
    wrapper adds nothing of its own; and the run is reproducible."""
    runs = {}
    for name, factory in [("numpy", numpy_pendulum), ("rust", lambda: mgail.make("Pendulum-v1")), ("again", numpy_pendulum)]:
        result = mgail.expert_train(factory, tmp_path / name, env_id="pendulum-test", seed=3, **SMALL)
        runs[name] = rows(result.out)
    assert runs["numpy"] == runs["rust"] == runs["again"]
    assert len(runs["numpy"]) == 4 and runs["numpy"][-1]["eval_return"] != ""
    other = mgail.expert_train(numpy_pendulum, tmp_path / "seed4", env_id="pendulum-test", seed=4, **SMALL)
    assert rows(other.out) != runs["numpy"], "the run's seed reaches the environment"
    # What the run records: the id given, and the Python class in its identity.
    identity = json.loads((tmp_path / "numpy" / "run.json").read_text())["identity"]
    assert identity["config"]["env_id"] == "pendulum-test"
    assert identity["files"]["env"]["python"] == f"{__name__}:NumpyPendulum"


def test_resets_are_seeded_from_the_run(tmp_path) -> None:
    env = TimeLimit(NumpyPendulum(), 200)
    made: list[NumpyPendulum] = []

    def factory():
        made.append(NumpyPendulum())
        return TimeLimit(made[-1], 200)

    mgail.expert_train(factory, tmp_path / "a", env_id="p", seed=0, **SMALL)
    used = [e.seeds for e in made if e.seeds]
    assert all(isinstance(s, int) and 0 <= s < 2**64 for seeds in used for s in seeds)
    # The rollout worker's env first (4 × 200 steps: a reset, then one after
    # each of 4 episodes, each with a new seed), then one env per evaluation
    # (iterations 0, 2, 4), each with the same two seeds: every evaluation
    # sees the same episodes.
    worker, *evaluations = used
    assert len(worker) == 5 and len(set(worker)) == 5
    assert len(evaluations) == 3 and all(e == evaluations[0] for e in evaluations) and len(set(evaluations[0])) == 2
    first = [e.seeds for e in made]
    made.clear()
    mgail.expert_train(factory, tmp_path / "b", env_id="p", seed=0, **SMALL)
    assert [e.seeds for e in made] == first
    # An instance is copied, never stepped itself.
    mgail.expert_train(env, tmp_path / "c", env_id="p", seed=0, **SMALL)
    assert env.unwrapped.seeds == []


def test_gymnasiums_pendulum_learns(tmp_path) -> None:
    """TRPO on Gymnasium's own Pendulum-v1 (gymnasium.make, stepped through
    Python) improves on its initial policy within a small budget."""
    result = mgail.expert_train(gym.make("Pendulum-v1"), tmp_path / "gym", seed=0, iterations=50, samples_per_iteration=2000,
                                workers=2, config={"eval_every": 5, "eval_episodes": 4, "checkpoint_every": 50})
    assert result.out.joinpath("config.toml").read_text().startswith('env_id = "Pendulum-v1"')
    p = result.progress
    evals = p["eval_return"][np.isfinite(p["eval_return"])]
    start = mgail.load_policy(result.out / "checkpoints/policy-000000.safetensors").info["eval_return"]
    # Measured: -1023 at the start, -549 after 100 000 samples; the mean
    # return of the last ten training episodes from -1335 to -710.
    assert evals[-1] > start + 300, (start, evals)
    assert p["mean_return"][-1] > p["mean_return"][0] + 300, p["mean_return"]


def test_gail_on_a_python_environment(tmp_path) -> None:
    """An expert, datasets collected from the environment (matched to it by
    id and sizes), then M-GAIL on it; termination and truncation as the
    environment reports them."""
    expert = mgail.expert_train(Corridor, tmp_path / "expert", env_id="Corridor-v0", seed=0, iterations=6,
                                samples_per_iteration=400, workers=2, config={"eval_episodes": 2, "checkpoint_every": 3})
    last = sorted(expert.out.glob("checkpoints/policy-*.safetensors"))[-1]
    demos = mgail.collect(last, tmp_path / "expert.npz", episodes=6, seed=1, env=Corridor, env_id="Corridor-v0")
    assert demos.metadata["env_id"] == "Corridor-v0"
    # Terminations and truncations kept apart, each where the env put it.
    ends = demos.terminated | demos.truncated
    assert not (demos.terminated & demos.truncated).any() and ends.sum() == 6
    assert np.all(demos.terminated == (demos.next_observations[:, 0] >= 1.0))
    assert np.all(demos.truncated == ((demos.next_observations[:, 1] >= 1.0) & ~demos.terminated))
    mgail.collect(expert.out / "checkpoints/policy-000000.safetensors", tmp_path / "ne.npz", transitions=300, seed=2,
                  role="non-expert", env=Corridor, env_id="Corridor-v0")
    result = mgail.train("m-gail", Corridor, tmp_path / "expert.npz", [tmp_path / "ne.npz"], out=tmp_path / "m-gail",
                         env_id="Corridor-v0", seed=0, iterations=3, samples_per_iteration=200, eval_every=1, workers=1,
                         config={"eval_episodes": 2})
    assert list(result.progress["iteration"]) == [0, 1, 2, 3]
    assert result.discriminator.reward(demos.observations[:3], demos.actions[:3]).shape == (3,)
    assert result.policy.act(np.zeros(2)).shape == (1,)
    # Datasets are matched by id...
    with pytest.raises(ValueError, match=r"expert\.npz: env_id: the data is of Corridor-v0, the run of Corridor-v1"):
        mgail.train("gail", Corridor, tmp_path / "expert.npz", out=tmp_path / "g1", env_id="Corridor-v1", iterations=1)
    # ... and by sizes.
    with pytest.raises(ValueError, match=r"expert\.npz: observations: 2 observation and 1 action components, Corridor-v0 has 3 and 1"):
        mgail.train("gail", lambda: Corridor(obs_shape=(3,)), tmp_path / "expert.npz", out=tmp_path / "g2",
                    env_id="Corridor-v0", iterations=1)


def test_a_resume_on_a_python_environment_says_it_is_not_exact(tmp_path) -> None:
    out = tmp_path / "run"
    mgail.expert_train(numpy_pendulum, out, env_id="p", seed=0, **{**SMALL, "iterations": 2})
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = mgail.expert_train(numpy_pendulum, out, env_id="p", seed=0, **SMALL)
    assert any(issubclass(w.category, RuntimeWarning) and "not give the numbers of an uninterrupted" in str(w.message)
               for w in caught), [str(w.message) for w in caught]
    assert list(result.progress["iteration"]) == [1, 2, 3, 4]
    # A run of mgail's own Pendulum-v1 does not resume on a Python
    # environment of that id: the run's identity names the Python class.
    own = mgail.expert_train("Pendulum-v1", tmp_path / "own", seed=0, **SMALL)
    with pytest.raises(ValueError, match="another config or other data"):
        mgail.expert_train(numpy_pendulum, own.out, env_id="Pendulum-v1", seed=0, **SMALL)


@pytest.mark.parametrize(
    ("env", "error", "match"),
    [
        (lambda: Corridor(action_space=spaces.Discrete(3)), TypeError, r"action_space: Discrete\(3\) is not supported; expected a gymnasium.spaces.Box of floats of shape \(n,\)"),
        (lambda: Corridor(action_space=spaces.Box(0, 3, shape=(1,), dtype=np.int64)), TypeError, "Box.*int64.* expected a gymnasium.spaces.Box of floats of shape"),
        (lambda: Corridor(obs_shape=(2, 2)), TypeError, r"observation_space: Box\(.*\(2, 2\).*expected a gymnasium.spaces.Box of numbers of shape \(n,\)"),
        (lambda: 42, TypeError, "the factory returned int, expected a gymnasium.Env"),
        (3.5, TypeError, "expected an mgail environment id"),
    ],
)
def test_unsupported_environments_are_refused(tmp_path, env, error, match) -> None:
    with pytest.raises(error, match=match):
        mgail.expert_train(env, tmp_path / "x", env_id="x", **SMALL)
    assert not (tmp_path / "x").exists()


def test_what_an_environment_returns_is_checked(tmp_path) -> None:
    with pytest.raises(ValueError, match=r"Corridor-v0: reset returned an observation of shape \(3,\), dtype float64, "
                                         r"expected numbers of shape \(2,\) as observation_space says"):
        mgail.expert_train(lambda: Corridor(bad_obs=True), tmp_path / "x", env_id="Corridor-v0", **SMALL)


class Broken(Corridor):
    def step(self, action):
        if self.t == 5:
            raise KeyError("the user's bug")
        return super().step(action)


def test_an_exception_of_the_environment_is_raised_as_itself(tmp_path) -> None:
    with pytest.raises(KeyError, match="the user's bug"):
        mgail.expert_train(Broken, tmp_path / "x", env_id="b", **SMALL)
    with pytest.raises(ValueError, match="env_id= names a Python environment"):
        mgail.expert_train("Pendulum-v1", tmp_path / "y", env_id="b", **SMALL)
