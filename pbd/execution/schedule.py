r"""From a primitive sequence to a timed plan of controller phases.

Each segment of the demonstration keeps its duration (times ``time_scale``). The transitions
between segments are *centred on the demo's segment boundaries*, so the execution changes
primitive where the human did (this is what the round-trip re-segmentation compares):

* noncontact → contact primitive B (boundary ``b``):
  ``approach`` (current posture → B's pre-grasp posture: the grasp posture with the tips backed
  off ``pregrasp_offset`` along the contact normals), ``contact`` (pre-grasp → grasp posture),
  both before ``b``, then ``ramp`` of the force targets 0 → f_B over ``[b − T_r/2, b + T_r/2]``,
  then ``hold`` until the next transition.
* contact A → noncontact: ``ramp`` f_A → 0 centred on ``b``, ``retract`` to A's pre-grasp
  posture, ``open`` (move to the hand's open posture and stay) when the no-contact segment is
  long enough to come back unhurried, else wait at the pre-grasp posture.
* contact A → contact B on the same contact points: ``ramp`` f_A → f_B (and posture A → B)
  centred on ``b``. On other contact points: a regrasp (ramp down, retract, approach, contact,
  ramp up) centred on ``b``.

Phases that would not fit in the time the neighbouring segments leave are shortened
proportionally (never below 20 % of their nominal length, then they eat into the hold).
Blends use the minimum-jerk profile :func:`pbd.control.ramp.minimum_jerk` (zero rate at the ends).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from pbd.errors import ConfigError
from pbd.execution.timing import TransitionTiming
from pbd.primitives import PrimitiveSequence

if TYPE_CHECKING:
    from pbd.robot import HandModel
    from pbd.targets import ForceTargets

__all__ = [
    "PHASE_KINDS",
    "Phase",
    "Schedule",
    "TransitionTiming",
    "build_schedule",
    "offset_posture",
    "open_posture",
    "segment_bounds",
]

PHASE_KINDS = ("open", "approach", "contact", "ramp", "hold", "retract")
"""Phase kinds, in the order of their integer codes (the ``phase`` channel of an execution log)."""


@dataclass(frozen=True)
class Phase:
    """One controller phase.

    Attributes
    ----------
    kind : str
        One of :data:`PHASE_KINDS`.
    start, end : float
        Execution time [s] (log time base), ``end > start``.
    primitive : int
        Primitive whose targets the phase pursues (the goal's primitive; -1 for none).
    posture_from, posture_to : ndarray (n,)
        Joint postures [rad] (hand ``joint_names`` order) blended over the phase.
    force_from, force_to : ndarray (M, 3)
        Contact force targets [N], object frame, blended over the phase.
    active : ndarray (M,) bool
        Fingertips under force control during the phase.
    points, normals : ndarray (M, 3)
        Contact points [m] and inward unit normals (object frame) of the active contacts.
    wrench : ndarray (6,) or None
        Net object wrench the active contacts apply at the end of the phase (object frame: force
        [N], torque about the object origin [N m]); None when the forces ramp to zero or none act.
    """

    kind: str
    start: float
    end: float
    primitive: int
    posture_from: NDArray[np.float64]
    posture_to: NDArray[np.float64]
    force_from: NDArray[np.float64]
    force_to: NDArray[np.float64]
    active: NDArray[np.bool_]
    points: NDArray[np.float64]
    normals: NDArray[np.float64]
    wrench: NDArray[np.float64] | None = None

    @property
    def code(self) -> int:
        """Integer code of the phase's kind (index into :data:`PHASE_KINDS`)."""
        return PHASE_KINDS.index(self.kind)

    @property
    def moves(self) -> bool:
        """Whether the posture changes during the phase."""
        return bool(np.any(self.posture_from != self.posture_to))

    @property
    def ramps(self) -> bool:
        """Whether the force targets change during the phase."""
        return bool(np.any(self.force_from != self.force_to))


@dataclass
class Schedule:
    """Timed phases covering ``[0, duration]`` of execution time.

    Attributes
    ----------
    phases : list of Phase
        Consecutive, covering ``[0, duration]``.
    duration : float
        Execution length [s].
    time_scale : float
        Execution time per demo time.
    demo_start : float
        Demo time [s] of execution time 0: ``t_demo = demo_start + t_exec / time_scale``.
    segment_primitive : ndarray (S,) int, segment_start, segment_end : ndarray (S,) [s]
        The demo's segments on the execution time base (half-open ``[start, end)``).
    initial_posture : ndarray (n,)
    """

    phases: list[Phase]
    duration: float
    time_scale: float
    demo_start: float
    segment_primitive: NDArray[np.int64]
    segment_start: NDArray[np.float64]
    segment_end: NDArray[np.float64]
    initial_posture: NDArray[np.float64]
    transitions: list[dict[str, Any]] = field(default_factory=list)

    def primitive_at(self, t: NDArray[np.float64]) -> NDArray[np.int64]:
        """The demo's primitive id (T,) at execution times ``t`` (T,) [s]."""
        idx = np.searchsorted(self.segment_end[:-1], np.asarray(t, dtype=np.float64), side="right")
        return self.segment_primitive[idx]

    def to_dict(self) -> dict[str, Any]:
        """JSON-able summary (kept in the execution log's meta)."""
        return {
            "duration": self.duration,
            "time_scale": self.time_scale,
            "demo_start": self.demo_start,
            "phases": [{"kind": p.kind, "start": p.start, "end": p.end, "primitive": p.primitive} for p in self.phases],
            "segments": [
                {"primitive": int(pid), "start": float(s), "end": float(e)}
                for pid, s, e in zip(self.segment_primitive, self.segment_start, self.segment_end, strict=True)
            ],
            "transitions": self.transitions,
        }


# ---------------------------------------------------------------------------------------- helpers
def segment_bounds(sequence: PrimitiveSequence) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Half-open demo-time spans ``[start_i, end_i)`` (S,) of the segments, touching each other.

    Neighbouring segments meet half-way between one's last frame and the next one's first (the
    rule of :meth:`PrimitiveSequence.frame_labels`); the last one ends one frame period after
    its last frame.
    """
    segs = sequence.segments
    if not segs:
        raise ConfigError("primitive sequence has no segments: nothing to execute")
    starts = np.array([s.start for s in segs], dtype=np.float64)
    ends = np.array([s.end for s in segs], dtype=np.float64)
    period = 1.0 / sequence.rate if np.isfinite(sequence.rate) and sequence.rate > 0 else 0.0
    if not period and len(segs) > 1:
        period = float(np.median(starts[1:] - ends[:-1]))
    mids = 0.5 * (ends[:-1] + starts[1:])
    lo = np.concatenate(([starts[0]], mids))
    hi = np.concatenate((mids, [ends[-1] + period]))
    return lo, hi


def offset_posture(
    hand: HandModel,
    q: NDArray[np.float64],
    offsets: NDArray[np.float64],
    active: NDArray[np.bool_],
    *,
    iterations: int = 8,
    damping: float = 1e-3,
) -> NDArray[np.float64]:
    """Joint angles (n,) moving the active fingertip centres by ``offsets`` (M, 3) [m] (world) from ``q``.

    Damped least squares on the hand's Pinocchio model; inactive fingertips are held where they
    are. The result is clipped to the joint limits.
    """
    q = np.array(q, dtype=np.float64)
    target = hand.fingertip_positions(q) + np.where(np.asarray(active)[:, None], offsets, 0.0)
    n = q.shape[0]
    for _ in range(iterations):
        err = (target - hand.fingertip_positions(q)).reshape(-1)
        if np.max(np.abs(err)) < 1e-5:
            break
        jac = hand.contact_jacobians(q).reshape(-1, n)
        dq = jac.T @ np.linalg.solve(jac @ jac.T + damping**2 * np.eye(jac.shape[0]), err)
        q = np.clip(q + dq, hand.lower, hand.upper)
    return q


def _rotation(quat_wxyz: NDArray[np.float64]) -> NDArray[np.float64]:
    w, x, y, z = np.asarray(quat_wxyz, dtype=np.float64) / np.linalg.norm(quat_wxyz)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


@dataclass(frozen=True)
class _Goal:
    """What a primitive asks of the hand (object frame)."""

    primitive: int
    contact: bool
    posture: NDArray[np.float64]
    pregrasp: NDArray[np.float64]
    squeeze: NDArray[np.float64]
    forces: NDArray[np.float64]
    active: NDArray[np.bool_]
    points: NDArray[np.float64]
    normals: NDArray[np.float64]
    wrench: NDArray[np.float64] | None = None


def _goal(
    pid: int,
    kind: str,
    targets: ForceTargets,
    hand: HandModel,
    open_q: NDArray[np.float64],
    rot: NDArray[np.float64],
    timing: TransitionTiming,
) -> _Goal:
    m = hand.n_fingers
    zeros = np.zeros((m, 3))
    none = np.zeros(m, dtype=bool)
    if kind == "noncontact":
        return _Goal(pid, False, open_q, open_q, open_q, zeros, none, zeros, zeros)
    try:
        pt = targets.for_primitive(pid)
    except Exception as exc:  # the targets module raises its own PbdError; keep its message
        raise ConfigError(f"force targets have no entry for primitive {pid} ({exc})") from exc
    active = np.asarray(pt.active, dtype=bool).reshape(m)
    if pt.posture is None or not active.any():
        return _Goal(pid, False, open_q, open_q, open_q, zeros, none, zeros, zeros)
    posture = np.clip(np.asarray(pt.posture, dtype=np.float64), hand.lower, hand.upper)
    normals = np.asarray(pt.normals, dtype=np.float64).reshape(m, 3)
    points = np.asarray(pt.points, dtype=np.float64).reshape(m, 3)
    forces = np.where(active[:, None], np.asarray(pt.forces, dtype=np.float64).reshape(m, 3), 0.0)
    normals_world = normals @ rot.T
    pregrasp = offset_posture(hand, posture, -timing.pregrasp_offset * normals_world, active)
    squeeze = offset_posture(hand, posture, timing.squeeze * normals_world, active)
    wrench = getattr(pt, "wrench", None)
    wrench = None if wrench is None else np.asarray(wrench, dtype=np.float64).reshape(6)
    return _Goal(pid, True, posture, pregrasp, squeeze, forces, active, points, normals, wrench)


def _same_grasp(a: _Goal, b: _Goal) -> bool:
    return bool(
        np.array_equal(a.active, b.active) and np.all(np.linalg.norm(a.points - b.points, axis=1)[a.active] < 1e-3)
    )


# ---------------------------------------------------------------------------------------- schedule
_Step = tuple[str, float, _Goal | None, _Goal]
"""One step of a transition: kind, nominal duration [s] (times ``time_scale``), goal it leaves, goal it reaches."""

_Plan = tuple[list[_Step], float]
"""A transition's steps and the offset [s] of its centre (the middle of the force ramp that carries the
primitive change) from the transition's start."""

