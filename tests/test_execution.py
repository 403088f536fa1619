"""Execution on the small trifinger hand: schedule, closed loop, recorded log, Ctrl-C, contact reading."""

from __future__ import annotations

import itertools
from types import SimpleNamespace

import numpy as np
import pytest

from pbd.control import optimal_contact_forces
from pbd.errors import ConfigError
from pbd.evaluation import force_tracking, grasp_health
from pbd.execution import PHASE_KINDS, ContactReader, build_schedule, execute, offset_posture
from pbd.execution.schedule import TransitionTiming
from pbd.primitives import Primitive, PrimitiveSequence, Segment
from pbd.robot import load_hand
from pbd.robot.grasp_posture import default_prism_contacts, grasp_posture
from pbd.robot.scene import build_scene
from pbd.sensing import matsuo_prism

RATE = 33.0


@pytest.fixture(scope="module")
def setup():
    hand = load_hand("trifinger")
    layout = matsuo_prism()
    scene = build_scene(hand, layout, fixture="hinge", hinge_damping=0.05)
    contacts = default_prism_contacts(hand, layout)
    q = grasp_posture(hand, scene, contacts)
    m = hand.n_fingers
    pts, nrm, act = np.zeros((m, 3)), np.zeros((m, 3)), np.zeros(m, bool)
    for c in contacts:
        j = hand.fingers.index(c.finger)
        i = layout.index(c.pad)
        pts[j], nrm[j], act[j] = layout.positions[i], -layout.normals[i], True
    cf = optimal_contact_forces(pts[act], nrm[act], 0.5, np.zeros(6), f_min=2.0)  # pure squeeze
    forces = np.zeros((m, 3))
    forces[act] = cf.forces
    pt = SimpleNamespace(
        posture=q,
        active=act,
        forces=forces,
        points=pts,
        normals=nrm,
        wrench=np.zeros(6),
        cfi_target=None,
        cfi_achieved=None,
        sensors=[c.pad for c in contacts],
    )
    empty = SimpleNamespace(
        posture=None,
        active=np.zeros(m, bool),
        forces=np.zeros((m, 3)),
        points=np.zeros((m, 3)),
        normals=np.zeros((m, 3)),
        wrench=np.zeros(6),
    )
    targets = SimpleNamespace(mu=0.5, for_primitive=lambda pid: pt if pid == 1 else empty)
    p = 1.0 / RATE
    seq = PrimitiveSequence(
        [Primitive(0, "noncontact"), Primitive(1, "contact")],
        [Segment(0, 0.0, 0.8), Segment(1, 0.8 + p, 2.0), Segment(0, 2.0 + p, 2.6)],
        rate=RATE,
        layout=layout,
    )
    return SimpleNamespace(hand=hand, layout=layout, scene=scene, targets=targets, pt=pt, seq=seq, q=q)


@pytest.fixture(scope="module")
def run(setup):
    return execute(setup.seq, setup.targets, setup.scene, progress=False)


