"""CLI: ``pbd synth`` (a synthetic demonstration log) and ``pbd synth --list``.

``pbd synth TASK --seed S -o OUT.h5 [--force] [--duration-scale X] [--repeats N] [--layout L.json]
[--rate HZ] [--family tune|heldout|wide]``.
"""

from __future__ import annotations

import argparse
import math
from typing import Any

from pbd._command_io import command_io
from pbd.cli_args import integer, number, seed
from pbd.errors import ConfigError

__all__ = ["register"]


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``synth`` subcommand."""
    p = subparsers.add_parser(
        "synth",
        help="write a synthetic demonstration (a paper's protocol with ground-truth labels)",
        description="Synthesize a demonstration log of one of the papers' protocols, with per-frame "
        "ground-truth labels. The same task and seed give a byte-identical file.",
    )
    p.add_argument("task", nargs="?", metavar="TASK", help="task name (see --list)")
    p.add_argument("--seed", type=seed, default=0, help="subject/session seed (default 0)")
    p.add_argument("-o", "--output", metavar="OUT.h5", help="output log (HDF5, pbd.demo/1)")
    p.add_argument("--force", action="store_true", help="overwrite an existing output")
    p.add_argument(
        "--duration-scale",
        type=number(0, low_open=True),
        default=None,
        metavar="X",
        help="multiply every phase duration by X (prism tasks: screw, writing)",
    )
    p.add_argument(
        "--repeats",
        type=integer(1),
        default=None,
        metavar="N",
        help="perform the protocol's rotations N times (screw; e.g. 80 for a one-hour benchmark log)",
    )
    p.add_argument(
        "--layout",
        metavar="L.json",
        default=None,
        help="instrumented object of your own (pbd.layout/1 JSON; screw, writing): the grasps are placed on "
        "its object (its 'object' entry, else inferred from the pads)",
    )
    p.add_argument(
        "--rate",
        type=number(0, 100000, low_open=True),
        default=None,
        metavar="HZ",
        help="sampling rate [Hz] (every task; default: the device's, 33 prism / 500 glove)",
    )
    p.add_argument(
        "--family",
        choices=("tune", "heldout", "wide"),
        default=None,
        help="draw the generator settings (ramps, drift, sensor artefacts, rate, annotator, glove) from this "
        "family per seed (docs/synth.md; default: the embedded demos' settings)",
    )
    p.add_argument("--list", action="store_true", help="list the tasks and exit")
    p.set_defaults(func=command_io(run, outputs=("output",)))


def run(args: argparse.Namespace) -> int:
    from pbd.synth import TASK_DESCRIPTIONS, TASKS, synthesize

    if args.list:
        width = max(map(len, TASKS))
        for name in TASKS:
            print(f"{name:<{width}}  {TASK_DESCRIPTIONS.get(name, '')}")
        return 0
    if not args.task:
        raise ConfigError(f"pbd synth: give a TASK ({', '.join(TASKS)}) or --list")
    if not args.output:
        raise ConfigError(f"pbd synth {args.task}: give the output file with -o OUT.h5")
    kw: dict[str, Any] = {}
    if args.duration_scale is not None:
        if not (math.isfinite(args.duration_scale) and args.duration_scale > 0):
            raise ConfigError(f"--duration-scale must be > 0 and finite, got {args.duration_scale}")
        kw["duration_scale"] = args.duration_scale
    if args.repeats is not None:
        kw["repeats"] = args.repeats
    if args.layout is not None:
        from pbd.sensing import SensorLayout

        kw["layout"] = SensorLayout.load_json(args.layout)
    if args.rate is not None:
        kw["rate"] = args.rate
    if args.family is not None:
        kw["family"] = args.family
    from pbd._io import check_output_path
    from pbd.logs import save

    check_output_path(args.output, overwrite=args.force)  # fail before synthesizing
    log = synthesize(args.task, seed=args.seed, **kw)
    save(log, args.output, overwrite=args.force)
    counts = ""
    if log.labels is not None:
        names, n = _label_counts(log.labels)
        counts = ", ".join(f"{a}: {b}" for a, b in zip(names, n, strict=True))
    print(
        f"wrote {args.output}: {args.task} seed={args.seed}, {log.n_frames} frames x {log.n_sensors} sensors, "
        f"{log.duration:.2f} s at {log.rate:g} Hz ({counts})"
    )
    return 0


def _label_counts(labels: Any) -> tuple[list[str], list[int]]:
    order: dict[str, int] = {}
    for lab in labels.tolist():
        order[lab] = order.get(lab, 0) + 1
    return list(order), list(order.values())
