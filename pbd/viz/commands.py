"""``pbd view``: a rerun recording of a demo or execution log (thin CLI over :func:`pbd.viz.write_recording`)."""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
from pathlib import Path

from pbd._command_io import Arg, command_io
from pbd.cli_args import number

__all__ = ["register"]


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``view`` to the ``pbd`` parser."""
    p = subparsers.add_parser(
        "view",
        help="write a rerun recording (.rrd) of a demo or execution log, or open it in the rerun viewer",
        description="Convert a demo or execution log to a rerun recording: sensors as 3-D points coloured and "
        "sized by force, the CFI and region means as time series, labels and primitives as state lanes; for an "
        "execution log also the posed hand and object, force arrows at the contacts, joint torques and the "
        "active primitive (docs/viz.md). Needs the viz extra: pip install 'pbd[viz]'.",
    )
    p.add_argument("log", help="demo or execution log (.h5)")
    p.add_argument("--rrd", help="recording to write (default: the log's name with .rrd)")
    p.add_argument("--spawn", action="store_true", help="also open the recording in the rerun viewer (needs a display)")
    p.add_argument("--primitives", help="primitive sequence (pbd.primitives/1 JSON) to show as a state lane")
    p.add_argument(
        "--rate",
        type=number(0, low_open=True, unit="Hz"),
        default=30.0,
        help="largest rate [Hz] of 3-D frames (points, poses, arrows); time series keep every sample (default 30)",
    )
    p.add_argument("--force", action="store_true", help="overwrite an existing recording")
    p.set_defaults(
        func=command_io(
            _view,
            inputs=("log", "primitives"),
            outputs=(Arg("rrd", lambda v, a: [Path(v) if v else Path(a.log).with_suffix(".rrd")]),),
            positional=("log",),
        )
    )


def _has_display() -> bool:
    if sys.platform.startswith("linux"):
        return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return True


def _view(args: argparse.Namespace) -> int:
    from pbd import logs
    from pbd.errors import ConfigError, SceneError
    from pbd.primitives import PrimitiveSequence
    from pbd.viz import write_recording
    from pbd.viz._rerun import import_rerun

    import_rerun()  # the extra's error before any work
    if args.spawn and not _has_display():
        raise SceneError(
            "--spawn: no display for the rerun viewer (DISPLAY/WAYLAND_DISPLAY unset); write a file with --rrd "
            "and open it where a display exists (`rerun FILE.rrd`)"
        )
    if not (args.rate > 0):
        raise ConfigError(f"--rate must be a positive frame rate [Hz], got {args.rate}")
    log = logs.load(args.log)
    sequence = PrimitiveSequence.load(args.primitives) if args.primitives else None
    out = Path(args.rrd) if args.rrd else Path(args.log).with_suffix(".rrd")
    inputs = [args.log] + ([args.primitives] if args.primitives else [])
    summary = write_recording(
        log, out, primitives=sequence, max_rate=args.rate, overwrite=args.force, inputs=tuple(inputs), source=args.log
    )
    print(f"recording: {summary.path}  ({summary.kind} log, {log.n_frames} frames, {summary.seconds:.2f} s)")
    if args.spawn:
        viewer = shutil.which("rerun")
        cmd = [viewer, str(out)] if viewer else [sys.executable, "-m", "rerun", str(out)]
        subprocess.Popen(cmd, start_new_session=True)
        print(f"viewer: {' '.join(cmd)}")
    return 0
