"""The ``pbd`` command line: thin subcommands over the library.

Each area registers its subcommands from ``pbd.<area>.commands.register(subparsers)``. A
user-caused failure (:class:`pbd.errors.PbdError`) prints one line on stderr and exits with
status 2; Ctrl-C exits with 130.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence

from pbd import __version__
from pbd.errors import PbdError

__all__ = ["COMMAND_MODULES", "build_parser", "cli_reference", "main"]

COMMAND_MODULES = (
    "pbd.logs.commands",  # import, info
    "pbd.synth.commands",  # synth
    "pbd.segmentation.commands",  # segment, train-tactile, evaluate-segmentation
    "pbd.robot.commands",  # render
    "pbd.control.commands",
    "pbd.targets_commands",  # targets
    "pbd.execution.commands",  # execute, replay
    "pbd.evaluation.commands",  # evaluate
    "pbd.pipeline_commands",  # run
    "pbd.batch.commands",  # batch
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="pbd",
        description="Programming by demonstration to a robot hand: demo log -> primitives -> force targets -> "
        "QP grasp-force control in MuJoCo -> evaluation.",
    )
    parser.add_argument("--version", action="version", version=f"pbd {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def cli_reference() -> str:
    """The CLI reference (``docs/cli.md``): every subcommand's ``--help``, at a fixed width of 100 columns."""
    old = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = "100"
    try:
        root = build_parser()
        root.prog = "pbd"
        out = [
            "# CLI reference",
            "",
            "Generated from the parsers (`python -c 'from pbd.cli import cli_reference; "
            "print(cli_reference(), end=\"\")' > docs/cli.md`); `tests/test_cli_reference.py` checks it is current.",
            "",
            "```",
            root.format_help().rstrip(),
            "```",
        ]

        def walk(parser: argparse.ArgumentParser, name: str) -> None:
            for sub_name, sub in _subparsers(parser).items():
                full = f"{name} {sub_name}"
                out.extend(["", f"## `{full}`", "", "```", sub.format_help().rstrip(), "```"])
                walk(sub, full)

        walk(root, "pbd")
        return "\n".join(out) + "\n"
    finally:
        if old is None:
            os.environ.pop("COLUMNS", None)
        else:
            os.environ["COLUMNS"] = old


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        parser.print_help(sys.stderr)
        return 2
    try:
        return int(args.func(args) or 0)
    except PbdError as err:
        print(f"pbd: error: {err}", file=sys.stderr)
        return err.exit_code
    except KeyboardInterrupt:
        print("pbd: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # `pbd info log.h5 | head`: the reader went away; not an error of ours (Python docs, signal/SIGPIPE)
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
