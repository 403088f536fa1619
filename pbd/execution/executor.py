r"""Run a primitive sequence on a simulated hand and record the execution log.

The loop, at the control rate (one MuJoCo step of 1 ms per control step at 1 kHz):

1. enter the next phase of the :mod:`~pbd.execution.schedule` when its time comes (new
   force targets, converted from the object frame to the world with the object's pose of the
   moment, ramped by the controller over the phase);
2. blend the desired posture while the phase moves the hand (minimum jerk);
3. ``τ = controller.step(q, q̇, t, measured_forces, contact_points)``, write it to the motors;
4. ``mj_step``; read what each fingertip did to the object in that step (contact forces from
   ``efc_force`` of the contacts just solved — the force that ``τ`` produced at the state it was
   computed from; the controller sees it at the next step, like a force sensor with one sample
   of delay) and, at the demo's rate, the replica's pad readings;
5. record everything into preallocated buffers (:class:`~pbd.execution.recorder.ExecutionRecorder`).

Ctrl-C stops the loop cleanly: the log of what was recorded is returned with
``meta["interrupted"] = True``.
"""

from __future__ import annotations

import math
import time
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from pbd.control.ramp import minimum_jerk
from pbd.errors import ConfigError, SceneError
from pbd.execution.recorder import ExecutionRecorder
from pbd.execution.schedule import Phase, Schedule, TransitionTiming, build_schedule, offset_posture, phase_codes
from pbd.execution.virtual_glove import make_virtual_glove
from pbd.logs import DemoLog
from pbd.primitives import PrimitiveSequence
from pbd.progress import ProgressBar

__all__ = ["ContactReader", "execute", "load_targets"]

#: Re-express hold-phase force targets in the world when the object has turned more than this [rad].
RETARGET_ANGLE = 2e-3


def load_targets(targets: Any, sequence: PrimitiveSequence) -> Any:
    """A ``pbd.targets.ForceTargets`` from an object, a dict, a JSON path, or ``sequence.targets``."""
    from pbd import targets as tg

    if targets is None:
        if sequence.targets is None:
            raise ConfigError(
                "no force targets: pass targets (pbd.targets.make_targets / --targets targets.json) or a "
                "primitive sequence with embedded targets"
            )
        targets = sequence.targets
    if isinstance(targets, dict):
        return tg.ForceTargets.from_dict(targets)
    if isinstance(targets, str) or hasattr(targets, "__fspath__"):
        return tg.ForceTargets.load(targets)
    return targets


