"""Choosing K by change points: how many distinct kinds of segment a demonstration has.

A likelihood criterion over mixture fits (:mod:`pbd.segmentation.model_selection`) measures how
well K Gaussians describe the *frames*. On the synthetic writing task the eight groups are not
the most likely 8-component mixture of its frames (ramps and regrasps take components), so no
price on parameters and switches finds 8 there while finding 2-3 on the screw task (measurements:
docs/segmentation.md, "K = 'auto' (beyond the paper)"). What the two tasks differ in is how
many kinds of *held segment* they have. So:

1. **Change points** (ruptures ``Pelt``, cost ``"l2"``): the standardised, compressed features
   (T, d) are averaged over blocks of ``block`` seconds (10 Hz: a grasp is held for longer, and the
   cost of the search stays small at any frame rate), and segmented with the penalty
   ``penalty · log n`` per change point (n blocks; BIC-like, in units of the standardised variance).
2. **Segment kinds**: each segment's mean, divided per feature by the pooled within-segment
   standard deviation (so "different" means "further apart than the features fluctuate within a
   held segment"), is clustered by average linkage (``scipy.cluster.hierarchy``); the tree is cut
   at ``separation`` standard deviations. K = the number of clusters (at most ``k_max``).

The constants (``block`` = 0.1 s, ``penalty`` = 1, ``separation`` = 2.75 sd,
``transition_fraction`` = 0.25) were chosen on the ``tune`` family only (seeds 100-115 of screw
and writing, and the real F-Scan insole export): the one setting of a grid that gives K = 2-3 on
every screw log and 7-9 on every writing log (measurements: docs/segmentation.md, "K = 'auto'
(beyond the paper)"; the ``heldout`` family: "Validation protocol").
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["MAX_BLOCKS", "HeldSegments", "changepoint_k", "held_segments"]

MAX_BLOCKS = 3000
"""At most this many blocks enter the change-point search (longer logs get longer blocks): the
search costs ~0.3 s for 3000 blocks, and grows faster than linearly."""


@dataclass(frozen=True)
class HeldSegments:
    """Change-point segmentation of standardised features (T, d), and the kinds of its segments.

    Attributes
    ----------
    bounds : (S+1,) int
        Frame boundaries: segment s covers frames ``bounds[s]:bounds[s+1]``.
    means : (S, d)
        Mean features of each segment (the blocks it covers).
    scaled_means : (S, d)
        ``means`` divided per feature by the pooled within-segment standard deviation.
    block_frames : int
        Frames per block of the search.
    """

    bounds: NDArray[np.int64]
    means: NDArray[np.float64]
    scaled_means: NDArray[np.float64]
    block_frames: int

    def frame_kinds(self, kinds: NDArray[np.int64]) -> NDArray[np.int64]:
        """(T,) kind of every frame, from the kind (S,) of every segment."""
        return np.repeat(np.asarray(kinds, dtype=np.int64), np.diff(self.bounds))


def held_segments(Z: NDArray[np.float64], rate: float, *, block: float = 0.1, penalty: float = 1.0) -> HeldSegments:
    """Change points of Z (T, d) at ``rate`` [Hz], and the segments' mean features.

    ruptures ``Pelt`` (cost "l2", penalty ``penalty · log n``) on means of blocks of ``block``
    seconds (longer if the log would give more than :data:`MAX_BLOCKS` blocks).
    """
    import ruptures as rpt

    Z = np.asarray(Z, dtype=np.float64)
    T = Z.shape[0]
    step = max(1, round(float(rate) * float(block)), int(np.ceil(T / MAX_BLOCKS)))
    n = T // step
    if n < 4:
        bounds = np.array([0, T], dtype=np.int64)
        m = Z.mean(axis=0, keepdims=True)
        return HeldSegments(bounds, m, np.zeros_like(m), step)
    Y = Z[: n * step].reshape(n, step, Z.shape[1]).mean(axis=1)
    bk = rpt.Pelt(model="l2", min_size=2, jump=1).fit(Y).predict(pen=penalty * float(np.log(n)))
    bounds = np.concatenate([[0], np.asarray(bk, dtype=np.int64)]) * step
    bounds[-1] = T  # the last segment takes the frames of the dropped partial block
    # means and the pooled within-segment sd from the frames themselves: block means fluctuate
    # less at a high frame rate (more frames per block), frames do not, so the scale is rate-free
    means = np.array([Z[bounds[i] : bounds[i + 1]].mean(axis=0) for i in range(bounds.size - 1)])
    ss = sum(float(0) + np.sum((Z[bounds[i] : bounds[i + 1]] - means[i]) ** 2, axis=0) for i in range(means.shape[0]))
    sd = np.sqrt(np.asarray(ss) / T)
    sd = np.where(sd > 1e-6, sd, 1e-6)
    return HeldSegments(bounds.astype(np.int64), means, means / sd, step)


def changepoint_k(
    Z: NDArray[np.float64],
    rate: float,
    *,
    k_max: int = 8,
    block: float = 0.1,
    penalty: float = 1.0,
    separation: float = 2.75,
    transition_fraction: float = 0.25,
    segments: HeldSegments | None = None,
) -> tuple[int, dict[str, Any]]:
    """K for features Z (T, d) at ``rate`` [Hz] (module docstring) and a JSON-able account.

    ``segments`` may pass the result of :func:`held_segments` for Z if already computed.
    Segments shorter than ``transition_fraction`` x the median segment duration are transitions
    between held segments (a ramp detected as a piece of its own) and do not define a kind.

    Returns
    -------
    k : int
        Number of segment kinds, in 1..``k_max``.
    info : dict
        ``n_segments``, ``breaks_s`` (change-point times [s]), ``merge_separations`` (the
        linkage heights in sd, largest first: K clusters remain for cuts between the (K-1)-th
        and K-th), ``separation``, ``penalty``, ``block_s``.
    """
    from scipy.cluster.hierarchy import fcluster, linkage

    seg = held_segments(Z, rate, block=block, penalty=penalty) if segments is None else segments
    S = seg.means.shape[0]
    info: dict[str, Any] = {
        "penalty": penalty,
        "separation": separation,
        "block_s": round(seg.block_frames / float(rate), 6),
        "n_segments": int(S),
        "breaks_s": [round(float(x) / float(rate), 4) for x in seg.bounds[1:-1]],
        "merge_separations": [],
    }
    dur = np.diff(seg.bounds).astype(np.float64)
    held = dur >= transition_fraction * float(np.median(dur))
    info["n_held"] = int(np.count_nonzero(held))
    info["transition_fraction"] = transition_fraction
    if info["n_held"] < 2:
        return 1, info
    L = linkage(seg.scaled_means[held], method="average")
    info["merge_separations"] = [round(float(h), 4) for h in sorted(L[:, 2], reverse=True)]
    k = int(fcluster(L, separation, criterion="distance").max())
    return int(min(max(k, 1), k_max)), info
