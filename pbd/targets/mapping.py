"""make_targets: a primitive sequence + a robot hand -> :class:`ForceTargets`.

Per primitive kind:

* ``"contact"`` (CFI): contact selection on the object's pads (:func:`select_contacts`, starting
  from the robot's default prism grasp) and CFI matching (:func:`match_cfi`) with the demo's
  λ = 1/r and torque origin; the posture from :func:`pbd.robot.grasp_posture.grasp_posture`.
* ``"tactile"``: normal forces at the active fingertips on a mug (:func:`tactile_targets`).
* ``"noncontact"``: no contact, the hand opens: every fingertip inactive, zero forces, posture None;
  ``cfi_target`` = ``cfi_achieved`` = 0 (the target *is* no contact; the human's residual CFI is
  kept in ``extra["primitive_cfi_mean"]``).

The tuning options are one :class:`~pbd.targets.params.TargetParams`; :func:`make_targets` gathers
what a sequence shares (the object, the task wrench, the reachability tests: :class:`_Setting`),
then maps each primitive, then (optionally) shares one contact set and re-matches within the joint
torque limits.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pbd.errors import ConfigError, InfeasibleTargetError, LayoutError
from pbd.primitives import Primitive, PrimitiveSequence
from pbd.sensing.layout import SensorLayout
from pbd.targets.cfi_matching import CfiMatch, target_moments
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
from pbd.targets.params import FIXTURE_FREE_COMPONENTS, TargetParams
from pbd.targets.tactile import Cylinder, tactile_capacity_scale, tactile_targets

if TYPE_CHECKING:
    from pbd.robot.hand_model import HandModel

__all__ = ["FIXTURE_FREE_COMPONENTS", "make_targets", "task_wrench"]

Bounds = tuple[NDArray[np.float64], ...]
"""Linear force bounds ``(A (r, 3K), lower (r,), upper (r,))`` on the stacked forces of K contacts."""


def task_wrench(
    wrench: str | ArrayLike, mass: float | None, hand: HandModel, layout: SensorLayout | None = None
) -> NDArray[np.float64]:
    """Resolve ``wrench`` ("weight", "zero" or (6,) numbers) to a (6,) object-frame wrench.

    The weight's direction is gravity in the frame of ``layout`` as the scene places it (default:
    the robot config's object pose).
    """
    if isinstance(wrench, str):
        if wrench == "zero":
            return np.zeros(6)
        if wrench == "weight":
            if mass is None:
                raise ConfigError("wrench='weight' needs the object's mass (layout.object['mass']); give a wrench")
            return weight_wrench(mass, object_pose(hand, layout)[1])
        raise ConfigError(f"wrench must be 'weight', 'zero' or 6 numbers, got {wrench!r}")
    w = np.asarray(wrench, dtype=np.float64).reshape(-1)
    if w.shape != (6,) or not np.all(np.isfinite(w)):
        raise ConfigError(f"wrench must be 6 finite numbers (force [N], torque [N m]), got {wrench!r}")
    return w


def _net_wrench(points: NDArray[np.float64], forces: NDArray[np.float64], origin: ArrayLike) -> NDArray[np.float64]:
    """Net wrench (6,) of forces (M, 3) [N] at points (M, 3) [m] about ``origin``: ``G f``."""
    from pbd.control.grasp_matrix import grasp_matrix  # pbd.control loads Pinocchio: imported when first needed

    return grasp_matrix(points, np.asarray(origin, dtype=np.float64)) @ np.asarray(forces).reshape(-1)


def _config_torque_aware(hand: HandModel) -> bool:
    """The robot config's ``[grasp] torque_aware_selection`` (default false)."""
    config = getattr(hand, "config", None)
    raw = getattr(config, "raw", None) or {}
    value = raw.get("grasp", {}).get("torque_aware_selection", False)
    if not isinstance(value, bool):
        raise ConfigError(
            f"{getattr(config, 'source', hand)} [grasp] torque_aware_selection: expected true or false, got {value!r}"
        )
    return value


def _torque_ratio(
    hand: HandModel, posture: ArrayLike, points: ArrayLike, forces: ArrayLike, layout: SensorLayout | None = None
) -> float:
    """max_i |τ_i| / τ_max,i of the static torques holding the targets at ``posture`` (> 1: over the limit)."""
    tau = joint_torques(hand, posture, points, forces, layout=layout)
    return float(np.max(np.abs(tau) / np.asarray(hand.torque_limit, dtype=np.float64)))


