"""mgail from Python: Gymnasium-identical MuJoCo environments in Rust, a
native vector environment, datasets as numpy arrays, and the GAIL family
(GAIL, U-, V-, M-, MM-GAIL), the offline baselines and TRPO experts trained
by the same Rust core as the ``mgail`` command line, and grids of runs
(plan, run, status, export, report, results as data).

Importing the package registers every environment with Gymnasium under
``mgail/``: ``gymnasium.make("mgail/Hopper-v5")`` is :func:`make`'s
environment.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from . import _mgail
from ._mgail import (
    MUJOCO_VERSION,
    Dataset,
    Discriminator,
    Policy,
    TrainResult,
    __version__,
    canonical_id,
    collect,
    env_ids,
    expert_train,
    export_minari,
    grid_export,
    grid_plan,
    grid_report,
    grid_results,
    grid_run,
    grid_status,
    import_minari,
    load_dataset,
    load_policy,
    read_progress,
    save_dataset,
    train,
)
from .envs import Env
from .vector import VectorEnv
from .video import episode_frames, record_video

__all__ = [
    "MUJOCO_VERSION",
    "Dataset",
    "Discriminator",
    "Env",
    "Policy",
    "TrainResult",
    "VectorEnv",
    "__version__",
    "canonical_id",
    "collect",
    "env_ids",
    "episode_frames",
    "expert_train",
    "export_minari",
    "grid_export",
    "grid_plan",
    "grid_report",
    "grid_results",
    "grid_run",
    "grid_status",
    "import_minari",
    "load_dataset",
    "load_policy",
    "make",
    "make_vec",
    "read_progress",
    "record_video",
    "save_dataset",
    "tasks",
    "train",
]


def tasks() -> list[str]:
    """Gymnasium's ids of every task mgail has (``mgail/ID`` is registered for each)."""
    return [task for task, _, _ in _mgail.tasks()]


def _register() -> None:
    for task, max_episode_steps, _ in _mgail.tasks():
        gym.register(
            id=f"mgail/{task}",
            entry_point="mgail.envs:Env",
            vector_entry_point="mgail.vector:VectorEnv",
            max_episode_steps=max_episode_steps,
            kwargs={"task": task},
        )


_register()


def _split(id: str, kwargs: dict[str, Any]) -> tuple[str, dict[str, Any]]:
    """Gymnasium's task and keyword arguments of an mgail id (``ID:key=value,...``)
    with ``kwargs`` on top."""
    task, id_kwargs = _mgail.gymnasium_call(id)
    return task, {**id_kwargs, **kwargs}


def make(id: str, **kwargs: Any) -> gym.Env:
    """``gymnasium.make(id, **kwargs)`` with mgail's environment: the same
    wrappers, time limit, spaces and numbers. ``id`` is Gymnasium's
    (``"Hopper-v5"``) or an mgail id with arguments
    (``"Hopper-v5:ctrl_cost_weight=0.01"``); ``kwargs`` are the task's
    keyword arguments or ``gymnasium.make``'s."""
    task, kwargs = _split(id, kwargs)
    return gym.make(f"mgail/{task}", **kwargs)


def make_vec(id: str, num_envs: int = 1, *, threads: int | None = None, **kwargs: Any) -> VectorEnv:
    """A native :class:`VectorEnv` of ``num_envs`` copies of ``id`` stepped in
    ``threads`` Rust threads (default: one per core): ``gymnasium.make_vec(id,
    num_envs)``'s API, seeds and autoreset, with the loop in Rust."""
    task, kwargs = _split(id, kwargs)
    return VectorEnv(num_envs, task, threads=threads, **kwargs)
