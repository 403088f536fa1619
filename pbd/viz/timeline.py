"""The recording's timeline: the log's own time [s], and the frames kept for 3-D content.

Every entity is logged on one timeline named :data:`TIMELINE` (a duration, the log's ``time`` in
seconds as written in the file, not shifted to 0). Time series keep every sample; 3-D content
(sensor points, poses, arrows) is decimated to at most ``max_rate`` frames per second.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from pbd.errors import ConfigError

__all__ = ["DEFAULT_MAX_RATE", "TIMELINE", "decimated_frames", "time_column"]

TIMELINE = "time"
"""Name of the recording's timeline."""

DEFAULT_MAX_RATE = 30.0
"""Default largest rate [Hz] of 3-D frames (points, poses, arrows)."""


def time_column(rr: Any, times: NDArray[np.float64]) -> Any:
    """A rerun index column on :data:`TIMELINE` for times (K,) [s]."""
    return rr.TimeColumn(TIMELINE, duration=np.asarray(times, dtype=np.float64))


def decimated_frames(times: NDArray[np.float64], max_rate: float | None) -> NDArray[np.intp]:
    """Indices of the frames kept at most ``max_rate`` [Hz] (every k-th frame, first and last kept).

    ``k = max(1, round(rate / max_rate))`` with ``rate`` from the median frame period; ``None`` or
    ``inf`` keeps every frame.
    """
    t = np.asarray(times, dtype=np.float64)
    n = t.shape[0]
    if max_rate is not None and not (max_rate > 0):
        raise ConfigError(f"--rate must be a positive frame rate [Hz], got {max_rate}")
    if n < 2 or max_rate is None or not np.isfinite(max_rate):
        return np.arange(n, dtype=np.intp)
    period = float(np.median(np.diff(t)))
    stride = max(1, round((1.0 / period) / max_rate)) if period > 0 else 1
    idx = np.arange(0, n, stride, dtype=np.intp)
    if idx[-1] != n - 1:
        idx = np.append(idx, n - 1)
    return idx
