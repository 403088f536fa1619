"""The ``pbd`` command line: thin subcommands over the library.

Each area registers its subcommands from ``pbd.<area>.commands.register(subparsers)``. Start-up
is lazy: :data:`COMMANDS` is a static table of subcommand name -> (module, one-line help), so
``pbd --help`` needs no command module at all and ``pbd info LOG.h5`` imports only
``pbd.logs.commands``; the other subcommands appear as placeholders with their help line.
:func:`cli_reference` (``docs/cli.md``) imports every module and builds every parser.

Adding a command is one line in :data:`COMMANDS`::

    "view": ("pbd.viz.commands", "show a log's forces and CFI in rerun"),

The module's ``register(subparsers)`` adds the parser(s) with the same name(s) and help line(s)
(``tests/test_cli.py`` checks the table against what the modules register), and keeps heavy
imports (numpy, h5py, mujoco, pinocchio, matplotlib, scipy, sklearn, ...) inside its handlers.
A subcommand of an existing command (e.g. ``pbd import lerobot``) is registered by the module
that owns the command (``pbd.lerobot.import_commands`` for ``import``), which may delegate to another
module's register function, as ``pbd.segmentation.commands`` does for ``train-tactile``. A module
listed only in :data:`COMMAND_MODULES` still works, but is imported on every call.

Exit status (the epilog of ``pbd --help`` and ``docs/cli.md``): 0 done and passed; 1 done, but
the evaluation failed its thresholds (``pbd run``, ``pbd evaluate``) or a batch item failed or
failed its thresholds (``pbd batch``); 2 user error (bad option, file or value: one ``pbd: error: ...`` line on
stderr); 130 interrupted (Ctrl-C).
"""

from __future__ import annotations

import argparse
import importlib
import os
import re
import sys
from collections.abc import Iterable, Sequence
from typing import NoReturn

from pbd import __version__
from pbd.errors import PbdError, shorten

__all__ = [
    "COMMANDS",
    "COMMAND_MODULES",
    "EXIT_FAILED",
    "EXIT_INTERRUPTED",
    "EXIT_OK",
    "EXIT_USAGE",
    "build_parser",
    "cli_reference",
    "main",
]

EXIT_OK = 0
"""Done, and the evaluation (if any) passed its thresholds."""
EXIT_FAILED = 1
"""Done, but the evaluation failed its thresholds (``run``, ``evaluate``) or a ``batch`` item failed."""
EXIT_USAGE = 2
"""User error: a bad option, file or value (one ``pbd: error:`` line on stderr)."""
EXIT_INTERRUPTED = 130
"""Interrupted (Ctrl-C / SIGINT)."""

COMMAND_MODULES = (
    "pbd.lerobot.import_commands",  # import (csv, tekscan from pbd.logs; lerobot)
    "pbd.logs.commands",  # info
    "pbd.synth.commands",  # synth
    "pbd.objects.commands",  # object
    "pbd.segmentation.commands",  # segment, train-tactile, evaluate-segmentation
    "pbd.robot.commands",  # render
    "pbd.control.commands",
    "pbd.targets.commands",  # targets
    "pbd.execution.commands",  # execute, replay
    "pbd.evaluation.commands",  # evaluate
    "pbd.pipeline.commands",  # run
    "pbd.batch.commands",  # batch
    "pbd.viz.commands",  # view
    "pbd.lerobot.commands",  # export lerobot (import lerobot is registered under `import`)
)
"""Command modules, in the order of ``pbd --help`` (modules only in :data:`COMMANDS` come after)."""