class ContactReader:
    """Fingertip–object contact forces of the last solved step.

    Same convention as :func:`pbd.robot.contact_sensing.fingertip_contacts` (force ON the object,
    world frame, summed over the tip's contacts; mean contact point), with the geom → fingertip
    lookups precomputed so one read costs a few microseconds per contact. Points of tips without
    contact are NaN (the controller then uses its kinematic contact point).
    """

    def __init__(self, scene: Any) -> None:
        m = scene.model
        self.model, self.data = m, scene.data
        self.n_tips = scene.hand.n_fingers
        tip_of_geom = np.full(m.ngeom, -1, dtype=np.intp)
        for j, frame in enumerate(scene.hand.fingertips):
            bid = m.body(frame).id
            geoms = np.flatnonzero((m.geom_bodyid == bid) & (m.geom_contype != 0))
            tip_of_geom[geoms] = j
        is_object = np.zeros(m.ngeom, dtype=bool)
        for g in scene.replica.geoms:
            is_object[m.geom(g).id] = True
        # (tip, sign) per ordered geom pair: +1 when geom2 is the object (force on geom2 = +frame^T f)
        self._pair: dict[tuple[int, int], tuple[int, float]] = {}
        for g_tip in np.flatnonzero(tip_of_geom >= 0):
            for g_obj in np.flatnonzero(is_object):
                self._pair[(int(g_tip), int(g_obj))] = (int(tip_of_geom[g_tip]), 1.0)
                self._pair[(int(g_obj), int(g_tip))] = (int(tip_of_geom[g_tip]), -1.0)
        self.forces = np.zeros((self.n_tips, 3))
        self.points = np.full((self.n_tips, 3), np.nan)
        self.mask = np.zeros(self.n_tips, dtype=bool)
        self._local = np.zeros(6)
        self._any = False
        self.elliptic = int(m.opt.cone) == int(mujoco.mjtCone.mjCONE_ELLIPTIC)

    def read(self) -> None:
        """Update :attr:`forces` (M, 3) [N], :attr:`points` (M, 3) [m] and :attr:`mask` (M,)."""
        d = self.data
        ncon = d.ncon
        acc: dict[int, list[float]] = {}
        if ncon:
            con = d.contact
            geom = con.geom.tolist()
            adr = con.efc_address.tolist()
            pair = self._pair
            hits = []
            for i in range(ncon):
                g = geom[i]
                hit = pair.get((g[0], g[1]))
                if hit is not None and adr[i] >= 0:
                    hits.append((i, hit))
            if hits:
                frames = con.frame.tolist()
                pos = con.pos.tolist()
                efc = d.efc_force
                dims = con.dim.tolist()
                local = self._local
                for i, (j, sign) in hits:
                    if self.elliptic:  # contact-frame force stored directly: normal, tangent 1, tangent 2
                        a0 = adr[i]
                        l0, l1, l2 = efc[a0 : a0 + 3].tolist() if dims[i] >= 3 else (float(efc[a0]), 0.0, 0.0)
                    else:  # pragma: no cover - pyramidal cones: let MuJoCo convert
                        mujoco.mj_contactForce(self.model, d, i, local)
                        l0, l1, l2 = local[0], local[1], local[2]
                    l0, l1, l2 = l0 * sign, l1 * sign, l2 * sign
                    f = frames[i]  # rows: normal, tangent 1, tangent 2 (world)
                    p = pos[i]
                    a = acc.get(j)
                    if a is None:
                        a = acc[j] = [0.0] * 7
                    a[0] += l0 * f[0] + l1 * f[3] + l2 * f[6]
                    a[1] += l0 * f[1] + l1 * f[4] + l2 * f[7]
                    a[2] += l0 * f[2] + l1 * f[5] + l2 * f[8]
                    a[3] += p[0]
                    a[4] += p[1]
                    a[5] += p[2]
                    a[6] += 1.0
        if not acc:
            if self._any:
                self.forces.fill(0.0)
                self.points.fill(np.nan)
                self.mask.fill(False)
                self._any = False
            return
        nan = math.nan
        fl = [[0.0, 0.0, 0.0] if j not in acc else acc[j][0:3] for j in range(self.n_tips)]
        pl = [
            [nan, nan, nan] if j not in acc else [acc[j][3] / acc[j][6], acc[j][4] / acc[j][6], acc[j][5] / acc[j][6]]
            for j in range(self.n_tips)
        ]
        self.forces[:] = fl
        self.points[:] = pl
        self.mask[:] = [j in acc for j in range(self.n_tips)]
        self._any = True


def _rotation_of(data: Any, body: int) -> NDArray[np.float64]:
    return data.xmat[body].reshape(3, 3).copy()


def _angle_between(r1: NDArray[np.float64], r2: NDArray[np.float64]) -> float:
    c = (np.trace(r1.T @ r2) - 1.0) * 0.5
    return float(math.acos(min(1.0, max(-1.0, c))))


MAX_STEPS = 10**6
"""Most control steps one execution may take (1000 s simulated at 1 kHz; the log holds ~1 kB a step)."""


def check_targets_for_hand(targets: Any, hand: Any) -> None:
    """Refuse targets whose fingertips or postures do not fit ``hand`` (names the primitive and the field)."""
    tips = tuple(getattr(hand, "fingertips", ()) or ())
    n_joints = int(getattr(hand, "n_joints", 0) or 0)
    for pid in getattr(targets, "ids", []):
        t = targets.for_primitive(pid)
        if tips and tuple(t.fingertips) != tips:
            raise ConfigError(
                f"force targets of primitive {pid}: fingertips {list(t.fingertips)[:8]} are not the hand "
                f"{hand.name!r}'s {list(tips)}; compute targets for this robot (pbd targets ... --robot {hand.name})"
            )
        if t.posture is not None and n_joints and np.shape(t.posture) != (n_joints,):
            raise ConfigError(
                f"force targets of primitive {pid}: posture has {np.size(t.posture)} joint angles, the hand "
                f"{hand.name!r} has {n_joints} joints"
            )


