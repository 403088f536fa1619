r"""The controller's contact-force QP: preallocated data (build) and a persistent backend (solve).

Over the stacked contact forces ``f`` (3M,) [N]

.. math::

    \min_f \|f - f^*\|^2 + \varepsilon\|f\|^2 \quad\text{s.t.}\quad
    a_{jk}\cdot f_j \le 0,\;
    f_\min \le n_j\cdot f_j \le f_\max,\;
    l \le J^T f \le u ,

in the form ``min ½ fᵀHf + cᵀf, l ≤ A f ≤ u`` with ``H = 2(1 + ε) I``, ``c = −2 f*`` and the rows
of ``A`` ordered ``[friction (Mk) | normal (M) | torque (n)]``. The friction-pyramid and normal
rows change only with the normals (:meth:`ContactForceQP.set_normal_rows`), their bounds only with
the contact modes (:meth:`ContactForceQP.set_mode_bounds`); the torque rows ``Jᵀ`` and their
bounds :math:`l = \min(-\rho\,\tau_\max - g, 0)`, :math:`u = \max(\rho\,\tau_\max - g, 0)` are
refilled every step in place (:meth:`ContactForceQP.set_torque_rows`).
"""

from __future__ import annotations

import numpy as np
import qpsolvers

from pbd.control.backends import INF, QpBackend, make_backend
from pbd.control.friction import FrictionPyramid

__all__ = ["ContactForceQP"]


def _sparsity_pattern(m: int, n: int, k: int) -> np.ndarray:
    """``(Mk + M + n, 3M)`` bool: entries of ``A`` that may be non-zero."""
    pattern = np.zeros((m * k + m + n, 3 * m), dtype=bool)
    for j in range(m):
        pattern[j * k : (j + 1) * k, 3 * j : 3 * j + 3] = True
        pattern[m * k + j, 3 * j : 3 * j + 3] = True
    pattern[m * k + m :, :] = True
    return pattern