COMMANDS: dict[str, tuple[str, str]] = {
    "import": (
        "pbd.lerobot.import_commands",
        "import a recorded demo (CSV, Tekscan ASCII export, LeRobot v3 dataset) into .h5 logs",
    ),
    "info": ("pbd.logs.commands", "one-screen summary of a .h5 log"),
    "layout": (
        "pbd.logs.commands",
        "print or write a sensor layout JSON (prism, glove, a .json to check, a .h5 log's layout)",
    ),
    "synth": ("pbd.synth.commands", "write a synthetic demonstration (a paper's protocol with ground-truth labels)"),
    "object": (
        "pbd.objects.commands",
        "show the object of a sensor layout (explicit, or inferred from the pads' positions and normals)",
    ),
    "segment": (
        "pbd.segmentation.commands",
        "segment a demo log into primitives (EM on the CFI, raw pads, or the tactile classifier)",
    ),
    "evaluate-segmentation": (
        "pbd.segmentation.commands",
        "score a primitive sequence against the log's ground-truth labels",
    ),
    "train-tactile": (
        "pbd.segmentation.commands",
        "learn the tactile grasp-primitive classifier (Faria) from labelled glove logs",
    ),
    "render": (
        "pbd.robot.commands",
        "render a robot scene or an execution log's last frame to PNG (offscreen, MUJOCO_GL=egl)",
    ),
    "robots": ("pbd.robot.commands", "list the shipped robots or describe one"),
    "grasp-forces": ("pbd.control.commands", "fingertip forces holding the prism against gravity (grasp-force QP)"),
    "targets": ("pbd.targets.commands", "map primitives to contact-force targets for a robot hand"),
    "execute": ("pbd.execution.commands", "run a primitive sequence on a simulated hand, write the execution log"),
    "replay": (
        "pbd.execution.commands",
        "re-render an execution log to MP4 (offscreen) or watch it in MuJoCo's viewer",
    ),
    "evaluate": (
        "pbd.evaluation.commands",
        "evaluate an execution log against its demo: force tracking, CFI, grasp health, round trip",
    ),
    "run": (
        "pbd.pipeline.commands",
        "the whole pipeline: segment a demo, map to force targets, execute in MuJoCo, evaluate",
    ),
    "batch": ("pbd.batch.commands", "run the pipeline over many logs and settings (resumable)"),
    "view": (
        "pbd.viz.commands",
        "write a rerun recording (.rrd) of a demo or execution log, or open it in the rerun viewer",
    ),
    "export": ("pbd.lerobot.commands", "export logs to another ecosystem's format (LeRobot v3)"),
}
"""Subcommand name -> (module whose ``register(subparsers)`` adds it, one-line help)."""

_DESCRIPTION = (
    "Programming by demonstration to a robot hand: demo log -> primitives -> force targets -> QP grasp-force\n"
    "control in MuJoCo -> evaluation."
)

_EPILOG = """\
exit status:
  0    done (and the evaluation, if any, passed its thresholds)
  1    done, but the evaluation failed its thresholds (run, evaluate), or a batch item failed or failed
       its thresholds (batch; the first item's reason on one stderr line)
  2    user error: a bad option, file or value; one line 'pbd: error: ...' on stderr
  130  interrupted (Ctrl-C)

environment:
  PBD_ROBOTS_PATH  folder of robot TOML files to use instead of the shipped robots
  PBD_DEMOS_PATH   folder of demo logs to use instead of the shipped demos (pbd run's default screw.h5)
  MUJOCO_GL        MuJoCo's OpenGL backend for offscreen rendering (egl or osmesa without a display)"""

_QUOTED = re.compile(r"'((?:[^'\\]|\\.){80,})'")


class _UsageError(Exception):
    """Raised by :class:`PbdArgumentParser` instead of exiting, to let :func:`main` return 2."""

    def __init__(self, line: str) -> None:
        super().__init__(line)
        self.line = line


