"""Discrete per-frame states (ground-truth labels, primitives, execution phases) as rerun state lanes.

A per-frame label array becomes a :class:`rerun.StateChange` at each frame where the value changes
(the state timeline view draws the lanes), so a 1-hour log of a few segments costs a few rows.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from pbd.viz.timeline import time_column

__all__ = ["change_points", "log_state_changes"]


def change_points(values: ArrayLike) -> np.ndarray:
    """Indices (K,) of the first frame and of every frame whose value differs from the previous one."""
    v = np.asarray(values)
    if v.shape[0] == 0:
        return np.zeros(0, dtype=np.intp)
    return np.concatenate([[0], np.flatnonzero(v[1:] != v[:-1]) + 1]).astype(np.intp)


def log_state_changes(
    rec: Any, rr: Any, entity: str, times: ArrayLike, values: Sequence[Any] | np.ndarray, names: dict[Any, str] | None
) -> int:
    """Log the changes of per-frame ``values`` (T,) at ``times`` (T,) [s] on ``entity``; return how many.

    ``names`` maps a value to the text shown (default ``str(value)``).
    """
    v = np.asarray(values)
    t = np.asarray(times, dtype=np.float64)
    idx = change_points(v)
    if idx.size == 0:
        return 0
    text = [names.get(x.item() if hasattr(x, "item") else x, str(x)) if names else str(x) for x in v[idx]]
    rec.send_columns(entity, indexes=[time_column(rr, t[idx])], columns=rr.StateChange.columns(state=text))
    return int(idx.size)