# ------------------------------------------------------------------------------------------- schedule
def test_schedule_covers_the_demo_and_centres_transitions(setup):
    # the synthetic demo's 0.8 s first no-contact segment is sized for 0.15 s contact / 0.2 s ramp
    # phases (the defaults before they were lengthened for the hinged prism): keep testing with those
    timing = TransitionTiming(contact=0.15, ramp=0.20)
    sched = build_schedule(setup.seq, setup.targets, setup.hand, object_pose=setup.scene.object_pose, timing=timing)
    ph = sched.phases
    assert ph[0].start == 0.0
    assert ph[-1].end == pytest.approx(sched.duration)
    for a, b in itertools.pairwise(ph):
        assert b.start == pytest.approx(a.end)
        assert b.end > b.start
    assert {p.kind for p in ph} <= set(PHASE_KINDS)
    kinds = [p.kind for p in ph]
    # the last no-contact segment (0.6 s) is too short to open the hand fully: it waits at the pre-grasp
    assert kinds == ["open", "approach", "contact", "ramp", "hold", "ramp", "retract", "open"]
    assert np.allclose(ph[-1].posture_to, ph[-2].posture_to)
    # the force ramps are centred on the demo's segment boundaries (half-way between frames)
    b1 = 0.5 * (0.8 + 0.8 + 1 / RATE)
    b2 = 0.5 * (2.0 + 2.0 + 1 / RATE)
    ramps = [p for p in ph if p.kind == "ramp"]
    assert 0.5 * (ramps[0].start + ramps[0].end) == pytest.approx(b1)
    assert 0.5 * (ramps[1].start + ramps[1].end) == pytest.approx(b2)
    # ramp up to the targets, ramp down to zero
    np.testing.assert_allclose(ramps[0].force_to, setup.pt.forces)
    np.testing.assert_allclose(ramps[1].force_to, 0.0)
    assert sched.duration == pytest.approx(2.6 + 1 / RATE)
    # with a long last segment the hand opens
    long_seq = PrimitiveSequence(
        setup.seq.primitives, [*setup.seq.segments[:2], Segment(0, 2.0 + 1 / RATE, 5.0)], rate=RATE, layout=setup.layout
    )
    kinds_long = [p.kind for p in build_schedule(long_seq, setup.targets, setup.hand).phases]
    assert kinds_long[-3:] == ["retract", "open", "open"]


def test_schedule_time_scale(setup):
    s1 = build_schedule(setup.seq, setup.targets, setup.hand)
    s2 = build_schedule(setup.seq, setup.targets, setup.hand, time_scale=2.0)
    assert s2.duration == pytest.approx(2 * s1.duration)
    np.testing.assert_allclose([p.start for p in s2.phases], [2 * p.start for p in s1.phases])
    with pytest.raises(ConfigError):
        build_schedule(setup.seq, setup.targets, setup.hand, time_scale=0.0)


def test_offset_posture_moves_the_tips_along_the_normals(setup):
    hand = setup.hand
    off = np.zeros((hand.n_fingers, 3))
    off[0] = [0.01, 0.0, 0.0]
    act = np.array([True, False, False])
    q2 = offset_posture(hand, setup.q, off, act)
    moved = hand.fingertip_positions(q2) - hand.fingertip_positions(setup.q)
    np.testing.assert_allclose(moved[0], off[0], atol=2e-5)
    np.testing.assert_allclose(moved[1:], 0.0, atol=1e-9)


# ------------------------------------------------------------------------------------------- closed loop
def test_execution_log_has_the_demo_schema(run, setup):
    log = run.validate()
    assert log.layout.names == setup.layout.names
    assert log.rate == RATE
    np.testing.assert_allclose(np.diff(log.time), 1 / RATE)
    n_steps = int(np.floor((2.6 + 1 / RATE) / 0.001 + 1e-9)) + 1
    m, n = setup.hand.n_fingers, setup.hand.n_joints
    shapes = {
        "q": (n_steps, n),
        "tau": (n_steps, n),
        "force_cmd": (n_steps, m, 3),
        "force_meas": (n_steps, m, 3),
        "contact_mask": (n_steps, m),
        "object_pose": (n_steps, 7),
        "primitive": (n_steps,),
        "qp_status": (n_steps,),
        "fallback": (n_steps,),
    }
    for name, shape in shapes.items():
        assert log.channels[name].shape == shape, name
        np.testing.assert_allclose(log.channel_times(name)[:3], [0.0, 0.001, 0.002])
    assert log.meta["interrupted"] is False
    assert log.meta["robot"] == "trifinger"
    assert np.isfinite(log.channels["tau"]).all()
    assert np.all(np.abs(log.channels["tau"]) <= setup.hand.torque_limit + 1e-12)