_Timed = tuple[str, float, float, _Goal | None, _Goal]
"""A placed transition step: kind, start [s], end [s] (execution time), goal it leaves, goal it reaches."""


def build_schedule(
    sequence: PrimitiveSequence,
    targets: ForceTargets,
    hand: HandModel,
    *,
    object_pose: NDArray[np.float64] | None = None,
    time_scale: float = 1.0,
    timing: TransitionTiming | Mapping[str, float] | None = None,
    initial_posture: NDArray[np.float64] | None = None,
) -> Schedule:
    """Plan the execution of ``sequence`` with ``targets`` (``pbd.targets.ForceTargets``) on ``hand``.

    Parameters
    ----------
    sequence : PrimitiveSequence
        Segments (demo times) and primitives.
    targets : ForceTargets
        ``targets.for_primitive(pid)`` gives ``posture``, ``active``, ``forces``, ``points``, ``normals``.
    hand : HandModel
        The robot hand (kinematics for the pre-grasp postures).
    object_pose : ndarray (7,), optional
        Object position [m] and quaternion (w, x, y, z) in the world at the start (to put the
        pre-grasp offsets in the world frame); default identity.
    time_scale : float
        Execution time per demo time (> 0); 2 runs twice as slowly.
    timing : TransitionTiming or mapping, optional
        Phase durations (a mapping of its fields is validated by
        :meth:`TransitionTiming.from_mapping`); default :class:`TransitionTiming`'s.
    initial_posture : ndarray (n,), optional
        Default: the hand's "open" posture (zeros within the limits if it has none).

    Returns
    -------
    Schedule
        Phases covering the segments' span on the execution time base.
    """
    if not (np.isfinite(time_scale) and time_scale > 0):
        raise ConfigError(f"time_scale must be a positive number, got {time_scale!r}")
    timing = TransitionTiming.of(timing, where="timing")
    pose = np.array([0, 0, 0, 1, 0, 0, 0], dtype=np.float64) if object_pose is None else np.asarray(object_pose)
    rot = _rotation(pose[3:7])
    open_q = open_posture(hand)
    q0 = open_q if initial_posture is None else np.asarray(initial_posture, dtype=np.float64)

    lo, hi = segment_bounds(sequence)
    demo_start = float(lo[0])
    s_lo = (lo - demo_start) * time_scale
    s_hi = (hi - demo_start) * time_scale
    duration = float(s_hi[-1])
    goals = _segment_goals(sequence, targets, hand, open_q, rot, timing)
    plans = _plan_transitions(goals, s_hi - s_lo, timing, time_scale)
    timed, transitions = _place_transitions(plans, goals, s_lo, s_hi - s_lo)
    return Schedule(
        phases=_materialise(timed, q0, open_q, duration, hand.n_fingers),
        duration=duration,
        time_scale=float(time_scale),
        demo_start=demo_start,
        segment_primitive=np.array([s.primitive for s in sequence.segments], dtype=np.int64),
        segment_start=s_lo,
        segment_end=s_hi,
        initial_posture=q0.copy(),
        transitions=transitions,
    )


