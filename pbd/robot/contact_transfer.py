"""Contact transfer: the pads of another object's layout that play the role of the reference grasp's pads.

A robot TOML's ``[grasp] default_contacts`` names pads of the reference prism
(:func:`pbd.sensing.matsuo_prism`). A demo recorded on the user's own object has other pads
(other names, shape and size), so the default grasp is carried over as GEOMETRY. The scene puts
every object's own frame (centre, axis: :class:`pbd.objects.ObjectShape`) where the TOML's
``[scene] object_pos`` / ``object_rpy`` put the reference prism's, so in that frame each
reference contact is described by

* its outward normal ``n_ref`` (the face direction relative to the palm and the fingertips), and
* its position ``p_ref`` [m] (where along the axis, and across the face, the fingertip presses).

Each finger then gets the pad ``i`` of the new layout minimising
``|n_i − n_ref|² + |p_i − p_ref|² / L²`` (:data:`POSITION_SCALE` ``L``) over the pads whose face is
towards the finger's ``pre_grasp`` fingertip (all pads if none is), every pad used once: an
optimal assignment (``scipy.optimize.linear_sum_assignment``, deterministic). Positions are
compared in metres, not normalised by the object's size: the fingers' spacing along the axis is
fixed by the hand, so on a shorter object the fingers keep their places (the end pads when the
reference pads lie beyond the object). On the reference prism the transfer returns the named pads.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from pbd.errors import LayoutError
from pbd.objects import object_of_layout
from pbd.sensing import SensorLayout

__all__ = ["POSITION_SCALE", "object_frame_pads", "transfer_pads"]

POSITION_SCALE = 0.02
"""[m] ``L``: a position error of L costs as much as a normal error of 1 (~ 60°); ~ the reference pad pitch."""

_INFEASIBLE = 1e6
"""Cost of a pad whose face is away from the fingertip (used only when no pad faces it)."""


def _object_frame(layout: SensorLayout) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Centre (3,) [m] and rotation (3, 3) (local -> layout, column 2 the axis) of the layout's object.

    The inferred (or declared) object's frame; the pads' centroid and the layout axes when no
    object fits the pads (the robot half then fails later with the object's own error).
    """
    try:
        shape = object_of_layout(layout, check=False)
    except LayoutError:
        return np.asarray(layout.positions, dtype=np.float64).mean(axis=0), np.eye(3)
    return np.asarray(shape.centre, dtype=np.float64), np.asarray(shape.rotation, dtype=np.float64)


def object_frame_pads(layout: SensorLayout) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Pads in the object's own frame (centre, axis z).

    Returns
    -------
    normals : ndarray, (N, 3)
        Unit outward normals.
    positions : ndarray, (N, 3) [m]
        Pad centres.
    """
    centre, rot = _object_frame(layout)
    local = (np.asarray(layout.positions, dtype=np.float64) - centre) @ rot
    normals = np.asarray(layout.normals, dtype=np.float64) @ rot
    return normals / np.linalg.norm(normals, axis=1, keepdims=True), local


def transfer_pads(
    reference: SensorLayout,
    pads: Sequence[str],
    layout: SensorLayout,
    facing: NDArray[np.bool_] | None = None,
) -> list[str]:
    """The pads of ``layout`` that play the role of the ``reference`` pads ``pads`` (module docstring).

    Parameters
    ----------
    reference : SensorLayout
        The layout the pad names refer to (the reference prism).
    pads : sequence of str, (K,)
        One reference pad per finger.
    layout : SensorLayout
        The demo's layout (N pads, N >= K).
    facing : ndarray of bool, (K, N), optional
        Whether pad i of ``layout`` faces finger k's fingertip; a finger with no facing pad may
        take any pad.

    Returns
    -------
    list of str, (K,)
        Distinct pad names of ``layout``, in the order of ``pads``.
    """
    from scipy.optimize import linear_sum_assignment

    if len(pads) > layout.n_sensors:
        raise LayoutError(
            f"layout {layout.name!r} has {layout.n_sensors} pads, fewer than the {len(pads)} fingers of the grasp"
        )
    ref_n, ref_p = object_frame_pads(reference)
    new_n, new_p = object_frame_pads(layout)
    idx = [reference.index(p) for p in pads]
    cost = ((new_n[None, :, :] - ref_n[idx, None, :]) ** 2).sum(axis=-1)
    cost += ((new_p[None, :, :] - ref_p[idx, None, :]) ** 2).sum(axis=-1) / POSITION_SCALE**2
    if facing is not None:
        away = ~np.asarray(facing, dtype=bool)
        away[~(~away).any(axis=1)] = False  # no pad faces this finger: any pad
        cost = cost + _INFEASIBLE * away
    rows, cols = linear_sum_assignment(cost)
    chosen = dict(zip(rows.tolist(), cols.tolist(), strict=True))
    return [layout.names[chosen[k]] for k in range(len(pads))]
