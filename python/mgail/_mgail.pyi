"""Type stubs of the Rust extension ``mgail._mgail`` (python/src/)."""

from collections.abc import Callable, Sequence
from os import PathLike
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt

__version__: str
MUJOCO_VERSION: str

_Path = str | PathLike[str]
_F64 = npt.NDArray[np.float64]
# A Gymnasium environment of one's own, or a zero-argument callable that makes one.
_EnvSource = gym.Env | Callable[[], gym.Env]

# Environment ids (python/src/env.rs)

def make_id(task: str, kwargs: dict[str, Any] | None = None) -> str:
    """The canonical mgail id of ``gymnasium.make(task, **kwargs)``; ValueError
    names an unknown task or argument, TypeError an argument of a type ids cannot hold."""

def canonical_id(id: str) -> str:
    """The canonical form of an mgail id (arguments at their defaults dropped, sorted)."""

def gymnasium_call(id: str) -> tuple[str, dict[str, Any]]:
    """``(gymnasium_id, kwargs)``: the ``gymnasium.make`` call of an mgail id."""

def tasks() -> list[tuple[str, int, str]]:
    """Every task: ``(gymnasium_id, max_episode_steps, summary)``."""

def env_ids() -> list[str]:
    """Every task's default id, then the variants mgail's experiments use."""

class RawEnv:
    """One mgail environment; :class:`mgail.Env` is the gymnasium.Env around it."""

    def __init__(self, id: str) -> None: ...
    @property
    def id(self) -> str:
        """The canonical id."""
    @property
    def obs_dim(self) -> int: ...
    @property
    def obs_f32(self) -> bool:
        """Whether observations are float32 (Pendulum-v1) rather than float64."""
    @property
    def obs_bounds(self) -> tuple[_F64, _F64]: ...
    @property
    def action_bounds(self) -> tuple[_F64, _F64]:
        """The actuators' control range."""
    @property
    def dt(self) -> float: ...
    @property
    def max_episode_steps(self) -> int: ...
    @property
    def state_dims(self) -> tuple[int, int]:
        """``(nq, nv)``."""
    def reset(self, np_random: np.random.Generator) -> tuple[np.ndarray, dict[str, Any]]:
        """Draws the initial state from ``np_random`` in Gymnasium's order."""
    def step(self, action: npt.ArrayLike) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]: ...
    def observation(self) -> np.ndarray: ...
    def set_state(self, qpos: npt.ArrayLike, qvel: npt.ArrayLike) -> None: ...
    def qpos_qvel(self) -> tuple[_F64, _F64]: ...

# The native vector environment (python/src/vector.rs)

class RawVecEnv:
    """``num_envs`` environments stepped in ``threads`` Rust threads; :class:`mgail.VectorEnv` wraps it."""

    def __init__(self, id: str, num_envs: int, threads: int = 1, max_episode_steps: int | None = None) -> None: ...
    @property
    def id(self) -> str: ...
    @property
    def num_envs(self) -> int: ...
    @property
    def threads(self) -> int: ...
    @property
    def obs_f32(self) -> bool: ...
    @property
    def obs_bounds(self) -> tuple[_F64, _F64]: ...
    @property
    def action_bounds(self) -> tuple[_F64, _F64]: ...
    @property
    def max_episode_steps(self) -> int: ...
    def reset(
        self, generators: Sequence[np.random.Generator | None], mask: Sequence[bool] | None = None
    ) -> tuple[np.ndarray, dict[str, np.ndarray]]: ...
    def step(
        self, actions: npt.ArrayLike
    ) -> tuple[np.ndarray, _F64, npt.NDArray[np.bool_], npt.NDArray[np.bool_], dict[str, np.ndarray]]: ...
    def qpos_qvel(self, index: int) -> tuple[_F64, _F64]: ...

# Datasets (python/src/data.rs)

class Dataset:
    """A validated transition dataset as numpy arrays (row t is transition t)."""

    observations: _F64
    """``(n, obs_dim)`` float64."""
    actions: _F64
    """``(n, act_dim)`` float64."""
    rewards: _F64
    """``(n,)`` float64, the environment's rewards."""
    next_observations: _F64
    """``(n, obs_dim)`` float64."""
    terminated: npt.NDArray[np.bool_]
    """``(n,)``: the episode ended by termination after this transition."""
    truncated: npt.NDArray[np.bool_]
    """``(n,)``: the episode was cut by the time limit after this transition."""
    episode_id: npt.NDArray[np.int64]
    """``(n,)``, non-decreasing; an episode is a run of equal ids."""
    @property
    def metadata(self) -> dict[str, Any]:
        """Provenance: env_id, role, seed, sampling, source policy, versions."""
    @property
    def env_id(self) -> str: ...
    def __len__(self) -> int: ...

