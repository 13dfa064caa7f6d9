"""record_video: the frames are env.render() of the episode's states, and
the file holds them, at the right count, size and rate."""

from __future__ import annotations

import os
import pathlib
import subprocess
import sys

import imageio.v2 as imageio
import numpy as np
import pytest

import mgail
from mgail.__main__ import main

from conftest import mgail_cli

# Small frames and short episodes: rendering is the slow part.
VIEW = dict(width=64, height=48)
STEPS = 12


@pytest.fixture(scope="module")
def hopper_policy(tmp_path_factory: pytest.TempPathFactory) -> pathlib.Path:
    """A Hopper policy file: the initial policy of a one-iteration expert run."""
    out = tmp_path_factory.mktemp("hopper") / "expert"
    mgail.expert_train("Hopper-v5", out, seed=0, iterations=1, samples_per_iteration=200, workers=1,
                       config={"eval_episodes": 1})
    return out / "checkpoints" / "policy-000000.safetensors"


def short_env():
    return mgail.make("Hopper-v5", render_mode="rgb_array", max_episode_steps=STEPS, **VIEW)


def reference(policy: mgail.Policy, episodes: int, seed: int) -> tuple[list[np.ndarray], list[float]]:
    """The same episodes stepped here: frames after each reset and step, and the returns."""
    env = short_env()
    frames, returns = [], []
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i)
        frames.append(env.render())
        returns.append(0.0)
        done = False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(policy.act(obs))
            frames.append(env.render())
            returns[-1] += reward
            done = terminated or truncated
    env.close()
    return frames, returns


def test_frames_are_the_rendered_states(hopper_policy: pathlib.Path) -> None:
    policy = mgail.load_policy(hopper_policy)
    expected, _ = reference(policy, episodes=2, seed=3)
    env = short_env()
    frames = list(mgail.episode_frames(hopper_policy, env, episodes=2, seed=3))
    env.close()
    assert len(frames) == len(expected) == 2 * (STEPS + 1)
    assert all(np.array_equal(a, b) for a, b in zip(frames, expected))
    # The episodes move: not one frame repeated.
    assert not np.array_equal(frames[0], frames[STEPS])


def test_mp4_holds_the_frames(hopper_policy: pathlib.Path, tmp_path: pathlib.Path) -> None:
    policy = mgail.load_policy(hopper_policy)
    expected, expected_returns = reference(policy, episodes=2, seed=0)
    env = short_env()
    returns = mgail.record_video(policy, env, tmp_path / "hopper.mp4", episodes=2, seed=0)
    env.close()
    assert returns == expected_returns
    reader = imageio.get_reader(tmp_path / "hopper.mp4")
    meta = reader.get_meta_data()
    decoded = [frame for frame in reader]
    reader.close()
    assert meta["fps"] == 125.0  # Hopper's render_fps, real time
    assert meta["codec"] == "h264"
    assert len(decoded) == len(expected)
    assert decoded[0].shape == (48, 64, 3)
    # H.264 is lossy: each decoded frame is close to its own frame, and
    # closer to it than to the other episode's frame at the same step.
    for i, frame in enumerate(decoded):
        error = np.abs(frame.astype(int) - expected[i].astype(int)).mean()
        assert error < 3.0, (i, error)
    late = STEPS  # the first episode's last frame, vs the second's
    own = np.abs(decoded[late].astype(int) - expected[late].astype(int)).mean()
    other = np.abs(decoded[late].astype(int) - expected[-1].astype(int)).mean()
    assert own < other


