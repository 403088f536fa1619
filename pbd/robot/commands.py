"""``pbd render`` and ``pbd robots``: thin CLI over pbd.robot.

* ``pbd render allegro_right --out scene.png [--posture open|pre_grasp|grasp] [--fixture ...]``
  renders a robot's scene (hand + prism replica) offscreen; ``grasp`` solves the default prism
  grasp first. ``pbd render run.h5 --out last.png`` renders the last recorded state of an
  execution log (its ``mj_qpos`` channel, scene rebuilt from the log's meta).
* ``pbd robots [NAME]`` lists the shipped robots, or describes one (joints, fingertips, postures,
  default prism contacts, scene build time).
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pbd._command_io import Arg, command_io
from pbd.cli_args import integer
from pbd.errors import RobotModelError
from pbd.robot.files import robot_files

if TYPE_CHECKING:  # the scene module imports MuJoCo: loaded only when a command runs
    from pbd.robot.scene import Scene

__all__ = ["register"]

_LOG_SUFFIXES = (".h5", ".hdf5")


def _source_files(value: Any, args: argparse.Namespace) -> list[Path]:
    """SCENE_OR_LOG -> the files it reads: the log, or the robot's TOML and URDF."""
    if not value:
        return []
    if Path(value).suffix.lower() in _LOG_SUFFIXES:
        return [Path(value)]
    return [Path(value), *robot_files(value, args)]


def register(subparsers: Any) -> None:
    """Add ``render`` and ``robots`` to the ``pbd`` parser."""
    p = subparsers.add_parser(
        "render",
        help="render a robot scene or an execution log's last frame to PNG (offscreen, MUJOCO_GL=egl)",
        description="Render a robot's scene (hand + instrumented prism) or the last state of an execution log.",
    )
    p.add_argument("source", metavar="SCENE_OR_LOG", help="robot name (e.g. allegro_right), robot .toml, or .h5 log")
    p.add_argument("--out", required=True, help="output PNG path")
    p.add_argument(
        "--posture",
        default="pre_grasp",
        help="hand posture for a robot scene: a configured posture (open, pre_grasp) or 'grasp' "
        "(the default prism grasp, solved by IK); default pre_grasp",
    )
    p.add_argument("--fixture", default="free", choices=["free", "hinge", "fixed"], help="object fixture")
    p.add_argument("--camera", default="overview", help="camera name (default overview)")
    p.add_argument("--width", type=integer(1, 16384), default=960)
    p.add_argument("--height", type=integer(1, 16384), default=720)
    p.add_argument("--no-pads", action="store_true", help="do not draw the pads")
    p.add_argument("--force", action="store_true", help="overwrite --out if it exists")
    p.set_defaults(
        func=command_io(_cmd_render, inputs=(Arg("source", _source_files),), outputs=("out",), positional=("source",))
    )

    r = subparsers.add_parser("robots", help="list the shipped robots or describe one")
    r.add_argument("name", nargs="?", help="robot name or .toml path")
    r.set_defaults(func=_cmd_robots)


def _scene_from_log(path: Path) -> Scene:
    import mujoco

    from pbd.errors import LogFormatError
    from pbd.logs import load

    log = load(path)
    if "mj_qpos" not in log.channels:
        raise LogFormatError(f"{path}: no 'mj_qpos' channel; only execution logs recorded by pbd can be rendered")
    from pbd.robot.log_scene import scene_for_log

    scene = scene_for_log(log)
    qpos = log.channels["mj_qpos"]
    if qpos.ndim != 2 or qpos.shape[1] != scene.model.nq or len(qpos) == 0:
        raise LogFormatError(f"{path}: mj_qpos has shape {qpos.shape}, the rebuilt scene needs (T, {scene.model.nq})")
    scene.data.qpos[:] = qpos[-1]
    scene.data.qvel[:] = 0.0
    mujoco.mj_forward(scene.model, scene.data)
    return scene


def _cmd_render(args: argparse.Namespace) -> int:
    os.environ.setdefault("MUJOCO_GL", "egl")
    from pbd._io import check_output_path
    from pbd.robot.grasp_posture import default_prism_contacts, grasp_posture
    from pbd.robot.render import render_scene
    from pbd.robot.scene import build_scene

    out = check_output_path(args.out, overwrite=args.force, inputs=[args.source])
    src = Path(args.source)
    if src.suffix.lower() in _LOG_SUFFIXES:
        scene = _scene_from_log(src)
        what = f"last frame of {src}"
    else:
        scene = build_scene(args.source, fixture=args.fixture)
        hand = scene.hand
        if args.posture == "grasp":
            q = grasp_posture(hand, scene, default_prism_contacts(hand, scene.layout))
        else:
            q = hand.posture(args.posture)
        scene.set_q(q)
        what = f"{hand.name} ({args.posture}, object {args.fixture})"
    render_scene(
        scene,
        out,
        camera=args.camera,
        width=args.width,
        height=args.height,
        show_pads=not args.no_pads,
        overwrite=args.force,
    )
    print(f"wrote {out}: {what}, {args.width}x{args.height}, camera {args.camera}")
    return 0


def _cmd_robots(args: argparse.Namespace) -> int:
    from pbd.robot.config import known_robots, no_robots_message
    from pbd.robot.grasp_posture import default_prism_contacts
    from pbd.robot.hand_model import load_hand
    from pbd.robot.scene import build_scene
    from pbd.sensing import matsuo_prism

    if not args.name:
        names = known_robots()
        if not names:
            raise RobotModelError(no_robots_message())
        for name in names:
            print(name)
        return 0
    hand = load_hand(args.name)
    t0 = time.perf_counter()
    scene = build_scene(hand)
    build = time.perf_counter() - t0
    cfg = hand.config
    print(f"robot {hand.name}: {cfg.raw.get('description', '')}")
    print(f"  config {cfg.source}")
    print(f"  urdf {cfg.urdf_path}")
    print(f"  joints ({hand.n_joints}, HandModel order): {', '.join(hand.joint_names)}")
    print(f"  fingertips: {', '.join(f'{f}={t}' for f, t in zip(hand.fingers, hand.fingertips, strict=True))}")
    print(f"  tip radius {hand.tip_radius * 1e3:.1f} mm, torque limit {hand.torque_limit.max():.2f} N m")
    print(f"  postures: {', '.join(sorted(hand.postures))}")
    contacts = default_prism_contacts(hand, matsuo_prism())
    print(f"  default prism contacts: {', '.join(f'{c.finger}->{c.pad}' for c in contacts)}")
    print(f"  scene: {scene.model.nbody} bodies, {scene.model.ngeom} geoms, built in {build * 1e3:.0f} ms")
    return 0
