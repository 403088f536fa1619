"""LeRobot v3.0 datasets out of and into pbd logs (``pbd export lerobot``, ``pbd import lerobot``).

Written and read with pyarrow against the documented format (docs/lerobot.md); neither lerobot
nor torch is needed. Install with ``pip install pbd[lerobot]``. Names are resolved lazily so
that ``pbd`` starts without importing pyarrow.
"""

from __future__ import annotations

from typing import Any

__all__ = ["ExportResult", "export_lerobot", "grid_sensor_cells", "read_lerobot"]

_WHERE = {
    "ExportResult": "pbd.lerobot.export",
    "export_lerobot": "pbd.lerobot.export",
    "read_lerobot": "pbd.lerobot.reader",
    "grid_sensor_cells": "pbd.lerobot.grid",
}


def __getattr__(name: str) -> Any:
    if name in _WHERE:
        import importlib

        return getattr(importlib.import_module(_WHERE[name]), name)
    raise AttributeError(f"module 'pbd.lerobot' has no attribute {name!r}")