class ContactForceQP:
    """The contact-force QP of ``M`` contacts and ``n`` joints, refilled in place every step.

    Parameters
    ----------
    n_contacts, n_joints:
        ``M`` and ``n``.
    pyramid:
        Inner friction pyramid (``k`` facets) of every contact.
    torque_bound:
        ``(n,)`` [N·m] ``ρ τ_max``: the joint torques the contact forces may use.
    regularization:
        ``ε`` of the objective.
    solver, fast_path:
        Backend (:func:`pbd.control.backends.make_backend`).

    Attributes
    ----------
    a, lower, upper:
        ``(Mk + M + n, 3M)``, ``(Mk + M + n,)``: constraint rows and bounds (absent bound ``±INF``).
    c:
        ``(3M,)`` linear term ``−2 f*`` (the soft wrench term adds to it).
    h:
        ``(3M, 3M)`` constant Hessian ``2(1 + ε) I``.
    """

    def __init__(
        self,
        n_contacts: int,
        n_joints: int,
        pyramid: FrictionPyramid,
        torque_bound: np.ndarray,
        regularization: float,
        solver: str,
        fast_path: bool,
    ) -> None:
        m, n, k = n_contacts, n_joints, int(pyramid.facets)
        self.pyramid = pyramid
        self._r_norm, self._r_tau = m * k, m * k + m
        n_rows = m * k + m + n
        self.a = np.zeros((n_rows, 3 * m))
        self.lower = np.full(n_rows, -INF)
        self.upper = np.zeros(n_rows)
        self.c = np.zeros(3 * m)
        self.h = 2.0 * (1.0 + regularization) * np.eye(3 * m)
        self.pattern = _sparsity_pattern(m, n, k)
        # views of the rows refilled every step
        self._a_tau = self.a[self._r_tau :]
        self.lower_tau = self.lower[self._r_tau :]
        self.upper_tau = self.upper[self._r_tau :]
        self._tau_pm = np.stack([-torque_bound, torque_bound])  # (2, n)
        self._bounds = np.zeros((2, n))
        # flat indices of the per-contact blocks that only change with the normals:
        # a[j k + i, 3 j + c] (friction), a[Mk + j, 3 j + c] (normal)
        cols = 3 * np.arange(m)[:, None, None] + np.arange(3)[None, None, :]
        rows = k * np.arange(m)[:, None, None] + np.arange(k)[None, :, None]
        self._friction_index = (rows * 3 * m + cols).astype(np.intp)
        self._normal_index = ((self._r_norm + np.arange(m))[:, None] * 3 * m + cols[:, 0, :]).astype(np.intp)
        self.c_final = False  # True once c holds the final ramp value
        self._solver, self._fast_path = solver, bool(fast_path)
        self.backend: QpBackend = make_backend(solver, self.h, self.pattern, fast_path=fast_path)

    def reset(self) -> None:
        """A new backend (no warm start) and a linear term to be refilled."""
        self.backend = make_backend(self._solver, self.h, self.pattern, fast_path=self._fast_path)
        self.c_final = False

    def set_normal_rows(self, normals: np.ndarray, which: np.ndarray) -> None:
        """Friction-pyramid and normal-force rows of contacts ``which`` from their ``normals`` ``(M, 3)``."""
        which = np.asarray(which, dtype=np.intp)
        if which.size == 0:
            return
        rows = normals[which]
        flat = self.a.reshape(-1)  # a view: a is C-contiguous
        flat[self._friction_index[which]] = self.pyramid.facet_rows(rows)
        flat[self._normal_index[which]] = rows

    def set_mode_bounds(self, pushing: np.ndarray, f_min: float, f_max: float) -> None:
        """Bounds of the friction and normal rows: ``f_min ≤ n·f ≤ f_max`` on contacts ``pushing``, else ``0 ≤``.

        ``pushing`` ``(M,)`` bool: contacts under force control with an active goal (a contact
        being released may go down to zero force).
        """
        r0, r1 = self._r_norm, self._r_tau
        self.lower[:r0] = -INF
        self.upper[:r0] = 0.0
        self.lower[r0:r1] = np.where(pushing, f_min, 0.0)
        self.upper[r0:r1] = min(f_max, INF)

    def set_torque_rows(self, jstack: np.ndarray, g: np.ndarray) -> None:
        """Torque rows ``Jᵀ`` ``(n, 3M)`` and their bounds ``min(−ρτ_max − g, 0) ≤ Jᵀf ≤ max(ρτ_max − g, 0)``."""
        self._a_tau[:] = jstack.T
        bounds = np.subtract(self._tau_pm, g, out=self._bounds)  # rows: -ρτ_max - g, ρτ_max - g
        np.minimum(bounds[0], 0.0, out=self.lower_tau)
        np.maximum(bounds[1], 0.0, out=self.upper_tau)

    def set_targets(self, targets: np.ndarray, final: bool) -> bool:
        """Set the linear term ``c = −2 f*`` for the targets ``(M, 3)`` [N]; returns whether ``c`` changed.

        Once ``final`` (the ramp is done) ``c`` is left as it is until :meth:`unfreeze`.
        """
        if self.c_final:
            return False
        np.multiply(targets.reshape(-1), -2.0, out=self.c)
        self.c_final = final
        return True

    def unfreeze(self) -> None:
        """The targets changed (or another term rewrites ``c``): refill ``c`` at the next step."""
        self.c_final = False

    def solve(self, h: np.ndarray | None, c_changed: bool) -> tuple[np.ndarray | None, str, float]:
        """``(f (3M,) or None, status, solve time [s])`` with Hessian ``h`` (None: the constant one)."""
        return self.backend.solve(self.c, self.a, self.lower, self.upper, h, c_changed)

    def problem(self, h: np.ndarray | None = None) -> qpsolvers.Problem:
        """The current QP as a ``qpsolvers.Problem`` (copies; one-sided ``G x ≤ h``, absent bounds dropped)."""
        up, lo = self.upper < INF, self.lower > -INF
        g = np.vstack([self.a[up], -self.a[lo]])
        bound = np.concatenate([self.upper[up], -self.lower[lo]])
        hess = self.h if h is None else h
        return qpsolvers.Problem(hess.copy(), self.c.copy(), g, bound)
