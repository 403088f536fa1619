"""Choosing K by change points: how many distinct kinds of segment a demonstration has.

A likelihood criterion over mixture fits (:mod:`pbd.segmentation.model_selection`) measures how
well K Gaussians describe the *frames*. On the synthetic writing task the eight groups are not
the most likely 8-component mixture of its frames (ramps and regrasps take components), so no
price on parameters and switches finds 8 there while finding 2-3 on the screw task (measured on
the ``tune`` settings family: a per-frame log-likelihood gain of 0.13-0.29 nats for the 7th-9th
writing components, 0.2-0.7 for the 4th screw component). What the two tasks differ in is how
many kinds of *held segment* they have. So:

1. **Change points** (ruptures ``Pelt``, cost ``"l2"``): the standardised, compressed features
   (T, d) are averaged over blocks of ``block`` seconds (10 Hz: a grasp is held for longer, and the
   cost of the search stays small at any frame rate), and segmented with the penalty
   ``penalty · log n`` per change point (n blocks; BIC-like, in units of the standardised variance).
2. **Segment kinds**: each segment's mean, divided per feature by the pooled within-segment
   standard deviation (so "different" means "further apart than the features fluctuate within a
   held segment"), is clustered by average linkage (``scipy.cluster.hierarchy``); the tree is cut
   at ``separation`` standard deviations. K = the number of clusters (at most ``k_max``).

The constants (``block`` = 0.1 s, ``penalty`` = 1, ``separation`` = 3 sd) were chosen on the
``tune`` family only (seeds 100-105 of screw and writing, and the real F-Scan insole export);
docs/segmentation.md reports them on the ``heldout`` family.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["block_means", "changepoint_k"]


def block_means(Z: NDArray[np.float64], rate: float, block: float) -> NDArray[np.float64]:
    """(n, d) means of consecutive blocks of ``round(rate · block)`` frames of Z (T, d) (a last partial block dropped)."""
    step = max(1, round(float(rate) * float(block)))
    n = Z.shape[0] // step
    if n < 2:
        return Z.copy()
    return Z[: n * step].reshape(n, step, Z.shape[1]).mean(axis=1)


def changepoint_k(
    Z: NDArray[np.float64],
    rate: float,
    *,
    k_max: int = 8,
    block: float = 0.1,
    penalty: float = 1.0,
    separation: float = 3.0,
) -> tuple[int, dict[str, Any]]:
    """K for features Z (T, d) at ``rate`` [Hz] (module docstring) and a JSON-able account.

    Returns
    -------
    k : int
        Number of segment kinds, in 1..``k_max``.
    info : dict
        ``n_segments``, ``breaks_s`` (change-point times [s]), ``merge_separations`` (the
        linkage heights in sd, largest first: K clusters remain for cuts between the (K-1)-th
        and K-th), ``separation``, ``penalty``, ``block_s``.
    """
    import ruptures as rpt
    from scipy.cluster.hierarchy import fcluster, linkage

    Y = block_means(np.asarray(Z, dtype=np.float64), rate, block)
    n = Y.shape[0]
    step = max(1, round(float(rate) * float(block))) if n < Z.shape[0] else 1
    info: dict[str, Any] = {"penalty": penalty, "separation": separation, "block_s": block}
    if n < 4:
        info.update(n_segments=1, breaks_s=[], merge_separations=[])
        return 1, info
    bk = rpt.Pelt(model="l2", min_size=2, jump=1).fit(Y).predict(pen=penalty * float(np.log(n)))
    b = np.concatenate([[0], np.asarray(bk, dtype=np.int64)])
    means = np.array([Y[b[i] : b[i + 1]].mean(axis=0) for i in range(b.size - 1)])
    info["n_segments"] = int(means.shape[0])
    info["breaks_s"] = [round(float(x * step / rate), 4) for x in b[1:-1]]
    if means.shape[0] < 2:
        info["merge_separations"] = []
        return 1, info
    resid = np.concatenate([Y[b[i] : b[i + 1]] - means[i] for i in range(b.size - 1)])
    sd = np.sqrt(np.mean(resid**2, axis=0))
    sd = np.where(sd > 1e-6, sd, 1e-6)
    L = linkage(means / sd, method="average")
    info["merge_separations"] = [round(float(h), 4) for h in sorted(L[:, 2], reverse=True)]
    k = int(fcluster(L, separation, criterion="distance").max())
    return int(min(max(k, 1), k_max)), info
