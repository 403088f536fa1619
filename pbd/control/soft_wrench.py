r"""The optional soft object-wrench term of the contact-force QP.

Added to the QP's objective when the targets come with an object wrench ``w`` (ramped like the
forces) and ``wrench_weight`` :math:`\rho > 0`:

.. math::  \rho\,\|S\,(G_a f - w)\|^2, \qquad S = \mathrm{diag}(1, 1, 1, 1/L, 1/L, 1/L),

with :math:`G_a` the grasp matrix (:func:`pbd.control.grasp_matrix`) of the contacts under force
control at the current contact points, torques about the wrench's origin, and ``L``
(``wrench_length``) [m] making torque errors weigh like force errors. In ``½ fᵀHf + cᵀf`` form it
adds :math:`2\rho\,G_s^T G_s` to ``H`` and :math:`-2\rho\,G_s^T S w` to ``c`` (:math:`G_s = S G_a`).
"""

from __future__ import annotations

import numpy as np

from pbd.control.grasp_matrix import grasp_matrix
from pbd.control.input_error import ControlInputError, float_array, shaped_array
from pbd.control.ramp import ForceRamp

__all__ = ["SoftWrenchTerm"]


class SoftWrenchTerm:
    """Soft wrench term ``ρ‖S(G f − w)‖²`` over ``M`` contacts.

    Parameters
    ----------
    n_contacts:
        ``M``.
    weight:
        ``ρ`` ≥ 0 (0: the term is never on).
    length:
        ``L`` > 0 [m].
    hessian:
        ``(3M, 3M)`` the QP's constant Hessian (the term's Hessian is added to it).

    Attributes
    ----------
    on:
        Is the term part of the objective (a wrench was given and ``ρ > 0``)?
    hessian_now:
        ``(3M, 3M)`` the QP's Hessian with the term, as of the last :meth:`add_to`.
    """

    def __init__(self, n_contacts: int, weight: float, length: float, hessian: np.ndarray) -> None:
        self.weight = float(weight)
        self._scale = np.array([1.0, 1.0, 1.0, 1.0, 1.0, 1.0])
        self._scale[3:] /= float(length)
        self._ramp = ForceRamp(2)  # (2, 3) = force, torque
        self.on = False
        self.origin = np.zeros(3)
        self._gmat = np.zeros((6, 3 * n_contacts))
        self._gmat_3 = self._gmat.reshape(6, n_contacts, 3)
        self._hessian = hessian
        self.hessian_now = hessian.copy()

    def reset(self) -> None:
        """Switch the term off and forget its ramp."""
        self._ramp = ForceRamp(2)
        self.on = False

    def set(
        self,
        wrench: np.ndarray | None,
        origin: np.ndarray | None,
        duration: float,
        forces_now: np.ndarray,
        points_now: np.ndarray,
    ) -> None:
        """New wrench ``(6,)`` (force [N], torque about ``origin`` [N·m]), ramped over ``duration`` [s].

        ``None`` switches the term off. Switched on, the ramp starts from the wrench that the
        current force targets ``forces_now`` ``(M, 3)`` [N] apply at ``points_now`` ``(M, 3)`` [m]
        (from the new wrench itself when a point is unknown).
        """
        if wrench is None:
            self.on = False
            return
        w = float_array(wrench, "wrench").reshape(-1)
        if w.shape != (6,) or not np.all(np.isfinite(w)):
            raise ControlInputError(
                f"wrench must be a finite (6,) vector (force [N], torque [N·m]), got shape {w.shape}"
            )
        o = np.zeros(3) if origin is None else shaped_array(origin, (3,), "origin", "[m]")
        if not self.on:
            start = grasp_matrix(points_now, o) @ forces_now.reshape(-1) if np.all(np.isfinite(points_now)) else w
            self._ramp = ForceRamp(2)
            self._ramp.retarget(start.reshape(2, 3), 0.0)
            self._ramp.value(0.0)
        self._ramp.retarget(w.reshape(2, 3), duration)
        self.origin = o
        self.on = self.weight > 0

    def add_to(self, c: np.ndarray, points: np.ndarray, active: np.ndarray, t: float) -> np.ndarray:
        """Add the term at time ``t`` [s]: updates ``c`` ``(3M,)`` in place, returns the new Hessian.

        ``points`` ``(M, 3)`` [m] are the contact points, ``active`` ``(M,)`` the contacts under
        force control (the others apply no wrench).
        """
        grasp_matrix(points, self.origin, out=self._gmat)
        gs = (self._gmat_3 * active[None, :, None]).reshape(self._gmat.shape) * self._scale[:, None]
        w = self._ramp.value(t).reshape(6) * self._scale
        rho2 = 2.0 * self.weight
        np.add(self._hessian, rho2 * (gs.T @ gs), out=self.hessian_now)
        c -= rho2 * (gs.T @ w)
        return self.hessian_now
