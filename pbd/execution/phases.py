r"""The schedule's phases driven on the controller during the loop: enter, hold, retarget, release.

:class:`PhaseDriver` is the executor's view of the :class:`~pbd.execution.schedule.Schedule`:

* **enter** a phase when its time comes (:meth:`PhaseDriver.advance`): the phase's force targets,
  planned in the object frame, go to the controller in the world with the object's pose of the
  moment (ramped over a ``ramp`` phase), and the desired posture of the phase is planned — an
  ``approach`` re-aims the coming grasp at where the object is now (:func:`regrasp_shift`);
  free motion starts from where the hand is;
* **track** the phase every control step (:meth:`PhaseDriver.track`): blend the desired posture
  over a moving phase (minimum jerk);
* **hold** and **retarget**: during a hold under force control, every 10 steps, re-express the
  hold's targets in the world once the object has turned more than :data:`RETARGET_ANGLE`;
* **release**: a ``retract`` backs the tips off from where they are, along the current normals
  of the grasp being left, rather than from the planned grasp posture.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pbd.control import GraspForceController
from pbd.control.ramp import minimum_jerk
from pbd.execution.schedule import Phase, Schedule, offset_posture
from pbd.robot import HandModel

__all__ = ["RETARGET_ANGLE", "PhaseDriver", "PostureBlend", "regrasp_shift", "rotation_of", "safe_normals"]

RETARGET_ANGLE = 2e-3
"""Re-express hold-phase force targets in the world when the object has turned more than this [rad]."""

RETARGET_EVERY = 10
"""Control steps between two checks of the object's rotation during a hold."""


@dataclass(slots=True)
class PostureBlend:
    """Desired posture of the current phase: ``q_from + minimum_jerk((t - start) / duration) * q_delta``.

    Attributes
    ----------
    start, duration : float
        Phase start [s] and length [s] (> 0).
    q_from, q_delta : ndarray (n,)
        Posture [rad] at the start and the change [rad] over the phase.
    moving : bool
        Does the posture change (else it stays at ``q_from``)?
    """

    start: float
    duration: float
    q_from: NDArray[np.float64]
    q_delta: NDArray[np.float64]
    moving: bool = False

    def at(self, t: float) -> NDArray[np.float64]:
        """Desired posture (n,) [rad] at execution time ``t`` [s]."""
        return self.q_from + minimum_jerk((t - self.start) / self.duration) * self.q_delta


@dataclass(slots=True)
class _Hold:
    """Object-frame targets of the current phase and the object rotation they were put in the world with."""

    forces: NDArray[np.float64]
    points: NDArray[np.float64]
    normals: NDArray[np.float64]
    active: NDArray[np.bool_]
    wrench: NDArray[np.float64] | None
    rot: NDArray[np.float64]
    check: bool = False


@dataclass(slots=True)
class _Release:
    """The last grasp under force control: the tips a ``retract`` backs off, and their normals (object frame)."""

    active: NDArray[np.bool_] | None = None
    normals: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 3)))


