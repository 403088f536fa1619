"""A sensor layout named on the command line: a reference device, a layout JSON, or a log's layout."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from pbd.errors import ConfigError, unknown_choice

if TYPE_CHECKING:
    from pbd.sensing.layout import SensorLayout

__all__ = ["REFERENCE_LAYOUTS", "reference_layout"]

REFERENCE_LAYOUTS = ("prism", "glove")


def reference_layout(name_or_path: str) -> SensorLayout:
    """``prism`` / ``glove`` -> the reference device; a ``.json`` path -> that layout; a ``.h5`` log -> its layout."""
    key = name_or_path.strip().lower()
    if key in ("prism", "matsuo-prism", "matsuo_prism"):
        from pbd.sensing.prism import matsuo_prism

        return matsuo_prism()
    if key in ("glove", "tekscan-grip-glove", "tekscan_grip_glove"):
        try:
            from pbd.sensing.glove import tekscan_grip_glove  # type: ignore[import-not-found,unused-ignore]
        except ImportError:
            raise ConfigError("layout 'glove': the Tekscan glove device is not available in this build") from None
        return tekscan_grip_glove()
    p = Path(name_or_path)
    if p.suffix.lower() in (".h5", ".hdf5"):
        from pbd.logs.hdf5 import load

        return load(p).layout
    if p.suffix.lower() == ".json" or p.exists():
        from pbd.sensing.layout import SensorLayout

        return SensorLayout.load_json(p)
    raise ConfigError(
        f"{unknown_choice('layout', str(name_or_path), REFERENCE_LAYOUTS)} (or a layout .json file or a .h5 log)"
    )
