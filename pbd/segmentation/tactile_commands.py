"""``pbd train-tactile``: learn Faria's grasp-primitive classifier from labelled glove logs.

Registered by :mod:`pbd.segmentation.commands` (``tactile_commands.register(subparsers)``).
The model it writes is used by ``pbd segment LOG.h5 --method tactile --model model.json``.
"""

from __future__ import annotations

import argparse
from typing import Any

from pbd._command_io import command_io
from pbd.cli_args import number
from pbd.errors import ConfigError

__all__ = ["register", "run_train_tactile"]


def register(subparsers: Any) -> None:
    """Add the ``train-tactile`` subcommand."""
    p = subparsers.add_parser(
        "train-tactile",
        help="learn the tactile grasp-primitive classifier (Faria) from labelled glove logs",
        description="Learn P(S_i | G) histograms of the 15 hand regions' activation levels from labelled "
        "training logs (Faria Ch. 5: 500 ms windows, NotActive/LowActive/HighActive, Laplace smoothing) "
        "and write the model as JSON (pbd.tactile-classifier/1).",
    )
    p.add_argument("train", nargs="+", metavar="TRAIN.h5", help="labelled training log(s) (pbd.demo/1)")
    p.add_argument("-o", "--output", required=True, metavar="MODEL.json", help="model file to write")
    p.add_argument(
        "--window",
        type=number(0, low_open=True, unit="s"),
        default=0.5,
        metavar="S",
        help="averaging window [s] (default 0.5)",
    )
    p.add_argument(
        "--thresholds",
        type=number(),
        nargs=2,
        default=(10.0, 190.0),
        metavar=("NOT", "LOW"),
        help="inclusive upper bounds of NotActive and LowActive (default 10 190)",
    )
    p.add_argument(
        "--alpha", type=number(0, low_open=True), default=1.0, help="Laplace smoothing of the histograms (default 1.0)"
    )
    p.add_argument(
        "--smoothing",
        choices=("none", "hmm"),
        default="hmm",
        help="decoding stored in the model: window MAP (paper) or frame-rate HMM (default hmm; "
        "`pbd segment --smoothing` overrides it)",
    )
    p.add_argument(
        "--dwell",
        type=number(0, low_open=True, unit="s"),
        default=1.0,
        metavar="S",
        help="expected primitive duration for hmm [s]",
    )
    p.add_argument("--force", action="store_true", help="overwrite an existing output file")
    p.set_defaults(func=command_io(run_train_tactile, inputs=("train",), outputs=("output",), positional=("train",)))


def run_train_tactile(args: argparse.Namespace) -> int:
    """Fit the classifier on the labelled logs, print its classes and training accuracy, save it.

    Raises
    ------
    ConfigError
        ``--thresholds`` not increasing.
    """
    import numpy as np

    from pbd._io import check_output_path
    from pbd.logs import load
    from pbd.segmentation.tactile import TactilePrimitiveClassifier

    t_not, t_low = args.thresholds
    if not t_not < t_low:
        raise ConfigError(f"--thresholds {t_not:g} {t_low:g}: expected NOT < LOW (e.g. --thresholds 10 190)")
    check_output_path(args.output, overwrite=args.force, inputs=args.train)
    logs = [load(path) for path in args.train]
    clf = TactilePrimitiveClassifier(
        window=args.window,
        thresholds=tuple(args.thresholds),
        alpha=args.alpha,
        smoothing=args.smoothing,
        dwell=args.dwell,
    ).fit(logs, sources=[str(p) for p in args.train])
    levels, labels = clf.training_windows(logs, clf.regions_)
    acc = float(np.mean(clf.predict(levels) == labels))
    clf.save(args.output, overwrite=args.force)
    print(f"trained tactile classifier on {len(logs)} log(s): {labels.size} windows of {args.window:g} s")
    for k, c in enumerate(clf.classes_):
        kind = "noncontact" if clf.noncontact_[k] else "tactile"
        print(f"  id {k}  {c:<6} {kind:<10} {int(clf.class_count_[k]):4d} windows")
    print(f"training window accuracy {acc:.3f}")
    print(f"wrote {args.output}")
    return 0
