r"""Grasp postures on the mug that touch it with the fingertip spheres only.

On a mug (r ≈ 41 mm) the fingertip IK of the tactile targets (tip-sphere centres on the contact
points, redundancy resolved towards the pre-grasp posture) leaves the distal phalanges of the
Allegro hand 0.2–2.4 mm off the mug's wall (measured with ``mj_geomDistance``): a millimetre of
object motion puts the distal link on the mug, which then takes part of the fingertip's force.

:func:`clearance_posture` uses each finger's redundancy (Allegro: 4 joints for 3 position
coordinates) to point the distal phalanx into the surface and to keep the finger's other links
clear of the object, at the grasp and at the pre-grasp posture the execution passes through;
:func:`distal_clearance` measures the link-object distances of a posture.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import least_squares

from pbd.robot.hand_model import HandModel
from pbd.robot.scene import Scene

__all__ = ["clearance_posture", "distal_clearance"]

_MAX_DISTANCE = 0.05
"""[m] farthest link-object distance ``mj_geomDistance`` looks for (farther reads as this)."""


def _object_geoms(scene: Scene) -> list[int]:
    """Ids of the object's collision geoms but its support feet."""
    m = scene.model
    return [m.geom(g).id for g in scene.replica.geoms if "foot" not in g]


def distal_clearance(scene: Scene, q: ArrayLike) -> dict[str, float]:
    """Smallest distance [m] from each non-fingertip hand link to the object's geoms at posture ``q``.

    Uses ``mujoco.mj_geomDistance`` (up to 5 cm; farther links report 0.05).
    """
    scene.set_q(q)
    m, d = scene.model, scene.data
    obj = _object_geoms(scene)
    tips = {m.body(t).id for t in scene.hand.fingertips}
    out: dict[str, float] = {}
    fromto = np.zeros(6)
    for name in scene.hand.frame_names:
        try:
            bid = m.body(name).id
        except KeyError:
            continue
        if bid in tips:
            continue
        geoms = np.flatnonzero((m.geom_bodyid == bid) & (m.geom_contype != 0))
        if len(geoms) == 0:
            continue
        out[name] = min(
            float(mujoco.mj_geomDistance(m, d, int(g), int(o), _MAX_DISTANCE, fromto)) for g in geoms for o in obj
        )
    return out


@dataclass(frozen=True)
class _ClearanceTerms:
    """Scales of the residual terms of :func:`clearance_posture` (see its parameters)."""

    clearance: float
    position_tol: float
    clearance_tol: float
    rest_weight: float
    pointing_weight: float


