"""CLI: the ``pbd import`` command, with the formats of pbd.logs (``csv``, ``tekscan``) and ``lerobot``.

The command is registered here, above both packages, so that pbd.logs (which pbd.lerobot reads
and writes) needs nothing from pbd.lerobot. Registering imports nothing heavy: numpy, h5py and
pyarrow load in the handlers.
"""

from __future__ import annotations

import argparse

from pbd.lerobot.commands import register_import
from pbd.logs.commands import register_import_formats

__all__ = ["IMPORT_HELP", "register"]

IMPORT_HELP = "import a recorded demo (CSV, Tekscan ASCII export, LeRobot v3 dataset) into .h5 logs"
"""The one-line help of ``pbd import`` (the same as its line in :data:`pbd.cli.COMMANDS`)."""


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``import`` (formats ``csv``, ``tekscan``, ``lerobot``) to the ``pbd`` parser.

    Parameters
    ----------
    subparsers:
        The sub-parsers action of the ``pbd`` parser.
    """
    imp = subparsers.add_parser("import", help=IMPORT_HELP)
    formats = imp.add_subparsers(dest="import_format", metavar="FORMAT", required=True)
    register_import_formats(formats)
    register_import(formats)
