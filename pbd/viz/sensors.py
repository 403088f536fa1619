"""The sensors of a layout as 3-D points, coloured and sized by their reading, frame by frame.

Positions are the layout's (object frame for an instrumented object; for the glove, its flat
palmar map: x radial, y distal, z = 0, see :mod:`pbd.sensing.glove`), or per-frame world
positions (an execution's pads on the moving replica). Colours and radii follow
:mod:`pbd.viz.force_style`. Per-frame components are sent in one columnar batch.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from pbd.sensing import SensorLayout
from pbd.viz.force_style import full_scale, reading_colors, reading_radii, sensor_spacing
from pbd.viz.timeline import time_column

__all__ = ["log_sensor_points"]


def log_sensor_points(
    rec: Any,
    rr: Any,
    entity: str,
    layout: SensorLayout,
    times: NDArray[np.float64],
    readings: NDArray[np.float64],
    *,
    positions: NDArray[np.float64] | None = None,
    scale: float | None = None,
) -> dict[str, float]:
    """Log ``layout``'s N sensors on ``entity`` at the K frames ``times`` (K,) [s] with ``readings`` (K, N).

    Static: the sensor names (labels) and, without ``positions``, the layout's positions (N, 3) [m].
    Per frame: colours and radii from the readings, and the points' positions (K, N, 3) [m] when
    given. ``scale`` is the full-scale reading (default :func:`~pbd.viz.force_style.full_scale` of
    ``readings``; pass the whole log's when ``readings`` are a decimated part of it).
    Returns ``{"full_scale": ..., "spacing": ...}`` (reading units, m).
    """
    r = np.asarray(readings, dtype=np.float64)
    k, n = r.shape
    scale = full_scale(r, layout.saturation) if scale is None else float(scale)
    base = layout.positions if positions is None else np.asarray(positions)[0]
    spacing = sensor_spacing(base)
    static: dict[str, Any] = {"labels": list(layout.names), "show_labels": False}
    if positions is None:
        static["positions"] = layout.positions
    rec.log(entity, rr.Points3D.from_fields(**static), static=True)
    cols: dict[str, Any] = {
        "colors": reading_colors(r, scale).reshape(k * n, 3),
        "radii": reading_radii(r, scale, spacing).reshape(k * n),
    }
    if positions is not None:
        cols["positions"] = np.asarray(positions, dtype=np.float64).reshape(k * n, 3)
    rec.send_columns(
        entity,
        indexes=[time_column(rr, times)],
        columns=rr.Points3D.columns(**cols).partition(np.full(k, n)),
    )
    return {"full_scale": scale, "spacing": spacing}