def open_posture(hand: HandModel) -> NDArray[np.float64]:
    """The hand's "open" posture (n,) [rad]; zeros within the joint limits if it has none."""
    if "open" in getattr(hand, "postures", {}):
        return np.asarray(hand.postures["open"], dtype=np.float64)
    return np.clip(np.zeros(hand.n_joints), hand.lower, hand.upper)


def _segment_goals(
    sequence: PrimitiveSequence,
    targets: ForceTargets,
    hand: HandModel,
    open_q: NDArray[np.float64],
    rot: NDArray[np.float64],
    timing: TransitionTiming,
) -> list[_Goal]:
    """The goal of each segment's primitive, in segment order (one :class:`_Goal` per primitive)."""
    kinds = {p.id: p.kind for p in sequence.primitives}
    cache: dict[int, _Goal] = {}
    goals: list[_Goal] = []
    for seg in sequence.segments:
        if seg.primitive not in cache:
            cache[seg.primitive] = _goal(seg.primitive, kinds[seg.primitive], targets, hand, open_q, rot, timing)
        goals.append(cache[seg.primitive])
    return goals


def _plan_transitions(
    goals: list[_Goal], seg_len: NDArray[np.float64], timing: TransitionTiming, time_scale: float
) -> list[_Plan]:
    """The transition into each segment (the first one's lead-in starts at t = 0: centre 0)."""
    durations = {k: getattr(timing, k) * time_scale for k in ("approach", "contact", "ramp", "retract")}
    min_open = timing.min_open * time_scale
    plans: list[_Plan] = [(_transition_steps(None, goals[0], durations, min_open)[0], 0.0)]
    for i in range(1, len(goals)):
        plans.append(_transition_steps(goals[i - 1], goals[i], durations, min_open, room=float(seg_len[i])))
    return plans