@dataclass(frozen=True)
class _Matcher:
    """CFI matching on a contact set with what a sequence shares: friction, λ, task wrench, origin, options."""

    mu: float
    lam: float
    wrench: NDArray[np.float64]
    origin: NDArray[np.float64]
    options: dict[str, Any]

    def match(self, cs: ContactSet, s_f: NDArray[np.float64], s_t: NDArray[np.float64], **changes: Any) -> CfiMatch:
        """:func:`match_cfi` on the active contacts of ``cs`` (``changes`` override the options)."""
        act = cs.active_index
        return match_cfi(
            cs.points[act],
            cs.normals[act],
            s_f,
            s_t,
            mu=self.mu,
            lam=self.lam,
            wrench=self.wrench,
            origin=self.origin,
            **{**self.options, **changes},
        )


@dataclass(frozen=True)
class _Setting:
    """What every primitive of a sequence shares.

    The object, its default contacts, the task wrench, the reachability tests of the hand and the matcher.
    """

    layout: SensorLayout
    on_prism: bool
    default: ContactSet
    object_name: str
    lam: float
    wrench: NDArray[np.float64]
    torque_aware: bool
    reachable: Callable[[ContactSet], NDArray[np.float64] | None] | None
    pad_reachable: Callable[[int, str], bool] | None
    force_bounds: Callable[[ContactSet], Bounds | None] | None
    matcher: _Matcher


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
    extra: dict[str, Any] = field(default_factory=dict)


def _setting(
    sequence: PrimitiveSequence,
    hand: HandModel,
    params: TargetParams,
    layout: SensorLayout | None,
    contacts: ContactSet | None,
    cylinder: Cylinder | None,
) -> tuple[_Setting, TargetParams]:
    """The shared setting of ``sequence`` and the parameters as resolved (the wrench a fixture implies)."""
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
    if params.wrench == "weight" and mass is None and on_prism and params.fixture != "free":
        params = params.replace(wrench="zero")  # the fixture carries the weight (centre of mass at the torque origin)
    w = task_wrench(params.wrench, None if mass is None else float(mass), hand, lay if on_prism else None)
    reach = robot_reachability(hand, lay) if (params.check_posture and on_prism) else (None, None)
    torque_aware = params.torque_aware if params.torque_aware is not None else _config_torque_aware(hand)
    bounds_of = (
        robot_torque_bounds(hand, lay, params.torque_share)
        if (torque_aware and params.torque_share is not None and params.check_posture and on_prism)
        else None
    )
    matcher = _Matcher(float(params.mu), lam, w, np.asarray(lay.torque_origin), params.match_options())
    setting = _Setting(lay, on_prism, default, obj_name, lam, w, torque_aware, reach[0], reach[1], bounds_of, matcher)
    return setting, params


def _noncontact(p: Primitive, hand: HandModel, contacts: ContactSet) -> PrimitiveTargets:
    """The open hand of a noncontact primitive: no fingertip active, zero forces, no posture."""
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


def _tactile_scale(
    sequence: PrimitiveSequence,
    setting: _Setting,
    hand: HandModel,
    params: TargetParams,
    cylinder: Cylinder | None,
) -> float:
    """One factor on the glove's forces for the whole demonstration (1 without ``fit_to_hand``).

    The smallest :func:`tactile_capacity_scale` of its tactile primitives: the primitives keep
    their relative intensities.
    """
    kinds = {p.kind for p in sequence.primitives}
    if params.fit_to_hand is None or "tactile" not in kinds or setting.on_prism:
        return 1.0
    return min(
        tactile_capacity_scale(
            p,
            setting.layout,
            hand,
            setting.default,
            cylinder=cylinder,
            region_force=params.region_force,
            share=params.fit_to_hand,
        )
        for p in sequence.primitives
        if p.kind == "tactile"
    )


def _tactile(
    p: Primitive,
    setting: _Setting,
    hand: HandModel,
    params: TargetParams,
    cylinder: Cylinder | None,
    force_scale: float,
) -> PrimitiveTargets:
    """Targets of a tactile primitive (:func:`tactile_targets`, the sequence's one force scale)."""
    return tactile_targets(
        p,
        setting.layout,
        hand,
        setting.default,
        mu=params.mu,
        wrench=None if setting.on_prism else setting.wrench,
        cylinder=cylinder,
        f_min=params.f_min,
        facets=params.facets,
        friction_margin=params.friction_margin,
        region_force=params.region_force,
        fit_to_hand=None,
        force_scale=force_scale,
        solver=params.solver,
    )


