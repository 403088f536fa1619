"""``pbd run``: the whole pipeline in one command (the README's main command)."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from pbd._command_io import Arg, OutDir, command_io
from pbd._robot_input import ROBOT
from pbd.cli_args import integer, number, seed

__all__ = ["register"]

RUN_FILES = (
    "primitives.json",
    "model.json",
    "targets.json",
    "exec.h5",
    "exec.mp4",
    "exec.rrd",
    "report/report.json",
    "report/report.md",
    "report/*.png",
)
"""What ``pbd run`` writes into --out (pbd.pipeline.OUTPUT_FILES, figures and the video)."""


def _demo_files(value: Any, args: argparse.Namespace) -> list[Any]:
    """DEMO, or the embedded screw demo it defaults to."""
    if value:
        return [value]
    from pbd.resources import demos_dir

    return [demos_dir() / "screw.h5"]


def register(subparsers: Any) -> None:
    """Add ``pbd run`` to ``subparsers``."""
    p = subparsers.add_parser(
        "run",
        help="the whole pipeline: segment a demo, map to force targets, execute in MuJoCo, evaluate",
        description="Segment DEMO (default: the embedded screw demo), compute force targets for the robot, execute "
        "them in MuJoCo under the QP grasp-force controller, and evaluate force tracking, CFI fidelity and the "
        "round trip. Everything goes into --out.",
    )
    p.add_argument("demo", nargs="?", help="demo log (.h5); default the embedded screw demo (demos/screw.h5)")
    p.add_argument("--robot", default="allegro_right", help="robot name or TOML path (default allegro_right)")
    p.add_argument("--method", default="cfi", choices=("cfi", "raw", "tactile"), help="segmentation method")
    p.add_argument(
        "--k", type=integer(1, words=("auto",)), default="2", help="number of primitives, or 'auto' (default 2)"
    )
    p.add_argument("--model", help="use this fitted segmentation model (JSON) instead of fitting one")
    p.add_argument("--out", default="pbd_run", help="output folder (default ./pbd_run)")
    p.add_argument(
        "--fixture",
        default="hinge",
        choices=("hinge", "free", "fixed"),
        help="how the object is held (default hinge: turns about its axis with damping)",
    )
    p.add_argument(
        "--object",
        default=None,
        metavar="NAME",
        help="what a glove demo's hand held (hand-mounted sensors): mug (default: the layout's object.held, else mug)",
    )
    p.add_argument(
        "--time-scale", type=number(0, low_open=True), default=1.0, help="execution time per demo time (default 1)"
    )
    p.add_argument("--seed", type=seed, default=0, help="random state of the segmenter")
    p.add_argument("--video", action="store_true", help="also render exec.mp4 (offscreen)")
    p.add_argument("--rrd", action="store_true", help="also write exec.rrd, a rerun recording (pbd view; pbd[viz])")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--force", action="store_true", help="overwrite existing outputs in --out")
    p.set_defaults(
        func=command_io(
            _run,
            inputs=(Arg("demo", _demo_files), "model", ROBOT),
            out_dirs=(OutDir("out", RUN_FILES, default="pbd_run"),),
            positional=("demo",),
        )
    )


def _run(args: argparse.Namespace) -> int:
    from pbd.pipeline import run_pipeline

    try:
        s = run_pipeline(
            args.demo,
            robot=args.robot,
            method=args.method,
            k=args.k,
            model=args.model,
            out_dir=args.out,
            video=args.video,
            rrd=args.rrd,
            seed=args.seed,
            progress=not args.no_progress,
            overwrite=args.force,
            fixture=args.fixture,
            time_scale=args.time_scale,
            held_object=args.object,
        )
    except KeyboardInterrupt as exc:
        print(f"pbd run: {exc or 'interrupted'}", file=sys.stderr)
        return 130
    return _print_summary(s, args)


def _print_summary(s: dict[str, Any], args: argparse.Namespace) -> int:
    """Print the outputs and the headline figures of a run; the exit status (1 when it failed its thresholds)."""

    def pct(x: Any) -> str:
        return "—" if x is None or x != x else f"{100 * x:.2f} %"

    paths = s["paths"]
    print(f"outputs in {args.out}/")
    for name in ("primitives", "model", "targets", "execution", "report_json", "report_md", "video", "rrd"):
        if name in paths:
            print(f"  {name:12s} {paths[name]}")
    print(
        f"robot {s['robot']} ({s['fixture']} object): steady force RMS error measured vs target "
        f"{pct(s.get('force_rms_rel_target'))} ({s.get('force_worst_contact')}, worst contact x primitive; "
        f"commanded vs target {pct(s.get('force_rms_rel_cmd_target'))}, measured vs commanded "
        f"{pct(s['force_rms_rel_steady'])}), CFI vs target {pct(s['cfi_rel_error_max'])} (worst primitive), "
        f"round trip {pct(s['roundtrip_agreement'])} ({'same' if s['same_order'] else 'DIFFERENT'} order), "
        f"fallbacks {s['fallbacks']}, non-finite torques {s['nonfinite_torques']}"
    )
    failed = [k for k, v in s["checks"].items() if not v]
    print(
        f"wall time {s['wall_time_s']:.1f} s (execution {s['execution_wall_time_s']:.1f} s, real-time factor "
        f"{s['realtime_factor']:.2f})   {'PASS' if s['passed'] else 'FAIL: ' + ', '.join(failed)}"
    )
    if not s["passed"]:  # exit status 1: done, but the evaluation failed its thresholds
        where = paths.get("report_md", args.out)
        print(f"pbd: run: FAIL: {', '.join(failed)} (see {where})", file=sys.stderr)
        return 1
    return 0
