"""Per-feature statistics of ``meta/stats.json`` and the episodes' ``stats/<feature>/<stat>`` columns.

LeRobot's statistics of a feature are element-wise over frames: ``min``, ``max``, ``mean``,
``std`` (population, ddof = 0), each of the feature's shape, and ``count`` = [frames].
Episodes are merged by their counts (pooled mean and variance), so the dataset statistics
equal those of all frames taken together.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["FeatureStats", "feature_stats", "merge_stats"]

_BLOCK_BYTES = 64 << 20
"""Values are reduced in blocks of rows of about this many float64 bytes (bounded memory)."""


@dataclass(frozen=True)
class FeatureStats:
    """Statistics of one feature over ``count`` frames (each array has the feature's shape)."""

    min: NDArray[np.float64]
    max: NDArray[np.float64]
    mean: NDArray[np.float64]
    std: NDArray[np.float64]
    count: int

    def to_dict(self) -> dict[str, Any]:
        """LeRobot's JSON form: lists of the feature's shape (shape (1,) for scalars), count [n]."""

        def lst(a: NDArray[np.float64]) -> Any:
            return np.atleast_1d(a).tolist()

        return {
            "min": lst(self.min),
            "max": lst(self.max),
            "mean": lst(self.mean),
            "std": lst(self.std),
            "count": [int(self.count)],
        }


def feature_stats(values: NDArray[Any]) -> FeatureStats:
    """Statistics of ``values`` (T, *shape) over the T frames (T >= 1).

    The variance is accumulated about the first frame (shifted sums) in float64 blocks, so it
    neither overflows 8-bit data nor loses precision to a large mean.
    """
    values = np.asarray(values)
    if values.dtype.kind == "b":
        values = values.view(np.uint8)
    t = values.shape[0]
    if values.dtype.kind in "iu" and values.dtype.itemsize <= 2:
        return _small_int_stats(values)
    row = int(np.prod(values.shape[1:], dtype=np.int64)) or 1
    step = max(1, _BLOCK_BYTES // (8 * row))
    shift = np.array(values[0], dtype=np.float64)
    s1 = np.zeros(values.shape[1:])
    s2 = np.zeros(values.shape[1:])
    lo = np.array(values[0], dtype=np.float64)
    hi = lo.copy()
    for start in range(0, t, step):
        block = values[start : start + step]
        lo = np.minimum(lo, block.min(axis=0))
        hi = np.maximum(hi, block.max(axis=0))
        d = block.astype(np.float64)
        d -= shift
        s1 += d.sum(axis=0)
        d *= d
        s2 += d.sum(axis=0)
    m1 = s1 / t
    var = np.maximum(s2 / t - m1 * m1, 0.0)
    return FeatureStats(min=lo, max=hi, mean=shift + m1, std=np.sqrt(var), count=t)


def _small_int_stats(values: NDArray[np.integer[Any]]) -> FeatureStats:
    """8/16-bit integers: exact int64 sums of values and squares (no float64 copy of the data)."""
    t = values.shape[0]
    sq_dtype = np.int32 if values.dtype.itemsize == 1 else np.int64
    row = int(np.prod(values.shape[1:], dtype=np.int64)) or 1
    step = max(1, _BLOCK_BYTES // (8 * row))
    s1 = np.zeros(values.shape[1:], dtype=np.int64)
    s2 = np.zeros(values.shape[1:], dtype=np.int64)
    for start in range(0, t, step):
        block = values[start : start + step]
        s1 += block.sum(axis=0, dtype=np.int64)
        s2 += np.square(block, dtype=sq_dtype).sum(axis=0, dtype=np.int64)
    mean = s1 / t
    var = np.maximum(s2 / t - mean * mean, 0.0)
    return FeatureStats(
        min=np.asarray(values.min(axis=0), dtype=np.float64),
        max=np.asarray(values.max(axis=0), dtype=np.float64),
        mean=mean,
        std=np.sqrt(var),
        count=t,
    )


def merge_stats(parts: list[FeatureStats]) -> FeatureStats:
    """Statistics of the union of the frames of ``parts`` (pooled by counts)."""
    n = np.array([p.count for p in parts], dtype=np.float64)
    total = float(n.sum())
    w = (n / total).reshape((-1,) + (1,) * np.ndim(parts[0].mean))
    means = np.stack([p.mean for p in parts])
    mean = (w * means).sum(axis=0)
    second = (w * (np.stack([p.std for p in parts]) ** 2 + means**2)).sum(axis=0)
    return FeatureStats(
        min=np.min(np.stack([p.min for p in parts]), axis=0),
        max=np.max(np.stack([p.max for p in parts]), axis=0),
        mean=mean,
        std=np.sqrt(np.maximum(second - mean**2, 0.0)),
        count=int(total),
    )
