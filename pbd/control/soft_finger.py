r"""Soft-finger contacts: a contact force and a torsional moment about the contact normal.

A soft finger (Murray, Li & Sastry 1994, ch. 5.2) transmits, at contact :math:`j` with unit inward
normal :math:`n_j` and tangent basis :math:`(t_1, t_2)` (:func:`~pbd.control.friction.tangent_basis`),
the normal force :math:`f_n = n\cdot f`, the tangential force :math:`f_t = (t_1\cdot f, t_2\cdot f)`
(2) and the moment :math:`m_n` [N·m] about :math:`n`. Its unknowns are ``(f_j, m_j)``: the force
``(3,)`` [N] in the world frame and the scalar moment [N·m] — four per contact.

Exact cone
----------
MuJoCo's elliptic cone for a condim-4 contact (MuJoCo documentation, "Contact", ``condim``):

.. math::  \sqrt{\left(\frac{\|f_t\|}{\mu}\right)^2 + \left(\frac{m_n}{\gamma}\right)^2} \le f_n ,

with :math:`\mu` [-] the sliding and :math:`\gamma` [m] the torsional friction coefficient. In the
scene (:mod:`pbd.robot.scene`) every fingertip geom has ``condim = 4`` and ``friction =
(sliding, torsional, rolling)`` = ``DEFAULT_FRICTION`` = (0.8, 0.005 m, 1e-4 m); MuJoCo takes the
element-wise maximum of the two geoms' ``friction``, and the object uses the same triple, so a tip
contact has :math:`\gamma` = ``friction[1]`` = :data:`SCENE_TORSIONAL_FRICTION` = 5 mm: the largest
moment about the normal is 5 mm times the normal force when nothing slides.

Linearisation
-------------
In the scaled coordinates :math:`y = (f_t/\mu,\; m_n/\gamma)` ``(3,)`` the cone is the unit ball
times :math:`f_n`. The QP replaces the ball by an *inscribed* polytope :math:`P` (vertices on the unit
sphere): ``facets`` azimuths :math:`\theta_i = (2i+1)\pi/k` (the edges of the point-contact
:class:`~pbd.control.friction.FrictionPyramid`) on rings at latitudes :math:`\beta = l\,2\pi/k`,
:math:`|\beta| < \pi/2`, plus the two poles :math:`(0, 0, \pm 1)`. With the facets of :math:`P`
written :math:`a_u\cdot u + a_v v \le d` (unit :math:`(a_u, a_v)`, :math:`d > 0`), the constraint
for contact :math:`j` is linear in :math:`x_j = (f_j, m_j)`:

.. math::  \left(a_{u,1} t_1 + a_{u,2} t_2 - \mu d\, n\right)\cdot f + \frac{\mu}{\gamma} a_v\, m_n \le 0 ,

one row per facet (:meth:`SoftFingerPyramid.facet_rows`, the point rows multiplied by :math:`\mu`).
Because the vertices lie on the sphere, :math:`P` is inside the ball (every admitted ``(f, m)`` is
in the exact cone), and it contains the ball of radius :math:`r` = :attr:`SoftFingerPyramid.inradius`
(slightly above :math:`\cos^2(\pi/k)`; 0.8629 for ``k = 8``): the pyramid lies between the exact cones with
coefficients :math:`(r\mu, r\gamma)` and :math:`(\mu, \gamma)`. Its cross-section at
:math:`m_n = 0` is exactly the point-contact pyramid (inscribed radius :math:`\cos(\pi/k)`), so for
:math:`\gamma \to 0` the soft model becomes the point model.

The grasp map gains one column per contact: the moment :math:`m_n n_j` adds to the object torque
(:func:`soft_grasp_matrix`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy.spatial import ConvexHull

from pbd.control.friction import tangent_basis
from pbd.control.grasp_matrix import grasp_matrix
from pbd.control.input_error import ControlInputError

__all__ = [
    "SCENE_TORSIONAL_FRICTION",
    "SoftFingerPyramid",
    "soft_cone_violation",
    "soft_grasp_matrix",
    "unit_ball_polytope",
]

#: [m] torsional friction coefficient γ of the scene's condim-4 fingertip contacts: the second
#: component of ``pbd.robot.replica.DEFAULT_FRICTION`` (tested to stay equal).
SCENE_TORSIONAL_FRICTION = 0.005


def soft_cone_violation(
    forces: np.ndarray,
    moments: np.ndarray,
    normals: np.ndarray,
    mu: float | np.ndarray,
    gamma: float | np.ndarray,
) -> np.ndarray:
    r"""How far each ``(f, m_n)`` lies outside its exact soft-finger (condim-4 elliptic) cone.

    Parameters
    ----------
    forces:
        ``(M, 3)`` [N] contact forces.
    moments:
        ``(M,)`` [N·m] moments about the normals.
    normals:
        ``(M, 3)`` unit inward normals.
    mu, gamma:
        Sliding [-] and torsional [m] friction coefficients, scalars or ``(M,)``.

    Returns
    -------
    ``(M,)`` [N]: :math:`\sqrt{(\|f_t\|/\mu)^2 + (m_n/\gamma)^2} - f_n`, zero or negative inside.
    """
    f = np.asarray(forces, dtype=float).reshape(-1, 3)
    n = np.asarray(normals, dtype=float).reshape(-1, 3)
    m = np.asarray(moments, dtype=float).reshape(-1)
    fn = np.einsum("ij,ij->i", f, n)
    ft = np.linalg.norm(f - fn[:, None] * n, axis=1)
    return np.hypot(ft / np.asarray(mu, dtype=float), m / np.asarray(gamma, dtype=float)) - fn


def soft_grasp_matrix(positions: np.ndarray, normals: np.ndarray, origin: np.ndarray | None = None) -> np.ndarray:
    r"""Grasp matrix of soft-finger contacts.

    .. math::  w = \sum_j \begin{bmatrix} I_3 & 0 \\ [p_j - o]_\times & n_j \end{bmatrix}
               \begin{bmatrix} f_j \\ m_j \end{bmatrix}

    Parameters
    ----------
    positions:
        ``(M, 3)`` [m] contact points.
    normals:
        ``(M, 3)`` unit normals (the axes of the moments).
    origin:
        ``(3,)`` [m] point the torque is taken about (default: the frame's origin).

    Returns
    -------
    ``(6, 4M)``: maps ``x = (f_1, m_1, …, f_M, m_M)`` [N, N·m] to force [N] and torque [N·m].
    """
    n = np.asarray(normals, dtype=float).reshape(-1, 3)
    m = n.shape[0]
    g = np.zeros((6, m, 4))
    g[:, :, :3] = grasp_matrix(positions, origin).reshape(6, m, 3)
    g[3:, :, 3] = n.T
    return g.reshape(6, 4 * m)


def unit_ball_polytope(facets: int) -> np.ndarray:
    """Facets of the polytope inscribed in the unit 3-ball (see module docstring).

    Parameters
    ----------
    facets:
        Number of azimuths ``k`` (>= 3); rings are spaced ``2π/k`` in latitude.

    Returns
    -------
    ``(K, 4)``: rows ``(a_u1, a_u2, a_v, d)`` with unit ``a`` and ``d > 0``; ``y`` is in the
    polytope iff ``a · y <= d`` for every row.
    """
    k = int(facets)
    theta = (2 * np.arange(k) + 1) * np.pi / k
    step = 2 * np.pi / k
    n_side = math.ceil(0.5 * np.pi / step) - 1  # rings strictly between the equator and a pole
    points = [np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]])]
    for beta in step * np.arange(-n_side, n_side + 1):
        ring = np.column_stack([np.cos(beta) * np.cos(theta), np.cos(beta) * np.sin(theta), np.full(k, np.sin(beta))])
        points.append(ring)
    hull = ConvexHull(np.vstack(points))
    rows = np.column_stack([hull.equations[:, :3], -hull.equations[:, 3]])  # qhull: a·y + e <= 0
    # coplanar triangles of one quadrilateral facet give the same row: keep one of each
    _, keep = np.unique(np.round(rows, 9), axis=0, return_index=True)
    return rows[np.sort(keep)]


@dataclass(frozen=True)
class SoftFingerPyramid:
    """Inscribed polyhedral approximation of the soft-finger cone with coefficients ``mu``, ``gamma``.

    Parameters
    ----------
    mu:
        Sliding friction coefficient of the true cone (> 0).
    gamma:
        Torsional friction coefficient [m] of the true cone (> 0).
    facets:
        Azimuths ``k`` of the polytope (>= 3), as the point-contact pyramid's sides.
    """

    mu: float
    gamma: float
    facets: int = 8

    def __post_init__(self) -> None:
        for name in ("mu", "gamma"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ControlInputError(f"SoftFingerPyramid: {name} must be a positive finite number, got {value!r}")
        if int(self.facets) != self.facets or self.facets < 3:
            raise ControlInputError(f"SoftFingerPyramid: facets must be an integer >= 3, got {self.facets!r}")

    @cached_property
    def unit_facets(self) -> np.ndarray:
        """``(K, 4)`` facets ``(a_u1, a_u2, a_v, d)`` of the polytope in ``(f_t/μ, m_n/γ)`` space."""
        return unit_ball_polytope(self.facets)

    @property
    def inradius(self) -> float:
        """``r``: radius of the largest ball inside the polytope (the cone ``(rμ, rγ)`` is inside)."""
        return float(np.min(self.unit_facets[:, 3]))

    def facet_rows(self, normals: np.ndarray) -> np.ndarray:
        r"""Half-space rows with ``rows[j] @ (f_j, m_j) <= 0`` ⇔ ``(f_j, m_j)`` in the pyramid.

        Parameters
        ----------
        normals:
            ``(M, 3)`` unit inward normals.

        Returns
        -------
        ``(M, K, 4)``: :math:`(a_{u,1} t_1 + a_{u,2} t_2 - \mu d\, n,\; \mu a_v/\gamma)`.
        """
        n = np.asarray(normals, dtype=float).reshape(-1, 3)
        t1, t2 = tangent_basis(n)
        a = self.unit_facets
        rows = np.empty((n.shape[0], a.shape[0], 4))
        rows[:, :, :3] = (
            a[None, :, 0, None] * t1[:, None, :]
            + a[None, :, 1, None] * t2[:, None, :]
            - self.mu * a[None, :, 3, None] * n[:, None, :]
        )
        rows[:, :, 3] = self.mu / self.gamma * a[None, :, 2]
        return rows

    def contains(
        self, forces: np.ndarray, moments: np.ndarray, normals: np.ndarray, *, tol: float = 1e-9
    ) -> np.ndarray:
        """``(M,)`` bool: whether each ``(f (3,) [N], m_n [N·m])`` is inside its pyramid (within ``tol``)."""
        x = np.column_stack(
            [np.asarray(forces, dtype=float).reshape(-1, 3), np.asarray(moments, dtype=float).reshape(-1)]
        )
        return np.all(np.einsum("mkj,mj->mk", self.facet_rows(normals), x) <= tol, axis=1)