def load_dataset(path: _Path) -> Dataset:
    """Reads and validates a dataset file (.npz); errors name the file and the array."""

def save_dataset(
    path: _Path,
    dataset: Dataset | None = None,
    *,
    observations: npt.ArrayLike | None = None,
    actions: npt.ArrayLike | None = None,
    rewards: npt.ArrayLike | None = None,
    next_observations: npt.ArrayLike | None = None,
    terminated: npt.ArrayLike | None = None,
    truncated: npt.ArrayLike | None = None,
    episode_id: npt.ArrayLike | None = None,
    env_id: str | None = None,
    metadata: dict[str, Any] | None = None,
) -> None:
    """Writes ``dataset`` or the seven arrays (with ``env_id=`` or a full
    ``metadata=``) after the library's validation."""

def collect(
    checkpoint: _Path,
    out: _Path,
    *,
    episodes: int | None = None,
    transitions: int | None = None,
    seed: int = 0,
    role: str = "expert",
    env_id: str | None = None,
    env: _EnvSource | None = None,
) -> Dataset:
    """``mgail data collect``: rolls a policy file out and writes the dataset,
    in its own environment, in the mgail environment ``env_id``, or in
    ``env`` (a Gymnasium environment of one's own or a callable that makes
    one, as in :func:`expert_train`; the dataset is of ``env_id``)."""

def import_minari(path: _Path) -> Dataset:
    """Reads a Minari dataset directory (Minari 0.5's HDF5 layout, Box spaces)."""

def export_minari(dataset: Dataset | _Path, path: _Path, dataset_id: str | None = None) -> None:
    """Writes a dataset as a Minari dataset directory (default id ``ENV/mgail-ROLE-v0``)."""

# Policies and discriminators (python/src/policy.rs)

class Policy:
    """A Gaussian policy from a policy file."""

    def act(self, obs: npt.ArrayLike, deterministic: bool = True) -> npt.NDArray[np.float32]:
        """Actions for ``(obs_dim,)`` or ``(n, obs_dim)`` observations: the mean, or a draw."""
    @property
    def env_id(self) -> str: ...
    @property
    def iteration(self) -> int: ...
    @property
    def obs_dim(self) -> int: ...
    @property
    def act_dim(self) -> int: ...
    @property
    def std(self) -> npt.NDArray[np.float32]: ...
    @property
    def info(self) -> dict[str, Any]: ...
    def evaluate(self, episodes: int = 10, seed: int = 0, deterministic: bool = True, threads: int = 1) -> tuple[float, float]:
        """Mean and standard deviation of the return, as ``mgail policy eval``."""

def load_policy(path: _Path, seed: int = 0) -> Policy:
    """Reads a policy file; ``seed`` seeds ``act(..., deterministic=False)``."""

class Discriminator:
    """A trained discriminator with its method's class and reward weights."""

    def reward(self, obs: npt.ArrayLike, act: npt.ArrayLike) -> _F64 | float:
        """The method's reward of each (s, a) pair (a float for one pair)."""
    def posteriors(self, obs: npt.ArrayLike, act: npt.ArrayLike) -> _F64:
        """``[P_E, P_N1, …, P_Nm, P_A]`` of each pair: ``(n, m + 2)``, or ``(m + 2,)``."""
    @property
    def classes(self) -> list[str]: ...
    @property
    def method(self) -> str: ...

# Training (python/src/train.rs)

class TrainResult:
    """What a run left in its directory."""

    out: PathLike[str]
    progress: dict[str, np.ndarray]
    """progress.csv as numpy columns (int64, or float64 with NaN where blank)."""
    total_return: float
    final_return: float
    final_return_rule: str
    policy: Policy
    """The policy of the last checkpoint."""
    discriminator: Discriminator | None
    """The discriminator at the end (imitation runs)."""

def read_progress(path: _Path) -> dict[str, np.ndarray]:
    """A run's progress.csv (the file, or its run directory) as numpy columns."""

def expert_train(
    env: str | _EnvSource,
    out: _Path,
    *,
    env_id: str | None = None,
    seed: int = 0,
    iterations: int | None = None,
    samples_per_iteration: int | None = None,
    workers: int | None = None,
    config: dict[str, Any] | _Path | None = None,
    callback: Callable[[dict[str, Any]], object] | None = None,
    progress: bool | None = None,
) -> TrainResult:
    """``mgail expert train``; resumes a run in ``out``; ``callback(row)`` after every iteration.

    ``env`` is an mgail id, or a Gymnasium environment of one's own (a
    ``gymnasium.Env``, copied for every worker and evaluation, or a
    zero-argument callable that makes one) with ``Box`` observation and
    action spaces, recorded as ``env_id`` (default its ``spec.id``, else its
    class path). Its resets are ``reset(seed=s)`` with ``s`` from the run's
    seeded generators; its own ``terminated`` and ``truncated`` are used. Its
    state cannot be saved, so a resumed run starts fresh episodes (and warns
    that it is not exact)."""

