r"""The controller's torque law: contact forces to joint torques, with the posture term and limits.

.. math::

    \tau = g(q) + J^T f + (I - J^T (J J^T + \lambda^2 I)^{-1} J)\,\tau_p
           + J^T K_f (f - f_\mathrm{meas}) + J^T z - D \dot q ,
    \qquad \tau_p = K_p (q_d - q) - K_d \dot q ,

clipped to ±``torque_limit``: the QP's contact forces ``f`` through the contact Jacobian ``J``,
the posture PD ``τ_p`` in the (damped) null space of ``J``, the proportional force feedback
``K_f`` on measured forces, the integral term ``z`` (:mod:`pbd.control.integral_feedback`) and
joint damping ``D``. Rows of ``J`` of fingers without an active contact are zero, so those fingers
follow the posture PD fully. Computed as :math:`\tau = g + \tau_p + J^T (f - y + K_f e + z)` with
:math:`y = (J J^T + \lambda^2 I)^{-1} J \tau_p` (one Cholesky solve, LAPACK ``dposv``).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike
from scipy.linalg.lapack import dposv as _dposv

from pbd.control.input_error import ControlInputError, shaped_array

__all__ = ["TorqueLaw", "per_joint"]


def per_joint(value: ArrayLike, n: int, name: str) -> np.ndarray:
    """``value`` (scalar or ``(n,)``) as an ``(n,)`` array, finite and >= 0 (else :class:`ControlInputError`)."""
    try:
        arr = np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()
    except (TypeError, ValueError):
        arr = np.full(n, np.nan)
    if not np.all(np.isfinite(arr) & (arr >= 0)):
        raise ControlInputError(f"{name} must be finite and >= 0 (scalar or ({n},)), got {value!r}")
    return arr


class TorqueLaw:
    """Joint torques from contact forces, posture PD, force feedback and damping, within the limits.

    Parameters
    ----------
    n_contacts:
        ``M``.
    torque_limit, lower, upper:
        ``(n,)`` joint torque limits [N·m] and position limits [rad] (the posture is clipped to them).
    kp, kd:
        Posture gains [N·m/rad], [N·m·s/rad], scalar or ``(n,)``.
    force_gain:
        ``K_f`` ≥ 0 [-] of the proportional force feedback.
    joint_damping:
        ``D`` [N·m·s/rad], scalar or ``(n,)``.
    singular_damping:
        ``λ`` > 0 of the damped null-space projector.
    """

    def __init__(
        self,
        n_contacts: int,
        torque_limit: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        *,
        kp: ArrayLike,
        kd: ArrayLike,
        force_gain: float,
        joint_damping: ArrayLike,
        singular_damping: float,
    ) -> None:
        n = int(np.shape(torque_limit)[0])
        self.n_joints, self.n_contacts = n, n_contacts
        self.torque_limit = torque_limit
        self._lower_q, self._upper_q = lower, upper
        self.kp = per_joint(kp, n, "kp")
        self.kd = per_joint(kd, n, "kd")
        self.force_gain = float(force_gain)
        self.joint_damping = per_joint(joint_damping, n, "joint_damping")
        self._any_damping = bool(self.joint_damping.any())
        self._lambda2_eye = singular_damping**2 * np.eye(3 * n_contacts)
        self._jj = np.zeros((3 * n_contacts, 3 * n_contacts))
        self._neg_limit = -torque_limit
        self._tmp_n = np.empty(n)
        self.q_des = 0.5 * (np.clip(lower, -np.pi, np.pi) + np.clip(upper, -np.pi, np.pi))

    def set_posture(self, q_des: np.ndarray) -> None:
        """Desired posture ``(n,)`` [rad] (finite), clipped to the joint limits."""
        clipped = np.maximum(q_des, self._lower_q)  # = np.clip(q, lower, upper), without np.clip's overhead
        self.q_des = np.minimum(clipped, self._upper_q, out=clipped)

    def set_gains(self, kp: ArrayLike | None, kd: ArrayLike | None) -> None:
        """New posture gains (None: keep)."""
        if kp is not None:
            self.kp = per_joint(kp, self.n_joints, "kp")
        if kd is not None:
            self.kd = per_joint(kd, self.n_joints, "kd")

    def torque(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        g: np.ndarray,
        contact: tuple[np.ndarray, np.ndarray] | None,
        measured_forces: np.ndarray | None,
        active: np.ndarray,
        integral: np.ndarray | None,
    ) -> np.ndarray:
        """Unclipped torque ``(n,)`` [N·m] (a new array; may be non-finite for non-finite inputs).

        Parameters
        ----------
        q, dq:
            ``(n,)`` joint positions [rad] and velocities [rad/s].
        g:
            ``(n,)`` [N·m] gravity torque ``g(q)``.
        contact:
            ``(J (3M, n), f (M, 3) [N])``, or None when no contact is under force control.
        measured_forces:
            ``(M, 3)`` [N] measured contact forces (NaN rows: not measured), or None.
        active:
            ``(M,)`` bool, contacts under force control (the force feedback acts on them only).
        integral:
            ``(3M,)`` [N] integral term ``z``, or None when it is zero.
        """
        tau_posture = np.subtract(self.q_des, q)
        tau_posture *= self.kp
        tau_posture -= np.multiply(self.kd, dq, out=self._tmp_n)
        if contact is None:
            tau = g + tau_posture
        else:
            # τ = g + τ_p + Jᵀ w, w = f − y + K_f e + z, y = (J Jᵀ + λ² I)⁻¹ J τ_p (null-space projection of τ_p)
            jstack, f = contact
            fvec = f.reshape(-1)
            jj = self._jj
            np.matmul(jstack, jstack.T, out=jj)
            jj += self._lambda2_eye
            # jj is symmetric: its transpose is the Fortran-ordered matrix LAPACK wants (no copy)
            w = fvec - _dposv(jj.T, jstack @ tau_posture, overwrite_a=1, overwrite_b=1)[1]
            if self.force_gain > 0 and measured_forces is not None:
                w += self._force_feedback(fvec, measured_forces, active)
            if integral is not None:
                w += integral
            tau = jstack.T @ w
            tau += g
            tau += tau_posture
        if self._any_damping:
            tau -= self.joint_damping * dq
        return tau

    def _force_feedback(self, fvec: np.ndarray, measured_forces: np.ndarray, active: np.ndarray) -> np.ndarray:
        """``K_f (f − f_meas)`` ``(3M,)`` [N] on the measured contacts under force control (else 0)."""
        m = self.n_contacts
        err = fvec.reshape(m, 3) - shaped_array(measured_forces, (m, 3), "measured_forces", "[N]")
        err[~(np.isfinite(err).all(axis=1) & active)] = 0.0
        return self.force_gain * err.reshape(-1)

    def clip(self, tau: np.ndarray) -> tuple[np.ndarray, bool] | None:
        """``(τ clipped to ±torque_limit (a new array), saturated?)``, or None if ``τ`` is not finite."""
        if not math.isfinite(tau.dot(tau)):
            return None
        limit = self.torque_limit
        clipped = np.maximum(tau, self._neg_limit)
        np.minimum(clipped, limit, out=clipped)
        # equal bytes ⇒ equal values (the common, unsaturated case); else compare as numbers
        saturated = clipped.tobytes() != tau.tobytes() and bool((clipped != tau).any())
        return clipped, saturated
