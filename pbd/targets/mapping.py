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

from pbd.errors import ConfigError, InfeasibleTargetError, LayoutError, SceneError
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


def task_wrench(wrench: str | ArrayLike, mass: float | None, hand: Any, obj: Any = None) -> NDArray[np.float64]:
    """Resolve ``wrench`` ("weight", "zero" or (6,) numbers) to a (6,) object-frame wrench."""
    if isinstance(wrench, str):
        if wrench == "zero":
            return np.zeros(6)
        if wrench == "weight":
            if mass is None:
                raise ConfigError("wrench='weight' needs the object's mass (layout.object['mass']); give a wrench")
            return weight_wrench(mass, object_pose(hand, obj)[1])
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


def _torque_ratio(hand: Any, posture: ArrayLike, points: ArrayLike, forces: ArrayLike, obj: Any = None) -> float:
    """max_i |τ_i| / τ_max,i of the static torques holding the targets at ``posture`` (> 1: over the limit)."""
    tau = joint_torques(hand, posture, points, forces, obj=obj)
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


def _human_prior(sequence: PrimitiveSequence) -> NDArray[np.float64] | None:
    """Per-pad human force (N,) [N]: the contact primitives' mean pad forces, frame-weighted."""
    total = None
    for p in sequence.primitives:
        if p.kind != "contact" or p.mean_forces is None:
            continue
        f = np.clip(np.asarray(p.mean_forces, dtype=np.float64), 0.0, None) * max(int(p.n_frames), 1)
        total = f if total is None else total + f
    return total


def _force_scale(sequence: PrimitiveSequence) -> float:
    """Largest per-contact force the contact primitives ask for [N]: sqrt of the largest σ_f1²."""
    best = 1.0
    for p in sequence.primitives:
        if p.kind == "contact" and p.cfi_mean is not None:
            best = max(best, float(np.asarray(p.cfi_mean, dtype=np.float64)[0]))
    return best


def _no_placement(exc: Exception) -> None:
    """No placement could be planned (e.g. no MuJoCo replica of the object): the robot config's default."""
    import warnings

    warnings.warn(f"placement not planned ({exc}); using the robot config's default object pose", stacklevel=3)
    return None


def _choose_placement(
    hand: Any, lay: SensorLayout, prior: Any, force_scale: float, seed: int, score: Any, plan: Any
) -> Any:
    """The hand's own preferred grasp — its grasp cage pose with pad-centre contacts — when it
    serves the demo (score ≤ 0.15 before contact selection, which then refines it), else the
    better, on the demo's score, of it and the
    placement searched around the cage."""
    good = 0.15
    found = []
    for kwargs in ({"angles": 1, "offsets": (0.0,), "axial_offsets": (0.0,), "grid_spacing": None}, {}):
        if found and found[0][0] <= good:
            break
        try:
            pl = plan(hand, lay, prior=prior, force_scale=force_scale, seed=seed, score_fn=score, **kwargs)
        except SceneError as exc:  # no replica of this object to verify grasps on: the config's default
            return _no_placement(exc)
        except InfeasibleTargetError as exc:
            found.append((math.inf, None, str(exc)))
            continue
        value = pl.info.get("demo_score")
        value = float(score(pl.contacts, pl)) if value is None else float(value)
        pl.info["demo_score"] = value
        pl.info["kind"] = "searched around the grasp cage" if not kwargs else "grasp cage, pad centres"
        found.append((value, pl, ""))
    best = min(found, key=lambda item: item[0])
    if best[1] is None:
        raise InfeasibleTargetError(f"placement: {found[0][2]}")
    names = ("grasp cage", "searched")
    best[1].info["alternatives"] = {
        names[k]: (None if not math.isfinite(v) else v) for k, (v, _, _) in enumerate(found)
    }
    return best[1]