def _transition_steps(
    a: _Goal | None, b: _Goal, durations: dict[str, float], min_open: float, room: float = np.inf
) -> _Plan:
    """Steps from goal ``a`` to goal ``b`` and the offset of their centre; ``room`` [s]: the next segment's length.

    ``durations`` are the nominal phase durations and ``min_open`` [s] the time the hand must be
    able to stay open, all times ``time_scale``.
    """
    T = durations
    if a is None or not a.contact:  # enter: approach, contact, force ramp
        if not b.contact:
            return [], 0.0
        steps = [("approach", T["approach"], a, b), ("contact", T["contact"], a, b), ("ramp", T["ramp"], a, b)]
        return steps, T["approach"] + T["contact"] + 0.5 * T["ramp"]
    if not b.contact:  # release: ramp down, retract, open
        steps = [("ramp", T["ramp"], a, b), ("retract", T["retract"], a, b)]
        # open the hand only if the no-contact segment leaves time to come back unhurried
        back = T["approach"] + T["contact"] + T["ramp"]
        if room >= 0.5 * T["ramp"] + T["retract"] + 2 * T["approach"] + back + min_open:
            steps.append(("open", T["approach"], a, b))
        return steps, 0.5 * T["ramp"]
    if _same_grasp(a, b):  # same contacts: one force ramp
        return [("ramp", T["ramp"], a, b)], 0.5 * T["ramp"]
    steps = [  # regrasp
        ("ramp", T["ramp"], a, b),
        ("retract", T["retract"], a, b),
        ("approach", T["approach"], a, b),
        ("contact", T["contact"], a, b),
        ("ramp", T["ramp"], a, b),
    ]
    total = sum(s[1] for s in steps)
    return steps, 0.5 * total


