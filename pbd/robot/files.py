"""The files a robot name stands for (its TOML and URDF): what a command given ``--robot`` reads.

``pbd._command_io`` guards every command's inputs against its outputs; the commands' ``--robot``
input (:data:`pbd._robot_input.ROBOT`) resolves a name here, in the package that knows where the
robot files are.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

__all__ = ["robot_files"]


def robot_files(value: Any, args: argparse.Namespace | None = None) -> list[Path]:
    """A robot name or TOML path -> its TOML file (and URDF, when the TOML parses); ``[]`` when none is found."""
    if not value:
        return []
    text = str(value)
    path = Path(text)
    if not path.is_file():
        try:
            from pbd.robot.config import _config_paths

            path = _config_paths().get(text, path)
        except Exception:
            return []
    if not path.is_file():
        return []
    files = [path]
    try:
        from pbd.robot.config import parse_robot_config

        files.append(Path(parse_robot_config(path).urdf_path))
    except Exception:
        pass
    return files
