"""Contact forces as 3-D arrows that push onto the surface: the head at the contact point.

An arrow of force ``f`` [N] (the force the finger applies to the object) at contact point ``p``
[m] is drawn from ``p - s f`` to ``p`` with ``s`` = :data:`ARROW_SCALE` [m/N], so it stays
outside the object's surface (an arrow from ``p`` along ``f`` would be hidden inside it).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from pbd.viz.timeline import time_column

__all__ = ["ARROW_SCALE", "log_force_arrows"]

ARROW_SCALE = 0.005
"""Length of a force arrow per newton [m/N] (10 N draws 5 cm)."""


def log_force_arrows(
    rec: Any,
    rr: Any,
    entity: str,
    times: NDArray[np.float64],
    points: NDArray[np.float64],
    forces: NDArray[np.float64],
    *,
    labels: list[str] | None = None,
    color: tuple[int, int, int] | None = None,
) -> int:
    """Log M arrows per frame on ``entity``: contact points (K, M, 3) [m] or (M, 3) fixed, forces (K, M, 3) [N].

    Static: labels and one colour. Returns M.
    """
    f = np.asarray(forces, dtype=np.float64)
    k, m = f.shape[:2]
    p = np.broadcast_to(np.asarray(points, dtype=np.float64), f.shape)
    vec = f * ARROW_SCALE
    static: dict[str, Any] = {}
    if labels is not None:
        static.update(labels=labels, show_labels=False)
    if color is not None:
        static["colors"] = [color] * m
    if static:
        rec.log(entity, rr.Arrows3D.from_fields(**static), static=True)
    rec.send_columns(
        entity,
        indexes=[time_column(rr, times)],
        columns=rr.Arrows3D.columns(origins=(p - vec).reshape(-1, 3), vectors=vec.reshape(-1, 3)).partition(
            np.full(k, m)
        ),
    )
    return int(m)
