"""mgail's environments as Gymnasium environments.

:class:`Env` is a :class:`gymnasium.Env` whose physics, reward and
termination are mgail's Rust implementation (the same as the CLI's), which
gives Gymnasium 1.4.0's numbers bit for bit on MuJoCo 3.17.0. This module
only adapts the interface: spaces, seeding (Gymnasium's own ``np_random``,
from which the Rust reset draws) and the return values.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from . import _mgail


def _spaces(raw: Any) -> tuple[spaces.Box, spaces.Box]:
    """Gymnasium's observation and action spaces of a raw environment.

    Observations are float64 (float32 for Pendulum-v1), actions float32
    boxes of the actuators' control ranges, as Gymnasium's.
    """
    low, high = raw.obs_bounds
    dtype = np.float32 if raw.obs_f32 else np.float64
    observation_space = spaces.Box(low=low.astype(dtype), high=high.astype(dtype), dtype=dtype)
    a_low, a_high = raw.action_bounds
    action_space = spaces.Box(low=a_low.astype(np.float32), high=a_high.astype(np.float32), dtype=np.float32)
    return observation_space, action_space


class Env(gym.Env):
    """One mgail environment: Gymnasium's ``task`` made with ``kwargs``.

    Made by :func:`mgail.make` (``gymnasium.make("mgail/Hopper-v5")`` is the
    same), which adds Gymnasium's usual wrappers and time limit; like
    Gymnasium's unwrapped environments, this class itself never truncates.
    """

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(self, task: str = "Hopper-v5", render_mode: str | None = None, **kwargs: Any) -> None:
        if render_mode is not None:
            raise ValueError(f"render_mode={render_mode!r}: mgail environments do not render yet (only render_mode=None)")
        self._raw = _mgail.RawEnv(_mgail.make_id(task, kwargs))
        self.render_mode = None
        self.observation_space, self.action_space = _spaces(self._raw)

    @property
    def env_id(self) -> str:
        """The canonical mgail id, e.g. ``Hopper-v5:ctrl_cost_weight=0.01``."""
        return self._raw.id

    @property
    def dt(self) -> float:
        """Seconds of simulated time per step."""
        return self._raw.dt

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Starts an episode; with ``seed``, reseeds ``np_random`` first (Gymnasium's rule)."""
        super().reset(seed=seed)
        if options and ({"x_init", "y_init"} & options.keys()):
            raise ValueError(f"reset options {sorted(options)}: Pendulum's x_init and y_init are not supported")
        return self._raw.reset(self.np_random)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """One step: ``(obs, reward, terminated, False, info)`` with the reward terms in ``info``."""
        obs, reward, terminated, _, info = self._raw.step(action)
        # The time limit is TimeLimit's (gymnasium.make adds it), as for
        # Gymnasium's own environments.
        return obs, reward, terminated, False, info

    def set_state(self, qpos: Any, qvel: Any) -> None:
        """Sets the physics state's positions and velocities (Gymnasium's ``set_state``)."""
        self._raw.set_state(qpos, qvel)

    def state_vector(self) -> np.ndarray:
        """``concatenate([qpos, qvel])``."""
        qpos, qvel = self._raw.qpos_qvel()
        return np.concatenate([qpos, qvel])