def test_gif_and_the_command(hopper_policy: pathlib.Path, tmp_path: pathlib.Path, capsys) -> None:
    out = tmp_path / "hopper.gif"
    code = main(["render", "--checkpoint", str(hopper_policy), "--out", str(out), "--episodes", "1",
                 "--width", "32", "--height", "24", "--max-steps", "30"])
    assert code == 0
    assert "1 episode(s)" in capsys.readouterr().out
    policy = mgail.load_policy(hopper_policy)
    length = sum(1 for _ in mgail.episode_frames(hopper_policy, None, width=32, height=24, max_episode_steps=30))
    frames = imageio.mimread(out)
    # 125 frames a second is over a GIF's 50: every third frame, at 125/3.
    assert len(frames) == -(-length // 3)
    assert frames[0].shape[:2] == (24, 32)
    assert main(["render", "--checkpoint", str(hopper_policy), "--out", str(tmp_path / "x.avi")]) == 2
    assert "expected a file name ending in .mp4 or .gif" in capsys.readouterr().err


def test_the_rust_command_films_through_the_package(hopper_policy: pathlib.Path, tmp_path: pathlib.Path) -> None:
    binary = mgail_cli()
    if binary is None:
        pytest.skip("no mgail binary (set MGAIL_BIN or build target/release/mgail); cargo xtask test sets it")
    view = ["--width", "32", "--height", "24", "--max-steps", "30"]
    ours = subprocess.run([str(binary), "policy", "render", "--checkpoint", str(hopper_policy), "--out", str(tmp_path / "cli.gif"),
                           "--python", sys.executable, *view], capture_output=True, text=True)
    assert ours.returncode == 0, ours.stderr
    assert "1 episode(s)" in ours.stdout
    assert main(["render", "--checkpoint", str(hopper_policy), "--out", str(tmp_path / "py.gif"), *view]) == 0
    assert np.array_equal(np.stack(imageio.mimread(tmp_path / "cli.gif")), np.stack(imageio.mimread(tmp_path / "py.gif")))
    # MGAIL_PYTHON names the interpreter when --python does not; errors
    # of the Python side come back as a failed command.
    env = dict(os.environ, MGAIL_PYTHON=sys.executable)
    bad = subprocess.run([str(binary), "policy", "render", "--checkpoint", str(hopper_policy), "--out", str(tmp_path / "x.avi")],
                         capture_output=True, text=True, env=env)
    assert bad.returncode != 0
    assert "expected a file name ending in .mp4 or .gif" in bad.stderr
    assert "python -m mgail render" in bad.stderr and "failed with exit status 2" in bad.stderr
    # An interpreter without the package, and none at all.
    # (The venv's base interpreter has no mgail: pip installed it into the venv.)
    base = pathlib.Path(sys.base_prefix) / "bin" / "python3"
    for python, says in [(str(base), "cannot import"), (str(tmp_path / "no-python"), "was not found")]:
        out = subprocess.run([str(binary), "policy", "render", "--checkpoint", str(hopper_policy), "--out", str(tmp_path / "y.mp4"),
                              "--python", python], capture_output=True, text=True)
        assert out.returncode != 0 and says in out.stderr, out.stderr
        assert "pip install './python[video]'" in out.stderr
    assert not (tmp_path / "y.mp4").exists()


def test_clear_errors(hopper_policy: pathlib.Path, tmp_path: pathlib.Path, pendulum, monkeypatch) -> None:
    with pytest.raises(ValueError, match="render_mode=None"):
        mgail.record_video(hopper_policy, mgail.make("Hopper-v5"), tmp_path / "a.mp4")
    pendulum_policy = pendulum["run"] / "checkpoints" / "policy-000000.safetensors"
    with pytest.raises(ValueError, match=r"policy for Pendulum-v1 .* does not fit Hopper-v5"):
        mgail.record_video(pendulum_policy, "Hopper-v5", tmp_path / "a.mp4", **VIEW)
    with pytest.raises(TypeError, match="expected an mgail.Policy"):
        mgail.record_video(3, None, tmp_path / "a.mp4")
    with pytest.raises(ValueError, match="episodes=0"):
        mgail.record_video(hopper_policy, short_env(), tmp_path / "a.mp4", episodes=0)
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)
    with pytest.raises(ImportError, match=r"needs imageio-ffmpeg: pip install 'mgail\[video\]'"):
        mgail.record_video(hopper_policy, short_env(), tmp_path / "a.mp4")
    monkeypatch.setitem(sys.modules, "imageio", None)
    with pytest.raises(ImportError, match=r"needs imageio: pip install 'mgail\[video\]'"):
        mgail.record_video(hopper_policy, short_env(), tmp_path / "a.gif")
    assert not (tmp_path / "a.mp4").exists() and not (tmp_path / "a.gif").exists()
