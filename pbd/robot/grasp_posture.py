"""Grasp postures: joint angles that put fingertips on chosen pads of the instrumented object.

A contact is ``ContactSpec(finger, pad)``: the tip sphere of ``finger`` touches the centre of
pad ``pad`` (a sensor name of the object's layout). The tip centre target is the pad point plus
the tip radius along the pad's outward normal, ``c = p + r n``, so the sphere's surface touches
the pad at its centre.

:func:`grasp_posture` solves inverse kinematics on the Pinocchio model (damped least squares
over all fingertip position tasks at once, joint limits by clipping, a null-space pull towards
the ``pre_grasp`` posture, several restarts) and verifies each candidate in MuJoCo: every tip
within ``tol_check`` (1 mm) of its pad point and no contact other than tip–pad (no other
hand–object, hand–hand or hand–floor contact). Among valid candidates it returns the one with
the largest clearance between the object and the hand's non-tip geoms.

:func:`default_prism_contacts` proposes a contact set for a hand and an object: the robot
config's ``[grasp] default_contacts`` when given (pads of the reference prism, chosen offline so
they are reachable with margin; on another object the pads playing the same role,
:mod:`pbd.robot.contact_transfer`), else a nearest-pad heuristic from the ``pre_grasp`` posture.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal, overload

import mujoco
import numpy as np
from numpy.typing import NDArray

from pbd.errors import ConfigError, InfeasibleTargetError, SceneError
from pbd.robot.hand_model import HandModel
from pbd.robot.scene import Scene, build_scene, layout_pose
from pbd.sensing import SensorLayout

__all__ = [
    "ContactSpec",
    "GraspCheck",
    "check_grasp",
    "contact_targets",
    "default_prism_contacts",
    "grasp_posture",
    "solve_fingertip_ik",
]


@dataclass(frozen=True)
class ContactSpec:
    """Fingertip ``finger`` (a name in ``hand.fingers``) on pad ``pad`` (a layout sensor name)."""

    finger: str
    pad: str


@dataclass(frozen=True)
class GraspCheck:
    """MuJoCo verification of a grasp posture.

    Attributes
    ----------
    tip_errors : ndarray, (K,) [m]
        Distance of each tip's surface point (centre − r n) from its pad point.
    surface_gaps : ndarray, (K,) [m]
        MuJoCo signed distance between each tip sphere and the object (≈ 0: touching).
    unwanted : list of (str, str)
        Bodies in contact other than tip–object (hand–object, hand–hand, hand–floor).
    clearance : float
        Smallest distance [m] between the object and a non-tip hand geom (or another finger's tip).
    ok : bool
        All tip errors below the tolerance and no unwanted contact.
    """

    tip_errors: NDArray[np.float64]
    surface_gaps: NDArray[np.float64]
    unwanted: list[tuple[str, str]]
    clearance: float
    ok: bool


def _object_pose(hand: HandModel, obj: SensorLayout | Scene) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    if isinstance(obj, Scene):
        pose = obj.object_pose
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, pose[3:])
        return pose[:3].copy(), rot.reshape(3, 3)
    return layout_pose(hand, obj)


def _layout(obj: SensorLayout | Scene) -> SensorLayout:
    return obj.layout if isinstance(obj, Scene) else obj


def contact_targets(
    hand: HandModel, obj: SensorLayout | Scene, contacts: Sequence[ContactSpec]
) -> tuple[NDArray[np.intp], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """World targets of a contact set.

    Returns
    -------
    fingers : (K,) int
        Fingertip index of each contact.
    points : (K, 3) [m]
        Pad centres in the world.
    normals : (K, 3)
        Outward pad normals in the world.
    centres : (K, 3) [m]
        Tip-sphere centre targets ``points + r normals``.
    """
    layout = _layout(obj)
    pos, rot = _object_pose(hand, obj)
    fingers = []
    idx = []
    for c in contacts:
        if c.finger not in hand.fingers:
            raise ConfigError(
                f"contact {c}: robot {hand.name!r} has no finger {c.finger!r}; fingers: {list(hand.fingers)}"
            )
        if c.pad not in layout.names:
            raise ConfigError(f"contact {c}: layout {layout.name!r} has no pad {c.pad!r} (e.g. {layout.names[0]!r})")
        fingers.append(hand.fingers.index(c.finger))
        idx.append(layout.index(c.pad))
    if len(set(fingers)) != len(fingers):
        raise ConfigError(f"contact set {list(contacts)} uses a finger twice")
    points = np.asarray(layout.positions, dtype=np.float64)[idx] @ rot.T + pos
    normals = np.asarray(layout.normals, dtype=np.float64)[idx] @ rot.T
    return np.array(fingers, dtype=np.intp), points, normals, points + hand.tip_radius * normals


def solve_fingertip_ik(
    hand: HandModel,
    fingers: NDArray[np.intp],
    centres: NDArray[np.float64],
    q0: NDArray[np.float64],
    *,
    q_rest: NDArray[np.float64] | None = None,
    damping: float = 1e-3,
    rest_gain: float = 0.05,
    max_iter: int = 300,
    tol: float = 1e-6,
) -> tuple[NDArray[np.float64], float]:
    r"""Damped least squares on the stacked fingertip position tasks.

    .. math:: \Delta q = J^T (J J^T + \lambda^2 I)^{-1} e + (I - J^+ J)\, k (q_{rest} - q)

    with joint limits enforced by clipping. Fingers without a task keep their ``q0`` joints.

    Returns
    -------
    q : (n,) [rad]
    error : float
        Largest tip-centre error [m].
    """
    q = np.clip(np.asarray(q0, dtype=np.float64).copy(), hand.lower, hand.upper)
    rest = q.copy() if q_rest is None else np.asarray(q_rest, dtype=np.float64)
    cols = np.concatenate([hand.finger_joints[f] for f in fingers])
    err = np.inf
    eye_task = damping**2 * np.eye(3 * len(fingers))
    eye_joint = np.eye(len(cols))
    for _ in range(max_iter):
        tips, jacs = hand.fingertip_kinematics(q)
        diff = centres - tips[fingers]
        err = float(np.abs(diff).max())
        if err < tol:
            break
        jac = jacs[fingers].reshape(-1, hand.n_joints)[:, cols]
        pinv = jac.T @ np.linalg.inv(jac @ jac.T + eye_task)
        dq = pinv @ diff.reshape(-1) + (eye_joint - pinv @ jac) @ (rest_gain * (rest[cols] - q[cols]))
        step = np.max(np.abs(dq))
        if step > 0.2:
            dq *= 0.2 / step
        q[cols] = np.clip(q[cols] + dq, hand.lower[cols], hand.upper[cols])
    return q, err


_CHECK_SCENES: dict[str, Scene] = {}


def _check_scene(hand: HandModel, obj: SensorLayout | Scene) -> Scene:
    if isinstance(obj, Scene):
        return obj
    key = f"{hand.config.source}:{obj.name}"
    scene = _CHECK_SCENES.get(key)
    if scene is None or scene.hand is not hand:
        scene = build_scene(hand, obj, fixture="fixed")
        _CHECK_SCENES[key] = scene
    return scene


def check_grasp(
    scene: Scene, q: NDArray[np.float64], contacts: Sequence[ContactSpec], *, tol: float = 1e-3
) -> GraspCheck:
    """Put the hand at ``q`` in ``scene`` (object where it is) and measure the grasp in MuJoCo.

    The scene's state is restored afterwards.
    """
    hand = scene.hand
    m, d = scene.model, scene.data
    saved_q, saved_v, saved_t = d.qpos.copy(), d.qvel.copy(), d.time
    try:
        fingers, points, normals, _ = contact_targets(hand, scene, contacts)
        scene.set_q(q)
        tip_bodies = [m.body(hand.fingertips[f]).id for f in fingers]
        surface = d.xpos[tip_bodies] - hand.tip_radius * normals
        errors = np.linalg.norm(surface - points, axis=1)
        tip_geoms = [int(scene._ix.tip_geoms[f][0]) for f in fingers]
        fromto = np.zeros(6)
        gaps = np.array(
            [
                min(mujoco.mj_geomDistance(m, d, g, int(og), 0.05, fromto) for og in scene._ix.object_geoms)
                for g in tip_geoms
            ]
        )
        used = set(tip_geoms)
        clearance = np.inf
        for b in scene._ix.hand_bodies:
            for g in np.flatnonzero((m.geom_bodyid == b) & (m.geom_contype != 0)):
                if int(g) in used:
                    continue
                for og in scene._ix.object_geoms:
                    clearance = min(clearance, mujoco.mj_geomDistance(m, d, int(g), int(og), 0.05, fromto))
        unwanted = scene.unwanted_contacts()
        ok = bool(np.all(errors < tol) and not unwanted and clearance > 0.0)
        return GraspCheck(errors, gaps, unwanted, float(clearance), ok)
    finally:
        d.qpos[:], d.qvel[:], d.time = saved_q, saved_v, saved_t
        mujoco.mj_forward(m, d)


@overload
def grasp_posture(
    hand: HandModel,
    obj: SensorLayout | Scene,
    contacts: Sequence[ContactSpec],
    *,
    restarts: int = ...,
    seed: int = ...,
    tol: float = ...,
    return_check: Literal[False] = ...,
) -> NDArray[np.float64]: ...


@overload
def grasp_posture(
    hand: HandModel,
    obj: SensorLayout | Scene,
    contacts: Sequence[ContactSpec],
    *,
    restarts: int = ...,
    seed: int = ...,
    tol: float = ...,
    return_check: Literal[True],
) -> tuple[NDArray[np.float64], GraspCheck]: ...


def grasp_posture(
    hand: HandModel,
    obj: SensorLayout | Scene,
    contacts: Sequence[ContactSpec],
    *,
    restarts: int = 12,
    seed: int = 0,
    tol: float = 1e-3,
    return_check: bool = False,
) -> NDArray[np.float64] | tuple[NDArray[np.float64], GraspCheck]:
    """Joint angles (n,) [rad] that put each contact's fingertip on its pad, verified in MuJoCo.

    Parameters
    ----------
    hand : HandModel
    obj : SensorLayout or Scene
        The object's layout (placed at the robot config's object pose) or a scene (object where
        it currently is; also used for the MuJoCo check).
    contacts : sequence of ContactSpec
        Fingers not listed stay in the ``open`` posture.
    restarts : int
        IK starts: ``pre_grasp``, ``open``, then random postures within the joint limits.
    tol : float
        Largest accepted distance [m] of a tip's surface point from its pad centre.
    return_check : bool
        Also return the :class:`GraspCheck` of the chosen posture.

    Raises
    ------
    InfeasibleTargetError
        No start reached every pad without an unwanted contact (message says what failed).
    """
    if not contacts:
        raise ConfigError("grasp_posture needs at least one ContactSpec")
    fingers, _, _, centres = contact_targets(hand, obj, contacts)
    scene = _check_scene(hand, obj)
    base = hand.posture("open") if "open" in hand.postures else np.clip(np.zeros(hand.n_joints), hand.lower, hand.upper)
    rest = hand.posture("pre_grasp") if "pre_grasp" in hand.postures else base
    rng = np.random.default_rng(seed)
    starts = [rest, base] + [rng.uniform(hand.lower, hand.upper) for _ in range(max(0, restarts - 2))]
    best: tuple[NDArray[np.float64], GraspCheck] | None = None
    failures: list[str] = []
    for start in starts:
        q0 = base.copy()
        cols = np.concatenate([hand.finger_joints[f] for f in fingers])
        q0[cols] = start[cols]
        q, err = solve_fingertip_ik(hand, fingers, centres, q0, q_rest=rest)
        if err > 1e-5:
            failures.append(f"IK residual {err * 1e3:.2f} mm")
            continue
        check = check_grasp(scene, q, contacts, tol=tol)
        if not check.ok:
            failures.append(
                f"tip errors {np.round(check.tip_errors * 1e3, 3).tolist()} mm, unwanted contacts {check.unwanted}"
            )
            continue
        if best is None or check.clearance > best[1].clearance:
            best = (q, check)
    if best is None:
        raise InfeasibleTargetError(
            f"robot {hand.name!r}: no grasp posture puts {[(c.finger, c.pad) for c in contacts]} on their pads "
            f"({len(starts)} IK starts; e.g. {failures[:3]}); choose pads closer to the fingertips' workspace "
            "(see default_prism_contacts)"
        )
    return best if return_check else best[0]


def _facing_pads(hand: HandModel, layout: SensorLayout) -> tuple[NDArray[np.bool_], NDArray[np.float64]]:
    """Which pads face each ``pre_grasp`` fingertip (K, N), and the tip-to-tip-centre-target distances (K, N) [m].

    World frame of the object pose the scene uses (:func:`pbd.robot.scene.layout_pose`); a pad
    faces a fingertip when its outward normal points towards the tip.
    """
    pos, rot = layout_pose(hand, layout)
    pads = np.asarray(layout.positions) @ rot.T + pos
    normals = np.asarray(layout.normals) @ rot.T
    centres = pads + hand.tip_radius * normals
    tips = hand.fingertip_positions(hand.posture("pre_grasp"))
    facing = np.einsum("kij,ij->ki", tips[:, None, :] - pads[None, :, :], normals) > 0
    dist = np.linalg.norm(centres[None, :, :] - tips[:, None, :], axis=-1)
    return facing, dist


def _configured_contacts(hand: HandModel, layout: SensorLayout, table: object) -> list[ContactSpec]:
    """``[grasp] default_contacts`` on ``layout``: the named pads, or the pads playing their role.

    The names refer to the reference prism; when one is not a pad of ``layout`` (the user's own
    object), every finger gets the pad of ``layout`` matching its reference pad's face direction
    and size-normalised position (:func:`pbd.robot.contact_transfer.transfer_pads`), facing its
    ``pre_grasp`` fingertip.
    """
    if not isinstance(table, dict):
        raise ConfigError(f"{hand.config.source} [grasp] default_contacts: expected a table finger -> pad")
    contacts = [ContactSpec(str(f), str(p)) for f, p in table.items()]
    if all(c.pad in layout.names for c in contacts):
        contact_targets(hand, layout, contacts)  # validates the finger names
        return contacts
    from pbd.robot.contact_transfer import transfer_pads
    from pbd.sensing import matsuo_prism

    reference = matsuo_prism()
    contact_targets(hand, reference, contacts)  # the names must be pads of the reference prism
    facing = None
    if "pre_grasp" in hand.postures:
        rows = [hand.fingers.index(c.finger) for c in contacts]
        facing = _facing_pads(hand, layout)[0][rows]
    pads = transfer_pads(reference, [c.pad for c in contacts], layout, facing)
    return [ContactSpec(c.finger, p) for c, p in zip(contacts, pads, strict=True)]


def default_prism_contacts(hand: HandModel, layout: SensorLayout) -> list[ContactSpec]:
    """A contact set for ``hand`` on the object ``layout`` that :func:`grasp_posture` reaches.

    The robot config's ``[grasp] default_contacts`` (finger -> pad of the reference prism) when
    present: those pads on the reference prism, the pads of ``layout`` playing the same role on
    any other object (:func:`pbd.robot.contact_transfer.transfer_pads`); otherwise, for each
    finger, the pad nearest to its ``pre_grasp`` fingertip among pads facing it (outward normal
    towards the tip), each pad used once.
    """
    table = hand.config.raw.get("grasp", {}).get("default_contacts")
    if table:
        return _configured_contacts(hand, layout, table)
    if "pre_grasp" not in hand.postures:
        raise SceneError(f"robot {hand.name!r} has neither [grasp] default_contacts nor a pre_grasp posture")
    facing, dist = _facing_pads(hand, layout)
    dist = np.where(facing, dist, np.inf)
    taken: set[int] = set()
    contacts = []
    for j, finger in enumerate(hand.fingers):
        dj = dist[j].copy()
        dj[list(taken)] = np.inf
        i = int(np.argmin(dj))
        taken.add(i)
        contacts.append(ContactSpec(finger, layout.names[i]))
    return contacts