class _FingerKinematics:
    """The scene's MuJoCo kinematics seen from the hand's joints: tip positions, link-object distances."""

    def __init__(self, scene: Scene) -> None:
        m = scene.model
        self.model, self.data, self.hand = m, scene.data, scene.hand
        self.obj = _object_geoms(scene)
        self.qadr = np.array([m.joint(j).qposadr[0] for j in scene.hand.joint_names], dtype=np.intp)
        self.tip_body = [m.body(t).id for t in scene.hand.fingertips]
        self._fromto = np.zeros(6)

    def set_posture(self, q: NDArray[np.float64]) -> None:
        """Hand joint angles (n,) [rad] into ``qpos``, then ``mj_kinematics``."""
        self.data.qpos[self.qadr] = q
        mujoco.mj_kinematics(self.model, self.data)

    def tip(self, finger: int) -> NDArray[np.float64]:
        """Tip-sphere centre (3,) [m] of ``finger`` at the last :meth:`set_posture`."""
        return self.data.xpos[self.tip_body[finger]]

    def distal_axis(self, finger: int) -> NDArray[np.float64]:
        """Vector (3,) [m] from the tip body's parent (the distal link) to the tip centre."""
        tip = self.tip_body[finger]
        return self.data.xpos[tip] - self.data.xpos[self.model.body_parentid[tip]]

    def distances(self, geoms: list[int]) -> NDArray[np.float64]:
        """Distance [m] of each geom of ``geoms`` to the nearest object geom (at most 5 cm)."""
        m, d, fromto = self.model, self.data, self._fromto
        return np.array(
            [min(mujoco.mj_geomDistance(m, d, g, o, _MAX_DISTANCE, fromto) for o in self.obj) for g in geoms]
        )

    def finger_link_geoms(self) -> list[list[int]]:
        """Per finger, the collision geoms of the non-tip bodies its joints move."""
        m, hand = self.model, self.hand
        dof_body = {int(m.jnt_bodyid[m.joint(j).id]): k for k, j in enumerate(hand.joint_names)}
        finger_geoms: list[list[int]] = []
        for j, cols in enumerate(hand.finger_joints):
            cols_set = {int(c) for c in cols}
            geoms = []
            for g in range(m.ngeom):
                b = int(m.geom_bodyid[g])
                if m.geom_contype[g] == 0 or b == self.tip_body[j]:
                    continue
                bb, moved = b, False  # walk up: is the body moved by one of the finger's joints?
                while bb > 0:
                    if dof_body.get(bb) in cols_set:
                        moved = True
                        break
                    bb = int(m.body_parentid[bb])
                if moved:
                    geoms.append(g)
            finger_geoms.append(geoms)
        return finger_geoms


def _solve_finger(
    kin: _FingerKinematics,
    terms: _ClearanceTerms,
    q: NDArray[np.float64],
    q_start: NDArray[np.float64],
    finger: int,
    centre: NDArray[np.float64],
    geoms: list[int],
    normal: NDArray[np.float64] | None,
    back: NDArray[np.float64] | None,
) -> NDArray[np.float64]:
    """Joint angles of ``finger`` (its columns of q) minimising the residual of :func:`clearance_posture`.

    ``centre`` (3,) [m] is the finger's tip target, ``normal`` (3,) its unit inward normal, ``back`` (3,)
    [m] its pre-grasp tip position (None: no pre-grasp clearance terms).
    """
    hand = kin.hand
    cols = np.asarray(hand.finger_joints[finger], dtype=np.intp)

    def residual(x: NDArray[np.float64]) -> NDArray[np.float64]:
        qq = q.copy()
        qq[cols] = x
        kin.set_posture(qq)
        res_p = (kin.tip(finger) - centre) / terms.position_tol
        res_d = np.maximum(0.0, terms.clearance - kin.distances(geoms)) / terms.clearance_tol
        parts = [res_p, res_d, terms.rest_weight * (x - q_start[cols])]
        if terms.pointing_weight > 0 and normal is not None:
            axis = kin.distal_axis(finger)
            parts.append(terms.pointing_weight * (axis / np.linalg.norm(axis) - normal))
        if back is not None:
            kin.set_posture(_finger_ik(hand, qq, finger, cols, back))
            parts.append(np.maximum(0.0, terms.clearance - kin.distances(geoms)) / terms.clearance_tol)
        return np.concatenate(parts)

    lo, hi = hand.lower[cols], hand.upper[cols]
    x0 = np.clip(q[cols], lo + 1e-9, hi - 1e-9)
    sol = least_squares(
        residual, x0, bounds=(lo, hi), method="trf", xtol=1e-10, ftol=1e-12, diff_step=1e-6, max_nfev=200
    )
    return np.asarray(sol.x, dtype=np.float64)


