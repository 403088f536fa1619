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

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import least_squares

__all__ = ["clearance_posture", "distal_clearance"]


def distal_clearance(scene: Any, q: ArrayLike) -> dict[str, float]:
    """Smallest distance [m] from each non-fingertip hand link to the object's geoms at posture ``q``.

    Uses ``mujoco.mj_geomDistance`` (up to 5 cm; farther links report 0.05).
    """
    import mujoco

    scene.set_q(q)
    m, d = scene.model, scene.data
    obj = [m.geom(g).id for g in scene.replica.geoms if "foot" not in g]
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
        out[name] = min(float(mujoco.mj_geomDistance(m, d, int(g), int(o), 0.05, fromto)) for g in geoms for o in obj)
    return out


def clearance_posture(
    scene: Any,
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
    r"""Refine posture ``q`` (n,): active tips on ``centres`` (M, 3) [m], the other links of their
    fingers at least ``clearance`` [m] from the object.

    Per active finger, bounded least squares over its joints of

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
    import mujoco

    m, d = scene.model, scene.data
    hand = scene.hand
    q = np.array(q, dtype=np.float64)
    q_start = q.copy()
    centres = np.asarray(centres, dtype=np.float64)
    obj = [m.geom(g).id for g in scene.replica.geoms if "foot" not in g]
    qadr = np.array([m.joint(j).qposadr[0] for j in hand.joint_names], dtype=np.intp)
    tip_body = [m.body(t).id for t in hand.fingertips]
    fromto = np.zeros(6)
    # non-tip collision geoms of each finger: bodies moved by the finger's joints
    dof_body = {int(m.jnt_bodyid[m.joint(j).id]): k for k, j in enumerate(hand.joint_names)}
    finger_geoms: list[list[int]] = []
    for j, cols in enumerate(hand.finger_joints):
        cols_set = {int(c) for c in cols}
        geoms = []
        for g in range(m.ngeom):
            b = int(m.geom_bodyid[g])
            if m.geom_contype[g] == 0 or b == tip_body[j]:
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

    def distances(geoms: list[int]) -> NDArray[np.float64]:
        return np.array([min(mujoco.mj_geomDistance(m, d, g, o, 0.05, fromto) for o in obj) for g in geoms])

    err, dmin = 0.0, np.inf
    nrm = None if normals is None else np.asarray(normals, dtype=np.float64)
    if nrm is not None:
        nrm = nrm / np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-12)
    for j_active in np.flatnonzero(np.asarray(active, dtype=bool)):
        j = int(j_active)
        cols = np.asarray(hand.finger_joints[j], dtype=np.intp)
        geoms = finger_geoms[j]

        back = None if nrm is None or pregrasp_offset <= 0 else centres[j] - pregrasp_offset * nrm[j]

        def residual(
            x: NDArray[np.float64],
            j: int = j,
            cols: NDArray[np.intp] = cols,
            geoms: list[int] = geoms,
            back: NDArray[np.float64] | None = back,
        ) -> NDArray[np.float64]:
            qq = q.copy()
            qq[cols] = x
            d.qpos[qadr] = qq
            mujoco.mj_kinematics(m, d)
            res_p = (d.xpos[tip_body[j]] - centres[j]) / position_tol
            res_d = np.maximum(0.0, clearance - distances(geoms)) / clearance_tol
            parts = [res_p, res_d, rest_weight * (x - q_start[cols])]
            if pointing_weight > 0 and nrm is not None:
                axis = d.xpos[tip_body[j]] - d.xpos[m.body_parentid[tip_body[j]]]
                parts.append(pointing_weight * (axis / np.linalg.norm(axis) - nrm[j]))
            if back is not None:
                d.qpos[qadr] = _finger_ik(hand, qq, j, cols, back)
                mujoco.mj_kinematics(m, d)
                parts.append(np.maximum(0.0, clearance - distances(geoms)) / clearance_tol)
            return np.concatenate(parts)

        lo, hi = hand.lower[cols], hand.upper[cols]
        x0 = np.clip(q[cols], lo + 1e-9, hi - 1e-9)
        sol = least_squares(
            residual, x0, bounds=(lo, hi), method="trf", xtol=1e-10, ftol=1e-12, diff_step=1e-6, max_nfev=200
        )
        q[cols] = sol.x
        d.qpos[qadr] = q
        mujoco.mj_kinematics(m, d)
        err = max(err, float(np.max(np.abs(d.xpos[tip_body[j]] - centres[j]))))
        if geoms:
            dmin = min(dmin, float(distances(geoms).min()))
    scene.set_q(q)
    return q, err, dmin


def _finger_ik(
    hand: Any,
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
