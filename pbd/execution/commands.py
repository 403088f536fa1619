"""``pbd execute`` and ``pbd replay``: thin CLI over :func:`pbd.execution.execute` and the video replay."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pbd._command_io import Arg, command_io
from pbd._robot_input import ROBOT
from pbd.cli_args import integer, number
from pbd.errors import ConfigError, SceneError
from pbd.execution.params import HINGE_DAMPING

if TYPE_CHECKING:
    from pbd.logs import DemoLog
    from pbd.robot import Scene

__all__ = ["register"]


def _replay_out(value: Any, args: argparse.Namespace) -> list[Path]:
    """The MP4 ``pbd replay`` writes: --out, else the log's name with .mp4 (none with --viewer)."""
    if args.viewer:
        return []
    return [Path(value) if value else Path(args.log).with_suffix(".mp4")]


def register(subparsers: Any) -> None:
    """Add ``pbd execute`` and ``pbd replay`` to the CLI's ``subparsers``."""
    p = subparsers.add_parser(
        "execute",
        help="run a primitive sequence on a simulated hand, write the execution log",
        description="Execute primitives.json with its force targets on a simulated hand in MuJoCo; the execution "
        "log (HDF5) has the demo's layout and rate plus robot channels at the control rate.",
    )
    p.add_argument("primitives", help="primitive sequence (pbd.primitives/1 JSON)")
    p.add_argument("--robot", default="allegro_right", help="robot name or TOML path (default allegro_right)")
    p.add_argument("-o", "--output", required=True, help="execution log to write (.h5)")
    p.add_argument("--targets", help="force targets JSON (default: embedded in primitives.json, else computed)")
    p.add_argument(
        "--fixture",
        default="hinge",
        choices=("hinge", "free", "fixed"),
        help="how the object is held (default hinge: the prism turns about its axis with damping; "
        "the mug of a glove demo stands free on its support)",
    )
    p.add_argument(
        "--hinge-damping",
        type=number(0, unit="N m s/rad"),
        default=HINGE_DAMPING,
        help=f"hinge damping [N m s/rad] (default {HINGE_DAMPING})",
    )
    p.add_argument(
        "--time-scale", type=number(0, low_open=True), default=1.0, help="execution time per demo time (default 1)"
    )
    p.add_argument(
        "--control-rate",
        type=number(0, low_open=True, unit="Hz"),
        default=1000.0,
        help="control rate [Hz] (default 1000)",
    )
    p.add_argument("--video", metavar="MP4", help="also render the execution to this MP4 (offscreen)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--force", action="store_true", help="overwrite existing outputs")
    p.set_defaults(
        func=command_io(
            _execute,
            inputs=("primitives", "targets", ROBOT),
            outputs=("output", "video"),
            positional=("primitives",),
        )
    )

    r = subparsers.add_parser(
        "replay",
        help="re-render an execution log to MP4 (offscreen) or watch it in MuJoCo's viewer",
        description="Replay an execution log: an MP4 rendered offscreen (MUJOCO_GL=egl, no display needed), or "
        "MuJoCo's interactive viewer with --viewer where a display exists.",
    )
    r.add_argument("log", help="execution log (.h5) written by `pbd execute` / `pbd run`")
    r.add_argument("--out", help="MP4 to write (default: the log's name with .mp4)")
    r.add_argument("--viewer", action="store_true", help="open MuJoCo's interactive viewer instead")
    r.add_argument("--width", type=integer(1, 16384), default=640)
    r.add_argument("--height", type=integer(1, 16384), default=480)
    r.add_argument(
        "--fps",
        type=number(0, low_open=True, unit="Hz"),
        default=16.5,
        help="video frame rate [Hz] (default 16.5: every 2nd prism frame)",
    )
    r.add_argument("--speed", type=number(0, low_open=True), default=1.0, help="viewer playback speed (default 1)")
    r.add_argument("--no-progress", action="store_true")
    r.add_argument("--force", action="store_true", help="overwrite an existing MP4")
    r.set_defaults(func=command_io(_replay, inputs=("log",), outputs=(Arg("out", _replay_out),), positional=("log",)))