def test_execution_tracks_the_forces(run, setup):
    tr = force_tracking(run)
    assert tr["force_rms_rel_steady"] < 0.01
    (steady,) = tr["steady"].values()
    for stats in steady["fingertips"].values():
        assert stats["cmd_rms"] == pytest.approx(np.linalg.norm(setup.pt.forces[0]), rel=1e-3)
    g = grasp_health(run)
    assert g["fallbacks"] == 0
    assert g["lost_contact_events"] == 0
    assert g["object_rotation_rad"] < 0.01


def test_pads_read_the_fingertips_normal_force(run, setup):
    hold = next(p for p in run.meta["schedule"]["phases"] if p["kind"] == "hold")
    frames = (run.time > hold["start"] + 0.3) & (run.time < hold["end"])
    for pad, f in zip(setup.pt.sensors, setup.pt.forces, strict=True):
        normal = float(np.dot(f, setup.layout.normals[setup.layout.index(pad)]) * -1.0)
        np.testing.assert_allclose(run.readings[frames, setup.layout.index(pad)], normal, rtol=0.02)
    # and nothing else is pressed
    others = [i for i, nm in enumerate(setup.layout.names) if nm not in setup.pt.sensors]
    assert run.readings[frames][:, others].max() < 0.02
    # before contact: nothing
    assert run.readings[run.time < 0.5].max() == 0.0


def test_primitive_channel_follows_the_demo(run):
    t = run.channel_times("primitive")
    prim = run.channels["primitive"]
    assert np.all(prim[t < 0.8] == 0)
    assert np.all(prim[(t > 0.9) & (t < 1.95)] == 1)
    assert np.all(prim[t > 2.1] == 0)


def test_contact_reader_matches_the_scene(setup):
    """The executor's contact reader agrees with pbd.robot's fingertip_contacts (after mj_forward)."""
    import mujoco

    scene = setup.scene
    ctl_forces = setup.pt.forces
    scene.reset()
    scene.set_q(setup.q)
    hand = setup.hand
    reader = ContactReader(scene)
    for _ in range(200):
        jac = hand.contact_jacobians(scene.q)
        scene.ctrl = hand.gravity(scene.q) + np.einsum("mi,min->n", ctl_forces, jac)
        mujoco.mj_step(scene.model, scene.data)
    scene.forward()
    reader.read()
    ref = scene.fingertip_contacts()
    np.testing.assert_allclose(reader.forces, ref.forces, atol=1e-9)
    np.testing.assert_array_equal(reader.mask, ref.in_contact)
    np.testing.assert_allclose(reader.points[reader.mask], ref.points[ref.in_contact], atol=1e-12)
    assert reader.mask.all()


class _InterruptingController:
    """Wraps a controller; raises KeyboardInterrupt (a Ctrl-C) at step ``at``."""

    def __init__(self, inner, at):
        self.inner, self.at, self.k = inner, at, 0

    def __getattr__(self, name):
        return getattr(self.inner, name)

    def reset(self):
        self.inner.reset()
        self.k = 0

    def step(self, *args, **kwargs):
        self.k += 1
        if self.k > self.at:
            raise KeyboardInterrupt
        return self.inner.step(*args, **kwargs)


def test_ctrl_c_keeps_what_was_recorded(setup, tmp_path):
    from pbd import logs
    from pbd.control import GraspForceController

    ctl = _InterruptingController(GraspForceController(setup.hand, mu=0.5), at=700)
    log = execute(setup.seq, setup.targets, setup.scene, controller=ctl, progress=False)
    assert log.meta["interrupted"] is True
    assert log.channels["q"].shape[0] == 700
    assert log.time[-1] <= 0.7
    assert log.n_frames == int(np.floor(0.699 * RATE)) + 1
    path = logs.save(log.validate(), tmp_path / "partial.h5") or tmp_path / "partial.h5"
    back = logs.load(tmp_path / "partial.h5")
    assert back.meta["interrupted"] is True
    np.testing.assert_allclose(back.channels["q"], log.channels["q"])
    del path