class PbdArgumentParser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose usage errors are one line: ``<command>: <message> (see '<prog> --help')``.

    Every subparser is of this class too (argparse makes subparsers of the parent's class), so the
    hook covers every subcommand. Values the user gave are cut with :func:`pbd.errors.shorten`.
    """

    def error(self, message: str) -> NoReturn:
        message = " ".join(str(message).split())
        message = _QUOTED.sub(lambda m: shorten(m.group(1)), message)
        command = self.prog.partition(" ")[2]
        where = f"{command}: " if command else ""
        raise _UsageError(f"{where}{message} (see '{self.prog} --help')")


def _modules() -> list[str]:
    """Command modules in help order: :data:`COMMAND_MODULES`, then those only named in :data:`COMMANDS`."""
    return list(dict.fromkeys([*COMMAND_MODULES, *(module for module, _ in COMMANDS.values())]))


def build_parser(commands: Iterable[str] | None = None) -> argparse.ArgumentParser:
    """The ``pbd`` parser.

    Parameters
    ----------
    commands:
        Subcommand names whose modules are imported and whose full parsers are built; every other
        subcommand of :data:`COMMANDS` is a placeholder with its help line (enough for ``pbd --help``
        and the list of choices). ``None`` (default) builds every parser (``cli_reference``).
    """
    parser = PbdArgumentParser(
        prog="pbd",
        description=_DESCRIPTION,
        epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"pbd {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=PbdArgumentParser)
    wanted = None if commands is None else {COMMANDS[c][0] if c in COMMANDS else c for c in commands}
    for module in _modules():
        names = [name for name, (mod, _) in COMMANDS.items() if mod == module]
        if wanted is None or module in wanted or not names:
            importlib.import_module(module).register(sub)
        else:
            for name in names:
                sub.add_parser(name, help=COMMANDS[name][1], add_help=False)
    return parser


def _chosen_command(argv: Sequence[str]) -> str | None:
    """The subcommand named in ``argv`` (the first word that is not an option of the root parser)."""
    for arg in argv:
        if arg == "--":
            return None
        if not arg.startswith("-"):
            return arg
    return None


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def _innermost(parser: argparse.ArgumentParser, args: argparse.Namespace) -> argparse.ArgumentParser:
    """The deepest subcommand parser that ``args`` went through (``pbd import csv`` -> its parser)."""
    while True:
        action = next((a for a in parser._actions if isinstance(a, argparse._SubParsersAction)), None)
        name = getattr(args, action.dest, None) if action is not None and action.dest else None
        if action is None or name not in action.choices:
            return parser
        parser = action.choices[name]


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
            'print(cli_reference(), end="")\' > docs/cli.md`); `tests/test_cli_reference.py` checks it is current.',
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


def _usage_error(line: str) -> int:
    print(f"pbd: error: {line}", file=sys.stderr)
    return EXIT_USAGE


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``pbd`` with ``argv`` (default ``sys.argv[1:]``); return the exit status (see the module docstring)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        chosen = _chosen_command(argv)
        parser = build_parser([chosen] if chosen else [])
        args, extras = parser.parse_known_args(argv)
        if args.command is not None and getattr(args, "func", None) is None:
            # the guess of the subcommand was wrong (a placeholder was parsed): parse with every parser
            parser = build_parser()
            args, extras = parser.parse_known_args(argv)
        if extras:  # reported by the (sub)command that was given them, with its --help
            _innermost(parser, args).error(f"unrecognized arguments: {' '.join(extras)}")
        if getattr(args, "func", None) is None:
            return _usage_error(f"no command given; choose one of {', '.join(_subparsers(parser))} (see 'pbd --help')")
        return int(args.func(args) or 0)
    except _UsageError as err:
        return _usage_error(err.line)
    except PbdError as err:
        text = " ".join(str(err).splitlines())  # one line, whatever the message
        print(f"pbd: error: {text}", file=sys.stderr)
        return err.exit_code
    except KeyboardInterrupt:
        print("pbd: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        # `pbd info log.h5 | head`: the reader went away; not an error of ours (Python docs, signal/SIGPIPE)
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141
    except OSError as err:
        # the system refused a file operation (permission, disk full, ...) the library did not anticipate:
        # still the user's environment, so one line; any other exception is a defect of pbd (traceback)
        print(f"pbd: error: {_os_error_line(err)}", file=sys.stderr)
        return 2


def _os_error_line(err: OSError) -> str:
    """``err`` on one line: what the system said, and the file(s) it was about."""
    what = err.strerror or " ".join(str(err).splitlines()) or type(err).__name__
    files = [shorten(str(f)) for f in (err.filename, err.filename2) if f is not None]
    return f"{', '.join(files)}: {what}" if files else what


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
