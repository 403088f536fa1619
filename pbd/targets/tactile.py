"""Tactile primitives (Faria's glove) -> normal-force targets at the active fingertips on a mug.

A tactile primitive says which hand regions press and how hard (``region_levels``,
``region_means`` in the glove's raw counts). The mapping:

* **regions -> fingertips**: the robot config's region map (glove region -> robot link,
  ``hand.regions``); a link belongs to the finger whose joints move it (``hand.finger_joints``).
  Palm regions map to the palm, which is not force-controlled: their force is not assigned.
  A fingertip is active when any region of its finger is LowActive or HighActive.
* **intensity -> force**: region force = region mean [counts] × the region's gain (+ offset)
  through the layout's calibration: by default (``region_force="total"``) the sum of its
  elements' gains, the force on the whole region if every element read the mean; ``"mean"``: the
  mean gain, the force on one element reading the mean (with the glove's assumed 50 kPa full
  scale below what holding a mug takes, so the balancing QP overrides the pattern and every
  primitive gets the same forces; measurements: docs/targets.md, "Tactile primitives"). A
  fingertip's normal force is the sum over its finger's active regions.
* **object**: a cylinder of a mug's size (:class:`pbd.objects.Cylinder`, from the layout's ``object`` when it
  describes one), placed at the robot config's object pose, axis = object z. Each fingertip's
  contact point is on the cylinder in the direction of its default pad on the prism grasp (same
  height), inward normal radial.
* **capacity**: the glove's absolute force scale rests on an assumed calibration; the pattern is
  scaled down (``fit_to_hand``, default to 80 % of the joint torque limits at the posture) when
  the hand could not hold it, ``extra["force_scale"]`` says by how much. :func:`make_targets`
  uses one factor for the whole sequence (the smallest of its primitives'
  :func:`tactile_capacity_scale`), so the primitives keep their relative intensities.
* **balance**: the forces are made to apply the task wrench with the grasp-force QP of
  :mod:`pbd.control` (reference = the glove's normal forces), so ``G f = w`` holds.
* ``cfi_target`` is the CFI of the (scaled) glove normal forces at the contact points, ``cfi_achieved``
  the CFI of the balanced forces (both with λ = 1/r of the cylinder, r its largest surface
  distance from its centre).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pbd.errors import ConfigError, InfeasibleTargetError, LayoutError, unknown_choice
from pbd.objects.cylinder import Cylinder
from pbd.primitives import Primitive
from pbd.sensing.layout import SensorLayout
from pbd.targets.cfi_matching import TargetsInputError, cfi_relative_error, contact_cfi
from pbd.targets.contact_selection import ContactSet, joint_torques, object_pose
from pbd.targets.force_targets import PrimitiveTargets, weight_wrench
from pbd.targets.params import REGION_FORCES

if TYPE_CHECKING:
    from pbd.robot.hand_model import HandModel

__all__ = [
    "ACTIVE_LEVELS",
    "Cylinder",
    "cylinder_contacts",
    "fingertip_region_forces",
    "region_fingers",
    "region_gains",
    "tactile_capacity_scale",
    "tactile_targets",
]

ACTIVE_LEVELS = ("LowActive", "HighActive")
"""Activation levels that make a region (and its finger) active (Faria: NotActive is [0, 10])."""


def region_fingers(hand: HandModel) -> dict[str, int | None]:
    """Glove region -> fingertip index (None: palm / no finger) through ``hand.regions``."""
    from pbd.sensing.regions import RegionMap

    model = hand.model
    out: dict[str, int | None] = RegionMap()  # looked up with the glove's own spellings
    for region, link in hand.regions.items():
        joint = int(model.frames[int(model.getFrameId(link))].parentJoint) - 1
        finger = None
        for j, joints in enumerate(hand.finger_joints):
            if joint in set(int(k) for k in joints):
                finger = j
                break
        out[region] = finger
    return out


def region_gains(layout: SensorLayout, region_force: str = "mean") -> tuple[dict[str, float], dict[str, float]]:
    """Per region: the gain [N/count] and offset [N] turning the region mean into a force.

    ``region_force="mean"``: the mean of its elements' calibration gains and offsets (the force of
    an element reading the mean); ``"total"``: their sums (the force of the whole region if every
    element read the mean).
    """
    if region_force not in REGION_FORCES:
        raise TargetsInputError(unknown_choice("region_force", region_force, REGION_FORCES, where="region_gains"))
    n = layout.n_sensors
    if layout.calibration is None:
        if layout.reading_units != "N":
            raise LayoutError(
                f"layout {layout.name!r}: readings in {layout.reading_units!r} without calibration; "
                "tactile targets need a calibration {gain, offset} to turn region intensity into force"
            )
        gain, offset = np.ones(n), np.zeros(n)
    else:
        gain = np.broadcast_to(layout.calibration.gain, (n,))
        offset = np.broadcast_to(layout.calibration.offset, (n,))
    idx = layout.region_indices()
    agg = np.sum if region_force == "total" else np.mean
    return ({r: float(agg(gain[i])) for r, i in idx.items()}, {r: float(agg(offset[i])) for r, i in idx.items()})


def fingertip_region_forces(
    primitive: Primitive, layout: SensorLayout, hand: HandModel, region_force: str = "mean"
) -> tuple[NDArray[np.float64], NDArray[np.bool_], dict[str, Any]]:
    """Normal force (M,) [N] and activity (M,) of each fingertip from a tactile primitive.

    ``region_force``: see :func:`region_gains`.

    Returns
    -------
    forces : (M,) [N]
    active : (M,) bool
    info : dict
        ``unassigned``: active regions with no finger (palm, unmapped), ``regions``: region -> finger.
    """
    levels = primitive.region_levels or {}
    means = primitive.region_means or {}
    if not levels and not means:
        raise InfeasibleTargetError(
            f"tactile primitive {primitive.id} has neither region_levels nor region_means; "
            "segment with method='tactile' to get them"
        )
    gains, offsets = region_gains(layout, region_force)
    fingers = region_fingers(hand)
    m = hand.n_fingers
    forces = np.zeros(m)
    active = np.zeros(m, dtype=bool)
    unassigned = []
    for region in dict.fromkeys([*levels, *means]):
        is_active = levels.get(region) in ACTIVE_LEVELS if levels else float(means.get(region, 0.0)) > 10.0
        if not is_active:
            continue
        j = fingers.get(region)
        if j is None:
            unassigned.append(region)
            continue
        active[j] = True
        if region in gains:
            forces[j] += max(0.0, float(means.get(region, 0.0)) * gains[region] + offsets[region])
    return forces, active, {"unassigned": unassigned, "regions": {r: f for r, f in fingers.items()}}


def cylinder_contacts(cylinder: Cylinder, prism_contacts: ContactSet) -> ContactSet:
    """Contact points on ``cylinder`` in the directions (and at the heights) of a prism contact set."""
    pts = np.asarray(prism_contacts.points, dtype=np.float64)
    radial = pts[:, :2] / np.linalg.norm(pts[:, :2], axis=1, keepdims=True)
    margin = 0.5 * cylinder.height - 0.01
    z = np.clip(pts[:, 2], -margin, margin)
    points = np.column_stack([cylinder.radius * radial, z])
    normals = np.column_stack([-radial, np.zeros(len(z))])
    return ContactSet(prism_contacts.fingertips, (None,) * len(z), points, normals)


def _cylinder_posture(
    hand: HandModel, contacts: ContactSet, active: NDArray[np.bool_]
) -> tuple[NDArray[np.float64], float]:
    """Fingertip IK (Pinocchio) putting the active tips on the cylinder contacts; others open."""
    from pbd.robot.grasp_posture import solve_fingertip_ik

    pos, rot = object_pose(hand)
    base = hand.posture("open") if "open" in hand.postures else np.clip(np.zeros(hand.n_joints), hand.lower, hand.upper)
    rest = hand.posture("pre_grasp") if "pre_grasp" in hand.postures else base
    fingers = np.flatnonzero(active)
    world_pts = contacts.points[fingers] @ rot.T + pos
    centres = world_pts - hand.tip_radius * (contacts.normals[fingers] @ rot.T)  # inward normal: tip is outside
    q0 = base.copy()
    cols = np.concatenate([hand.finger_joints[f] for f in fingers])
    q0[cols] = rest[cols]
    return solve_fingertip_ik(hand, fingers, centres, q0, q_rest=rest)


def _capacity_scale(
    hand: HandModel,
    posture: NDArray[np.float64],
    contacts: ContactSet,
    forces: NDArray[np.float64],
    active: NDArray[np.bool_],
    share: float,
) -> float:
    """Largest s in [0, 1] with |g + s Jᵀ f| ≤ share τ_max at ``posture`` (every joint)."""
    g = np.asarray(hand.gravity(posture), dtype=np.float64)
    a = joint_torques(hand, posture, contacts.points, forces, active) - g
    lim = share * np.asarray(hand.torque_limit, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        bound = np.where(a > 0, (lim - g) / a, np.where(a < 0, (lim + g) / -a, np.inf))
    return float(np.clip(np.min(bound), 0.0, 1.0))


def tactile_capacity_scale(
    primitive: Primitive,
    layout: SensorLayout,
    hand: HandModel,
    prism_contacts: ContactSet,
    *,
    cylinder: Cylinder | None = None,
    region_force: str = "total",
    share: float = 0.8,
) -> float:
    """Largest factor s ≤ 1 on the glove's forces of ``primitive`` that the hand holds.

    Within ``share`` of its joint torque limits at the primitive's posture (before balancing).
    """
    cyl = cylinder or Cylinder.from_object(layout.object)
    mags, active, _ = fingertip_region_forces(primitive, layout, hand, region_force)
    if not np.any(active):
        return 1.0
    contacts = cylinder_contacts(cyl, prism_contacts)
    q, _ = _cylinder_posture(hand, contacts, active)
    return _capacity_scale(hand, q, contacts, mags[:, None] * contacts.normals, active, share)


def tactile_targets(
    primitive: Primitive,
    layout: SensorLayout,
    hand: HandModel,
    prism_contacts: ContactSet,
    *,
    mu: float,
    wrench: ArrayLike | None = None,
    cylinder: Cylinder | None = None,
    f_min: float = 0.2,
    facets: int = 8,
    friction_margin: float = 1.0,
    region_force: str = "total",
    fit_to_hand: float | None = 0.8,
    force_scale: float = 1.0,
    solver: str = "daqp",
) -> PrimitiveTargets:
    """Targets of a tactile primitive (module docstring).

    Parameters
    ----------
    primitive : Primitive
        kind "tactile" with ``region_levels`` / ``region_means``.
    layout : SensorLayout
        The glove's layout (regions, calibration).
    hand : HandModel
    prism_contacts : ContactSet
        The hand's default prism contact set (directions and heights of the fingertips).
    mu : float
        Friction coefficient.
    wrench : (6,), optional
        Net wrench, object frame; default: hold the cylinder's weight at the config's object pose.
    cylinder : Cylinder, optional
        Default :meth:`Cylinder.from_object` of ``layout.object``.
    f_min : float [N]
        Smallest normal force of an active fingertip.
    facets : int
        Sides of the controller's friction pyramid (the forces stay in its inscribed cone).
    friction_margin : float
        Share (≤ 1) of that cone the forces may use.
    region_force : {"total", "mean"}
        Region intensity -> force (:func:`region_gains`).
    fit_to_hand : float or None
        Scale the glove's force pattern down (never up) so that holding it at the posture needs at
        most this share of the joint torque limits (``extra["force_scale"]``); None: keep the
        glove's absolute forces.
    force_scale : float
        Factor on the glove's forces applied first (e.g. one scale for a whole demonstration,
        :func:`tactile_capacity_scale`); ``extra["force_scale"]`` is the product of both.
    solver : str
        QP solver (qpsolvers name).
    """
    cyl = cylinder or Cylinder.from_object(layout.object)
    mags, active, info = fingertip_region_forces(primitive, layout, hand, region_force)
    contacts = cylinder_contacts(cyl, prism_contacts)
    m = contacts.n_contacts
    if wrench is None:
        if cyl.mass is None:
            raise ConfigError(f"object {cyl.name!r} has no mass: give a wrench (or the object's mass) for its targets")
        wrench = weight_wrench(cyl.mass, object_pose(hand)[1])
    w = np.asarray(wrench, dtype=np.float64).reshape(6)
    lam = 1.0 / cyl.r_max
    forces = np.zeros((m, 3))
    extra: dict[str, Any] = {"object": cyl.name, "unassigned_regions": info["unassigned"], "status": "optimal"}
    posture: NDArray[np.float64] | None = None
    scale = float(force_scale)
    if np.any(active):
        posture, ik_err = _cylinder_posture(hand, contacts, active)
        extra["posture_error_m"] = float(ik_err)
        if fit_to_hand is not None:
            pattern = scale * mags[:, None] * contacts.normals
            scale *= _capacity_scale(hand, posture, contacts, pattern, active, fit_to_hand)
    extra["force_scale"] = scale
    mags = scale * mags
    if posture is not None:
        reference = np.maximum(mags, f_min)[:, None] * contacts.normals
        mu_c = friction_margin * mu * math.cos(math.pi / facets)
        forces = _balanced_forces(contacts, active, reference, mu_c, w, f_min, facets, solver, extra)
        tau = joint_torques(hand, posture, contacts.points, forces, active)
        extra["max_torque_ratio"] = float(np.max(np.abs(tau) / np.asarray(hand.torque_limit, dtype=np.float64)))
    glove_forces = np.where(active[:, None], mags[:, None] * contacts.normals, 0.0)
    cfi_target = contact_cfi(glove_forces, contacts.points, lam=lam)
    cfi_achieved = contact_cfi(forces, contacts.points, lam=lam)
    fn = np.einsum("mj,mj->m", forces, contacts.normals)
    cfi_normal = contact_cfi(fn[:, None] * contacts.normals, contacts.points, lam=lam)
    extra["glove_normal_forces"] = (mags / scale if scale > 0 else mags).tolist()
    extra["wrench_residual"] = _wrench_residual(contacts.points, forces, w) if np.any(active) else None
    return PrimitiveTargets(
        primitive=primitive.id,
        kind="tactile",
        fingertips=tuple(hand.fingertips),
        active=active,
        sensors=(None,) * m,
        points=contacts.points,
        normals=contacts.normals,
        forces=forces,
        wrench=w,
        cfi_target=cfi_target,
        cfi_achieved=cfi_achieved,
        cfi_rel_error=cfi_relative_error(cfi_achieved, cfi_target),
        posture=posture,
        cfi_normal=cfi_normal,
        fingers=tuple(hand.fingers),
        extra=extra,
    )


def _balanced_forces(
    contacts: ContactSet,
    active: NDArray[np.bool_],
    reference: NDArray[np.float64],
    mu_c: float,
    wrench: NDArray[np.float64],
    f_min: float,
    facets: int,
    solver: str,
    extra: dict[str, Any],
) -> NDArray[np.float64]:
    """Forces (M, 3) [N] of the active fingertips that apply ``wrench``, nearest the glove's ``reference``.

    The grasp-force QP of :mod:`pbd.control`; when it is infeasible, its best-effort (least
    violation) forces, with ``extra["status"] = "best_effort"`` and the QP's message.
    """
    from pbd.control import optimal_contact_forces

    forces = np.zeros((contacts.n_contacts, 3))
    sel = np.flatnonzero(active)
    try:
        sol = optimal_contact_forces(
            contacts.points[sel],
            contacts.normals[sel],
            mu_c,
            wrench,
            f_min=f_min,
            facets=facets,
            reference=reference[sel],
            solver=solver,
        )
        forces[sel] = sol.forces
    except InfeasibleTargetError as err:
        if err.best_effort is None:
            raise
        forces[sel] = np.asarray(err.best_effort)
        extra["status"] = "best_effort"
        extra["message"] = str(err)
    return forces


def _wrench_residual(points: NDArray[np.float64], forces: NDArray[np.float64], wrench: NDArray[np.float64]) -> float:
    """``‖G f − w‖_∞`` [N, N m] of forces (M, 3) at points (M, 3) about the object origin."""
    from pbd.control.grasp_matrix import grasp_matrix  # pbd.control loads Pinocchio: imported when first needed

    return float(np.max(np.abs(grasp_matrix(points) @ forces.reshape(-1) - wrench)))