def _demo_score(
    sequence: PrimitiveSequence,
    hand: Any,
    lay: SensorLayout,
    mu: float,
    wrench: Any,
    fixture: str,
    f_min: float,
    friction_margin: float,
    cone: str,
    facets: int,
    tangential_weight: float,
    normal_weight: float,
    solver: str,
    n_starts: int,
    seed: int,
) -> Any:
    """``score(contacts, placement, q)`` for :func:`pbd.targets.placement.plan_placement`: the
    frame-weighted mean over the contact primitives of their fingertip CFI error on ``contacts``
    (few starts, all fingertips pressing) + 0.05 × the largest tangential share of a force (slip
    risk) + the excess of the static joint torques at ``q`` over 90 % of the limits; each primitive's
    term clipped at 0.3."""
    prims = [p for p in sequence.primitives if p.kind == "contact"]
    moments = [target_moments(p)[:2] for p in prims]
    weights = np.array([max(int(p.n_frames), 1) for p in prims], dtype=np.float64)
    mass = (lay.object or {}).get("mass")
    if isinstance(wrench, str) and wrench == "weight" and mass is None and fixture != "free":
        wrench = "zero"

    limit = np.asarray(hand.torque_limit, dtype=np.float64)

    def score(cs: ContactSet, scene: Any, q: Any = None) -> float:
        w = task_wrench(wrench, None if mass is None else float(mass), hand, scene)
        errs = []
        for s_f, s_t in moments:
            try:
                r = _match_on(
                    cs,
                    s_f,
                    s_t,
                    mu,
                    1.0 / lay.radius,
                    w,
                    lay,
                    dict(
                        match="singular_values",
                        cone=cone,
                        facets=facets,
                        friction_margin=friction_margin,
                        f_min=f_min,
                        n_starts=n_starts,
                        tangential_weight=tangential_weight,
                        normal_weight=normal_weight,
                        seed=seed,
                        solver=solver,
                        free=FIXTURE_FREE_COMPONENTS[fixture],
                    ),
                )
                value = float(r.rel_error)
                fn = np.einsum("mj,mj->m", r.forces, cs.normals)
                ft = np.linalg.norm(r.forces - fn[:, None] * cs.normals, axis=1)
                value += 0.05 * float(np.max(ft / np.maximum(fn, 1e-9)))  # tangential share: slip risk
                if q is not None:  # joint torques beyond 90 % of the limits at the sampled posture
                    tau = joint_torques(hand, q, cs.points, r.forces, obj=scene)
                    value += max(0.0, float(np.max(np.abs(tau) / limit)) - 0.9)
                errs.append(min(value, 0.3))
            except InfeasibleTargetError:
                errs.append(0.3)
        return float(np.sum(weights * np.asarray(errs)) / weights.sum()) if errs else 0.0

    return score


def _human_grasps(
    chosen: dict[int, _Choice], order: list[int], share: float = 0.2, jaccard: float = 0.5
) -> list[list[int]]:
    """Contact primitives grouped by the human's grasp: the pads each loaded (mean force above
    ``share`` of its largest), primitives linked when their pad sets overlap by Jaccard ≥ ``jaccard``
    (single linkage), groups in ``order`` of first appearance. Without pad forces: one group each."""
    loaded: dict[int, set[int]] = {}
    for pid in order:
        mf = chosen[pid].primitive.mean_forces
        if mf is None or not np.any(np.asarray(mf) > 0):
            loaded[pid] = set()
            continue
        arr = np.asarray(mf, dtype=np.float64)
        loaded[pid] = set(np.flatnonzero(arr > share * arr.max()).tolist())
    parent = {pid: pid for pid in order}

    def root(x: int) -> int:
        while parent[x] != x:
            x = parent[x]
        return x

    for a_i, a in enumerate(order):
        for b in order[a_i + 1 :]:
            sa, sb = loaded[a], loaded[b]
            if sa and sb and len(sa & sb) / len(sa | sb) >= jaccard:
                parent[root(b)] = root(a)
    groups: dict[int, list[int]] = {}
    for pid in order:
        groups.setdefault(root(pid), []).append(pid)
    return list(groups.values())


