"""A native vector environment: ``num_envs`` mgail environments stepped in
Rust threads with the GIL released, behind Gymnasium 1.x's ``VectorEnv``
API (next-step autoreset, per-environment seeds ``seed + i``)."""

from __future__ import annotations

import os
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from . import _mgail
from .envs import _spaces


class VectorEnv(gym.vector.VectorEnv):
    """``num_envs`` copies of Gymnasium's ``task`` made with ``kwargs``.

    Made by :func:`mgail.make_vec` (or ``gymnasium.make_vec("mgail/ID", n)``).
    ``threads`` Rust threads step them (default: one per core, at most one
    per environment); the numbers do not depend on it. The threads wait
    for the next ``step`` spinning for up to 100 µs before they sleep, so
    that a loop of steps does not pay for waking them. Each environment
    truncates after ``max_episode_steps`` (default: the task's limit) and
    resets on the step after its episode ended, as ``SyncVectorEnv`` does.
    """

    def __init__(
        self,
        num_envs: int = 1,
        task: str = "Hopper-v5",
        *,
        threads: int | None = None,
        max_episode_steps: int | None = None,
        autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
        render_mode: str | None = None,
        **kwargs: Any,
    ) -> None:
        if AutoresetMode(autoreset_mode) != AutoresetMode.NEXT_STEP:
            raise ValueError(f"autoreset_mode={autoreset_mode!r}: only next_step autoreset is supported")
        if render_mode is not None:
            raise ValueError(f"render_mode={render_mode!r}: mgail environments do not render yet (only render_mode=None)")
        if threads is None:
            threads = min(num_envs, os.cpu_count() or 1)
        self._raw = _mgail.RawVecEnv(_mgail.make_id(task, kwargs), num_envs, threads, max_episode_steps)
        self.num_envs = num_envs
        self.single_observation_space, self.single_action_space = _spaces(self._raw)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}
        self.render_mode = None
        self._generators: list[np.random.Generator | None] = [None] * num_envs

    @property
    def env_id(self) -> str:
        """The canonical mgail id of every sub-environment."""
        return self._raw.id

    @property
    def threads(self) -> int:
        """The Rust threads that step the sub-environments."""
        return self._raw.threads

    @property
    def np_random(self) -> tuple[np.random.Generator | None, ...]:
        """The sub-environments' generators (``SyncVectorEnv.np_random``'s)."""
        return tuple(self._generators)

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Resets every sub-environment (those of ``options["reset_mask"]``);
        an int seed gives sub-environment i the seed ``seed + i``."""
        n = self.num_envs
        if seed is None:
            seeds: list[int | None] = [None] * n
        elif isinstance(seed, int):
            seeds = [seed + i for i in range(n)]
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(f"{len(seeds)} seeds for num_envs={n}")
        mask = None
        if options and "reset_mask" in options:
            mask = np.asarray(options["reset_mask"])
            if mask.shape != (n,) or mask.dtype != np.bool_:
                raise ValueError(f"options['reset_mask'] must be a bool array of shape ({n},), got {mask.dtype} {mask.shape}")
        for i, s in enumerate(seeds):
            if (mask is None or mask[i]) and (s is not None or self._generators[i] is None):
                self._generators[i], _ = seeding.np_random(s)
        return self._raw.reset(self._generators, None if mask is None else mask.tolist())

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Steps every sub-environment: ``(obs, rewards, terminated, truncated, infos)``."""
        return self._raw.step(actions)

    def state(self, index: int) -> tuple[np.ndarray, np.ndarray]:
        """``(qpos, qvel)`` of sub-environment ``index``."""
        return self._raw.qpos_qvel(index)
