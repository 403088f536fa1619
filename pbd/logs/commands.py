"""CLI: ``pbd import csv|tekscan``, ``pbd info``, ``pbd layout`` (thin wrappers over pbd.logs).

The ``import`` command itself is registered by :mod:`pbd.lerobot.import_commands`, above both
packages, so that pbd.logs needs nothing from pbd.lerobot.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from pbd._command_io import command_io

if TYPE_CHECKING:  # the CLI imports numpy, h5py and the loaders only when a handler runs (lazy start-up)
    from pbd.logs.demo_log import DemoLog

__all__ = ["register", "register_import_formats"]


def _write_log(log: DemoLog, args: argparse.Namespace, source: str) -> None:
    from pbd.logs.hdf5 import save

    out = save(log, args.output, overwrite=args.force, inputs=(source,))
    rate = log.rate
    duration = f"{log.duration:.3f} s" if log.duration < 1e6 else f"{log.duration:.4g} s"
    at = f" at {rate:.4g} Hz" if math.isfinite(rate) else " (one frame: no frame rate)"
    print(
        f"wrote {out}: {log.n_frames} frame{'s' if log.n_frames != 1 else ''} x {log.n_sensors} sensors "
        f"({log.layout.reading_units}), {duration}{at}"
    )


def _cmd_import_csv(args: argparse.Namespace) -> int:
    from pbd._io import check_output_path
    from pbd.logs.csv_import import import_csv

    check_output_path(args.output, overwrite=args.force, inputs=(args.csv, args.layout))
    from pbd.logs.reference import reference_layout

    layout = reference_layout(args.layout)  # a layout .json, or a reference device name (prism, glove)
    log = import_csv(args.csv, layout, label=args.label, task=args.task, subject=args.subject)
    _write_log(log, args, args.csv)
    return 0


def _cmd_import_tekscan(args: argparse.Namespace) -> int:
    from pbd._io import check_output_path
    from pbd.logs.tekscan import import_tekscan

    check_output_path(args.output, overwrite=args.force, inputs=(args.export,))
    log = import_tekscan(args.export, allow_truncated=args.allow_truncated)
    if args.task is not None:
        log.meta["task"] = args.task
    if args.subject is not None:
        log.meta["subject"] = args.subject
    dropped = int(log.meta.get("frames_dropped") or 0)
    if dropped:
        first = (log.meta.get("dropped") or [{}])[0]
        where = f" (first at line {first['line']}: {first['reason']})" if first.get("line") else ""
        print(
            f"pbd: warning: {args.export}: dropped {dropped} incomplete or malformed frame(s){where}", file=sys.stderr
        )
    _write_log(log, args, args.export)
    if dropped:
        print(f"dropped {dropped} frame(s); kept {log.n_frames}")
    return 0


def _cmd_info(args: argparse.Namespace) -> int:
    from pbd.logs.hdf5 import load
    from pbd.logs.info import summarize

    log = load(args.log)
    print(f"{args.log}")
    print(summarize(log))
    return 0


def _cmd_layout(args: argparse.Namespace) -> int:
    from pbd._io import check_output_path, to_jsonable
    from pbd.logs.reference import reference_layout

    layout = reference_layout(args.layout)
    if args.output is None:
        text = json.dumps(to_jsonable(layout.to_dict()), indent=2) + "\n"
        try:
            sys.stdout.write(text)
            sys.stdout.flush()
        except BrokenPipeError:  # e.g. `pbd layout prism | head`
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    inputs = (args.layout,) if Path(args.layout).exists() else ()
    check_output_path(args.output, overwrite=args.force, inputs=inputs)
    out = layout.save_json(args.output, overwrite=args.force)
    print(
        f"wrote {out}: layout {layout.name!r}, {layout.n_sensors} sensors ({layout.reading_units}), "
        f"r = {1000 * layout.radius:.1f} mm"
    )
    return 0


def register_import_formats(import_subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``csv`` and ``tekscan`` under ``pbd import`` (the command itself: :mod:`pbd.lerobot.import_commands`).

    Parameters
    ----------
    import_subparsers:
        The sub-parsers action of the ``import`` parser.
    """
    c = import_subparsers.add_parser(
        "csv",
        help="CSV: header 'time,<sensor names>[,label]', one row per frame",
        description="Import a CSV demo: a header 'time,<sensor names>' (any order, matched to the layout by name, "
        "optional 'label' column), one row per frame, readings in the layout's units.",
    )
    c.add_argument("csv", help="the CSV file")
    c.add_argument(
        "--layout", required=True, metavar="LAYOUT.json", help="pbd.layout/1 JSON, or prism / glove (see `pbd layout`)"
    )
    c.add_argument("-o", "--output", required=True, metavar="OUT.h5", help="output log")
    c.add_argument("--label", metavar="NAME", help="label every frame NAME (one file per training run)")
    c.add_argument("--task", help="task name stored in meta")
    c.add_argument("--subject", help="subject id stored in meta")
    c.add_argument("--force", action="store_true", help="overwrite an existing output")
    c.set_defaults(func=command_io(_cmd_import_csv, inputs=("csv", "layout"), outputs=("output",), positional=("csv",)))

    t = import_subparsers.add_parser(
        "tekscan",
        help="Tekscan ASCII movie export (I-Scan .csv, F-Scan .asf)",
        description="Import a Tekscan ASCII movie export: one sensor per in-map cell, pressures converted to "
        "newtons per sensel, I-Scan Raw Sum checked.",
    )
    t.add_argument("export", help="the Tekscan ASCII export")
    t.add_argument("-o", "--output", required=True, metavar="OUT.h5", help="output log")
    t.add_argument(
        "--allow-truncated", action="store_true", help="keep the complete frames of a cut-short/corrupted file"
    )
    t.add_argument("--task", help="task name stored in meta")
    t.add_argument("--subject", help="subject id stored in meta")
    t.add_argument("--force", action="store_true", help="overwrite an existing output")
    t.set_defaults(
        func=command_io(_cmd_import_tekscan, inputs=("export",), outputs=("output",), positional=("export",))
    )


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``info`` and ``layout`` to the ``pbd`` parser.

    Parameters
    ----------
    subparsers:
        The sub-parsers action of the ``pbd`` parser.
    """
    i = subparsers.add_parser("info", help="one-screen summary of a .h5 log")
    i.add_argument("log", metavar="LOG.h5")
    i.set_defaults(func=_cmd_info)

    lay = subparsers.add_parser(
        "layout",
        help="print or write a sensor layout JSON (prism, glove, a .json to check, a .h5 log's layout)",
        description="Print (or write with -o) a pbd.layout/1 JSON: 'prism' (Matsuo's instrumented prism), "
        "'glove' (Tekscan-Grip-like glove), a layout .json (validated), or the layout of a .h5 log.",
    )
    lay.add_argument("layout", metavar="NAME_OR_JSON")
    lay.add_argument("-o", "--output", metavar="layout.json", help="write it here instead of printing")
    lay.add_argument("--force", action="store_true", help="overwrite an existing output")
    lay.set_defaults(func=command_io(_cmd_layout, inputs=("layout",), outputs=("output",), positional=("layout",)))