def _place_transitions(
    plans: list[_Plan], goals: list[_Goal], s_lo: NDArray[np.float64], seg_len: NDArray[np.float64]
) -> tuple[list[_Timed], list[dict[str, Any]]]:
    """Put each transition on the execution time base, centred on its segment boundary where it fits.

    Returns the placed steps and one summary per transition (for :meth:`Schedule.to_dict`).
    """
    timed: list[_Timed] = []
    transitions: list[dict[str, Any]] = []
    cursor = 0.0
    for i, (steps, centre) in enumerate(plans):
        if not steps:
            continue
        total = sum(s[1] for s in steps)
        boundary = float(s_lo[i])
        start, scale = _transition_span(i, len(goals), total, centre, boundary, cursor, seg_len)
        t = start
        for kind, dur, a, b in steps:
            d = dur * scale
            timed.append((kind, t, t + d, a, b))
            t += d
        transitions.append(
            {
                "segment": i,
                "boundary": boundary,
                "start": start,
                "end": t,
                "scale": scale,
                "from": None if i == 0 else int(goals[i - 1].primitive),
                "to": int(goals[i].primitive),
            }
        )
        cursor = t
    return timed, transitions


def _transition_span(
    i: int,
    n_segments: int,
    total: float,
    centre: float,
    boundary: float,
    cursor: float,
    seg_len: NDArray[np.float64],
) -> tuple[float, float]:
    """Start [s] and duration scale of the transition into segment ``i`` (``total`` [s] long, nominal).

    The room a transition may use: the first segment's lead-in 80 % of it; later ones, before the
    boundary, what the previous transition left of the previous segment (80 % of it unless that was
    the first), after it half of the segment (80 % for the last). Phases that do not fit are
    shortened proportionally, never below 20 %; never before ``cursor`` (the previous transition's end).
    """
    if i == 0:
        after_room = 0.8 * seg_len[0]
        return 0.0, (min(1.0, after_room / total) if total > 0 else 1.0)
    before_room = max(boundary - cursor, 0.0) * (1.0 if i - 1 == 0 else 0.8)
    after_room = 0.5 * seg_len[i] if i < n_segments - 1 else 0.8 * seg_len[i]
    need_before, need_after = centre, total - centre
    scale = 1.0
    if need_before > before_room:
        scale = min(scale, before_room / need_before)
    if need_after > after_room:
        scale = min(scale, after_room / need_after)
    scale = max(scale, 0.2)
    return max(boundary - centre * scale, cursor), scale


