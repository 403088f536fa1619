"""make_targets: a primitive sequence + a robot hand -> :class:`ForceTargets`.

Per primitive kind:

* ``"contact"`` (CFI): contact selection on the object's pads (:func:`select_contacts`, starting
  from the robot's default prism grasp) and CFI matching (:func:`match_cfi`) with the demo's
  λ = 1/r and torque origin; the posture from :func:`pbd.robot.grasp_posture.grasp_posture`.
* ``"tactile"``: normal forces at the active fingertips on a mug (:func:`tactile_targets`).
* ``"noncontact"``: no contact, the hand opens: every fingertip inactive, zero forces, posture None;
  ``cfi_target`` = ``cfi_achieved`` = 0 (the target *is* no contact; the human's residual CFI is
  kept in ``extra["primitive_cfi_mean"]``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pbd.errors import ConfigError, InfeasibleTargetError, LayoutError
from pbd.primitives import Primitive, PrimitiveSequence
from pbd.sensing.layout import SensorLayout
from pbd.targets.cfi_matching import CfiMatch, MatchMode, target_moments
from pbd.targets.contact_selection import (
    ContactSet,
    default_contact_set,
    joint_torques,
    match_cfi,
    object_pose,
    robot_reachability,
    robot_torque_bounds,
    select_contacts,
)
from pbd.targets.force_targets import ForceTargets, PrimitiveTargets, weight_wrench
from pbd.targets.tactile import Cylinder, tactile_capacity_scale, tactile_targets

__all__ = ["FIXTURE_FREE_COMPONENTS", "make_targets", "task_wrench"]

FIXTURE_FREE_COMPONENTS: dict[str, tuple[int, ...]] = {
    "free": (),
    "hinge": (0, 1, 2, 3, 4),
    "fixed": (0, 1, 2, 3, 4, 5),
}
"""Wrench components (object frame; 0-2 force, 3-5 torque) the scene's object fixture reacts, so the
contacts need not apply them (``pbd.robot.build_scene`` fixtures): a free object must be held
(all six), a hinge about the prism axis z leaves only the torque about z to the fingers (the
screw's axis: the forces must not spin it), a welded object reacts everything."""


def task_wrench(wrench: str | ArrayLike, mass: float | None, hand: Any) -> NDArray[np.float64]:
    """Resolve ``wrench`` ("weight", "zero" or (6,) numbers) to a (6,) object-frame wrench."""
    if isinstance(wrench, str):
        if wrench == "zero":
            return np.zeros(6)
        if wrench == "weight":
            if mass is None:
                raise ConfigError("wrench='weight' needs the object's mass (layout.object['mass']); give a wrench")
            return weight_wrench(mass, object_pose(hand)[1])
        raise ConfigError(f"wrench must be 'weight', 'zero' or 6 numbers, got {wrench!r}")
    w = np.asarray(wrench, dtype=np.float64).reshape(-1)
    if w.shape != (6,) or not np.all(np.isfinite(w)):
        raise ConfigError(f"wrench must be 6 finite numbers (force [N], torque [N m]), got {wrench!r}")
    return w


def _net_wrench(points: NDArray[np.float64], forces: NDArray[np.float64], origin: ArrayLike) -> NDArray[np.float64]:
    """Net wrench (6,) of forces (M, 3) [N] at points (M, 3) [m] about ``origin``."""
    out = np.empty(6)
    out[:3] = forces.sum(axis=0)
    out[3:] = np.cross(points - np.asarray(origin, dtype=np.float64), forces).sum(axis=0)
    return out


def _config_torque_aware(hand: Any) -> bool:
    """The robot config's ``[grasp] torque_aware_selection`` (default false)."""
    config = getattr(hand, "config", None)
    raw = getattr(config, "raw", None) or {}
    value = raw.get("grasp", {}).get("torque_aware_selection", False)
    if not isinstance(value, bool):
        raise ConfigError(
            f"{getattr(config, 'source', hand)} [grasp] torque_aware_selection: expected true or false, got {value!r}"
        )
    return value


def _torque_ratio(hand: Any, posture: ArrayLike, points: ArrayLike, forces: ArrayLike) -> float:
    """max_i |τ_i| / τ_max,i of the static torques holding the targets at ``posture`` (> 1: over the limit)."""
    tau = joint_torques(hand, posture, points, forces)
    return float(np.max(np.abs(tau) / np.asarray(hand.torque_limit, dtype=np.float64)))


def _noncontact(p: Primitive, hand: Any, contacts: ContactSet) -> PrimitiveTargets:
    m = contacts.n_contacts
    extra: dict[str, Any] = {}
    if p.cfi_mean is not None:
        extra["primitive_cfi_mean"] = np.asarray(p.cfi_mean).tolist()
    return PrimitiveTargets(
        primitive=p.id,
        kind="noncontact",
        fingertips=tuple(hand.fingertips),
        active=np.zeros(m, dtype=bool),
        sensors=(None,) * m,
        points=contacts.points.copy(),
        normals=contacts.normals.copy(),
        forces=np.zeros((m, 3)),
        wrench=np.zeros(6),
        cfi_target=np.zeros(6),
        cfi_achieved=np.zeros(6),
        cfi_rel_error=0.0,
        posture=None,
        cfi_normal=np.zeros(6),
        fingers=tuple(hand.fingers),
        extra=extra,
    )


@dataclass
class _Choice:
    """A contact primitive's contact set, matching result and posture (before building targets)."""

    primitive: Primitive
    cfi: NDArray[np.float64]
    s_f: NDArray[np.float64]
    s_t: NDArray[np.float64]
    contacts: ContactSet
    match: CfiMatch
    posture: NDArray[np.float64] | None
    extra: dict[str, Any]


def _match_on(
    cs: ContactSet,
    s_f: NDArray[np.float64],
    s_t: NDArray[np.float64],
    mu: float,
    lam: float,
    w: NDArray[np.float64],
    lay: SensorLayout,
    match_kwargs: dict[str, Any],
) -> CfiMatch:
    act = cs.active_index
    return match_cfi(
        cs.points[act], cs.normals[act], s_f, s_t, mu=mu, lam=lam, wrench=w, origin=lay.torque_origin, **match_kwargs
    )


def _share_contacts(
    chosen: dict[int, _Choice],
    default: ContactSet,
    mu: float,
    lam: float,
    w: NDArray[np.float64],
    lay: SensorLayout,
    match_kwargs: dict[str, Any],
    search_starts: int,
    normal_weight: float,
    reachable: Any,
) -> None:
    """One contact set for every contact primitive (no regrasp between them).

    Candidates: the default and each primitive's own selection (all reachable); each is scored by
    its worst primitive's score (CFI error + β × pads' CFI error, ``search_starts`` starts); the
    best is matched again with all starts for every primitive.
    """
    candidates = {default.key: default}
    for c in chosen.values():
        candidates.setdefault(c.contacts.key, c.contacts)
    quick = dict(match_kwargs, n_starts=search_starts)
    best_key, best_score = default.key, np.inf
    for key, cs in candidates.items():
        worst = 0.0
        for c in chosen.values():
            try:
                r = _match_on(cs, c.s_f, c.s_t, mu, lam, w, lay, quick)
                worst = max(worst, r.rel_error + normal_weight * r.rel_error_normal)
            except InfeasibleTargetError:
                worst = np.inf
                break
        if worst < best_score:
            best_key, best_score = key, worst
    shared = candidates[best_key]
    posture = None
    for c in chosen.values():
        if c.contacts.key == best_key:
            posture = c.posture
    if posture is None and reachable is not None:
        posture = reachable(shared)
    for c in chosen.values():
        if c.contacts.key != best_key:
            c.contacts = shared
            c.match = _match_on(shared, c.s_f, c.s_t, mu, lam, w, lay, match_kwargs)
        c.posture = posture
        c.extra["shared_contacts"] = True
        c.extra["shared_score"] = float(best_score)


def _torque_bounds(
    hand: Any, posture: NDArray[np.float64], cs: ContactSet, share: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Linear bounds ``lower ≤ A f ≤ upper`` on the active forces (object frame) that keep the
    static joint torques ``g + Σ J_jᵀ R f_j`` within ``share`` of the torque limits at ``posture``.
    """
    pos, rot = object_pose(hand)
    act = cs.active_index
    jac = hand.contact_jacobians(posture, cs.points @ rot.T + pos)[act]  # (K, 3, n)
    a = np.concatenate([jac[k].T @ rot for k in range(len(act))], axis=1)  # (n, 3K)
    g = np.asarray(hand.gravity(posture), dtype=np.float64)
    lim = share * np.asarray(hand.torque_limit, dtype=np.float64)
    return a, -lim - g, lim - g


def _respect_torques(
    c: _Choice,
    hand: Any,
    share: float,
    mu: float,
    lam: float,
    w: NDArray[np.float64],
    lay: SensorLayout,
    match_kwargs: dict[str, Any],
) -> None:
    """Re-match with joint torque limits at the posture when the targets need more than ``share``."""
    if c.posture is None:
        return
    forces = np.zeros((c.contacts.n_contacts, 3))
    forces[c.contacts.active_index] = c.match.forces
    ratio = _torque_ratio(hand, c.posture, c.contacts.points, forces)
    if ratio <= share:
        return
    bounds = _torque_bounds(hand, c.posture, c.contacts, share)
    limited = _match_on(c.contacts, c.s_f, c.s_t, mu, lam, w, lay, dict(match_kwargs, linear_bounds=bounds))
    a, lo, hi = bounds
    tau = a @ limited.forces.reshape(-1)
    if np.all(tau >= lo - 1e-6) and np.all(tau <= hi + 1e-6):
        c.match = limited
        c.extra["torque_limited"] = True
    else:
        c.extra["torque_limited"] = "infeasible"


def _contact_targets(c: _Choice, hand: Any, lay: SensorLayout) -> PrimitiveTargets:
    cs, res, posture = c.contacts, c.match, c.posture
    active = np.array(cs.active, dtype=bool)
    forces = np.zeros((cs.n_contacts, 3))
    forces[cs.active_index] = res.forces
    fn = np.einsum("mj,mj->m", forces, cs.normals)
    ft = np.linalg.norm(forces - fn[:, None] * cs.normals, axis=1)
    c.extra.update(
        objective=res.objective,
        wrench_residual=res.residual,
        cone_margin=res.cone_margin,
        tangential_ratio=np.where(active, ft / np.maximum(fn, 1e-12), 0.0).tolist(),
        max_torque_ratio=None if posture is None else _torque_ratio(hand, posture, cs.points, forces),
    )
    return PrimitiveTargets(
        primitive=c.primitive.id,
        kind="contact",
        fingertips=tuple(hand.fingertips),
        active=active,
        sensors=tuple(s if a else None for s, a in zip(cs.sensors, cs.active, strict=True)),
        points=cs.points,
        normals=cs.normals,
        forces=forces,
        wrench=_net_wrench(cs.points, forces, lay.torque_origin),
        cfi_target=c.cfi,
        cfi_achieved=res.cfi_achieved,
        cfi_rel_error=res.rel_error,
        posture=posture,
        cfi_normal=res.cfi_normal,
        fingers=tuple(hand.fingers),
        extra=c.extra,
    )


def make_targets(
    sequence: PrimitiveSequence,
    hand: Any,
    *,
    mu: float = 0.8,
    wrench: str | ArrayLike = "weight",
    fixture: str = "hinge",
    layout: SensorLayout | None = None,
    match: MatchMode = "singular_values",
    cone: str = "inner",
    facets: int = 8,
    friction_margin: float = 0.8,
    f_min: float = 1.0,
    f_max: float = math.inf,
    select: bool = True,
    contacts: ContactSet | None = None,
    max_steps: int = 3,
    tolerance: float = 0.02,
    n_starts: int = 12,
    search_starts: int = 3,
    tangential_weight: float = 1e-3,
    normal_weight: float = 1.0,
    check_posture: bool = True,
    min_active: int | None = 3,
    shared_contacts: bool = False,
    torque_share: float | None = 0.9,
    torque_aware: bool | None = None,
    cylinder: Cylinder | None = None,
    region_force: str = "total",
    fit_to_hand: float | None = 0.8,
    seed: int = 0,
    solver: str = "daqp",
) -> ForceTargets:
    """Force targets of every primitive of ``sequence`` for ``hand`` (module docstring).

    Parameters
    ----------
    sequence : PrimitiveSequence
    hand : HandModel or str
        The robot (a name is loaded with :func:`pbd.robot.load_hand`).
    mu : float
        Friction coefficient of the fingertip-object contacts.
    wrench : "weight", "zero" or (6,)
        Net wrench the contacts apply, object frame: ``"weight"`` holds the object (mass from the
        layout's ``object``) at the robot config's object pose; ``"zero"``: balanced forces.
    fixture : {"hinge", "free", "fixed"}
        How the execution scene holds the object (:data:`FIXTURE_FREE_COMPONENTS`): only the
        components the fixture does not react are imposed (``G f = w`` on those rows). Default
        "hinge", the execution's default. The stored ``wrench`` is the net wrench of the target
        forces (equal to the task wrench on the imposed components).
    layout : SensorLayout, optional
        The demo's layout (default ``sequence.layout``): λ = 1/r, torque origin, pads, calibration.
    match : {"singular_values", "moments"}
        CFI distance (see :mod:`pbd.targets.cfi_matching`).
    cone : {"inner", "exact"}
        Friction cone of the targets.
    facets : int
        Sides of the controller's friction pyramid.
    friction_margin : float
        Share of the friction cone the targets may use (default 0.8: a 20 % margin against slip
        while the controller tracks them).
    f_min, f_max : float [N]
        Normal-force bounds of active fingertips (default f_min 1 N: in simulation, fingertips
        commanded below ~1 N lose contact and track worst).
    select : bool
        Search pad assignments (:func:`select_contacts`); False: match on ``contacts`` / the default.
    contacts : ContactSet, optional
        Starting contact set (default: the robot's default prism grasp).
    max_steps, tolerance, search_starts : see :func:`select_contacts`.
    n_starts : int
        Starts of the final matching.
    tangential_weight, normal_weight : see :func:`match_cfi`.
    check_posture : bool
        Verify reachability with :func:`pbd.robot.grasp_posture.grasp_posture` and store postures.
    min_active : int or None
        Contact selection may lift fingertips while at least this many stay on the object (a
        weak or one-sided human grasp is better reproduced by fewer, firmer contacts); None: all
        fingertips press.
    shared_contacts : bool
        One contact set for all contact primitives (the one whose worst primitive scores best
        among the default and each primitive's own selection): no regrasp between primitives, at
        some cost in CFI error. Default False: each primitive its own contacts.
    torque_share : float or None
        Contact targets whose static joint torques at the posture exceed this share of the torque
        limits are matched again with those limits as constraints (``extra["torque_limited"]``);
        None: no check.
    torque_aware : bool or None
        With ``torque_share`` and ``check_posture``: the contact selection scores each assignment
        within those joint torque limits (:func:`pbd.targets.contact_selection.robot_torque_bounds`:
        an assignment whose unconstrained match needs more is matched again with the limits as
        constraints), so it prefers contacts the hand can press hard enough. Assignments whose
        match is within the limits score as without it. None (default): the robot config's
        ``[grasp] torque_aware_selection`` (false when absent; the trifinger sets it).
    cylinder : Cylinder, optional
        Object of tactile primitives (default: a mug).
    region_force : {"total", "mean"}
        Tactile: region intensity -> force (:func:`pbd.targets.tactile.region_gains`).
    fit_to_hand : float or None
        Tactile: scale the glove's forces by one factor (the whole sequence) so that every
        primitive's pattern needs at most this share of the joint torque limits; None: keep them
        (e.g. when the caller scales the demonstration itself, ``pbd.targets.glove``).
    seed : int
    solver : str
        QP solver (qpsolvers name).
    """
    if isinstance(hand, str):
        from pbd.robot import load_hand

        hand = load_hand(hand)
    lay = layout if layout is not None else sequence.layout
    if lay is None:
        raise LayoutError("the primitive sequence has no layout; pass layout= (the demo's SensorLayout)")
    kinds = {p.kind for p in sequence.primitives}
    on_prism = "contact" in kinds or ("tactile" not in kinds)
    if on_prism:
        default = contacts if contacts is not None else default_contact_set(hand, lay)
        mass = (lay.object or {}).get("mass")
        obj_name, lam = lay.name, 1.0 / lay.radius
    else:  # tactile: fingertip directions/heights from the hand's default prism grasp, on a mug
        from pbd.sensing import matsuo_prism

        cyl = cylinder or Cylinder.from_object(lay.object)
        default = contacts if contacts is not None else default_contact_set(hand, matsuo_prism())
        mass, obj_name, lam = cyl.mass, cyl.name, 1.0 / cyl.r_max
    if fixture not in FIXTURE_FREE_COMPONENTS:
        raise ConfigError(f"unknown fixture {fixture!r}; valid: {sorted(FIXTURE_FREE_COMPONENTS)}")
    if isinstance(wrench, str) and wrench == "weight" and mass is None and on_prism and fixture != "free":
        wrench = "zero"  # the fixture carries the weight (centre of mass at the torque origin)
    w = task_wrench(wrench, None if mass is None else float(mass), hand)
    free = FIXTURE_FREE_COMPONENTS[fixture]
    reach = robot_reachability(hand, lay) if (check_posture and on_prism) else (None, None)
    if torque_aware is None:
        torque_aware = _config_torque_aware(hand)
    bounds_of = (
        robot_torque_bounds(hand, lay, torque_share)
        if (torque_aware and torque_share is not None and check_posture and on_prism)
        else None
    )
    match_kwargs: dict[str, Any] = dict(
        match=match,
        cone=cone,
        facets=facets,
        friction_margin=friction_margin,
        f_min=f_min,
        f_max=f_max,
        n_starts=n_starts,
        tangential_weight=tangential_weight,
        normal_weight=normal_weight,
        seed=seed,
        solver=solver,
        free=free,
    )
    seq_scale = 1.0
    if fit_to_hand is not None and "tactile" in kinds and not on_prism:
        # one factor for the whole demonstration: the primitives keep their relative intensities
        seq_scale = min(
            tactile_capacity_scale(
                p, lay, hand, default, cylinder=cylinder, region_force=region_force, share=fit_to_hand
            )
            for p in sequence.primitives
            if p.kind == "tactile"
        )
    out: dict[int, PrimitiveTargets] = {}
    chosen: dict[int, _Choice] = {}
    for p in sequence.primitives:
        if p.kind == "noncontact":
            out[p.id] = _noncontact(p, hand, default)
            continue
        if p.kind == "tactile":
            out[p.id] = tactile_targets(
                p,
                lay,
                hand,
                default,
                mu=mu,
                wrench=w if on_prism is False else None,
                cylinder=cylinder,
                f_min=f_min,
                facets=facets,
                friction_margin=friction_margin,
                region_force=region_force,
                fit_to_hand=None,
                force_scale=seq_scale,
                solver=solver,
            )
            continue
        s_f, s_t, cfi = target_moments(p)
        extra: dict[str, Any] = {
            "match": match,
            "cone": cone,
            "fixture": fixture,
            "free_wrench_components": list(free),
            "task_wrench": w.tolist(),
            "default_sensors": list(default.sensors),
        }
        if select:
            sel = select_contacts(
                lay,
                default,
                s_f,
                s_t,
                mu=mu,
                wrench=w,
                max_steps=max_steps,
                tolerance=tolerance,
                search_starts=search_starts,
                reachable=reach[0],
                pad_reachable=reach[1],
                min_active=min_active,
                force_bounds=bounds_of,
                **match_kwargs,
            )
            extra["assignments_scored"] = sel.evaluated
            chosen[p.id] = _Choice(p, cfi, s_f, s_t, sel.contacts, sel.match, sel.posture, extra)
        else:
            res = _match_on(default, s_f, s_t, mu, lam, w, lay, match_kwargs)
            posture = reach[0](default) if reach[0] is not None else None
            chosen[p.id] = _Choice(p, cfi, s_f, s_t, default, res, posture, extra)
    if shared_contacts and len(chosen) > 1:
        _share_contacts(chosen, default, mu, lam, w, lay, match_kwargs, search_starts, normal_weight, reach[0])
    for pid, c in chosen.items():
        if torque_share is not None:
            _respect_torques(c, hand, torque_share, mu, lam, w, lay, match_kwargs)
        out[pid] = _contact_targets(c, hand, lay)
    params = dict(
        wrench=wrench if isinstance(wrench, str) else np.asarray(wrench).tolist(),
        fixture=fixture,
        match=match,
        cone=cone,
        facets=facets,
        friction_margin=friction_margin,
        f_min=f_min,
        f_max=None if not math.isfinite(f_max) else f_max,
        select=select,
        max_steps=max_steps,
        tolerance=tolerance,
        n_starts=n_starts,
        search_starts=search_starts,
        tangential_weight=tangential_weight,
        normal_weight=normal_weight,
        check_posture=check_posture,
        min_active=min_active,
        shared_contacts=shared_contacts,
        torque_share=torque_share,
        torque_aware=torque_aware,
        region_force=region_force,
        fit_to_hand=fit_to_hand,
        tactile_force_scale=seq_scale if "tactile" in kinds else None,
        seed=seed,
        solver=solver,
    )
    return ForceTargets(
        robot=hand.name,
        object=obj_name,
        mu=float(mu),
        primitives=out,
        lam=lam,
        torque_origin=np.asarray(lay.torque_origin, dtype=np.float64).copy(),
        params=params,
    )