def test_bad_control_rate(setup):
    with pytest.raises(ConfigError):
        execute(setup.seq, setup.targets, setup.scene, control_rate=300.0, progress=False)


# ------------------------------------------------------------------------------------------- parameters
def test_timing_as_a_mapping_plans_the_same_schedule(setup):
    a = build_schedule(setup.seq, setup.targets, setup.hand, timing=TransitionTiming(contact=0.15, ramp=0.20))
    b = build_schedule(setup.seq, setup.targets, setup.hand, timing={"contact": 0.15, "ramp": 0.20})
    assert a.to_dict() == b.to_dict()
    with pytest.raises(ConfigError, match="timing: unknown transition timing parameter 'contakt'"):
        build_schedule(setup.seq, setup.targets, setup.hand, timing={"contakt": 0.15})


def test_execution_parameters_are_checked_before_any_step(setup):
    with pytest.raises(ConfigError, match=r"ExecutionParams\.time_scale must be > 0"):
        execute(setup.seq, setup.targets, setup.scene, time_scale=0.0, progress=False)
    with pytest.raises(ConfigError, match="not a whole fraction"):
        execute(setup.seq, setup.targets, setup.scene, params={"control_rate": 300.0}, progress=False)
    with pytest.raises(ConfigError, match="params: unknown execution parameter 'rate'"):
        execute(setup.seq, setup.targets, setup.scene, params={"rate": 300.0}, progress=False)


def test_default_controller_comes_from_controller_params(setup, monkeypatch):
    from pbd.control.params import ControllerParams
    from pbd.execution import executor

    built: dict = {}
    real = executor.GraspForceController

    def spy(hand, **kw):
        built.clear()
        built.update(kw)
        return real(hand, **kw)

    monkeypatch.setattr(executor, "GraspForceController", spy)
    sched = build_schedule(setup.seq, setup.targets, setup.hand)
    executor._controller_for(None, setup.scene, setup.targets, sched, {"kp": 0.4}, None)
    assert built["mu"] == 0.5 and built["kp"] == 0.4  # mu from the targets, the rest from ControllerParams
    np.testing.assert_array_equal(built["posture"], sched.initial_posture)  # (stored as a tuple)
    assert built["force_integral_gain"] == ControllerParams().force_integral_gain  # the one default
    executor._controller_for(None, setup.scene, setup.targets, sched, {"mu": 0.7}, 50.0)
    assert built["mu"] == 0.7 and built["force_integral_gain"] == 50.0
    executor._controller_for(None, setup.scene, setup.targets, sched, ControllerParams(kd=0.02), None)
    assert built["mu"] == 0.6 and built["kd"] == 0.02
    np.testing.assert_array_equal(built["posture"], sched.initial_posture)
    with pytest.raises(ConfigError, match="controller_params: unknown controller parameter 'kp_posture'; valid: "):
        executor._controller_for(None, setup.scene, setup.targets, sched, {"kp_posture": 1.0}, None)


def test_a_controller_passed_in_is_used_as_it_is(setup):
    from pbd.control import GraspForceController

    ctl = _InterruptingController(GraspForceController(setup.hand, mu=0.5, force_integral_gain=0.0), at=50)
    log = execute(setup.seq, setup.targets, setup.scene, controller=ctl, progress=False)
    assert log.meta["interrupted"] is True
    assert ctl.inner.force_integral_gain == 0.0  # not overridden by the executor
    with pytest.raises(ConfigError, match="with a controller passed in"):
        execute(setup.seq, setup.targets, setup.scene, controller=ctl, controller_params={"kp": 1.0}, progress=False)
    with pytest.raises(ConfigError, match="with a controller passed in"):
        execute(setup.seq, setup.targets, setup.scene, controller=ctl, force_integral_gain=10.0, progress=False)
