r"""Run a primitive sequence on a simulated hand and record the execution log.

The loop, at the control rate (one MuJoCo step of 1 ms per control step at 1 kHz):

1. enter the next phase of the :mod:`~pbd.execution.schedule` when its time comes (new
   force targets, converted from the object frame to the world with the object's pose of the
   moment, ramped by the controller over the phase) and follow it: blend the desired posture while
   the phase moves the hand (minimum jerk), re-express a hold's targets when the object turns
   (:class:`~pbd.execution.phases.PhaseDriver`);
2. ``τ = controller.step(q, q̇, t, measured_forces, contact_points)``, write it to the motors;
3. ``mj_step``; read what each fingertip did to the object in that step (contact forces from
   ``efc_force`` of the contacts just solved — the force that ``τ`` produced at the state it was
   computed from; the controller sees it at the next step, like a force sensor with one sample
   of delay) and, at the demo's rate, the replica's pad readings;
4. record everything into preallocated buffers (:class:`~pbd.execution.recorder.ExecutionRecorder`).

Ctrl-C stops the loop cleanly: the log of what was recorded is returned with
``meta["interrupted"] = True``.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Mapping
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from pbd.control import GraspForceController
from pbd.control.params import ControllerParams
from pbd.errors import ConfigError
from pbd.execution.checks import (
    MAX_STEPS,
    check_layout,
    check_scheduled_length,
    check_targets_for_hand,
    control_substeps,
)
from pbd.execution.contacts import ContactReader
from pbd.execution.metadata import LoopOutcome, execution_meta
from pbd.execution.params import ExecutionParams
from pbd.execution.phases import RETARGET_ANGLE, PhaseDriver, rotation_of
from pbd.execution.recorder import ExecutionRecorder
from pbd.execution.schedule import Schedule, build_schedule, phase_codes
from pbd.execution.timers import ExecutionTimers
from pbd.execution.timing import TransitionTiming
from pbd.execution.virtual_glove import make_virtual_glove
from pbd.logs import DemoLog
from pbd.primitives import PrimitiveSequence
from pbd.progress import ProgressBar
from pbd.robot import Scene
from pbd.sensing import SensorLayout
from pbd.targets import ForceTargets

__all__ = [
    "MAX_STEPS",
    "RETARGET_ANGLE",
    "ContactReader",
    "ControlLoop",
    "check_targets_for_hand",
    "execute",
    "load_targets",
]


def load_targets(
    targets: ForceTargets | Mapping[str, Any] | str | os.PathLike[str] | None, sequence: PrimitiveSequence
) -> ForceTargets:
    """A ``pbd.targets.ForceTargets`` from an object, a dict, a JSON path, or ``sequence.targets``."""
    if targets is None:
        if sequence.targets is None:
            raise ConfigError(
                "no force targets: pass targets (pbd.targets.make_targets / --targets targets.json) or a "
                "primitive sequence with embedded targets"
            )
        targets = sequence.targets
    if isinstance(targets, dict):
        return ForceTargets.from_dict(targets)
    if isinstance(targets, str | os.PathLike):
        return ForceTargets.load(targets)
    return targets  # type: ignore[return-value]  # a ForceTargets (or a duck-typed stand-in)


def execute(
    sequence: PrimitiveSequence,
    targets: ForceTargets | Mapping[str, Any] | str | os.PathLike[str] | None,
    scene: Scene,
    *,
    controller: GraspForceController | None = None,
    params: ExecutionParams | Mapping[str, Any] | None = None,
    time_scale: float | None = None,
    control_rate: float | None = None,
    progress: bool = True,
    timing: TransitionTiming | Mapping[str, float] | None = None,
    controller_params: ControllerParams | Mapping[str, Any] | None = None,
    pad_rate: float | None = None,
    free_motion_gains: tuple[float, float] | None = None,
    force_integral_gain: float | None = None,
    timers: dict[str, float] | None = None,
) -> DemoLog:
    """Execute ``sequence`` with force ``targets`` on ``scene`` and return the execution log.

    Parameters
    ----------
    sequence : PrimitiveSequence
        Segments (demo times) and primitives.
    targets : ForceTargets, dict, path or None
        Per-primitive force targets (``None``: ``sequence.targets``).
    scene : pbd.robot.Scene
        Built with the same object layout as the demo (reset here).
    controller : GraspForceController, optional
        Used as it is (reset and set to the schedule's initial posture, its gains untouched).
        Default: ``GraspForceController(scene.hand, **controller_params)``.
    params : ExecutionParams or mapping, optional
        Time scale, control and pad rates, free-motion gains (:class:`ExecutionParams`; a mapping
        of its fields is validated). The keywords of the same names below override it.
    time_scale, control_rate, pad_rate, free_motion_gains : optional
        Fields of ``params`` (see :class:`~pbd.execution.params.ExecutionParams` for their
        meaning, bounds and the one default of each).
    progress : bool
        One-line progress bar on stderr.
    timing : TransitionTiming or mapping, optional
        Phase durations of the transitions (before ``time_scale``).
    controller_params : ControllerParams or mapping, optional
        Parameters of the default controller. A mapping (validated by
        ``ControllerParams.from_mapping``) takes ``mu`` from the targets and ``posture`` from the
        schedule's initial posture unless it sets them; a ``ControllerParams`` is used as it is
        (``posture=None``: the schedule's initial posture). Refused with ``controller``.
    force_integral_gain : float, optional
        Shorthand for ``controller_params["force_integral_gain"]``, ``K_i`` [1/s] of the controller's
        integral force feedback (default: :class:`~pbd.control.ControllerParams`'s). It removes the
        steady error that joint friction (MuJoCo ``frictionloss``) leaves under feed-forward force
        control; too high a gain destabilises the loop through the stiff contacts and the one-step
        sensing delay, well below the delay-free bound ``K_i Δt < 1`` (checked here; measurements:
        docs/control.md, "Why ``force_integral_gain`` = 100 /s"). Refused with ``controller``.
    timers : dict, optional
        When given, accumulates wall time [s] per part of the loop: ``"controller"`` (its step),
        ``"qp"`` (the controller's reported QP time), ``"mj_step"``, ``"contacts"`` (reading the
        contact forces), ``"loop"`` (the whole loop) and ``"steps"`` (count); for benchmarks.

    Returns
    -------
    DemoLog
        Same layout and rate as the demo; robot channels at the control rate (see
        :mod:`pbd.execution.recorder`); ``meta`` has ``robot``, ``fixture``, ``schedule``,
        ``wall_time_s``, ``realtime_factor``, ``interrupted``, ...
    """
    run = _execution_params(
        params, time_scale=time_scale, control_rate=control_rate, pad_rate=pad_rate, free_motion_gains=free_motion_gains
    )
    timing = TransitionTiming.of(timing, where="timing")
    targets = load_targets(targets, sequence)
    check_targets_for_hand(targets, scene.hand)
    check_layout(sequence.layout, scene)
    m, d = scene.model, scene.data
    n_sub = control_substeps(run.control_rate, float(m.opt.timestep))
    dt = n_sub * float(m.opt.timestep)
    scene.reset()
    sched = build_schedule(
        sequence, targets, scene.hand, object_pose=scene.object_pose, time_scale=run.time_scale, timing=timing
    )
    body = m.body(scene.replica.body).id
    nominal_pose = (rotation_of(d, body), d.xpos[body].copy())
    scene.reset(sched.initial_posture)
    controller = _controller_for(controller, scene, targets, sched, controller_params, force_integral_gain)
    n_steps = check_scheduled_length(sched.duration, dt)
    _check_integral_gain(controller, dt)
    loop = ControlLoop(
        scene,
        sequence,
        targets,
        sched,
        controller,
        dt=dt,
        n_sub=n_sub,
        n_steps=n_steps,
        pad_rate=_pad_rate(run.pad_rate, sequence, scene.layout),
        free_gains=run.free_motion_gains,
        pregrasp_offset=timing.pregrasp_offset,
        nominal_pose=nominal_pose,
    )
    outcome = loop.run(progress=progress, timers=timers)
    rec = loop.recorder
    ks = rec.n_steps_done
    rec.primitive[:ks] = sched.primitive_at(rec.step_time[:ks])
    rec.phase[:ks] = phase_codes(sched, rec.step_time[:ks])
    meta = execution_meta(sequence, scene, targets, sched, outcome, controller=controller, glove=loop.glove)
    return rec.to_log(scene.layout, meta)


def _execution_params(params: ExecutionParams | Mapping[str, Any] | None, **keywords: Any) -> ExecutionParams:
    """``params`` (validated) with the keywords that are not None applied."""
    base = params if isinstance(params, ExecutionParams) else ExecutionParams.from_mapping(params, where="params")
    changes = {k: v for k, v in keywords.items() if v is not None}
    return base.replace(**changes) if changes else base


def _pad_rate(pad_rate: float | None, sequence: PrimitiveSequence, layout: SensorLayout) -> float:
    """Rate of the pad readings [Hz]: ``pad_rate``, else the demo's, else the layout's object rate, else 33 Hz."""
    if pad_rate is not None:
        return pad_rate
    if np.isfinite(sequence.rate) and sequence.rate > 0:
        return sequence.rate
    return float((layout.object or {}).get("rate_hz", 33.0))


def _controller_for(
    controller: GraspForceController | None,
    scene: Scene,
    targets: ForceTargets,
    sched: Schedule,
    controller_params: ControllerParams | Mapping[str, Any] | None,
    force_integral_gain: float | None,
) -> GraspForceController:
    """The controller passed in (reset, at the initial posture) or a new one from the controller parameters."""
    if controller is not None:
        if controller_params is not None or force_integral_gain is not None:
            raise ConfigError(
                "execute: controller_params / force_integral_gain configure the default controller; with a "
                "controller passed in, set them on that controller"
            )
        controller.reset()
        controller.set_posture(sched.initial_posture)
        return controller
    if isinstance(controller_params, ControllerParams):
        params = controller_params
        if params.posture is None:
            params = params.replace(posture=sched.initial_posture)
    else:
        mapping = {"mu": float(getattr(targets, "mu", 0.6)), "posture": sched.initial_posture}
        mapping.update(controller_params or {})
        params = ControllerParams.from_mapping(mapping, where="controller_params")
    if force_integral_gain is not None:
        params = params.replace(force_integral_gain=force_integral_gain)
    return GraspForceController(scene.hand, **params.as_dict())


def _check_integral_gain(controller: GraspForceController, dt: float) -> None:
    """Refuse an integral force gain whose discrete loop cannot settle (``K_i Δt`` must be in [0, 1))."""
    ki_dt = float(getattr(controller, "force_integral_gain", 0.0)) * dt
    if not (0.0 <= ki_dt < 1.0):
        raise ConfigError(f"force_integral_gain * control period must be in [0, 1), got {ki_dt:g}")


class ControlLoop:
    """The closed loop of one execution: phases, controller, simulator, contact reading, recording.

    Built by :func:`execute` (all checks done); :meth:`run` runs it once and leaves the recording in
    :attr:`recorder`.
    """

    def __init__(
        self,
        scene: Scene,
        sequence: PrimitiveSequence,
        targets: ForceTargets,
        schedule: Schedule,
        controller: GraspForceController,
        *,
        dt: float,
        n_sub: int,
        n_steps: int,
        pad_rate: float,
        free_gains: tuple[float, float],
        pregrasp_offset: float,
        nominal_pose: tuple[NDArray[np.float64], NDArray[np.float64]],
    ) -> None:
        m, hand, layout = scene.model, scene.hand, scene.layout
        self.model, self.data, self.controller = m, scene.data, controller
        self.dt, self.n_sub, self.duration = dt, n_sub, schedule.duration
        self.ix_q = np.array([m.joint(j).qposadr[0] for j in hand.joint_names], dtype=np.intp)
        self.ix_v = np.array([m.joint(j).dofadr[0] for j in hand.joint_names], dtype=np.intp)
        self.ix_a = np.array([m.actuator(f"motor_{j}").id for j in hand.joint_names], dtype=np.intp)
        self.pad_adr = np.array([m.sensor(s).adr[0] for s in scene.replica.pad_sensors], dtype=np.intp)
        self.body = m.body(scene.replica.body).id
        self.recorder = ExecutionRecorder(
            n_steps=n_steps,
            control_dt=dt,
            n_joints=hand.n_joints,
            n_tips=hand.n_fingers,
            n_pads=layout.n_sensors,
            n_qpos=m.nq,
            pad_rate=pad_rate,
            duration=schedule.duration,
        )
        self.reader = ContactReader(scene)
        self.calibration = layout.calibration
        self.glove = make_virtual_glove(scene, sequence, targets)  # None unless the sensors are on the hand
        self.driver = PhaseDriver(
            schedule,
            controller,
            hand,
            scene.data,
            self.body,
            self.ix_q,
            free_gains=free_gains,
            pregrasp_offset=pregrasp_offset,
            dt=dt,
            nominal_pose=nominal_pose,
        )

    def run(self, *, progress: bool = True, timers: dict[str, float] | None = None) -> LoopOutcome:
        """Run every control step (until Ctrl-C); ``timers`` as in :func:`execute`."""
        bar = ProgressBar(self.duration, "execute ", enabled=progress)
        parts = ExecutionTimers() if timers is not None else None
        interrupted = False
        wall0 = time.perf_counter()
        try:
            self._steps(bar, parts)
        except KeyboardInterrupt:
            interrupted = True
        wall = time.perf_counter() - wall0
        rec = self.recorder
        sim_time = rec.n_steps_done * self.dt
        if parts is not None and timers is not None:
            parts.add_to(timers, loop=wall, steps=rec.n_steps_done)
        bar.close(sim_time, note="interrupted" if interrupted else "")
        n_fallbacks = int(np.count_nonzero(rec.fallback[: rec.n_steps_done]))
        return LoopOutcome(interrupted, wall, sim_time, n_fallbacks)

    def _steps(self, bar: ProgressBar, parts: ExecutionTimers | None) -> None:
        """The control steps (hot loop: attributes bound to locals, nothing allocated but the controller's)."""
        m, d, controller, reader, rec, driver = (
            self.model,
            self.data,
            self.controller,
            self.reader,
            self.recorder,
            self.driver,
        )
        ix_q, ix_v, ix_a, body, n_sub, dt = self.ix_q, self.ix_v, self.ix_a, self.body, self.n_sub, self.dt
        qpos, qvel, ctrl, xpos, xquat = d.qpos, d.qvel, d.ctrl, d.xpos, d.xquat
        rec_q, rec_dq, rec_tau = rec.q, rec.dq, rec.tau
        rec_fc, rec_ft, rec_fm = rec.force_cmd, rec.force_target, rec.force_meas
        rec_cp, rec_cm, rec_fa, rec_pose = rec.contact_points, rec.contact_mask, rec.force_active, rec.object_pose
        rec_st, rec_fb = rec.qp_status, rec.fallback
        frame_time, n_frames, status_code = rec.frame_time, rec.n_frames, rec.status_code
        codes: dict[str, int] = {}
        perf, mj_step = time.perf_counter, mujoco.mj_step
        fi = 0
        next_frame_t = frame_time[0]
        for k in range(rec.n_steps):
            t = k * dt
            driver.advance(t)
            driver.track(t, k)
            q = qpos[ix_q]
            dq = qvel[ix_v]
            take_frame = t >= next_frame_t - 1e-12 and fi < n_frames
            if take_frame:
                rec.mj_qpos[fi] = qpos
            c0 = perf() if parts is not None else 0.0
            tau = controller.step(q, dq, t, measured_forces=reader.forces, contact_points=reader.points)
            last = controller.last
            assert last is not None  # set by every step
            if parts is not None:
                c1 = perf()
                parts.controller += c1 - c0
                parts.qp += last.solve_time
            ctrl[ix_a] = tau
            c2 = perf() if parts is not None else 0.0
            for _ in range(n_sub):
                mj_step(m, d)
            if parts is not None:
                c3 = perf()
                parts.mj_step += c3 - c2
            reader.read()
            if parts is not None:
                parts.contacts += perf() - c3
            rec_q[k] = q
            rec_dq[k] = dq
            rec_tau[k] = tau
            rec_fc[k] = last.forces
            rec_ft[k] = last.targets
            rec_fm[k] = reader.forces
            rec_cp[k] = reader.points
            rec_cm[k] = reader.mask
            rec_fa[k] = last.active
            rec_pose[k, :3] = xpos[body]
            rec_pose[k, 3:] = xquat[body]
            code = codes.get(last.status)
            if code is None:
                code = codes[last.status] = status_code(last.status)
            rec_st[k] = code
            rec_fb[k] = last.fallback
            rec.n_steps_done = k + 1
            if take_frame:
                self._record_readings(fi)
                fi += 1
                rec.n_frames_done = fi
                next_frame_t = frame_time[fi] if fi < n_frames else math.inf
                bar.update(t)

    def _record_readings(self, fi: int) -> None:
        """Pad frame ``fi``: the virtual glove's reading, or the replica's calibrated pad sensors."""
        rec = self.recorder
        if self.glove is not None:
            rec.readings[fi] = self.glove.read(self.driver.phase.primitive)
        else:
            raw = self.data.sensordata[self.pad_adr]
            cal = self.calibration
            rec.readings[fi] = raw if cal is None else (raw - cal.offset) / cal.gain