class PhaseDriver:
    """Enters the phases of ``schedule`` on ``controller`` and tracks them (see the module docstring).

    Parameters
    ----------
    schedule : Schedule
        The timed phases.
    controller : GraspForceController
        Receives targets, postures and gains.
    hand : HandModel
        Kinematics for the regrasp and release postures.
    data : mujoco.MjData
        The simulation (object pose read from ``xmat``/``xpos``, joint angles from ``qpos``).
    body : int
        MuJoCo id of the object's body.
    ix_q : ndarray (n,) int
        ``qpos`` addresses of the hand's joints.
    free_gains : (float, float)
        Posture ``(kp, kd)`` while no fingertip is under force control.
    pregrasp_offset : float
        [m], for the release back-off.
    dt : float
        Control period [s] (shortest phase length).
    nominal_pose : (ndarray (3, 3), ndarray (3,))
        Object rotation and position [m] the schedule was planned for (see :func:`regrasp_shift`).
    """

    def __init__(
        self,
        schedule: Schedule,
        controller: GraspForceController,
        hand: HandModel,
        data: Any,
        body: int,
        ix_q: NDArray[np.intp],
        *,
        free_gains: tuple[float, float],
        pregrasp_offset: float,
        dt: float,
        nominal_pose: tuple[NDArray[np.float64], NDArray[np.float64]],
    ) -> None:
        self.phases = schedule.phases
        self.controller, self.hand, self.data, self.body, self.ix_q = controller, hand, data, body, ix_q
        self.force_gains = (np.array(controller.kp, dtype=float), np.array(controller.kd, dtype=float))
        self.free_gains = free_gains
        self.pregrasp_offset, self.dt = pregrasp_offset, dt
        self.nominal_rot, self.nominal_pos = nominal_pose
        self.index = -1
        self.phase: Phase = self.phases[0]
        self.next_start = self.phases[0].start
        n = hand.n_joints
        self.blend = PostureBlend(0.0, 1.0, np.zeros(n), np.zeros(n))
        self.hold = _Hold(
            self.phase.force_to, self.phase.points, self.phase.normals, self.phase.active, None, np.eye(3)
        )
        self.release = _Release(None, np.zeros((hand.n_fingers, 3)))
        self.zero_shift = np.zeros(n)
        self.q_shift = self.zero_shift

    # ---------------------------------------------------------------------------------------- per step
    def advance(self, t: float) -> None:
        """Enter every phase whose start has come by execution time ``t`` [s]."""
        while t >= self.next_start - 1e-12:
            i = self.index + 1
            self.next_start = self.phases[i + 1].start if i + 1 < len(self.phases) else math.inf
            self.enter(i)

    def track(self, t: float, k: int) -> None:
        """Follow the current phase at control step ``k`` (time ``t`` [s]): blend, or check the hold."""
        blend = self.blend
        if blend.moving:
            self.controller.set_posture(blend.q_from + minimum_jerk((t - blend.start) / blend.duration) * blend.q_delta)
        elif self.hold.check and k % RETARGET_EVERY == 0:
            self.retarget()

    # ---------------------------------------------------------------------------------------- phases
    def enter(self, i: int) -> None:
        """Start phase ``i``: its targets in the world, its posture plan and its gains."""
        self.index = i
        phase = self.phase = self.phases[i]
        d, body = self.data, self.body
        rot = rotation_of(d, body)
        pos = d.xpos[body].copy()
        dur = max(phase.end - phase.start, self.dt)
        normals = safe_normals(phase.normals)
        self.controller.set_targets(
            phase.force_to @ rot.T,
            phase.points @ rot.T + pos,
            normals @ rot.T,
            phase.active,
            ramp_time=dur if phase.kind == "ramp" else 0.0,
            **_wrench_kw(phase.wrench, rot, pos),
        )
        force = bool(phase.active.any())
        self.hold = _Hold(phase.force_to, phase.points, normals, phase.active, phase.wrench, rot)
        self.hold.check = phase.kind == "hold" and force
        self.blend = self._plan_posture(phase, rot, pos, dur)
        if force:
            self.release = _Release(phase.active, safe_normals(phase.normals))
            self.controller.set_posture(self.blend.q_from, kp=self.force_gains[0], kd=self.force_gains[1])
        else:
            self.controller.set_posture(self.blend.q_from, kp=self.free_gains[0], kd=self.free_gains[1])

    def _plan_posture(
        self, phase: Phase, rot: NDArray[np.float64], pos: NDArray[np.float64], dur: float
    ) -> PostureBlend:
        """The posture blend of ``phase`` entered with the object at ``rot``, ``pos``."""
        if phase.kind == "approach":
            # the object may have turned since the plan: re-aim this grasp at where it is now
            self.q_shift = regrasp_shift(
                self.hand, self.phases, self.index, rot, pos, self.nominal_rot, self.nominal_pos
            )
        elif phase.kind not in ("contact", "ramp", "hold"):
            self.q_shift = self.zero_shift
        q_from = phase.posture_from + self.q_shift
        q_delta = phase.posture_to - phase.posture_from
        moving = phase.moves
        if moving and not phase.active.any():
            # free motion starts from where the hand is (no jump of the posture target)
            q_from = self.data.qpos[self.ix_q].copy()
            q_delta = phase.posture_to + self.q_shift - q_from
        if phase.kind == "retract" and self.release.active is not None:
            q_from, q_delta = self._release_back_off(rot)
            moving = True
        return PostureBlend(phase.start, dur, q_from, q_delta, moving)

    def _release_back_off(self, rot: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Release: ``(q_from, q_delta)`` backing off from where the tips are now.

        The object may have turned: the tips back off along the current normals of the grasp being
        left, rather than from the planned grasp posture.
        """
        active = self.release.active
        assert active is not None  # checked by the caller
        q_now = self.data.qpos[self.ix_q].copy()
        offsets = -self.pregrasp_offset * (self.release.normals @ rot.T)
        q_to = offset_posture(self.hand, q_now, offsets, active)
        return q_now, q_to - q_now

    def retarget(self) -> None:
        """Hold: re-express the hold's targets in the world if the object turned more than :data:`RETARGET_ANGLE`."""
        d, body, hold = self.data, self.body, self.hold
        rot = d.xmat[body].reshape(3, 3)
        if not _angle_between(hold.rot, rot) > RETARGET_ANGLE:
            return
        hold.rot = rot = rot.copy()
        pos = d.xpos[body]
        self.controller.set_targets(
            hold.forces @ rot.T,
            hold.points @ rot.T + pos,
            hold.normals @ rot.T,
            hold.active,
            ramp_time=0.0,
            **_wrench_kw(hold.wrench, rot, pos),
        )


def regrasp_shift(
    hand: HandModel,
    phases: list[Phase],
    i: int,
    rot: NDArray[np.float64],
    pos: NDArray[np.float64],
    nominal_rot: NDArray[np.float64],
    nominal_pos: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Joint offset (n,) that moves the planned grasp after ``phases[i]`` onto the object's current pose.

    The grasp of the next force phase was planned for the pose ``nominal_rot``, ``nominal_pos``;
    the offset moves its tip centres onto the object at ``rot``, ``pos``. Zeros if it has not moved.
    """
    n = hand.n_joints
    goal = next((p for p in phases[i + 1 :] if p.active.any()), None)
    if goal is None:
        return np.zeros(n)
    moved = _angle_between(nominal_rot, rot) > 1e-4 or float(np.linalg.norm(pos - nominal_pos)) > 1e-5
    if not moved:
        return np.zeros(n)
    q_grasp = goal.posture_to
    centres_obj = goal.points - hand.tip_radius * safe_normals(goal.normals)  # tip centre, outside the surface
    target = centres_obj @ rot.T + pos
    offsets = target - hand.fingertip_positions(q_grasp)
    q_new = offset_posture(hand, q_grasp, offsets, goal.active, iterations=12)
    return q_new - q_grasp


def safe_normals(normals: NDArray[np.float64]) -> NDArray[np.float64]:
    """Unit normals; zero rows (inactive contacts) become +x so the controller accepts them."""
    n = np.array(normals, dtype=np.float64)
    norm = np.linalg.norm(n, axis=1)
    bad = norm < 1e-9
    n[bad] = (1.0, 0.0, 0.0)
    n[~bad] /= norm[~bad, None]
    return n


def _wrench_kw(
    wrench: NDArray[np.float64] | None, rot: NDArray[np.float64], pos: NDArray[np.float64]
) -> dict[str, Any]:
    """``wrench``/``origin`` keywords of ``set_targets`` in the world (object-frame wrench about its origin)."""
    if wrench is None:
        return {"wrench": None}
    return {"wrench": np.concatenate([rot @ wrench[:3], rot @ wrench[3:]]), "origin": np.array(pos, dtype=float)}


def rotation_of(data: Any, body: int) -> NDArray[np.float64]:
    """Rotation matrix (3, 3) of MuJoCo body ``body`` in ``data`` (a copy)."""
    return np.asarray(data.xmat[body].reshape(3, 3).copy(), dtype=np.float64)


def _angle_between(r1: NDArray[np.float64], r2: NDArray[np.float64]) -> float:
    c = (np.trace(r1.T @ r2) - 1.0) * 0.5
    return float(math.acos(min(1.0, max(-1.0, c))))
