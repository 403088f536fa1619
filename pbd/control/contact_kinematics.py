r"""Contact points and contact-point Jacobians of a hand's fingertips, one Pinocchio pass per step.

At the joint positions ``q`` the contact point of fingertip ``j`` is the measured one where given,
else the kinematic point :math:`p_j = o_j + r\,n_j` (tip-sphere centre ``o_j``, tip radius ``r``,
inward normal ``n_j``). Its Jacobian is taken from Pinocchio's world-frame joint Jacobian
(``computeJointJacobians``: the spatial velocity at the world origin),

.. math::  J_j = \bigl(J_\mathrm{lin} - [p_j]_\times J_\mathrm{ang}\bigr)\,M_j ,

with :math:`M_j` the mask of the joints that move fingertip ``j`` (Pinocchio's support of the tip
frame's parent joint) and of the contacts under force control (rows of the others are zero).
Every buffer is preallocated; :meth:`ContactKinematics.update` allocates nothing.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from pbd.control.input_error import shaped_array

if TYPE_CHECKING:
    from pbd.robot.hand_model import HandModel

__all__ = ["ContactKinematics"]


def _levi_civita_rows() -> np.ndarray:
    """``(9, 3)``: rows ``(j, a)``, column ``k`` hold ``ε_ajk``, so ``(E @ J_ang)[(j, a)] = Σ_k ε_ajk J_ang[k]``."""
    eps = np.zeros((3, 3, 3))
    for a, b, c in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        eps[a, b, c], eps[a, c, b] = 1.0, -1.0
    return np.ascontiguousarray(eps.transpose(1, 0, 2).reshape(9, 3))


def _finger_mask(model: pin.Model, tip_ids: list[int]) -> np.ndarray:
    """``(M, 1, n)``: 1 where joint ``i`` moves fingertip ``j`` (support of the tip frame's parent joint)."""
    mask = np.zeros((len(tip_ids), 1, int(model.nv)))
    for j, fid in enumerate(tip_ids):
        for joint in model.supports[model.frames[fid].parentJoint]:
            if joint > 0:
                idx_v = model.joints[joint].idx_v
                mask[j, 0, idx_v : idx_v + model.joints[joint].nv] = 1.0
    return mask


class ContactKinematics:
    """Contact points ``(M, 3)`` [m], Jacobians ``(M, 3, n)`` and gravity torque ``g(q)`` of a hand.

    Parameters
    ----------
    hand:
        The hand (uses ``model``, ``fingertips`` and ``tip_radius``).

    Attributes
    ----------
    model, data:
        Pinocchio model of the hand and this object's own data.
    points:
        ``(M, 3)`` [m] contact points of the last :meth:`update` (overwritten in place).
    jac:
        ``(M, 3, n)`` contact-point Jacobians of the last :meth:`update` (overwritten in place).
    jstack:
        ``(3M, n)`` view of ``jac`` (the stacked contact Jacobian ``J``).
    """

    def __init__(self, hand: HandModel) -> None:
        model = hand.model
        self.model = model
        self.data = model.createData()
        n, m = int(model.nv), len(hand.fingertips)
        self.tip_ids = [int(model.getFrameId(name)) for name in hand.fingertips]
        self.tip_radius = float(hand.tip_radius)
        self.jac = np.zeros((m, 3, n))
        self.jstack = self.jac.reshape(3 * m, n)
        self.jac_view = self.jac.view()
        self.jac_view.flags.writeable = False
        self._jw = self.data.J  # Pinocchio's world-frame joint Jacobian (6, n), updated in place
        self._jw_lin, self._jw_ang = self._jw[:3], self._jw[3:]
        self._eps_j = np.zeros((9, n))
        self._cross = np.zeros((m, 3 * n))
        self._cross_3 = self._cross.reshape(m, 3, n)
        self._eps_flat = self._eps_j.reshape(3, 3 * n)
        self._levi_civita = _levi_civita_rows()
        self._finger_mask = _finger_mask(model, self.tip_ids)
        self._jac_mask = np.zeros((m, 1, n))
        self.points = np.full((m, 3), np.nan)
        self.tip_offset = np.zeros((m, 3))
        self._dirty = False

    def set_normals(self, normals: np.ndarray) -> None:
        """Inward unit normals ``(M, 3)`` of the kinematic contact points ``o_j + r n_j``."""
        self.tip_offset = self.tip_radius * normals

    def set_force_active(self, force_active: np.ndarray) -> None:
        """``(M,)`` bool: contacts under force control (the others get zero Jacobian rows)."""
        np.multiply(self._finger_mask, force_active[:, None, None], out=self._jac_mask)

    def update(self, q: np.ndarray, contact_points: np.ndarray | None, with_jacobians: bool) -> np.ndarray:
        """Contact points and (``with_jacobians``) Jacobians at ``q``; returns ``g(q)`` ``(n,)`` [N·m].

        Parameters
        ----------
        q:
            ``(n,)`` [rad] joint positions.
        contact_points:
            ``(M, 3)`` [m] measured contact points, NaN rows not measured (kinematic point), or None.
        with_jacobians:
            Compute the Jacobians (else they are zero: no contact under force control).
        """
        model, data = self.model, self.data
        if with_jacobians:
            pin.computeJointJacobians(model, data, q)
        self._update_points(q, contact_points, with_jacobians)
        if with_jacobians:
            # J_j = (J_lin − [p_j]_× J_ang) M_j for all contacts at once: p (M, 3) @ (ε : J_ang) (3, 3n)
            np.matmul(self._levi_civita, self._jw_ang, out=self._eps_j)
            np.matmul(self.points, self._eps_flat, out=self._cross)
            np.subtract(self._jw_lin, self._cross_3, out=self.jac)
            self.jac *= self._jac_mask
            self._dirty = True
        elif self._dirty:
            self.jac.fill(0.0)
            self._dirty = False
        return pin.computeGeneralizedGravity(model, data, q)

    def _update_points(self, q: np.ndarray, contact_points: np.ndarray | None, placed: bool) -> None:
        """Measured points where given, else tip centre + ``r n`` (``placed``: joint placements are current)."""
        m = self.points.shape[0]
        points = self.points
        if contact_points is not None:
            cp = np.asarray(contact_points, dtype=float)
            if cp.shape != (m, 3):
                cp = shaped_array(cp, (m, 3), "contact_points", "[m]")
            ok = np.isfinite(cp).all(axis=1)
            if ok.all():  # every point measured: no frame placement at all
                np.copyto(points, cp)
                return
        model, data = self.model, self.data
        if not placed:
            pin.forwardKinematics(model, data, q)  # joint placements for the tip frames
        place = pin.updateFramePlacement
        for j, fid in enumerate(self.tip_ids):
            points[j] = place(model, data, fid).translation
        points += self.tip_offset
        if contact_points is not None:
            np.copyto(points, cp, where=ok[:, None])

    def clear(self) -> None:
        """Zero the Jacobians (after a reset)."""
        self.jac.fill(0.0)
        self._dirty = False
