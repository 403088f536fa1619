"""The ``--robot`` input of the commands that load a hand: a robot name stands for its TOML and URDF.

Apart from :mod:`pbd._command_io` (the guard every command goes through, :mod:`pbd.robot`'s own
commands included), so that the guard imports no package; light to import (the robot package
loads when a command's inputs are resolved, :func:`pbd.robot.files.robot_files`).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from pbd._command_io import Arg

__all__ = ["ROBOT", "robot_files"]


def robot_files(value: Any, args: argparse.Namespace | None = None) -> list[Path]:
    """A robot name or TOML path -> its TOML file (and URDF, when the TOML parses); ``[]`` when none is found."""
    if not value:
        return []
    from pbd.robot.files import robot_files as files_of

    return files_of(value, args)


ROBOT = Arg("robot", robot_files)
"""The ``--robot`` argument: a name stands for its shipped TOML (and URDF)."""
