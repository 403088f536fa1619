"""The log's features as time series: the contact force index and the region means.

* ``features/cfi``: the 6 singular values (σ_f1..3, σ_t1..3) [N] of Matsuo et al. (2009),
  :func:`pbd.features.contact_force_index` of the layout's force vectors, every frame. Not for a
  glove layout (its sensors lie on a flat map of the hand, the CFI has no meaning there), nor
  for readings that cannot be converted to newtons (raw units without a calibration).
* ``features/regions``: the mean reading of each region (Faria eq. 5.3, reading units), every
  frame (:func:`pbd.features.tactile.region_means`), for layouts with regions.
"""

from __future__ import annotations

from typing import Any

from pbd.logs import DemoLog
from pbd.viz.timeline import time_column

__all__ = ["CFI_NAMES", "in_newtons", "log_features"]

CFI_NAMES = ("sigma_f1", "sigma_f2", "sigma_f3", "sigma_t1", "sigma_t2", "sigma_t3")
"""Series names of ``features/cfi``, in the order of :func:`pbd.features.contact_force_index`."""


def _is_glove(log: DemoLog) -> bool:
    from pbd.robot.mug import is_glove_layout

    return bool(is_glove_layout(log.layout))


def in_newtons(layout: Any) -> bool:
    """Tell whether the layout's readings can be converted to newtons (a calibration, or readings in N)."""
    return layout.calibration is not None or layout.reading_units == "N"


def log_features(rec: Any, rr: Any, log: DemoLog, prefix: str = "features") -> dict[str, Any]:
    """Log the CFI and region-mean series of ``log`` under ``prefix``; return what was logged."""
    from pbd.features import contact_force_index
    from pbd.features.tactile import region_means

    done: dict[str, Any] = {}
    lay = log.layout
    tcol = time_column(rr, log.time)
    if not _is_glove(log) and in_newtons(lay):
        cfi = contact_force_index(log.forces(), lay.positions, torque_origin=lay.torque_origin)
        rec.log(f"{prefix}/cfi", rr.SeriesLines(names=list(CFI_NAMES)), static=True)
        rec.send_columns(f"{prefix}/cfi", indexes=[tcol], columns=rr.Scalars.columns(scalars=cfi))
        done["cfi"] = cfi.shape
    names = list(lay.region_names)
    if names:
        means = region_means(log.readings, lay, names)
        rec.log(f"{prefix}/regions", rr.SeriesLines(names=names), static=True)
        rec.send_columns(f"{prefix}/regions", indexes=[tcol], columns=rr.Scalars.columns(scalars=means))
        done["regions"] = names
    return done
