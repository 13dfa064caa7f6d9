"""mgail's environments as Gymnasium environments.

:class:`Env` is a :class:`gymnasium.Env` whose physics, reward and
termination are mgail's Rust implementation (the same as the CLI's), which
gives Gymnasium 1.4.0's numbers bit for bit on MuJoCo 3.17.0. This module
only adapts the interface: spaces, seeding (Gymnasium's own ``np_random``,
from which the Rust reset draws) and the return values.
"""

from __future__ import annotations

import os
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


# gymnasium.MujocoEnv's rendering arguments: they go to the renderer,
# not to the task.
RENDER_KWARGS = frozenset({"width", "height", "camera_id", "camera_name", "default_camera_config", "max_geom", "visual_options"})


def _renderer(task: str, kwargs: dict[str, Any], render_mode: str, render_kwargs: dict[str, Any]) -> Any:
    """Gymnasium's own environment ``task`` (unwrapped), made with the same
    arguments: only its renderer is used, on mgail's state (see
    :meth:`Env.render`).

    Without a display, MuJoCo renders offscreen through EGL (Mesa's
    ``libegl1`` and ``libgl1-mesa-dri`` on Debian) unless ``MUJOCO_GL``
    says otherwise (``osmesa`` needs ``libosmesa6``)."""
    if render_mode not in Env.metadata["render_modes"]:
        raise ValueError(f"render_mode={render_mode!r}: expected one of {Env.metadata['render_modes']} or None")
    if task == "Pendulum-v1":
        raise ValueError(f"render_mode={render_mode!r}: {task} does not render (the MuJoCo tasks do)")
    if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
        os.environ["MUJOCO_GL"] = "egl"
    return gym.make(task, render_mode=render_mode, disable_env_checker=True, **kwargs, **render_kwargs).unwrapped


class Env(gym.Env):
    """One mgail environment: Gymnasium's ``task`` made with ``kwargs``.

    Made by :func:`mgail.make` (``gymnasium.make("mgail/Hopper-v5")`` is the
    same), which adds Gymnasium's usual wrappers and time limit; like
    Gymnasium's unwrapped environments, this class itself never truncates.
    ``render_mode="rgb_array"`` (or ``"depth_array"``) renders the MuJoCo
    tasks with Gymnasium's renderer, which takes Gymnasium's ``width``,
    ``height``, ``camera_id``, ``camera_name``, ... arguments.
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array", "depth_array"]}

    def __init__(self, task: str = "Hopper-v5", render_mode: str | None = None, **kwargs: Any) -> None:
        render_kwargs = {k: kwargs.pop(k) for k in list(kwargs) if k in RENDER_KWARGS}
        self._raw = _mgail.RawEnv(_mgail.make_id(task, kwargs))
        self._renderer = None if render_mode is None else _renderer(task, kwargs, render_mode, render_kwargs)
        self.render_mode = render_mode
        self.metadata = {**Env.metadata, "render_fps": int(np.round(1.0 / self._raw.dt))}
        self.observation_space, self.action_space = _spaces(self._raw)

    def render(self) -> np.ndarray | None:
        """A frame of the current state (``render_mode="rgb_array"``: height ×
        width × 3 uint8; ``"depth_array"``: height × width float32), drawn by
        Gymnasium's MuJoCo renderer after its copy of the model is set to
        this state (``set_state(qpos, qvel)``); None without a render mode.

        After a step, Gymnasium's own environment draws the body positions
        of its last physics substep's start (``mj_step`` computes them
        before integrating); this draws those of the state reached, as
        Gymnasium's own does after ``set_state``."""
        if self._renderer is None:
            return None
        qpos, qvel = self._raw.qpos_qvel()
        self._renderer.set_state(qpos, qvel)
        return self._renderer.render()

    def close(self) -> None:
        """Closes the renderer, if there is one."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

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