def _plan_grasps(
    sequence: PrimitiveSequence,
    chosen: dict[int, _Choice],
    start: ContactSet,
    select_group: Any,
    match_on: Any,
    reachable: Any,
    keep_tolerance: float,
    goal: float = 0.10,
) -> dict[str, Any]:
    """One grasp through the sequence, regrasping only where the held grasp cannot do.

    1. Candidate grasps: the human's grasps (:func:`_human_grasps`: primitives that loaded the
       same pads), in order of first appearance; for each, unless a candidate already serves its
       representative primitive (most frames) within ``keep_tolerance``, a contact selection
       for all its primitives at once (an assignment scores its worst primitive), started from
       the previous candidate (the first from the planned placement's
       contacts). A primitive above ``goal`` on every candidate gets its own selection. Each
       candidate is scored on every primitive (fingertip CFI relative error, few starts).
    2. Assignment: each primitive takes a candidate that serves it within ``keep_tolerance``
       (the first such, i.e. the most shared), then, where several serve, the one its
       neighbouring contact segments use (fewer changes along the sequence); a primitive no
       candidate serves takes its best.
    3. The regrasps are the grasp changes between consecutive contact segments; each records
       the CFI error the grasp held before would reach (why it was not kept).
    """
    pids = sorted(chosen, key=lambda q: -max(int(chosen[q].primitive.n_frames), 1))
    cands: list[ContactSet] = []
    postures: list[NDArray[np.float64] | None] = []
    err: list[dict[int, float]] = []
    own: dict[int, int] = {}

    def score_all(cs: ContactSet) -> dict[int, float]:
        out = {}
        for pid in pids:
            try:
                out[pid] = float(match_on(chosen[pid], cs, quick=True).rel_error)
            except InfeasibleTargetError:
                out[pid] = math.inf
        return out

    def add(cs: ContactSet, posture: NDArray[np.float64] | None) -> int:
        for k, other in enumerate(cands):
            if other.key == cs.key:
                return k
        cands.append(cs)
        postures.append(posture if posture is not None else (reachable(cs) if reachable else None))
        err.append(score_all(cs))
        return len(cands) - 1

    # 1. one candidate per human grasp (in order of first appearance), unless a candidate serves it
    first_seen = []
    for sg in sequence.segments:
        if int(sg.primitive) in chosen and int(sg.primitive) not in first_seen:
            first_seen.append(int(sg.primitive))
    human = _human_grasps(chosen, first_seen)
    base = start
    for members in human:
        rep = max(members, key=lambda q: (max(int(chosen[q].primitive.n_frames), 1), -first_seen.index(q)))
        if err and min(e[rep] for e in err) <= keep_tolerance:
            continue
        group = [chosen[rep]] + [chosen[q] for q in members if q != rep]
        cs, posture = select_group(group, base)
        k = add(cs, posture)
        base = cands[k]
    for p in pids:
        if min(e[p] for e in err) > goal:
            best = int(np.argmin([e[p] for e in err]))
            cs, posture = select_group([chosen[p]], cands[best])
            own[p] = add(cs, posture)
    assign: dict[int, int] = {}
    for p in pids:
        options = [g for g in range(len(cands)) if err[g][p] <= keep_tolerance]
        assign[p] = options[0] if options else int(np.argmin([e[p] for e in err]))
    contact_segs = [int(sg.primitive) for sg in sequence.segments if int(sg.primitive) in chosen]
    for _ in range(3):  # follow the neighbours' grasp where another grasp in use serves too
        in_use = set(assign.values())
        for p in pids:
            options = [g for g in in_use if err[g][p] <= keep_tolerance]
            if len(options) < 2:
                continue
            votes = dict.fromkeys(options, 0)
            for k, q in enumerate(contact_segs):
                if q != p:
                    continue
                for nb in (k - 1, k + 1):
                    if 0 <= nb < len(contact_segs) and contact_segs[nb] != p and assign[contact_segs[nb]] in votes:
                        votes[assign[contact_segs[nb]]] += 1
            assign[p] = max(options, key=lambda g: (votes[g], -err[g][p]))
    for p in pids:
        g = assign[p]
        c = chosen[p]
        c.contacts, c.posture = cands[g], postures[g]
        c.match = match_on(c, cands[g])
        c.extra["grasp"] = g
        c.extra["grasp_cfi_errors"] = {str(k): err[k][p] for k in range(len(cands))}
    used = sorted(set(assign.values()))
    # regrasps along the sequence
    regrasps = []
    last: tuple[int, int] | None = None
    released = False
    seg_grasp: list[int | None] = []
    for k, seg in enumerate(sequence.segments):
        pid = int(seg.primitive)
        g = assign.get(pid)
        seg_grasp.append(g)
        if g is None:
            released = True
            continue
        if last is not None and last[0] != g:
            held_err = err[last[0]][pid]
            regrasps.append(
                {
                    "segment": k,
                    "time_s": float(seg.start),
                    "from_primitive": int(sequence.segments[last[1]].primitive),
                    "to_primitive": pid,
                    "from_grasp": last[0],
                    "to_grasp": g,
                    "through_release": released,
                    "held_grasp_cfi_error": held_err if math.isfinite(held_err) else None,
                    "reason": (
                        f"primitive {pid} on the held grasp {last[0]}: CFI error "
                        + (f"{100 * held_err:.1f} %" if math.isfinite(held_err) else "infeasible")
                        + f" > {100 * keep_tolerance:.0f} %"
                        if held_err > keep_tolerance
                        else f"primitive {pid} is served by the held grasp {last[0]} too ({100 * held_err:.1f} %) "
                        f"but its other segments are on grasp {g}"
                    ),
                }
            )
        last, released = (g, k), False
    return {
        "keep_tolerance": keep_tolerance,
        "human_grasps": human,
        "candidates": [
            {
                "contacts": list(cs.key),
                "cfi_error": {str(p): e[p] for p in pids},
                "own_of": [p for p, g in own.items() if g == k],
            }
            for k, (cs, e) in enumerate(zip(cands, err, strict=True))
        ],
        "grasps": {str(g): [p for p in pids if assign[p] == g] for g in used},
        "segment_grasp": seg_grasp,
        "n_regrasps": len(regrasps),
        "regrasps": regrasps,
    }


