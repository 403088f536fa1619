r"""Grasp matrix: contact forces -> the wrench they apply to the object.

For point contacts with friction at positions :math:`p_j` (forces only, no contact torques),

.. math::

    w = G f = \sum_j \begin{bmatrix} I_3 \\ [p_j - o]_\times \end{bmatrix} f_j ,

with :math:`o` the point torques are taken about (Murray, Li & Sastry 1994, ch. 5, eq. 5.8).
"""

from __future__ import annotations

import numpy as np

from pbd.control.input_error import ControlInputError, shaped_array

__all__ = ["grasp_matrix", "skew"]

_EYE_ROWS = np.eye(3)[:, None, :]  # (3, 1, 3): rows 0-2 of the grasp matrix, per contact


def skew(v: np.ndarray) -> np.ndarray:
    r"""Cross-product matrices :math:`[v]_\times`.

    Parameters
    ----------
    v:
        ``(..., 3)`` vectors.

    Returns
    -------
    ``(..., 3, 3)`` with ``skew(v) @ u == np.cross(v, u)``.
    """
    v = np.asarray(v, dtype=float)
    out = np.zeros((*v.shape[:-1], 3, 3))
    out[..., 0, 1] = -v[..., 2]
    out[..., 0, 2] = v[..., 1]
    out[..., 1, 0] = v[..., 2]
    out[..., 1, 2] = -v[..., 0]
    out[..., 2, 0] = -v[..., 1]
    out[..., 2, 1] = v[..., 0]
    return out


def grasp_matrix(
    positions: np.ndarray, origin: np.ndarray | None = None, *, out: np.ndarray | None = None
) -> np.ndarray:
    """Grasp matrix of point contacts with friction.

    Parameters
    ----------
    positions:
        ``(M, 3)`` [m] contact points, in the frame the forces and the wrench are expressed in
        (the world frame in the controller).
    origin:
        ``(3,)`` [m] point the torque is taken about, same frame (default: the frame's origin).
    out:
        Optional C-contiguous ``(6, 3M)`` array to write the matrix into (no allocation for it).

    Returns
    -------
    ``(6, 3M)``: rows 0–2 map the stacked forces ``f = (f_1, …, f_M)`` [N] to the net force,
    rows 3–5 to the net torque about ``origin`` [N·m] (``out`` when given).

    Examples
    --------
    >>> g = grasp_matrix(np.array([[0.1, 0.0, 0.0]]))
    >>> (g @ np.array([0.0, 1.0, 0.0])).tolist()  # a push along y at x = 0.1 m: torque about z
    [0.0, 1.0, 0.0, 0.0, 0.0, 0.1]
    """
    p = np.asarray(positions, dtype=float).reshape(-1, 3)
    if origin is not None:
        p = p - shaped_array(origin, (3,), "origin", "[m]")
    m = p.shape[0]
    if out is None:
        g = np.empty((6, m, 3))
    else:
        if out.shape != (6, 3 * m) or not out.flags.c_contiguous:
            raise ControlInputError(f"grasp_matrix: out must be a C-contiguous (6, {3 * m}) array, got {out.shape}")
        g = out.reshape(6, m, 3)
    g[:3] = _EYE_ROWS
    # rows 3-5: row i of [p_j]x for contact j (as skew(p), written in place)
    g[3, :, 0], g[3, :, 1], g[3, :, 2] = 0.0, -p[:, 2], p[:, 1]
    g[4, :, 0], g[4, :, 1], g[4, :, 2] = p[:, 2], 0.0, -p[:, 0]
    g[5, :, 0], g[5, :, 1], g[5, :, 2] = -p[:, 1], p[:, 0], 0.0
    return g.reshape(6, 3 * m) if out is None else out