def clearance_posture(
    scene: Scene,
    q: ArrayLike,
    centres: ArrayLike,
    active: ArrayLike,
    *,
    clearance: float = 0.005,
    position_tol: float = 1e-5,
    clearance_tol: float = 1e-3,
    rest_weight: float = 0.01,
    pregrasp_offset: float = 0.0,
    normals: ArrayLike | None = None,
    pointing_weight: float = 0.0,
) -> tuple[NDArray[np.float64], float, float]:
    r"""Refine posture ``q`` (n,) so active tips sit on ``centres`` and the other finger links keep clear.

    The active tips go on ``centres`` (M, 3) [m], the other links of their fingers at least
    ``clearance`` [m] from the object. Per active finger, bounded least squares over its joints of

    .. math:: \left[\, (x_{tip}(q) - c) / \epsilon_p ;\; \max(0, d_{safe} - d_g(q)) / \epsilon_d ;\;
              w (q - q_0) \,\right]

    with :math:`d_g` the MuJoCo distance (``mj_geomDistance``) from each collision geom of the
    finger's non-tip links to the object's geoms, :math:`\epsilon_p` = ``position_tol``,
    :math:`\epsilon_d` = ``clearance_tol``, :math:`w` = ``rest_weight`` [1/rad]. With
    ``pregrasp_offset`` > 0 the same clearance terms are added for the pre-grasp posture, the tips
    backed off that far [m] against the inward ``normals`` (M, 3) (world), which the execution
    passes through when it approaches and retracts (a few damped least-squares steps from q).
    With ``pointing_weight`` :math:`w_u` > 0 (needs ``normals``) the term
    :math:`w_u (u(q) - n)` points the distal phalanx into the surface: :math:`u` is the unit
    vector from the tip body's parent (the distal link) to the tip centre, :math:`n` the inward
    normal. ``clearance`` 0 disables the distance terms. Fingers with as many joints as position
    coordinates (trifinger) keep their position-only solution.

    Returns
    -------
    q : (n,) [rad]
    position_error : float
        Largest tip-centre error [m] of the active fingers.
    min_clearance : float
        Smallest link-object distance [m] over the active fingers' non-tip links.
    """
    q = np.array(q, dtype=np.float64)
    q_start = q.copy()
    centres = np.asarray(centres, dtype=np.float64)
    kin = _FingerKinematics(scene)
    terms = _ClearanceTerms(clearance, position_tol, clearance_tol, rest_weight, pointing_weight)
    finger_geoms = kin.finger_link_geoms()
    err, dmin = 0.0, np.inf
    nrm = None if normals is None else np.asarray(normals, dtype=np.float64)
    if nrm is not None:
        nrm = nrm / np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-12)
    for j_active in np.flatnonzero(np.asarray(active, dtype=bool)):
        j = int(j_active)
        geoms = finger_geoms[j]
        back = None if nrm is None or pregrasp_offset <= 0 else centres[j] - pregrasp_offset * nrm[j]
        normal = None if nrm is None else nrm[j]
        cols = np.asarray(scene.hand.finger_joints[j], dtype=np.intp)
        q[cols] = _solve_finger(kin, terms, q, q_start, j, centres[j], geoms, normal, back)
        kin.set_posture(q)
        err = max(err, float(np.max(np.abs(kin.tip(j) - centres[j]))))
        if geoms:
            dmin = min(dmin, float(kin.distances(geoms).min()))
    scene.set_q(q)
    return q, err, dmin


def _finger_ik(
    hand: HandModel,
    q: NDArray[np.float64],
    finger: int,
    cols: NDArray[np.intp],
    target: NDArray[np.float64],
    iterations: int = 6,
    damping: float = 1e-3,
) -> NDArray[np.float64]:
    """A few damped least-squares steps moving tip ``finger`` of posture ``q`` to ``target`` (world) [m]."""
    q = q.copy()
    eye = damping**2 * np.eye(3)
    for _ in range(iterations):
        tips, jacs = hand.fingertip_kinematics(q)
        e = target - tips[finger]
        if np.max(np.abs(e)) < 1e-5:
            break
        jac = jacs[finger][:, cols]
        q[cols] = np.clip(q[cols] + jac.T @ np.linalg.solve(jac @ jac.T + eye, e), hand.lower[cols], hand.upper[cols])
    return q