def execute(
    sequence: PrimitiveSequence,
    targets: Any,
    scene: Any,
    *,
    controller: Any = None,
    time_scale: float = 1.0,
    control_rate: float = 1000.0,
    progress: bool = True,
    timing: TransitionTiming | None = None,
    controller_params: dict[str, Any] | None = None,
    pad_rate: float | None = None,
    free_motion_gains: tuple[float, float] = (3.0, 0.1),
    force_integral_gain: float = 100.0,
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
        Default: ``GraspForceController(scene.hand, mu=targets.mu, **controller_params)``.
    time_scale : float
        Execution time per demo time (2 = twice as slow).
    control_rate : float
        [Hz]; a whole number of simulator steps per control step.
    progress : bool
        One-line progress bar on stderr.
    timing : TransitionTiming, optional
        Phase durations of the transitions (before ``time_scale``).
    controller_params : dict, optional
        Keyword arguments of the default controller.
    pad_rate : float, optional
        Rate of the pad readings [Hz]; default the demo's (``sequence.rate``).
    free_motion_gains : (kp, kd)
        Posture gains [N m/rad], [N m s/rad] while no fingertip is under force control (approach,
        contact, retract, open): stiff enough to follow the planned motion within a millimetre or
        so; force phases use the controller's own gains.
    force_integral_gain : float
        ``K_i`` [1/s] of the controller's integral force feedback
        (``GraspForceController(force_integral_gain=...)``, see docs/control.md),
        ``τ += Σ_j J_jᵀ z_j`` with ``z_j ← z_j + K_i Δt (f^cmd_j − f^meas_j)`` for tips under force
        control (also before they touch: it pushes a lightly loaded tip through joint friction onto
        the surface; reset when a tip leaves force control; each component of ``z_j`` bounded by
        ``2 N + 0.5 |f_j|`` with ``|f_j|`` the phase's largest target magnitude). It removes the
        steady error that joint friction (MuJoCo ``frictionloss``) leaves under feed-forward force
        control. Default 100 /s (``K_i Δt = 0.1``: a 10 ms time constant); measured on the short
        screw demo with Allegro, steady RMS error 2.4 / 1.6 / 1.3 / 1.0 / 1.7 / 20 % for K_i = 50 /
        75 / 100 / 130 / 160 / 200 /s: the loop through the stiff contacts and the one-step sensing
        delay degrades above ~150 /s, far below the delay-free bound ``K_i Δt < 1``. 0 disables.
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
    from pbd.control import GraspForceController

    targets = load_targets(targets, sequence)
    hand, layout = scene.hand, scene.layout
    robot = getattr(targets, "robot", None)
    if isinstance(robot, str) and robot and robot != hand.name:
        raise ConfigError(
            f"the force targets are for robot {robot!r}, the scene's hand is {hand.name!r}: "
            f"compute targets for {hand.name!r} (pbd targets ... --robot {hand.name})"
        )
    check_targets_for_hand(targets, hand)
    if not (np.isfinite(time_scale) and time_scale > 0):
        raise ConfigError(f"time_scale (--time-scale) must be a positive number, got {time_scale!r}")
    m, d = scene.model, scene.data
    if sequence.layout is not None and sequence.layout.names != layout.names:
        raise SceneError(
            f"the scene's object {layout.name!r} ({layout.n_sensors} sensors) is not the demo's "
            f"{sequence.layout.name!r} ({sequence.layout.n_sensors} sensors): build the scene with the demo's layout"
        )
    if not (np.isfinite(control_rate) and control_rate > 0):
        raise ConfigError(f"control_rate must be a positive number [Hz], got {control_rate!r}")
    dt_sim = float(m.opt.timestep)
    n_sub = round(1.0 / (control_rate * dt_sim))
    if n_sub < 1 or abs(n_sub * dt_sim * control_rate - 1.0) > 1e-6:
        raise ConfigError(
            f"control_rate {control_rate:g} Hz is not a whole fraction of the simulator rate {1 / dt_sim:g} Hz; "
            f"valid: {1 / dt_sim:g}, {0.5 / dt_sim:g}, {1 / (3 * dt_sim):g} Hz, ..."
        )
    dt = n_sub * dt_sim
    if pad_rate is None:
        pad_rate = (
            sequence.rate
            if np.isfinite(sequence.rate) and sequence.rate > 0
            else float((layout.object or {}).get("rate_hz", 33.0))
        )

    scene.reset()
    sched: Schedule = build_schedule(
        sequence, targets, hand, object_pose=scene.object_pose, time_scale=time_scale, timing=timing
    )
    nominal_rot = _rotation_of(d, m.body(scene.replica.body).id)
    nominal_pos = d.xpos[m.body(scene.replica.body).id].copy()
    scene.reset(sched.initial_posture)
    if controller is None:
        params: dict[str, Any] = {"mu": float(getattr(targets, "mu", 0.6))}
        params.update(controller_params or {})
        params.setdefault("posture", sched.initial_posture)
        params.setdefault("force_integral_gain", force_integral_gain)
        controller = GraspForceController(hand, **params)
    else:
        controller.reset()
        controller.set_posture(sched.initial_posture)
        controller.force_integral_gain = float(force_integral_gain)

    force_gains = (np.array(controller.kp, dtype=float), np.array(controller.kd, dtype=float))
    free_kp, free_kd = float(free_motion_gains[0]), float(free_motion_gains[1])
    if not (np.isfinite(sched.duration) and sched.duration / dt < MAX_STEPS):
        raise ConfigError(
            f"the execution would last {sched.duration:.4g} s simulated ({sched.duration / dt:.3g} control steps at "
            f"{1 / dt:g} Hz), more than the {MAX_STEPS:.0e} steps one execution may take: check the sequence's "
            "segment times and --time-scale"
        )
    n_steps = math.floor(sched.duration / dt + 1e-9) + 1
    ki_dt = float(force_integral_gain) * dt
    if not (0.0 <= ki_dt < 1.0):
        raise ConfigError(f"force_integral_gain * control period must be in [0, 1), got {ki_dt:g}")
    ix_q = np.array([m.joint(j).qposadr[0] for j in hand.joint_names], dtype=np.intp)
    ix_v = np.array([m.joint(j).dofadr[0] for j in hand.joint_names], dtype=np.intp)
    ix_a = np.array([m.actuator(f"motor_{j}").id for j in hand.joint_names], dtype=np.intp)
    pad_adr = np.array([m.sensor(s).adr[0] for s in scene.replica.pad_sensors], dtype=np.intp)
    body = m.body(scene.replica.body).id
    rec = ExecutionRecorder(
        n_steps=n_steps,
        control_dt=dt,
        n_joints=hand.n_joints,
        n_tips=hand.n_fingers,
        n_pads=layout.n_sensors,
        n_qpos=m.nq,
        pad_rate=pad_rate,
        duration=sched.duration,
    )
    reader = ContactReader(scene)
    cal = layout.calibration
    glove = make_virtual_glove(scene, sequence, targets)  # None unless the sensors are on the hand

    phases: list[Phase] = sched.phases
    n_phases = len(phases)
    pi = -1
    next_start = phases[0].start
    phase: Phase = phases[0]
    moving = False
    ps, pdur = 0.0, 1.0
    q_from = q_delta = np.zeros(hand.n_joints)
    hold_obj_f = hold_obj_n = hold_obj_p = None
    hold_wrench = None
    released_active: NDArray[np.bool_] | None = None
    zero_shift = np.zeros(hand.n_joints)
    q_shift = zero_shift
    released_normals = np.zeros((hand.n_fingers, 3))
    pregrasp_offset = (timing or TransitionTiming()).pregrasp_offset
    hold_rot = np.eye(3)
    hold_active = np.zeros(hand.n_fingers, dtype=bool)
    frame_time = rec.frame_time
    n_frames = rec.n_frames
    fi = 0
    next_frame_t = frame_time[0]
    bar = ProgressBar(sched.duration, "execute ", enabled=progress)
    qpos, qvel, ctrl, sensordata = d.qpos, d.qvel, d.ctrl, d.sensordata
    xpos, xquat = d.xpos, d.xquat
    rec_q, rec_dq, rec_tau = rec.q, rec.dq, rec.tau
    rec_fc, rec_ft, rec_fm = rec.force_cmd, rec.force_target, rec.force_meas
    rec_cp, rec_cm, rec_fa, rec_pose = rec.contact_points, rec.contact_mask, rec.force_active, rec.object_pose
    rec_st, rec_fb = rec.qp_status, rec.fallback
    status_code = rec.status_code
    codes: dict[str, int] = {}
    interrupted = False
    phase_force = hold_check = False
    perf = time.perf_counter
    t_ctrl = t_qp = t_mj = t_read = 0.0
    wall0 = time.perf_counter()
    k = 0
    try:
        for k in range(n_steps):
            t = k * dt
            # ---- phase switching
            while pi + 1 < n_phases and t >= next_start - 1e-12:
                pi += 1
                phase = phases[pi]
                next_start = phases[pi + 1].start if pi + 1 < n_phases else math.inf
                rot = _rotation_of(d, body)
                pos = xpos[body].copy()
                dur = max(phase.end - phase.start, dt)
                ramp_time = dur if phase.kind == "ramp" else 0.0
                controller.set_targets(
                    phase.force_to @ rot.T,
                    phase.points @ rot.T + pos,
                    _safe_normals(phase.normals) @ rot.T,
                    phase.active,
                    ramp_time=ramp_time,
                    **_wrench_kw(phase.wrench, rot, pos),
                )
                hold_obj_f, hold_obj_n, hold_obj_p = phase.force_to, _safe_normals(phase.normals), phase.points
                hold_wrench = phase.wrench
                hold_rot, hold_active = rot, phase.active
                moving = phase.moves
                ps, pdur = phase.start, dur
                if phase.kind == "approach":
                    # the object may have turned since the plan: re-aim this grasp at where it is now
                    q_shift = _regrasp_shift(hand, phases, pi, rot, pos, nominal_rot, nominal_pos)
                elif phase.kind not in ("contact", "ramp", "hold"):
                    q_shift = zero_shift
                q_from = phase.posture_from + q_shift
                q_delta = phase.posture_to - phase.posture_from
                if moving and not phase.active.any():
                    # free motion starts from where the hand is (no jump of the posture target)
                    q_from = qpos[ix_q].copy()
                    q_delta = phase.posture_to + q_shift - q_from
                if phase.kind == "retract" and released_active is not None:
                    # back off from where the tips are now (the object may have turned), along
                    # the current normals, rather than from the planned grasp posture
                    q_now = qpos[ix_q].copy()
                    q_from = q_now
                    q_to = offset_posture(hand, q_now, -pregrasp_offset * (released_normals @ rot.T), released_active)
                    q_delta = q_to - q_now
                    moving = True
                phase_force = bool(phase.active.any())
                hold_check = phase.kind == "hold" and phase_force
                if phase_force:
                    released_active, released_normals = phase.active, _safe_normals(phase.normals)
                if phase_force:
                    controller.set_posture(q_from, kp=force_gains[0], kd=force_gains[1])
                else:
                    controller.set_posture(q_from, kp=free_kp, kd=free_kd)
            if moving:
                controller.set_posture(q_from + minimum_jerk((t - ps) / pdur) * q_delta)
            elif hold_check and k % 10 == 0:
                rot = d.xmat[body].reshape(3, 3)
                if _angle_between(hold_rot, rot) > RETARGET_ANGLE:
                    hold_rot = rot.copy()
                    controller.set_targets(
                        hold_obj_f @ hold_rot.T,
                        hold_obj_p @ hold_rot.T + xpos[body],
                        hold_obj_n @ hold_rot.T,
                        hold_active,
                        ramp_time=0.0,
                        **_wrench_kw(hold_wrench, hold_rot, xpos[body]),
                    )
            # ---- control
            q = qpos[ix_q]
            dq = qvel[ix_v]
            if t >= next_frame_t - 1e-12 and fi < n_frames:
                rec.mj_qpos[fi] = qpos
                take_frame = True
            else:
                take_frame = False
            if timers is not None:
                c0 = perf()
            tau = controller.step(q, dq, t, measured_forces=reader.forces, contact_points=reader.points)
            last = controller.last
            if timers is not None:
                c1 = perf()
                t_ctrl += c1 - c0
                t_qp += last.solve_time
            ctrl[ix_a] = tau
            if timers is not None:
                c2 = perf()
            for _ in range(n_sub):
                mujoco.mj_step(m, d)
            if timers is not None:
                c3 = perf()
                t_mj += c3 - c2
            reader.read()
            if timers is not None:
                t_read += perf() - c3
            # ---- record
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
                if glove is not None:
                    rec.readings[fi] = glove.read(phase.primitive)
                else:
                    raw = sensordata[pad_adr]
                    rec.readings[fi] = raw if cal is None else (raw - cal.offset) / cal.gain
                fi += 1
                rec.n_frames_done = fi
                next_frame_t = frame_time[fi] if fi < n_frames else math.inf
                bar.update(t)
    except KeyboardInterrupt:
        interrupted = True
    wall = time.perf_counter() - wall0
    sim_time = rec.n_steps_done * dt
    if timers is not None:
        for key, value in (
            ("controller", t_ctrl),
            ("qp", t_qp),
            ("mj_step", t_mj),
            ("contacts", t_read),
            ("loop", wall),
            ("steps", float(rec.n_steps_done)),
        ):
            timers[key] = timers.get(key, 0.0) + value
    bar.close(sim_time, note="interrupted" if interrupted else "")

    ks = rec.n_steps_done
    rec.primitive[:ks] = sched.primitive_at(rec.step_time[:ks])
    rec.phase[:ks] = phase_codes(sched, rec.step_time[:ks])
    meta = {
        "device": f"simulated {layout.name} replica",
        "task": sequence.params.get("task", "") if isinstance(sequence.params, dict) else "",
        "subject": f"robot:{hand.name}",
        "source": "pbd.execution",
        "demo": sequence.source,
        "method": sequence.method,
        "robot": hand.name,
        "fixture": getattr(scene, "fixture", "?"),
        "scene_params": _scene_params(scene),
        "fingertips": list(hand.fingertips),
        "fingers": list(hand.fingers),
        "joint_names": list(hand.joint_names),
        "torque_limit": np.asarray(hand.torque_limit, dtype=float).tolist(),
        "time_scale": float(time_scale),
        "schedule": sched.to_dict(),
        "phase_kinds": list(_phase_kinds()),
        "interrupted": interrupted,
        "wall_time_s": wall,
        "sim_time_s": sim_time,
        "realtime_factor": sim_time / wall if wall > 0 else float("nan"),
        "n_fallbacks": int(np.count_nonzero(rec.fallback[:ks])),
        "controller": type(controller).__name__,
        "mu": float(getattr(targets, "mu", float("nan"))),
        "targets": targets.to_dict() if hasattr(targets, "to_dict") else None,
    }
    if glove is not None:
        meta["virtual_glove"] = glove.describe()
    return rec.to_log(layout, meta)


def _regrasp_shift(
    hand: Any,
    phases: list[Phase],
    i: int,
    rot: NDArray[np.float64],
    pos: NDArray[np.float64],
    nominal_rot: NDArray[np.float64],
    nominal_pos: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Joint offset (n,) that moves the planned grasp of the phases after ``phases[i]`` onto the object's
    current pose (``rot``, ``pos``) from the pose it was planned for; zeros if it has not moved.
    """
    n = hand.n_joints
    goal = next((p for p in phases[i + 1 :] if p.active.any()), None)
    if goal is None:
        return np.zeros(n)
    moved = _angle_between(nominal_rot, rot) > 1e-4 or float(np.linalg.norm(pos - nominal_pos)) > 1e-5
    if not moved:
        return np.zeros(n)
    q_grasp = goal.posture_to
    centres_obj = goal.points - hand.tip_radius * _safe_normals(goal.normals)  # tip centre, outside the surface
    target = centres_obj @ rot.T + pos
    offsets = target - hand.fingertip_positions(q_grasp)
    q_new = offset_posture(hand, q_grasp, offsets, goal.active, iterations=12)
    return q_new - q_grasp


def _wrench_kw(wrench: NDArray[np.float64] | None, rot: NDArray[np.float64], pos: NDArray[np.float64]) -> dict:
    """``wrench``/``origin`` keywords of ``set_targets`` in the world (object-frame wrench about its origin)."""
    if wrench is None:
        return {"wrench": None}
    return {"wrench": np.concatenate([rot @ wrench[:3], rot @ wrench[3:]]), "origin": np.array(pos, dtype=float)}


def _scene_params(scene: Any) -> dict[str, Any]:
    """Keyword arguments that rebuild the scene's object fixture (kept in the log for replay)."""
    out: dict[str, Any] = {"fixture": getattr(scene, "fixture", "hinge")}
    joint = getattr(scene.replica, "joint", None)
    if out["fixture"] == "hinge" and joint:
        out["hinge_damping"] = float(scene.model.joint(joint).damping[0])
    return out


def _phase_kinds() -> tuple[str, ...]:
    from pbd.execution.schedule import PHASE_KINDS

    return PHASE_KINDS


def _safe_normals(normals: NDArray[np.float64]) -> NDArray[np.float64]:
    """Unit normals; zero rows (inactive contacts) become +x so the controller accepts them."""
    n = np.array(normals, dtype=np.float64)
    norm = np.linalg.norm(n, axis=1)
    bad = norm < 1e-9
    n[bad] = (1.0, 0.0, 0.0)
    n[~bad] /= norm[~bad, None]
    return n