def _torque_bounds(
    hand: Any, posture: NDArray[np.float64], cs: ContactSet, share: float, obj: Any = None
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Linear bounds ``lower ≤ A f ≤ upper`` on the active forces (object frame) that keep the
    static joint torques ``g + Σ J_jᵀ R f_j`` within ``share`` of the torque limits at ``posture``."""
    pos, rot = object_pose(hand, obj)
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
    obj: Any = None,
) -> None:
    """Re-match with joint torque limits at the posture when the targets need more than ``share``."""
    if c.posture is None:
        return
    forces = np.zeros((c.contacts.n_contacts, 3))
    forces[c.contacts.active_index] = c.match.forces
    ratio = _torque_ratio(hand, c.posture, c.contacts.points, forces, obj)
    if ratio <= share:
        return
    bounds = _torque_bounds(hand, c.posture, c.contacts, share, obj)
    limited = _match_on(c.contacts, c.s_f, c.s_t, mu, lam, w, lay, dict(match_kwargs, linear_bounds=bounds))
    a, lo, hi = bounds
    tau = a @ limited.forces.reshape(-1)
    if np.all(tau >= lo - 1e-6) and np.all(tau <= hi + 1e-6):
        c.match = limited
        c.extra["torque_limited"] = True
    else:
        c.extra["torque_limited"] = "infeasible"


def _contact_targets(c: _Choice, hand: Any, lay: SensorLayout, obj: Any = None) -> PrimitiveTargets:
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
        max_torque_ratio=None if posture is None else _torque_ratio(hand, posture, cs.points, forces, obj),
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
    placement: Any = None,
    plan_placement: bool = True,
    hold_grasp: bool = True,
    keep_tolerance: float = 0.08,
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
    placement : Placement, optional
        The object's pose in the hand and the starting contacts
        (:func:`pbd.targets.placement.plan_placement`); default planned for this demo when
        ``plan_placement`` (the robot config's scene pose and default contacts otherwise).
    plan_placement : bool
        Plan the placement when none is given (default True; needs ``check_posture``: the
        candidate grasps are verified in MuJoCo). Without a MuJoCo replica of the object the
        robot config's default pose is used (a warning says so).
    hold_grasp : bool
        One grasp through the sequence (:func:`_plan_grasps`): a contact primitive keeps the
        grasp held before it when that grasp reaches its CFI within ``keep_tolerance``; only
        otherwise are contacts selected anew (a planned regrasp, reported in
        ``params["grasp_plan"]``). False: every primitive its own selection.
    keep_tolerance : float
        Largest fingertip CFI error of the targets on a held grasp (default 8 %: the 10 %
        execution goal less a margin for tracking).
    """
    if isinstance(hand, str):
        from pbd.robot import load_hand

        hand = load_hand(hand)
    lay = layout if layout is not None else sequence.layout
    if lay is None:
        raise LayoutError("the primitive sequence has no layout; pass layout= (the demo's SensorLayout)")
    kinds = {p.kind for p in sequence.primitives}
    on_prism = "contact" in kinds or ("tactile" not in kinds)
    obj: Any = None  # the placed object (a fixed scene at the planned pose)
    if on_prism:
        if placement is None and contacts is None and plan_placement and check_posture and "contact" in kinds:
            from pbd.targets.placement import plan_placement as _plan

            placement = _choose_placement(
                hand,
                lay,
                _human_prior(sequence),
                _force_scale(sequence),
                seed,
                _demo_score(
                    sequence,
                    hand,
                    lay,
                    mu,
                    wrench,
                    fixture,
                    f_min,
                    friction_margin,
                    cone,
                    facets,
                    tangential_weight,
                    normal_weight,
                    solver,
                    search_starts,
                    seed,
                ),
                _plan,
            )
        if placement is not None:
            obj = getattr(placement, "_scene", None)
            if obj is None:
                from pbd.robot.scene import build_scene

                obj = build_scene(hand, lay, fixture="fixed", object_pose=placement.object_pose)
        if contacts is not None:
            default = contacts
        elif placement is not None and placement.contacts is not None:
            default = placement.contacts
        else:
            default = default_contact_set(hand, lay)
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
    w = task_wrench(wrench, None if mass is None else float(mass), hand, obj)
    free = FIXTURE_FREE_COMPONENTS[fixture]
    placed = obj if obj is not None else lay
    reach = robot_reachability(hand, placed) if (check_posture and on_prism) else (None, None)
    if torque_aware is None:
        torque_aware = _config_torque_aware(hand)
    bounds_of = (
        robot_torque_bounds(hand, placed, torque_share)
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
            "default_sensors": list(default.labels),
        }
        chosen[p.id] = _Choice(p, cfi, s_f, s_t, default, None, None, extra)  # type: ignore[arg-type]

    def select_for(c: _Choice, start: ContactSet, group: list[_Choice] | None = None) -> Any:
        others = [(g.s_f, g.s_t) for g in (group or []) if g is not c]
        sel = select_contacts(
            lay,
            start,
            c.s_f,
            c.s_t,
            mu=mu,
            wrench=w,
            max_steps=max_steps,
            tolerance=tolerance,
            search_starts=search_starts,
            reachable=reach[0],
            pad_reachable=reach[1],
            min_active=min_active,
            force_bounds=bounds_of,
            also=others,
            **dict(match_kwargs, n_starts=search_starts if others else n_starts),
        )
        c.extra["assignments_scored"] = sel.evaluated
        if not others:
            c.contacts, c.match, c.posture = sel.contacts, sel.match, sel.posture
        return sel

    def select_group(group: list[_Choice], start: ContactSet) -> tuple[ContactSet, Any]:
        sel = select_for(group[0], start, group)
        return sel.contacts, sel.posture

    def match_on(c: _Choice, cs: ContactSet, quick: bool = False) -> CfiMatch:
        kw = dict(match_kwargs, n_starts=search_starts) if quick else match_kwargs
        res = _match_on(cs, c.s_f, c.s_t, mu, lam, w, lay, kw)
        bounds = bounds_of(cs) if bounds_of is not None else None
        if bounds is not None:
            a, lo, hi = bounds
            val = a @ res.forces.reshape(-1)
            if not (np.all(val >= lo - 1e-6) and np.all(val <= hi + 1e-6)):
                res = _match_on(cs, c.s_f, c.s_t, mu, lam, w, lay, dict(kw, linear_bounds=bounds))
        return res

    grasp_plan: dict[str, Any] | None = None
    if chosen and select and hold_grasp:
        grasp_plan = _plan_grasps(sequence, chosen, default, select_group, match_on, reach[0], keep_tolerance)
    elif chosen:
        for c in chosen.values():
            if select:
                select_for(c, default)
            else:
                c.match = _match_on(default, c.s_f, c.s_t, mu, lam, w, lay, match_kwargs)
                c.posture = reach[0](default) if reach[0] is not None else None
    if shared_contacts and len(chosen) > 1:
        _share_contacts(chosen, default, mu, lam, w, lay, match_kwargs, search_starts, normal_weight, reach[0])
    for pid, c in chosen.items():
        if torque_share is not None:
            _respect_torques(c, hand, torque_share, mu, lam, w, lay, match_kwargs, obj)
        out[pid] = _contact_targets(c, hand, lay, obj)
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
        hold_grasp=hold_grasp,
        keep_tolerance=keep_tolerance,
    )
    if placement is not None:
        params["placement"] = placement.to_dict()
    if grasp_plan is not None:
        params["grasp_plan"] = grasp_plan
    return ForceTargets(
        robot=hand.name,
        object=obj_name,
        mu=float(mu),
        primitives=out,
        lam=lam,
        torque_origin=np.asarray(lay.torque_origin, dtype=np.float64).copy(),
        params=params,
    )