def _contact_choice(p: Primitive, setting: _Setting, params: TargetParams) -> _Choice:
    """Contacts, CFI match and posture of a contact primitive (searched, or on the default contacts)."""
    s_f, s_t, cfi = target_moments(p)
    default = setting.default
    extra: dict[str, Any] = {
        "match": params.match,
        "cone": params.cone,
        "fixture": params.fixture,
        "free_wrench_components": list(params.free_components),
        "task_wrench": setting.wrench.tolist(),
        "default_sensors": list(default.sensors),
    }
    if not params.select:
        res = setting.matcher.match(default, s_f, s_t)
        posture = setting.reachable(default) if setting.reachable is not None else None
        return _Choice(p, cfi, s_f, s_t, default, res, posture, extra)
    sel = select_contacts(
        setting.layout,
        default,
        s_f,
        s_t,
        mu=params.mu,
        wrench=setting.wrench,
        max_steps=params.max_steps,
        tolerance=params.tolerance,
        search_starts=params.search_starts,
        reachable=setting.reachable,
        pad_reachable=setting.pad_reachable,
        min_active=params.min_active,
        force_bounds=setting.force_bounds,
        **setting.matcher.options,
    )
    extra["assignments_scored"] = sel.evaluated
    return _Choice(p, cfi, s_f, s_t, sel.contacts, sel.match, sel.posture, extra)


def _shared_score(cs: ContactSet, chosen: dict[int, _Choice], matcher: _Matcher, starts: int, beta: float) -> float:
    """Worst score over the primitives of contact set ``cs`` (CFI error + β × pads' CFI error; inf: infeasible)."""
    worst = 0.0
    for c in chosen.values():
        try:
            r = matcher.match(cs, c.s_f, c.s_t, n_starts=starts)
        except InfeasibleTargetError:
            return np.inf
        worst = max(worst, r.rel_error + beta * r.rel_error_normal)
    return worst


def _share_contacts(chosen: dict[int, _Choice], setting: _Setting, search_starts: int, normal_weight: float) -> None:
    """One contact set for every contact primitive (no regrasp between them).

    Candidates: the default and each primitive's own selection (all reachable); each is scored by
    its worst primitive's score (CFI error + β × pads' CFI error, ``search_starts`` starts); the
    best is matched again with all starts for every primitive.
    """
    default = setting.default
    candidates = {default.key: default}
    for c in chosen.values():
        candidates.setdefault(c.contacts.key, c.contacts)
    best_key, best_score = default.key, np.inf
    for key, cs in candidates.items():
        worst = _shared_score(cs, chosen, setting.matcher, search_starts, normal_weight)
        if worst < best_score:
            best_key, best_score = key, worst
    shared = candidates[best_key]
    posture = None
    for c in chosen.values():
        if c.contacts.key == best_key:
            posture = c.posture
    if posture is None and setting.reachable is not None:
        posture = setting.reachable(shared)
    for c in chosen.values():
        if c.contacts.key != best_key:
            c.contacts = shared
            c.match = setting.matcher.match(shared, c.s_f, c.s_t)
        c.posture = posture
        c.extra["shared_contacts"] = True
        c.extra["shared_score"] = float(best_score)


def _torque_bounds(
    hand: HandModel, posture: NDArray[np.float64], cs: ContactSet, share: float, layout: SensorLayout | None = None
) -> Bounds:
    """Linear bounds ``lower ≤ A f ≤ upper`` on the active forces (object frame) within the joint torques.

    They keep the static joint torques ``g + Σ J_jᵀ R f_j`` within ``share`` of the torque limits
    at ``posture``, with the object frame of ``layout`` as the scene places it.
    """
    pos, rot = object_pose(hand, layout)
    act = cs.active_index
    jac = hand.contact_jacobians(posture, cs.points @ rot.T + pos)[act]  # (K, 3, n)
    a = np.concatenate([jac[k].T @ rot for k in range(len(act))], axis=1)  # (n, 3K)
    g = np.asarray(hand.gravity(posture), dtype=np.float64)
    lim = share * np.asarray(hand.torque_limit, dtype=np.float64)
    return a, -lim - g, lim - g


