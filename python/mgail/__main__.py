"""``python -m mgail render``: a video of a policy (:func:`mgail.record_video`).

MuJoCo's renderer is reached through its Python bindings, so this is the
one implementation; the ``mgail`` command's ``mgail policy render`` (Rust)
runs it with the same flags::

    python -m mgail render --checkpoint runs/hopper/checkpoints/policy-000100.safetensors \\
        --out hopper.mp4 [--env ID] [--episodes 1] [--seed 0] [--fps F] [--width 480 --height 480] [--camera NAME] [--max-steps N]
"""

from __future__ import annotations

import argparse
import sys

from .video import record_video


def main(argv: list[str] | None = None) -> int:
    """Parses ``argv`` (default: the command line) and runs the command."""
    parser = argparse.ArgumentParser(prog="python -m mgail", description="mgail from Python")
    commands = parser.add_subparsers(dest="command", required=True)
    render = commands.add_parser("render", help="write an MP4 (or GIF) of a policy's episodes")
    render.add_argument("--checkpoint", required=True, help="policy file (checkpoints/policy-*.safetensors)")
    render.add_argument("--out", required=True, help="the video: a .mp4 or .gif file")
    render.add_argument("--env", default=None, help="mgail id to act in (default: the policy's own)")
    render.add_argument("--episodes", type=int, default=1)
    render.add_argument("--seed", type=int, default=0, help="episode i starts from reset(seed=SEED + i)")
    render.add_argument("--fps", type=float, default=None, help="frames a second (default: real time)")
    render.add_argument("--stochastic", action="store_true", help="draw actions from the Gaussian instead of its mean")
    render.add_argument("--width", type=int, default=None)
    render.add_argument("--height", type=int, default=None)
    render.add_argument("--camera", default=None, help="camera name of the model (default: Gymnasium's)")
    render.add_argument("--max-steps", type=int, default=None, help="end episodes after this many steps (default: the task's time limit)")
    args = parser.parse_args(argv)
    view = {k: v for k, v in [
        ("width", args.width), ("height", args.height), ("camera_name", args.camera), ("max_episode_steps", args.max_steps)] if v is not None}
    try:
        returns = record_video(
            args.checkpoint, args.env, args.out, episodes=args.episodes, seed=args.seed, fps=args.fps,
            deterministic=not args.stochastic, **view,
        )
    except (ImportError, ValueError, TypeError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    shown = ", ".join(f"{r:.1f}" for r in returns)
    print(f"{args.out}: {len(returns)} episode(s), return {shown}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
