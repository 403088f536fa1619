"""Contact selection: which pad each robot fingertip presses, chosen so the CFI targets are reachable.

The CFI does not constrain where the robot touches the object (Matsuo 2009, Sec. II-B), but the
reachable CFI does depend on it: the torque singular values σ_t come from the contacts' lever
arms (their heights along the prism axis), the force ones from the directions of the faces. So
the contact points are chosen by a local search over pad assignments (:func:`select_contacts`):

* start from the robot's default assignment (``pbd.robot.grasp_posture.default_prism_contacts``:
  the robot config's ``[grasp] default_contacts``; see :func:`default_contact_set`);
* a move sends one fingertip to a neighbouring pad (next pad on the same face, or the pad at the
  same height on an adjacent face), or, with ``min_active``, lifts one off the object while
  enough stay in contact; assignments stay within ``max_steps`` moves of the default per
  fingertip, use distinct pads, and only pads the fingertip can reach on its own (``pad_reachable``:
  fingertip inverse kinematics);
* each assignment is scored by the relative CFI error :func:`pbd.targets.match_cfi` reaches on it
  (few starts during the search); steepest descent, moving to the best-scoring move whose whole
  grasp is reachable (``reachable``: :func:`pbd.robot.grasp_posture`, IK verified in MuJoCo),
  until no move improves or the error is below ``tolerance``;
* the final assignment is matched again with all starts.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pbd.errors import InfeasibleTargetError, LayoutError
from pbd.sensing.layout import SensorLayout
from pbd.targets.cfi_matching import CfiMatch, TargetsInputError, match_cfi

if TYPE_CHECKING:
    from pbd.robot.grasp_posture import ContactSpec
    from pbd.robot.hand_model import HandModel

__all__ = [
    "ContactSet",
    "Selection",
    "contact_specs",
    "default_contact_set",
    "joint_torques",
    "object_pose",
    "pad_neighbours",
    "robot_reachability",
    "robot_torque_bounds",
    "select_contacts",
]


@dataclass(frozen=True, eq=False)
class ContactSet:
    """M robot contacts on the object, object frame.

    Attributes
    ----------
    fingertips : tuple of str, (M,)
        Fingertip frame names, hand order.
    sensors : tuple of (str or None), (M,)
        Pad each fingertip presses, or would press if lifted (None: a point not on a pad).
    points : ndarray (M, 3) [m]
        Contact points on the object surface.
    normals : ndarray (M, 3)
        Unit INWARD normals (direction of a pushing finger's force).
    active : tuple of bool, (M,)
        Fingertips in contact (default all); a lifted fingertip applies no force.
    """

    fingertips: tuple[str, ...]
    sensors: tuple[str | None, ...]
    points: NDArray[np.float64]
    normals: NDArray[np.float64]
    active: tuple[bool, ...] = ()

    def __post_init__(self) -> None:
        m = len(self.fingertips)
        pts = np.asarray(self.points, dtype=np.float64).reshape(m, 3)
        nrm = np.asarray(self.normals, dtype=np.float64).reshape(m, 3)
        nrm = nrm / np.linalg.norm(nrm, axis=1, keepdims=True)
        object.__setattr__(self, "points", pts)
        object.__setattr__(self, "normals", nrm)
        object.__setattr__(self, "fingertips", tuple(self.fingertips))
        object.__setattr__(self, "sensors", tuple(self.sensors))
        if len(self.sensors) != m:
            raise TargetsInputError(f"ContactSet: {len(self.sensors)} sensors for {m} fingertips")
        active = tuple(bool(a) for a in self.active) if len(self.active) else (True,) * m
        if len(active) != m:
            raise TargetsInputError(f"ContactSet: {len(active)} active flags for {m} fingertips")
        object.__setattr__(self, "active", active)

    @property
    def n_contacts(self) -> int:
        """Number of fingertips M."""
        return len(self.fingertips)

    @property
    def active_index(self) -> NDArray[np.intp]:
        """Indices of the active fingertips (K,)."""
        return np.flatnonzero(np.array(self.active, dtype=bool))

    @property
    def key(self) -> tuple[str, ...]:
        """Pad of each fingertip, "-" for a lifted one (identifies an assignment)."""
        return tuple(str(s) if a else "-" for s, a in zip(self.sensors, self.active, strict=True))

    def lifted(self, j: int) -> ContactSet:
        """Copy with fingertip ``j`` lifted off the object (inactive)."""
        active = list(self.active)
        active[j] = False
        return ContactSet(self.fingertips, self.sensors, self.points, self.normals, tuple(active))

    @classmethod
    def from_pads(cls, layout: SensorLayout, fingertips: Sequence[str], pads: Sequence[str]) -> ContactSet:
        """Fingertip j presses the centre of pad ``pads[j]`` (point = pad centre, normal = −outward)."""
        if len(pads) != len(fingertips):
            raise LayoutError(f"{len(pads)} pads given for {len(fingertips)} fingertips {list(fingertips)}")
        idx = [layout.index(p) for p in pads]
        return cls(tuple(fingertips), tuple(pads), layout.positions[idx].copy(), -layout.normals[idx])

    def with_pad(self, layout: SensorLayout, j: int, pad: str) -> ContactSet:
        """Copy with fingertip ``j`` moved to ``pad`` (activity kept)."""
        pads = list(self.sensors)
        pads[j] = pad
        moved = ContactSet.from_pads(layout, self.fingertips, [str(p) for p in pads])
        return ContactSet(moved.fingertips, moved.sensors, moved.points, moved.normals, self.active)


@dataclass
class Selection:
    """Result of :func:`select_contacts`.

    Attributes
    ----------
    contacts : ContactSet
    match : CfiMatch
        The matching on the active ``contacts`` (final, with all starts; forces (K, 3) of the K
        active fingertips, in ``contacts.active_index`` order).
    posture : ndarray (n,) or None
        What ``reachable`` returned for ``contacts`` (None without a callback).
    evaluated : int
        Assignments scored.
    history : list of (tuple of str, float)
        Every assignment scored and its score (see ``tolerance``), in order.
    """

    contacts: ContactSet
    match: CfiMatch
    posture: NDArray[np.float64] | None
    evaluated: int
    history: list[tuple[tuple[str, ...], float]] = field(default_factory=list)


def pad_neighbours(layout: SensorLayout, factor: float = 1.2) -> dict[str, tuple[str, ...]]:
    """Pads whose centres are within ``factor`` × the median nearest-pad distance of each pad.

    On the Matsuo prism: the next pads on the same face (20.8 mm) and the pads at the same height
    on the two adjacent faces (21.7 mm); diagonal pads (30 mm) are not neighbours.
    """
    pos = layout.positions
    d = np.linalg.norm(pos[:, None, :] - pos[None, :, :], axis=-1)
    np.fill_diagonal(d, np.inf)
    radius = factor * float(np.median(d.min(axis=1)))
    return {nm: tuple(layout.names[k] for k in np.flatnonzero(d[i] <= radius)) for i, nm in enumerate(layout.names)}


def object_pose(hand: HandModel, layout: SensorLayout | None = None) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Object frame in the world from the robot config's scene: position (3,) [m], rotation (3, 3).

    URDF roll-pitch-yaw (``R = Rz(yaw) Ry(pitch) Rx(roll)``), as the scene builds it. With
    ``layout``: the pose of that layout's frame in the scene (:func:`pbd.robot.scene.layout_pose`:
    another object's own centre and axis where the reference prism's are).
    """
    if layout is not None:
        from pbd.robot.scene import layout_pose

        return layout_pose(hand, layout)
    import pinocchio as pin

    cfg = hand.config
    return np.asarray(cfg.object_pos, dtype=np.float64).copy(), np.asarray(pin.rpy.rpyToMatrix(cfg.object_rpy))


def default_contact_set(hand: HandModel, layout: SensorLayout) -> ContactSet:
    """The robot's default assignment of fingertips (hand order) to pads of the object ``layout``.

    From :func:`pbd.robot.grasp_posture.default_prism_contacts` (the robot config's ``[grasp]
    default_contacts``, else the pads nearest to the ``pre_grasp`` fingertips, facing them).
    """
    from pbd.robot.grasp_posture import default_prism_contacts

    specs = {c.finger: c.pad for c in default_prism_contacts(hand, layout)}
    missing = [f for f in hand.fingers if f not in specs]
    if missing:
        raise LayoutError(
            f"robot {hand.name!r}: the default contact set {specs} has no pad for fingers {missing}; "
            f"give every finger of {list(hand.fingers)} a pad in [grasp] default_contacts"
        )
    return ContactSet.from_pads(layout, tuple(hand.fingertips), [specs[f] for f in hand.fingers])


def contact_specs(hand: HandModel, contacts: ContactSet) -> list[ContactSpec]:
    """``pbd.robot`` ContactSpec list (finger name, pad) of the active contacts of a set on pads."""
    from pbd.robot.grasp_posture import ContactSpec

    names = dict(zip(hand.fingertips, hand.fingers, strict=True))
    return [
        ContactSpec(names[t], str(p))
        for t, p, a in zip(contacts.fingertips, contacts.sensors, contacts.active, strict=True)
        if a
    ]


def robot_reachability(
    hand: HandModel, layout: SensorLayout
) -> tuple[Callable[[ContactSet], NDArray[np.float64] | None], Callable[[int, str], bool]]:
    """The two reachability tests of :func:`select_contacts` for a ``pbd.robot`` hand.

    Returns
    -------
    reachable : callable
        ``contacts -> posture (n,) or None``: :func:`pbd.robot.grasp_posture.grasp_posture`
        (IK for all fingertips at once, verified in MuJoCo: tips on their pads, no other contact).
    pad_reachable : callable
        ``(j, pad) -> bool``: fingertip j's IK alone reaches the tip-centre target of ``pad``
        (Pinocchio only, milliseconds).
    """
    from pbd.robot.grasp_posture import ContactSpec, contact_targets, grasp_posture, solve_fingertip_ik

    rest = (
        hand.posture("pre_grasp")
        if "pre_grasp" in hand.postures
        else np.clip(np.zeros(hand.n_joints), hand.lower, hand.upper)
    )

    def reachable(contacts: ContactSet) -> NDArray[np.float64] | None:
        try:
            return np.asarray(grasp_posture(hand, layout, contact_specs(hand, contacts)), dtype=np.float64)
        except InfeasibleTargetError:
            return None

    def pad_reachable(j: int, pad: str) -> bool:
        fingers, _, _, centres = contact_targets(hand, layout, [ContactSpec(hand.fingers[j], pad)])
        _, err = solve_fingertip_ik(hand, fingers, centres, rest, q_rest=rest, max_iter=100)
        return err < 1e-5

    return reachable, pad_reachable


def joint_torques(
    hand: HandModel,
    posture: ArrayLike,
    points: ArrayLike,
    forces: ArrayLike,
    active: ArrayLike | None = None,
    layout: SensorLayout | None = None,
) -> NDArray[np.float64]:
    """Joint torques (n,) [N m] holding ``posture`` while the tips apply ``forces`` at ``points``.

    ``τ = g(q) + Σ_j J_j(q)ᵀ R f_j`` with the contact-point Jacobians of ``hand`` (points and
    forces (M, 3) in the object frame, R the object's orientation in the robot config's scene);
    inactive tips (``active`` False) contribute nothing. With ``layout``, the object frame is that
    layout's pose in the scene (:func:`object_pose`), as the scene places it.
    """
    q = np.asarray(posture, dtype=np.float64)
    pos, rot = object_pose(hand, layout)
    pts = np.asarray(points, dtype=np.float64) @ rot.T + pos
    f = np.asarray(forces, dtype=np.float64) @ rot.T
    if active is not None:
        f = np.where(np.asarray(active, dtype=bool)[:, None], f, 0.0)
    jac = hand.contact_jacobians(q, pts)
    return np.asarray(hand.gravity(q) + np.einsum("mkn,mk->n", jac, f), dtype=np.float64)


def _within(bounds: tuple[NDArray[np.float64], ...], forces: NDArray[np.float64], tol: float = 1e-6) -> bool:
    """Stacked ``forces`` (K, 3) satisfy ``lower ≤ A f ≤ upper`` (within ``tol``)."""
    a, lo, hi = bounds
    val = a @ np.asarray(forces, dtype=np.float64).reshape(-1)
    return bool(np.all(val >= lo - tol) and np.all(val <= hi + tol))


def robot_torque_bounds(
    hand: HandModel, layout: SensorLayout, share: float
) -> Callable[[ContactSet], tuple[NDArray[np.float64], ...] | None]:
    """Joint torque limits as linear force bounds, for :func:`select_contacts` (``force_bounds``).

    For a contact set, each active fingertip's joints are solved by fingertip inverse kinematics
    from the ``pre_grasp`` posture (Pinocchio only, as ``pad_reachable``; fingers are independent
    chains), and the static torques ``g(q) + Σ_j J_j(q)ᵀ R f_j`` are bounded by ``share`` × the
    torque limits: ``A = [J_jᵀ R]``, ``lower = −share τ_max − g``, ``upper = share τ_max − g``
    (object-frame forces (K, 3) stacked). None when a fingertip's IK fails (the search's
    reachability test rejects such sets anyway). The posture :func:`pbd.robot.grasp_posture`
    finally returns may be another IK solution: ``make_targets`` checks the torques there again.
    """
    from pbd.robot.grasp_posture import ContactSpec, contact_targets, solve_fingertip_ik

    rest = (
        hand.posture("pre_grasp")
        if "pre_grasp" in hand.postures
        else np.clip(np.zeros(hand.n_joints), hand.lower, hand.upper)
    )
    pos, rot = object_pose(hand, layout)
    lim = share * np.asarray(hand.torque_limit, dtype=np.float64) * np.ones(hand.n_joints)
    solved: dict[tuple[int, str], NDArray[np.float64] | None] = {}

    def finger_q(j: int, pad: str) -> NDArray[np.float64] | None:
        if (j, pad) not in solved:
            fingers, _, _, centres = contact_targets(hand, layout, [ContactSpec(hand.fingers[j], pad)])
            q, err = solve_fingertip_ik(hand, fingers, centres, rest, q_rest=rest)
            solved[(j, pad)] = q if err < 1e-5 else None
        return solved[(j, pad)]

    def bounds(cs: ContactSet) -> tuple[NDArray[np.float64], ...] | None:
        act = cs.active_index
        q = rest.copy()
        for j in act:
            qj = finger_q(int(j), str(cs.sensors[j]))
            if qj is None:
                return None
            cols = hand.finger_joints[int(j)]
            q[cols] = qj[cols]
        jac = hand.contact_jacobians(q, cs.points @ rot.T + pos)[act]  # (K, 3, n)
        a = np.concatenate([jac[k].T @ rot for k in range(len(act))], axis=1)  # (n, 3K)
        g = np.asarray(hand.gravity(q), dtype=np.float64)
        return a, -lim - g, lim - g

    return bounds


def _steps_from(neighbours: dict[str, tuple[str, ...]], start: str, max_steps: int) -> dict[str, int]:
    dist = {start: 0}
    frontier = [start]
    for step in range(1, max_steps + 1):
        nxt = []
        for pad in frontier:
            for nb in neighbours[pad]:
                if nb not in dist:
                    dist[nb] = step
                    nxt.append(nb)
        frontier = nxt
    return dist


class _ContactSearch:
    """One search's scoring of assignments, with its caches (scores, postures, single-pad reachability).

    Parameters are those of :func:`select_contacts`; ``history`` lists every assignment scored.
    """

    def __init__(
        self,
        layout: SensorLayout,
        force_moment: ArrayLike,
        torque_moment: ArrayLike,
        *,
        mu: float,
        wrench: ArrayLike,
        search_starts: int,
        reachable: Callable[[ContactSet], NDArray[np.float64] | None] | None,
        pad_reachable: Callable[[int, str], bool] | None,
        force_bounds: Callable[[ContactSet], tuple[NDArray[np.float64], ...] | None] | None,
        match_kwargs: dict[str, Any],
    ) -> None:
        self.layout = layout
        self.force_moment, self.torque_moment = force_moment, torque_moment
        self.mu, self.wrench = mu, wrench
        self.reachable, self.pad_reachable, self.force_bounds = reachable, pad_reachable, force_bounds
        self.match_kwargs = match_kwargs
        self.search_kwargs = dict(match_kwargs)
        self.search_kwargs["n_starts"] = search_starts
        self.beta = float(match_kwargs.get("normal_weight", 0.0))
        self.cache: dict[tuple[str, ...], float] = {}
        self.postures: dict[tuple[str, ...], NDArray[np.float64] | None] = {}
        self.pad_ok: dict[tuple[int, str], bool] = {}
        self.history: list[tuple[tuple[str, ...], float]] = []

    def matched(self, cs: ContactSet, kwargs: dict[str, Any], bounded: bool = True) -> CfiMatch:
        """CFI match on the active contacts of ``cs``; within ``force_bounds`` when ``bounded``."""
        act = cs.active_index

        def run(**extra: Any) -> CfiMatch:
            return match_cfi(
                cs.points[act],
                cs.normals[act],
                self.force_moment,
                self.torque_moment,
                mu=self.mu,
                lam=1.0 / self.layout.radius,
                wrench=self.wrench,
                origin=self.layout.torque_origin,
                **kwargs,
                **extra,
            )

        res = run()
        bounds = None if (self.force_bounds is None or not bounded) else self.force_bounds(cs)
        if bounds is not None and not _within(bounds, res.forces):
            res = run(linear_bounds=bounds)
            if not _within(bounds, res.forces):  # no start reached forces within the bounds
                raise InfeasibleTargetError(f"contacts {cs.key}: no CFI match within the force bounds")
        return res

    def score(self, cs: ContactSet) -> float:
        """Relative CFI error + β × that of the normal parts (search starts; inf: infeasible), cached."""
        key = cs.key
        if key not in self.cache:
            try:
                res = self.matched(cs, self.search_kwargs)
                self.cache[key] = res.rel_error + self.beta * res.rel_error_normal
            except InfeasibleTargetError:
                self.cache[key] = math.inf
            self.history.append((key, self.cache[key]))
        return self.cache[key]

    def posture_of(self, cs: ContactSet) -> tuple[bool, NDArray[np.float64] | None]:
        """Whether the hand reaches ``cs`` and the posture that does (None without ``reachable``), cached."""
        if self.reachable is None:
            return True, None
        key = cs.key
        if key not in self.postures:
            self.postures[key] = self.reachable(cs)
        return self.postures[key] is not None, self.postures[key]

    def pad_allowed(self, j: int, pad: str) -> bool:
        """Fingertip ``j`` alone reaches ``pad`` (always without ``pad_reachable``), cached."""
        if self.pad_reachable is None:
            return True
        if (j, pad) not in self.pad_ok:
            self.pad_ok[(j, pad)] = bool(self.pad_reachable(j, pad))
        return self.pad_ok[(j, pad)]

    def start_score(self, default: ContactSet) -> float:
        """Score of the default assignment; InfeasibleTargetError if it is unreachable or infeasible."""
        if not self.posture_of(default)[0]:
            raise InfeasibleTargetError(
                f"the default contact set {dict(zip(default.fingertips, default.sensors, strict=True))} is not "
                "reachable by the hand; give a reachable one"
            )
        err = self.score(default)
        feasible = math.isfinite(err)
        if not feasible and self.force_bounds is not None:  # infeasible within the bounds only: search on
            try:
                self.matched(default, self.search_kwargs, bounded=False)
                feasible = True  # any move that scores within the bounds improves on it
            except InfeasibleTargetError:
                pass
        if not feasible:
            raise InfeasibleTargetError(
                f"the contacts {list(default.sensors)} cannot apply wrench "
                f"{np.array2string(np.asarray(self.wrench, dtype=float), precision=4)} within the friction cones "
                f"(mu={self.mu})"
            )
        return err

    def moves(
        self,
        current: ContactSet,
        neighbours: dict[str, tuple[str, ...]],
        allowed: list[dict[str, int]],
        min_active: int | None,
    ) -> list[tuple[float, int, ContactSet]]:
        """Every move from ``current`` (lift one fingertip, or move one to a free neighbouring pad), scored."""
        used = {s for s, a in zip(current.sensors, current.active, strict=True) if a}
        moves: list[tuple[float, int, ContactSet]] = []
        n_active = int(sum(current.active))
        for j, pad in enumerate(current.sensors):
            if not current.active[j]:
                continue
            if min_active is not None and n_active > min_active:
                lifted = current.lifted(j)
                moves.append((self.score(lifted), len(moves), lifted))
            for nb in neighbours[str(pad)]:
                if nb in used or nb not in allowed[j] or not self.pad_allowed(j, nb):
                    continue
                cand = current.with_pad(self.layout, j, nb)
                moves.append((self.score(cand), len(moves), cand))
        return moves

    def best_move(
        self, moves: list[tuple[float, int, ContactSet]], current_err: float
    ) -> tuple[ContactSet, float] | None:
        """The best-scoring reachable move that improves on ``current_err`` (None: a local minimum)."""
        for err, _, cand in sorted(moves, key=lambda item: (item[0], item[1])):
            if err >= current_err:
                return None
            if self.posture_of(cand)[0]:
                return cand, err
        return None


def select_contacts(
    layout: SensorLayout,
    default: ContactSet,
    force_moment: ArrayLike,
    torque_moment: ArrayLike,
    *,
    mu: float,
    wrench: ArrayLike,
    max_steps: int = 3,
    tolerance: float = 0.02,
    search_starts: int = 3,
    max_evaluations: int = 150,
    reachable: Callable[[ContactSet], NDArray[np.float64] | None] | None = None,
    pad_reachable: Callable[[int, str], bool] | None = None,
    min_active: int | None = None,
    force_bounds: Callable[[ContactSet], tuple[NDArray[np.float64], ...] | None] | None = None,
    **match_kwargs: Any,
) -> Selection:
    """Local search over pad assignments for the best reachable CFI match (module docstring).

    Parameters
    ----------
    layout : SensorLayout
        The object's pads (the demonstration's layout: λ = 1/r and torque origin).
    default : ContactSet
        Starting assignment (every fingertip on a pad); must be reachable.
    force_moment, torque_moment : (3, 3) [N²]
        Targets S_f*, S_t*.
    mu : float
        Friction coefficient.
    wrench : (6,)
        Net wrench the task needs, object frame.
    max_steps : int
        How many neighbour moves a fingertip may make from its default pad.
    tolerance : float
        Stop searching once the score is below it. Score = relative CFI error of the forces
        + ``normal_weight`` × relative CFI error of their normal parts (what pads measure).
    search_starts : int
        Starts per scored assignment during the search (the final match uses ``n_starts``).
    max_evaluations : int
        Budget of scored assignments.
    reachable : callable, optional
        ``reachable(contacts) -> posture (n,) or None`` (None: the hand cannot take this grasp),
        called on each assignment before the search moves to it.
    pad_reachable : callable, optional
        ``pad_reachable(j, pad) -> bool``: a cheap test whether fingertip ``j`` alone can reach
        ``pad`` (moves failing it are not scored).
    min_active : int, optional
        Also try lifting fingertips (a move makes one inactive) while at least this many stay in
        contact; None: every fingertip stays on the object.
    force_bounds : callable, optional
        ``force_bounds(contacts) -> (A (r, 3K), lower (r,), upper (r,)) or None``: linear limits on
        the stacked forces of the K active contacts, e.g. the joint torque limits at the posture
        that reaches them (:func:`robot_torque_bounds`). An assignment whose unconstrained match
        violates them is matched again with them as constraints (``match_cfi(linear_bounds=...)``)
        and scored on that, so the search prefers contacts the hand can press hard enough; the
        final match too. None: no limits (matches that satisfy them are unchanged either way).
    **match_kwargs
        Passed to :func:`match_cfi` (``match``, ``cone``, ``f_min``, ``n_starts``, ...).

    Raises
    ------
    InfeasibleTargetError
        The default assignment is unreachable, or cannot apply the wrench in the friction cones.
    """
    if any(s is None for s in default.sensors):
        raise LayoutError(
            f"select_contacts: every fingertip of the default set must be on a pad, got {default.sensors}"
        )
    neighbours = pad_neighbours(layout)
    allowed = [_steps_from(neighbours, str(p), max_steps) for p in default.sensors]
    search = _ContactSearch(
        layout,
        force_moment,
        torque_moment,
        mu=mu,
        wrench=wrench,
        search_starts=search_starts,
        reachable=reachable,
        pad_reachable=pad_reachable,
        force_bounds=force_bounds,
        match_kwargs=match_kwargs,
    )
    current, current_err = default, search.start_score(default)
    while current_err > tolerance and len(search.cache) < max_evaluations:
        step = search.best_move(search.moves(current, neighbours, allowed, min_active), current_err)
        if step is None:
            break
        current, current_err = step
    try:
        final = search.matched(current, match_kwargs)
    except InfeasibleTargetError:  # not within the bounds with all starts: the caller checks again
        final = search.matched(current, match_kwargs, bounded=False)
    return Selection(current, final, search.posture_of(current)[1], len(search.cache), search.history)