class _PhaseWriter:
    """Turns placed transition steps into :class:`Phase` objects, carrying the posture and force reached."""

    def __init__(self, q0: NDArray[np.float64], n_tips: int) -> None:
        self.phases: list[Phase] = []
        self.n_tips = n_tips
        self.zeros = np.zeros((n_tips, 3))
        self.posture = q0.copy()
        self.force = self.zeros.copy()

    def emit(
        self,
        kind: str,
        start: float,
        end: float,
        goal: _Goal | None,
        q_to: NDArray[np.float64],
        f_to: NDArray[np.float64],
        ctl: _Goal | None,
    ) -> None:
        """Append a phase from the current posture and force to ``q_to``, ``f_to`` (none if it has no length).

        ``goal`` gives the phase's primitive, ``ctl`` the contacts under force control (None: none).
        """
        if end - start <= 1e-9:
            self.posture, self.force = q_to.copy(), f_to.copy()
            return
        act = ctl.active if ctl is not None and ctl.contact else np.zeros(self.n_tips, dtype=bool)
        pts = ctl.points if ctl is not None else self.zeros
        nrm = ctl.normals if ctl is not None else self.zeros
        wrench = ctl.wrench if ctl is not None and ctl.contact and np.any(f_to != 0) else None
        self.phases.append(
            Phase(
                kind,
                start,
                end,
                -1 if goal is None else goal.primitive,
                self.posture.copy(),
                q_to.copy(),
                self.force.copy(),
                f_to.copy(),
                act.copy(),
                pts.copy(),
                nrm.copy(),
                None if wrench is None else wrench.copy(),
            )
        )
        self.posture, self.force = q_to.copy(), f_to.copy()

    def hold(self, start: float, end: float, current: _Goal | None) -> None:
        """Stay at the posture and force reached: ``hold`` in a grasp, ``open`` outside one."""
        kind = "hold" if current is not None and current.contact else "open"
        self.emit(kind, start, end, current, self.posture, self.force, current)

    def step(self, timed: _Timed, current: _Goal | None, open_q: NDArray[np.float64]) -> _Goal | None:
        """Emit one placed transition step; returns the goal whose grasp (or open hand) holds after it."""
        kind, start, end, a, b = timed
        zeros = self.zeros
        if kind == "approach":
            self.emit(kind, start, end, b, b.pregrasp, zeros, None)
        elif kind == "contact":
            self.emit(kind, start, end, b, b.squeeze, zeros, None)
        elif kind == "ramp":
            if a is not None and a.contact and (not b.contact or not _same_grasp(a, b)) and current is a:
                self.emit(kind, start, end, a, a.posture, zeros, a)  # ramp down before leaving a's grasp
            else:
                ctl = b if b.contact else a
                self.emit(kind, start, end, b, b.posture if b.contact else self.posture, b.forces, ctl)
                current = b
        elif kind == "retract":
            assert a is not None  # a retract always leaves a grasp (see _transition_steps)
            self.emit(kind, start, end, a, a.pregrasp, zeros, None)
            current = None
        elif kind == "open":
            self.emit(kind, start, end, b, open_q, zeros, None)
            current = b
        return current


def _materialise(
    timed: list[_Timed], q0: NDArray[np.float64], open_q: NDArray[np.float64], duration: float, n_tips: int
) -> list[Phase]:
    """The phases (consecutive, covering ``[0, duration]``): placed steps with holds between them."""
    writer = _PhaseWriter(q0, n_tips)
    current: _Goal | None = None
    t = 0.0
    for step in timed:
        start, end = step[1], step[2]
        if start > t + 1e-9:
            writer.hold(t, start, current)
        current = writer.step(step, current, open_q)
        t = end
    if duration > t + 1e-9:
        writer.hold(t, duration, current)
    if not writer.phases:
        writer.emit("open", 0.0, duration, None, writer.posture, writer.force, None)
    return writer.phases


def phase_codes(schedule: Schedule, t: Sequence[float] | NDArray[np.float64]) -> NDArray[np.int8]:
    """Phase code (T,) (index into :data:`PHASE_KINDS`) at execution times ``t``."""
    ends = np.array([p.end for p in schedule.phases[:-1]])
    idx = np.searchsorted(ends, np.asarray(t, dtype=np.float64), side="right")
    codes = np.array([p.code for p in schedule.phases], dtype=np.int8)
    return codes[idx]
