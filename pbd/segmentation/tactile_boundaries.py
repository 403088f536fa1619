"""Boundary placement of the frame-rate tactile decoding on the continuous region means.

The activation levels (eq. 5.6) see a change of grasp late or early depending on its direction: a
region that is loaded crosses the NotActive bound (10 counts) a good part of the way into its
onset, so a grasp that starts from no contact (P7 -> P1) is decoded late; a region that is added
crosses it early and one that is removed crosses it late, so a grasp-to-grasp change is decoded
early when the next grasp adds regions (P1 -> P5) and late when it drops some (P3 -> P5). The
Viterbi path is right about *which* primitives follow each other, and close about *when*; this
module moves each of its boundaries, within ``search`` seconds, to where the region means
themselves put it:

* **contact onset / release** (a noncontact class on one side): the first (last) frame whose total
  region intensity Σ_i h'_i rises above the noise floor of the noncontact segment, ``median + k MAD``
  of its frames but at least ``floor`` counts. A primitive without contact ends when contact
  begins, not when a region is LowActive.
* **grasp to grasp**: the frame where the region-mean vector h'(t) is as far from the hold profile
  of one segment as from the other's: the projection
  ``p(t) = (h'(t) - μ_A) · (μ_B - μ_A) / |μ_B - μ_A|²`` crosses 1/2 (μ = mean region means of the
  segment's frames away from its boundaries). For a cross-fade ``(1 - w) A + w B`` that is w = 1/2,
  its middle.

No boundary moves past the middle of a neighbouring segment, and a segment is never emptied, so
the decoded sequence of primitives is unchanged.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["refine_boundaries"]

_MAD_K = 5.0
"""Noise floor of the contact signal on a noncontact segment: median + _MAD_K * MAD."""


def refine_boundaries(
    ids: NDArray[np.int64],
    h: NDArray[np.float64],
    h_smooth: NDArray[np.float64],
    noncontact: NDArray[np.bool_],
    *,
    search: int,
    floor: float,
) -> NDArray[np.int64]:
    """Decoded ids (T,) with every boundary moved to where the region means place it.

    Parameters
    ----------
    ids : ndarray of int, (T,)
        Decoded class per frame (the Viterbi path).
    h : ndarray, (T, R)
        Region means per frame [reading units] (contact onset and release).
    h_smooth : ndarray, (T, R)
        The same after the frame smoothing (grasp-to-grasp crossing).
    noncontact : ndarray of bool, (K,)
        Classes without contact (Faria's Primitive 7).
    search : int
        Largest move of a boundary [frames]; 0 returns ``ids`` unchanged.
    floor : float
        Smallest contact threshold on the total region intensity [reading units].

    Returns
    -------
    ndarray of int, (T,)
        The ids with the same sequence of segments, boundaries moved.
    """
    change = np.flatnonzero(ids[1:] != ids[:-1]) + 1
    if search <= 0 or change.size == 0:
        return ids
    edges = np.concatenate(([0], change, [ids.size]))
    total = h.sum(axis=1)
    new = edges.copy()
    for j in range(1, edges.size - 1):
        a0, b, b1 = edges[j - 1], edges[j], edges[j + 1]
        lo = max(b - search, (a0 + b + 1) // 2, new[j - 1] + 1)
        hi = min(b + search, (b + b1) // 2)
        if hi <= lo:
            continue
        left, right = bool(noncontact[ids[a0]]), bool(noncontact[ids[b]])
        if left and not right:
            new[j] = _contact_onset(total, a0, b, lo, hi, floor)
        elif right and not left:
            new[j] = _contact_release(total, b, b1, lo, hi, floor)
        elif not (left or right):
            new[j] = _profile_crossing(h_smooth, (a0, b, b1), lo, hi, search)
    out = np.empty_like(ids)
    for j in range(edges.size - 1):
        out[new[j] : new[j + 1]] = ids[edges[j]]
    return out


def _noise_floor(total: NDArray[np.float64], floor: float) -> float:
    """Contact threshold on the total intensity of a noncontact segment's frames."""
    if total.size == 0:
        return floor
    med = float(np.median(total))
    mad = float(np.median(np.abs(total - med)))
    return max(med + _MAD_K * mad, floor)


def _contact_onset(total: NDArray[np.float64], a0: int, b: int, lo: int, hi: int, floor: float) -> int:
    """First frame of contact: after the last frame in [lo, hi) at or below the noise floor before contact.

    The decoded boundary ``b`` is kept when no frame of [lo, hi) is above the floor or none before
    the contact is at or below it.
    """
    thr = _noise_floor(total[a0:lo], floor)
    above = total[lo:hi] > thr
    if not above.any():
        return b
    first = int(np.argmax(above))  # first frame above the floor
    quiet = np.flatnonzero(~above[: max(b - lo, first) + 1])
    if quiet.size == 0:  # above the floor all the way back: no onset to find in reach
        return b
    return lo + int(quiet[-1]) + 1


def _contact_release(total: NDArray[np.float64], b: int, b1: int, lo: int, hi: int, floor: float) -> int:
    """First frame without contact: a contact onset in reversed time."""
    n = total.size
    return n - _contact_onset(total[::-1], n - b1, n - b, n - hi, n - lo, floor)


def _profile_crossing(h: NDArray[np.float64], seg: tuple[int, int, int], lo: int, hi: int, search: int) -> int:
    """Frame in [lo, hi) nearest the decoded boundary where h crosses midway between the two hold profiles."""
    a0, b, b1 = seg
    mu_a = _hold_profile(h, a0, b, search)
    mu_b = _hold_profile(h, b, b1, search)
    d = mu_b - mu_a
    dd = float(d @ d)
    if dd <= 0.0:
        return b
    p = (h[lo:hi] - mu_a) @ d / dd
    past = p >= 0.5
    up = np.flatnonzero(past[1:] & ~past[:-1]) + 1  # crossings from A's side to B's
    if up.size == 0:
        return b
    return lo + int(up[np.argmin(np.abs(lo + up - b))])


def _hold_profile(h: NDArray[np.float64], start: int, end: int, search: int) -> NDArray[np.float64]:
    """Mean region means (R,) of a segment's frames at least ``search`` frames from its ends (all if none)."""
    inner = h[start + search : end - search]
    return (inner if inner.shape[0] else h[start:end]).mean(axis=0)