def _execute(args: argparse.Namespace) -> int:
    from pbd import logs
    from pbd._io import check_output_path
    from pbd.execution import execute
    from pbd.execution.checks import check_execution_args, check_execution_length
    from pbd.primitives import PrimitiveSequence
    from pbd.robot import load_hand
    from pbd.robot.scene import build_scene
    from pbd.sensing import matsuo_prism

    check_execution_args(time_scale=args.time_scale, control_rate=args.control_rate, hinge_damping=args.hinge_damping)
    out = check_output_path(args.output, overwrite=args.force, inputs=[args.primitives])
    if args.video:
        check_output_path(args.video, overwrite=args.force)
    sequence = PrimitiveSequence.load(args.primitives)
    check_execution_length(
        sequence.segments[-1].end - sequence.segments[0].start,
        time_scale=args.time_scale,
        control_rate=args.control_rate,
        where=str(args.primitives),
    )
    if args.targets:  # every file is read before the (slow) hand model is built
        from pbd.targets import ForceTargets

        targets: ForceTargets | None = ForceTargets.load(args.targets)
    else:
        targets = None  # embedded in the sequence, or computed below
    hand = load_hand(args.robot)
    layout = sequence.layout if sequence.layout is not None else matsuo_prism()
    fixture = args.fixture
    from pbd.execution.schedule import TransitionTiming
    from pbd.robot.mug import is_glove_layout
    from pbd.targets.glove import glove_timing

    if is_glove_layout(layout):  # the mug of a glove demo stands free on its support by default
        from pbd.targets.glove import glove_fixture

        fixture = glove_fixture(fixture, "hinge")
    if targets is None and sequence.targets is None:
        from pbd.targets import make_targets

        print("pbd execute: no targets in the primitive sequence; computing them")
        if is_glove_layout(layout):
            from pbd.targets.glove import glove_params, glove_targets

            targets = glove_targets(sequence, hand, **glove_params(None))
        else:
            targets = make_targets(sequence, hand, fixture=fixture)
    scene = build_scene(hand, layout, fixture=fixture, hinge_damping=args.hinge_damping)
    log = execute(
        sequence,
        targets,
        scene,
        time_scale=args.time_scale,
        control_rate=args.control_rate,
        progress=not args.no_progress,
        timing=TransitionTiming(**glove_timing()) if is_glove_layout(layout) else None,
    )
    log.meta["primitives"] = str(args.primitives)
    logs.save(log, out, overwrite=args.force)
    m = log.meta
    print(
        f"execution log: {out}  ({log.n_frames} frames at {log.rate:g} Hz, {m['sim_time_s']:.2f} s simulated "
        f"in {m['wall_time_s']:.1f} s, real-time factor {m['realtime_factor']:.2f}, {m['n_fallbacks']} fallbacks)"
    )
    if m.get("interrupted"):
        print("pbd execute: interrupted; the log holds what was recorded (meta interrupted=true)", file=sys.stderr)
        return 130
    if args.video:
        from pbd.execution.video import render_log_video

        path = render_log_video(log, args.video, scene=scene, overwrite=args.force, progress=not args.no_progress)
        print(f"video: {path}")
    return 0


def _replay(args: argparse.Namespace) -> int:
    import math

    from pbd import logs
    from pbd.execution.video import render_log_video, scene_for_log

    if args.width < 1 or args.height < 1 or args.width > 8192 or args.height > 8192:
        raise ConfigError(f"--width/--height must be 1..8192 pixels, got {args.width}x{args.height}")
    if not (math.isfinite(args.fps) and 0 < args.fps <= 1000):
        raise ConfigError(f"--fps must be a frame rate in (0, 1000] Hz, got {args.fps}")
    if not (math.isfinite(args.speed) and args.speed > 0):
        raise ConfigError(f"--speed must be a positive number, got {args.speed}")
    log = logs.load(args.log)
    if args.viewer:
        return _viewer(log, scene_for_log(log), speed=args.speed)
    out = Path(args.out) if args.out else Path(args.log).with_suffix(".mp4")
    path = render_log_video(
        log,
        out,
        width=args.width,
        height=args.height,
        fps=args.fps,
        overwrite=args.force,
        progress=not args.no_progress,
    )
    print(f"video: {path}")
    return 0


def _viewer(log: DemoLog, scene: Scene, *, speed: float = 1.0) -> int:
    """Play the log's recorded states in MuJoCo's passive viewer (needs a display)."""
    import time

    import mujoco

    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise SceneError(
            "no display for MuJoCo's viewer (DISPLAY is not set); render an MP4 with `pbd replay LOG --out x.mp4`"
        )
    if speed <= 0:
        raise ConfigError(f"--speed must be positive, got {speed}")
    import mujoco.viewer

    qpos = log.channels["mj_qpos"]
    times = log.channel_times("mj_qpos")
    m = scene.model
    d = mujoco.MjData(m)
    with mujoco.viewer.launch_passive(m, d) as viewer:
        start = time.perf_counter()
        i = 0
        while viewer.is_running() and i < qpos.shape[0]:
            target = times[i] / speed
            now = time.perf_counter() - start
            if now < target:
                time.sleep(min(target - now, 0.05))
                continue
            d.qpos[:] = qpos[i]
            mujoco.mj_forward(m, d)
            viewer.sync()
            i += 1
    return 0
