r"""Coulomb friction cones and their inner polyhedral (pyramid) approximation.

A contact force :math:`f` with unit inward normal :math:`n` lies in the friction cone when

.. math::  \| f - (n\cdot f) n \| \le \mu \, (n\cdot f).

A QP needs linear constraints, so the cone is replaced by a pyramid of ``facets`` sides. The
*inner* pyramid has its edges on the cone (vertices :math:`n + \mu(\cos\theta_i t_1 + \sin\theta_i
t_2)`, :math:`\theta_i = (2i+1)\pi/k`) and its facet normals at :math:`\varphi_j = 2\pi j/k` in the
tangent plane:

.. math::  (\cos\varphi_j t_1 + \sin\varphi_j t_2)\cdot f \le \mu\cos(\pi/k)\,(n\cdot f),
           \quad j = 0,\dots,k-1 .

Every force it admits is inside the true cone (an *outer* pyramid, facets tangent to the cone,
admits forces up to :math:`1/\cos(\pi/k)` outside it). The price: in a tangential direction at
angle :math:`\psi` the largest ratio :math:`\|f_t\|/f_n` is :math:`\mu\cos(\pi/k)/\cos\delta`, with
:math:`\delta` the angle from :math:`\psi` to the nearest facet normal (:math:`|\delta|\le\pi/k`):
between :math:`\mu\cos(\pi/k)` (along a facet normal) and :math:`\mu` (along an edge).

The tangent basis :math:`(t_1, t_2)` of each normal is fixed by :func:`tangent_basis`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pbd.control.input_error import ControlInputError

__all__ = ["FrictionPyramid", "cone_violation", "tangent_basis"]


def tangent_basis(normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Deterministic right-handed tangent basis of each unit normal.

    ``t1 = normalize(a × n)`` with ``a`` the world axis least aligned with ``n`` (first one on
    ties), ``t2 = n × t1``, so ``(t1, t2, n)`` is right-handed.

    Parameters
    ----------
    normals:
        ``(M, 3)`` unit normals.

    Returns
    -------
    ``t1, t2``: each ``(M, 3)`` unit, orthogonal to ``normals`` and to each other.
    """
    n = np.asarray(normals, dtype=float).reshape(-1, 3)
    axis = np.zeros_like(n)
    axis[np.arange(n.shape[0]), np.argmin(np.abs(n), axis=1)] = 1.0
    t1 = np.cross(axis, n)
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    t2 = np.cross(n, t1)
    return t1, t2


def cone_violation(forces: np.ndarray, normals: np.ndarray, mu: float | np.ndarray) -> np.ndarray:
    r"""How far each force lies outside its exact friction cone.

    Parameters
    ----------
    forces:
        ``(M, 3)`` [N] contact forces.
    normals:
        ``(M, 3)`` unit inward normals.
    mu:
        Friction coefficient, scalar or ``(M,)``.

    Returns
    -------
    ``(M,)`` [N]: :math:`\|f_t\| - \mu f_n` — zero or negative inside the cone.
    """
    f = np.asarray(forces, dtype=float).reshape(-1, 3)
    n = np.asarray(normals, dtype=float).reshape(-1, 3)
    fn = np.einsum("ij,ij->i", f, n)
    ft = np.linalg.norm(f - fn[:, None] * n, axis=1)
    return ft - np.asarray(mu, dtype=float) * fn


@dataclass(frozen=True)
class FrictionPyramid:
    """Inner ``facets``-sided pyramid of the Coulomb cone with coefficient ``mu``.

    Parameters
    ----------
    mu:
        Friction coefficient of the true cone (> 0).
    facets:
        Number of pyramid sides ``k`` (≥ 3).
    """

    mu: float
    facets: int = 8

    def __post_init__(self) -> None:
        if not (np.isfinite(self.mu) and self.mu > 0):
            raise ControlInputError(f"FrictionPyramid: mu must be a positive finite number, got {self.mu!r}")
        if int(self.facets) != self.facets or self.facets < 3:
            raise ControlInputError(f"FrictionPyramid: facets must be an integer >= 3, got {self.facets!r}")

    @property
    def inner_mu(self) -> float:
        """``μ cos(π/k)``: the friction ratio the pyramid guarantees in every tangential direction."""
        return self.mu * math.cos(math.pi / self.facets)

    @property
    def facet_angles(self) -> np.ndarray:
        """``(k,)`` [rad] facet-normal angles ``φ_j = 2πj/k`` in the ``(t1, t2)`` plane."""
        return 2.0 * np.pi * np.arange(self.facets) / self.facets

    def facet_rows(self, normals: np.ndarray) -> np.ndarray:
        r"""Half-space rows :math:`a_{jk}` with :math:`a_{jk}\cdot f_j \le 0` ⇔ ``f_j`` in the pyramid.

        Parameters
        ----------
        normals:
            ``(M, 3)`` unit inward normals.

        Returns
        -------
        ``(M, k, 3)``: :math:`a = \cos\varphi\,t_1 + \sin\varphi\,t_2 - \mu\cos(\pi/k)\,n`.
        """
        n = np.asarray(normals, dtype=float).reshape(-1, 3)
        t1, t2 = tangent_basis(n)
        phi = self.facet_angles
        c, s = np.cos(phi)[None, :, None], np.sin(phi)[None, :, None]
        return c * t1[:, None, :] + s * t2[:, None, :] - self.inner_mu * n[:, None, :]

    def contains(self, forces: np.ndarray, normals: np.ndarray, *, tol: float = 1e-9) -> np.ndarray:
        """``(M,)`` bool: whether each force ``(M, 3)`` [N] is inside its pyramid (within ``tol`` [N])."""
        a = self.facet_rows(normals)
        f = np.asarray(forces, dtype=float).reshape(-1, 3)
        return np.all(np.einsum("mkj,mj->mk", a, f) <= tol, axis=1)

    def max_tangential_ratio(self, angle: float | np.ndarray) -> np.ndarray:
        r"""Largest ``‖f_t‖/f_n`` the pyramid admits in tangential direction ``angle`` [rad].

        ``μ cos(π/k) / cos δ`` with ``δ`` the angle to the nearest facet normal.
        """
        half = np.pi / self.facets
        delta = np.mod(np.asarray(angle, dtype=float) + half, 2 * half) - half
        return self.inner_mu / np.cos(delta)
