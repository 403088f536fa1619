"""How a sensor reading is drawn: a colour and a radius that grow with the reading.

The reading is normalised by a full scale (the largest reading of the log, at most the layout's
saturation), ``u = clip(reading / full_scale, 0, 1)``. Colour: a fixed ramp dark blue (u = 0) -> green
-> yellow -> red (u = 1) (:data:`RAMP`, piecewise linear). Radius: ``(0.15 + 0.35 u) d`` with
``d`` the median nearest-neighbour distance of the sensors, so the points never hide one another
whatever the device's size (a 9.5 mm pad or a 4 mm glove sensel).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["RADIUS_FRACTIONS", "RAMP", "full_scale", "reading_colors", "reading_radii", "sensor_spacing"]

RAMP = np.array(
    [
        [0.0, 40, 40, 120],
        [0.35, 30, 160, 90],
        [0.7, 240, 210, 40],
        [1.0, 220, 30, 30],
    ]
)
"""Colour ramp: rows (u, r, g, b), u ascending in [0, 1], RGB in 0..255."""

RADIUS_FRACTIONS = (0.15, 0.35)
"""Radius = (a + b u) times the sensor spacing, (a, b)."""


def full_scale(readings: NDArray[np.float64], saturation: float | None) -> float:
    """The reading drawn at full colour and size: the log's largest reading, capped at ``saturation``.

    (A 110 N pad pressed with 15 N would stay dark on a saturation scale.) 1 when nothing is pressed.
    """
    top = float(np.max(readings)) if readings.size else 0.0
    if saturation is not None and saturation > 0:
        top = min(top, float(saturation))
    return top if top > 0 else (float(saturation) if saturation else 1.0)


def sensor_spacing(positions: NDArray[np.float64]) -> float:
    """Median distance (N, 3) [m] -> [m] from each sensor to its nearest neighbour (1 cm for one sensor)."""
    p = np.asarray(positions, dtype=np.float64)
    if p.shape[0] < 2:
        return 0.01
    d = np.linalg.norm(p[:, None, :] - p[None, :, :], axis=-1)
    np.fill_diagonal(d, np.inf)
    nearest = d.min(axis=1)
    nearest = nearest[np.isfinite(nearest) & (nearest > 0)]
    return float(np.median(nearest)) if nearest.size else 0.01


def _unit(readings: NDArray[np.float64], scale: float) -> NDArray[np.float64]:
    return np.clip(np.asarray(readings, dtype=np.float64) / scale, 0.0, 1.0)


_LUT_SIZE = 1024
_LUT = np.rint(
    np.stack([np.interp(np.linspace(0.0, 1.0, _LUT_SIZE), RAMP[:, 0], RAMP[:, k]) for k in (1, 2, 3)], axis=-1)
).astype(np.uint8)


def reading_colors(readings: NDArray[np.float64], scale: float) -> NDArray[np.uint8]:
    """RGB colours (..., 3) uint8 of readings (...) on :data:`RAMP` for full scale ``scale``.

    Looked up in a 1024-entry table of the ramp (u rounded to 1/1023; the ends exact).
    """
    idx = np.rint(_unit(readings, scale) * (_LUT_SIZE - 1)).astype(np.intp)
    return _LUT[idx]


def reading_radii(readings: NDArray[np.float64], scale: float, spacing: float) -> NDArray[np.float32]:
    """Point radii (...) [m] of readings (...): ``(a + b u) spacing`` with (a, b) = :data:`RADIUS_FRACTIONS`."""
    a, b = RADIUS_FRACTIONS
    return ((a + b * _unit(readings, scale)) * spacing).astype(np.float32)