def _respect_torques(
    c: _Choice, hand: HandModel, share: float, matcher: _Matcher, layout: SensorLayout | None = None
) -> None:
    """Re-match with joint torque limits at the posture when the targets need more than ``share``."""
    if c.posture is None:
        return
    forces = np.zeros((c.contacts.n_contacts, 3))
    forces[c.contacts.active_index] = c.match.forces
    ratio = _torque_ratio(hand, c.posture, c.contacts.points, forces, layout)
    if ratio <= share:
        return
    bounds = _torque_bounds(hand, c.posture, c.contacts, share, layout)
    limited = matcher.match(c.contacts, c.s_f, c.s_t, linear_bounds=bounds)
    a, lo, hi = bounds
    tau = a @ limited.forces.reshape(-1)
    if np.all(tau >= lo - 1e-6) and np.all(tau <= hi + 1e-6):
        c.match = limited
        c.extra["torque_limited"] = True
    else:
        c.extra["torque_limited"] = "infeasible"


def _contact_targets(c: _Choice, hand: HandModel, lay: SensorLayout) -> PrimitiveTargets:
    """The targets of a contact primitive from its choice (forces of the lifted fingertips zero)."""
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
        max_torque_ratio=None if posture is None else _torque_ratio(hand, posture, cs.points, forces, lay),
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
    hand: HandModel | str,
    *,
    params: TargetParams | Mapping[str, Any] | None = None,
    layout: SensorLayout | None = None,
    contacts: ContactSet | None = None,
    cylinder: Cylinder | None = None,
    **overrides: Any,
) -> ForceTargets:
    """Force targets of every primitive of ``sequence`` for ``hand`` (module docstring).

    Parameters
    ----------
    sequence : PrimitiveSequence
        The primitives to map (contact, tactile and noncontact kinds).
    hand : HandModel or str
        The robot (a name is loaded with :func:`pbd.robot.load_hand`).
    params : TargetParams or mapping, optional
        Tuning options (:class:`~pbd.targets.params.TargetParams`: friction ``mu``, task
        ``wrench``, ``fixture``, CFI ``match`` and ``cone``, normal-force bounds, contact search,
        torque limits, tactile force mapping, ``seed``, ``solver``); a mapping names some of them
        (the others keep their defaults; an unknown key is a :class:`~pbd.errors.ConfigError`).
    layout : SensorLayout, optional
        The demo's layout (default ``sequence.layout``): λ = 1/r, torque origin, pads, calibration.
    contacts : ContactSet, optional
        Starting contact set (default: the robot's default prism grasp).
    cylinder : Cylinder, optional
        Object of tactile primitives (default: a mug).
    **overrides
        Fields of :class:`~pbd.targets.params.TargetParams` given one by one (e.g. ``mu=0.6,
        select=False``); they override ``params``.

    Returns
    -------
    ForceTargets
        ``params`` holds the options used (:meth:`TargetParams.record`).

    Raises
    ------
    ConfigError
        An unknown or invalid option (the message names the field and the valid values).
    LayoutError
        No layout, or contacts not on its pads.
    InfeasibleTargetError
        A primitive's targets cannot apply the task wrench within the friction cones and bounds.
    """
    tp = params if isinstance(params, TargetParams) else TargetParams.from_mapping(params, where="make_targets params")
    if overrides:
        tp = tp.replace(**overrides)
    if isinstance(hand, str):
        from pbd.robot import load_hand

        hand = load_hand(hand)
    setting, tp = _setting(sequence, hand, tp, layout, contacts, cylinder)
    seq_scale = _tactile_scale(sequence, setting, hand, tp, cylinder)
    out: dict[int, PrimitiveTargets] = {}
    chosen: dict[int, _Choice] = {}
    for p in sequence.primitives:
        if p.kind == "noncontact":
            out[p.id] = _noncontact(p, hand, setting.default)
        elif p.kind == "tactile":
            out[p.id] = _tactile(p, setting, hand, tp, cylinder, seq_scale)
        else:
            chosen[p.id] = _contact_choice(p, setting, tp)
    if tp.shared_contacts and len(chosen) > 1:
        _share_contacts(chosen, setting, tp.search_starts, tp.normal_weight)
    for pid, c in chosen.items():
        if tp.torque_share is not None:
            _respect_torques(c, hand, tp.torque_share, setting.matcher, setting.layout)
        out[pid] = _contact_targets(c, hand, setting.layout)
    has_tactile = any(p.kind == "tactile" for p in sequence.primitives)
    return ForceTargets(
        robot=hand.name,
        object=setting.object_name,
        mu=float(tp.mu),
        primitives=out,
        lam=setting.lam,
        torque_origin=np.asarray(setting.layout.torque_origin, dtype=np.float64).copy(),
        params=tp.record(torque_aware=setting.torque_aware, tactile_force_scale=seq_scale if has_tactile else None),
    )