def train(
    method: str,
    env: str | _EnvSource,
    expert: _Path,
    non_expert: Sequence[_Path] = (),
    *,
    out: _Path,
    env_id: str | None = None,
    seed: int = 0,
    lambda_: float | None = None,
    omega: float | None = None,
    eta: float | None = None,
    iterations: int | None = None,
    samples_per_iteration: int | None = None,
    steps_per_iteration: int | None = None,
    eval_every: int | None = None,
    final_eval_episodes: int | None = None,
    heldout_expert: _Path | None = None,
    clip_actions: bool = False,
    workers: int | None = None,
    config: dict[str, Any] | _Path | None = None,
    callback: Callable[[dict[str, Any]], object] | None = None,
    progress: bool | None = None,
) -> TrainResult:
    """``mgail train --method METHOD``; resumes a run in ``out``; ``callback(row)`` after every iteration.

    ``method`` is any method of ``mgail train``: the GAIL family (``gail``,
    ``u-gail``, ``v-gail``, ``m-gail``, ``mm-gail``, ``pu-gail``) or an
    offline baseline (``bc``, ``bc-all``, ``dwbc``, ``isw-bc``,
    ``demodice``). ``env`` as in :func:`expert_train` for the GAIL family;
    an offline method takes an mgail id only. The datasets must be of its
    id and of its observation and action sizes. ``lambda_`` (not GAIL's),
    ``omega`` (MM-GAIL's), ``eta`` (PU-GAIL's prior),
    ``samples_per_iteration``, ``heldout_expert`` and ``clip_actions`` are
    the GAIL family's, ``steps_per_iteration`` the offline methods'; one of
    the other kind, or a setting the method does not read, is a
    ``ValueError``. An offline result has ``discriminator`` None."""

# Grids (python/src/grid.rs)

def grid_plan(grid: _Path, out: _Path) -> dict[str, Any]:
    """``mgail grid plan GRID --out OUT``: writes ``OUT/plan.json`` and returns the plan
    (``grid``, ``data``: each task's build config, ``cells``: ``id``, ``env_id``,
    ``non_expert``, ``n``, ``config``)."""

def grid_run(
    dir: _Path,
    jobs: int | None = None,
    only: list[str] | tuple[str, ...] | None = None,
    mgail_bin: _Path | None = None,
    progress: bool | None = None,
) -> list[str]:
    """``mgail grid run DIR``: every cell not done (or those matching the glob
    patterns ``only``), ``jobs`` at a time (default: the cores), each in a
    process of the ``mgail`` program (``mgail_bin``, else ``MGAIL_BIN``, else
    ``mgail`` on ``PATH``), with a progress bar of cells on a terminal;
    resumes what an earlier run left. Returns the failed cells' ids (each
    has a ``log.txt``) and a line per failed data build. Ctrl-C (in the main
    thread) kills the running cells, which resume next time, and raises
    KeyboardInterrupt; a data build is not interrupted (the previous task's
    last cells run on beside it), the stop comes when it ends."""

def grid_status(dir: _Path, jobs: int = 1) -> dict[str, Any]:
    """``mgail grid status DIR``: ``done``, ``running``, ``failed`` (ids),
    ``pending``, ``eta_secs`` (for ``jobs`` at a time), ``eta_guessed`` (the
    parts of ``eta_secs`` that are a guess: a kind, ``"online"`` or
    ``"offline"``, none of whose cells has finished, then each offline
    method, e.g. ``"demodice"``, none of whose cells has finished while
    others of its kind have), ``per_env``, ``data``."""

def grid_export(dir: _Path, out: _Path, all_rows: bool = False, final_policies: bool = False) -> dict[str, int]:
    """``mgail grid export DIR --out OUT``: ``cells``, ``missing``, ``without_policy``."""

def grid_report(dir: _Path, out: _Path) -> dict[str, Any]:
    """``mgail report DIR --out OUT``: ``done``, ``missing``, ``damaged``, ``files``."""

def grid_results(dir: _Path) -> dict[str, Any]:
    """The report's model of a grid or an export, as data (nothing written):
    ``rows`` (``key``: task, non-expert set, N, K) of ``cells`` (``col``:
    method, λ, ω) with per-seed ``runs`` (``total``, ``final_``,
    ``final_eval``, ``heldout_acc``, ``cpu_secs``, …), ``stats`` per metric
    (total, final: mean, SE, bootstrap interval, IQM, p against GAIL) and
    ``against_gail``; ``aggregates``, ``per_cell`` compute, ``missing``,
    ``damaged``."""
