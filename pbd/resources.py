"""Where pbd's shipped resources live: robot configs (``robots/``) and embedded demos (``demos/``).

In the repository they sit at the top of the source tree, next to the ``pbd`` package, as the
architecture lays out. A wheel carries copies of them as package data under ``pbd/_resources/``
(the build step in ``setup.py``), found here through :mod:`importlib.resources`. The order is:

1. the environment variable (``PBD_ROBOTS_PATH`` / ``PBD_DEMOS_PATH``): one folder, used as is;
2. the package data of an installed wheel (``pbd/_resources/robots``, ``pbd/_resources/demos``);
3. the source tree (a checkout, ``pip install -e .`` or ``PYTHONPATH``): ``<repo>/robots``, ``<repo>/demos``.
"""

from __future__ import annotations

import importlib.resources
import os
from pathlib import Path

from pbd.errors import ConfigError, unknown_choice

__all__ = ["DEMOS_ENV", "ROBOTS_ENV", "demos_dir", "project_root", "resource_dir", "robots_dir"]

ROBOTS_ENV = "PBD_ROBOTS_PATH"
"""Environment variable naming a folder of robot TOML files to use instead of the shipped ones."""

DEMOS_ENV = "PBD_DEMOS_PATH"
"""Environment variable naming a folder of demo logs to use instead of the shipped ones."""

_ENV = {"robots": ROBOTS_ENV, "demos": DEMOS_ENV}


def project_root() -> Path:
    """The folder holding the ``pbd`` package (in a checkout: also ``robots/`` and ``demos/``)."""
    return Path(__file__).resolve().parent.parent


def resource_dir(name: str) -> Path:
    """The folder of the shipped resource ``name`` (``"robots"`` or ``"demos"``).

    Returns the environment variable's folder when it is set (whether it exists or not: the caller
    reports a missing file with its path), else the wheel's package data, else the source tree's
    folder (which may not exist, e.g. in a broken install; callers say so).
    """
    if name not in _ENV:
        raise ConfigError(unknown_choice("resource", name, sorted(_ENV)))
    env = os.environ.get(_ENV[name])
    if env:
        return Path(env).expanduser()
    shipped = importlib.resources.files("pbd") / "_resources" / name
    if shipped.is_dir():
        return Path(str(shipped))
    return project_root() / name


def robots_dir() -> Path:
    """Folder of robot configs (TOML) and our own small URDFs (``$PBD_ROBOTS_PATH`` if set)."""
    return resource_dir("robots")


def demos_dir() -> Path:
    """Folder of the small embedded demo logs used by the default ``pbd run`` (``$PBD_DEMOS_PATH`` if set)."""
    return resource_dir("demos")
