"""Tests of pbd.control.GraspForceController on the Allegro hand (Pinocchio model of pbd.robot)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pbd.control import FrictionPyramid, GraspForceController, minimum_jerk
from pbd.errors import ConfigError
from pbd.robot import load_hand


@pytest.fixture(scope="module")
def hand():
    return load_hand("allegro_right")


def grasp_geometry(hand, q):
    """Inward normals from each fingertip towards a point in front of the palm."""
    tips = hand.fingertip_positions(q)
    centre = tips.mean(axis=0) + np.array([0.02, 0.0, 0.0])
    n = centre - tips
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def material_point_jacobian_fd(hand, q, frame, point, eps=1e-7):
    """Finite-difference Jacobian (3, n) of a point rigidly attached to ``frame`` (independent of pbd)."""
    model, data = hand.model, hand.model.createData()
    fid = model.getFrameId(frame)
    pin.framesForwardKinematics(model, data, q)
    local = data.oMf[fid].actInv(point)
    jac = np.zeros((3, hand.n_joints))
    for i in range(hand.n_joints):
        dq = np.zeros(hand.n_joints)
        dq[i] = eps
        pin.framesForwardKinematics(model, data, q + dq)
        plus = data.oMf[fid].act(local)
        pin.framesForwardKinematics(model, data, q - dq)
        jac[:, i] = (plus - data.oMf[fid].act(local)) / (2 * eps)
    return jac


@pytest.mark.parametrize("robot", ["allegro_right", "trifinger"])
def test_static_contact_torque_reproduces_commanded_force(robot):
    """τ - g = Σ Jᵀ f at the kinematic contact point (tip centre + r n), checked by finite differences."""
    hand = load_hand(robot)
    q = hand.posture("pre_grasp") if "pre_grasp" in hand.postures else 0.5 * (hand.lower + hand.upper)
    n = grasp_geometry(hand, q)
    ctrl = GraspForceController(hand, kp=0.0, kd=0.0, mu=0.8)
    target = 0.4 * n
    ctrl.set_targets(target, None, n, np.ones(hand.n_fingers, bool), ramp_time=0.0)
    tau = ctrl.step(q, np.zeros(hand.n_joints), 0.0)
    last = ctrl.last
    assert last.status == "optimal" and not last.fallback and not last.saturated
    # a feasible target is met exactly: min ‖f − f*‖² + ε‖f‖² gives f = f* / (1 + ε)
    np.testing.assert_allclose(last.forces, target / (1 + 1e-6), rtol=1e-9, atol=1e-12)
    points = hand.fingertip_positions(q) + hand.tip_radius * n
    np.testing.assert_allclose(last.contact_points, points, atol=1e-12)
    expected = hand.gravity(q).copy()
    for j, frame in enumerate(hand.fingertips):
        expected += material_point_jacobian_fd(hand, q, frame, points[j]).T @ last.forces[j]
    np.testing.assert_allclose(tau, expected, atol=1e-7)


def test_measured_contact_points_move_the_jacobian(hand):
    q = hand.posture("pre_grasp")
    n = grasp_geometry(hand, q)
    ctrl = GraspForceController(hand, kp=0.0, kd=0.0, mu=0.8)
    ctrl.set_targets(0.3 * n, None, n, np.ones(4, bool), ramp_time=0.0)
    points = hand.fingertip_positions(q) + np.array([0.003, -0.004, 0.002])
    points[2] = np.nan  # not measured: kinematic point
    tau = ctrl.step(q, np.zeros(hand.n_joints), 0.0, contact_points=points)
    used = ctrl.last.contact_points
    np.testing.assert_allclose(used[[0, 1, 3]], points[[0, 1, 3]])
    np.testing.assert_allclose(used[2], hand.fingertip_positions(q)[2] + hand.tip_radius * n[2])
    expected = hand.gravity(q).copy()
    for j, frame in enumerate(hand.fingertips):
        expected += material_point_jacobian_fd(hand, q, frame, used[j]).T @ ctrl.last.forces[j]
    np.testing.assert_allclose(tau, expected, atol=1e-7)


def test_absurd_targets_respect_torque_limits_and_cones(hand):
    q = hand.posture("pre_grasp")
    n = grasp_geometry(hand, q)
    ctrl = GraspForceController(hand, kp=0.0, kd=0.0, mu=0.5, facets=8, torque_fraction=0.9)
    ctrl.set_targets(200.0 * n + 50.0, None, n, np.ones(4, bool), ramp_time=0.0)
    tau = ctrl.step(q, np.zeros(hand.n_joints), 0.0)
    last = ctrl.last
    assert last.status == "optimal"
    g = hand.gravity(q)
    contact_tau = tau - g
    assert np.all(np.abs(g + contact_tau) <= 0.9 * hand.torque_limit + 1e-6)
    assert np.all(FrictionPyramid(0.5, 8).contains(last.forces, n, tol=1e-7))
    assert np.all(np.einsum("ij,ij->i", last.forces, n) >= -1e-9)
    # some joint is at its QP torque limit: the forces are as large as the limits allow
    assert np.max(np.abs(tau) / hand.torque_limit) == pytest.approx(0.9, abs=1e-6)


def test_infeasible_step_takes_documented_fallback(hand):
    q = hand.posture("pre_grasp")
    n = grasp_geometry(hand, q)
    # 40 N minimum squeeze is far beyond 0.7 N m joints: the QP is infeasible
    ctrl = GraspForceController(hand, kp=0.0, kd=0.0, f_min=40.0, torque_fraction=0.8)
    ctrl.set_targets(45.0 * n, None, n, np.ones(4, bool), ramp_time=0.0)
    tau = ctrl.step(q, np.zeros(hand.n_joints), 0.0)
    last = ctrl.last
    assert last.fallback and ctrl.n_fallbacks == 1 and last.status != "optimal"
    assert np.all(np.isfinite(tau)) and np.all(np.abs(tau) <= hand.torque_limit)
    # fallback forces: along the (cone-projected) targets, scaled into the QP's torque bounds
    directions = last.forces / np.linalg.norm(last.forces, axis=1, keepdims=True)
    np.testing.assert_allclose(directions, n, atol=1e-9)
    g = hand.gravity(q)
    contact_tau = tau - g  # kp = kd = 0: the torque is g + Jᵀ f
    lower = np.minimum(-0.8 * hand.torque_limit - g, 0.0)
    upper = np.maximum(0.8 * hand.torque_limit - g, 0.0)
    assert np.all((contact_tau >= lower - 1e-12) & (contact_tau <= upper + 1e-12))
    # the scale is the largest that fits: one joint sits on its bound
    on_bound = np.isclose(contact_tau, lower, atol=1e-12) | np.isclose(contact_tau, upper, atol=1e-12)
    assert on_bound.any()


def test_nonfinite_state_gives_zero_torque(hand):
    ctrl = GraspForceController(hand)
    q = hand.posture("pre_grasp")
    q[3] = np.nan
    tau = ctrl.step(q, np.zeros(hand.n_joints), 0.0)
    np.testing.assert_array_equal(tau, 0.0)
    assert ctrl.last.fallback and ctrl.last.status == "invalid_input"


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    seed=st.integers(0, 2**31 - 1),
    scale=st.floats(1e-3, 1e4),
    f_min=st.sampled_from([0.0, 0.5, 30.0]),
    solver=st.sampled_from(["daqp", "osqp"]),
    wrench_weight=st.sampled_from([0.0, 1e3]),
    integral_gain=st.sampled_from([0.0, 100.0, 1e4]),
)
def test_torques_always_finite_and_within_limits(hand, seed, scale, f_min, solver, wrench_weight, integral_gain):
    rng = np.random.default_rng(seed)
    ctrl = GraspForceController(
        hand,
        f_min=f_min,
        solver=solver,
        kp=rng.uniform(0, 5),
        kd=rng.uniform(0, 1),
        force_gain=rng.uniform(0, 2),
        wrench_weight=wrench_weight,
        force_integral_gain=integral_gain,
    )
    span = hand.upper - hand.lower
    q = rng.uniform(hand.lower - 0.2 * span, hand.upper + 0.2 * span)
    dq = rng.normal(scale=5.0, size=hand.n_joints)
    n = rng.normal(size=(4, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    forces = scale * rng.normal(size=(4, 3))
    active = rng.random(4) < 0.7
    wrench = scale * rng.normal(size=6)
    ctrl.set_targets(forces, None, n, active, ramp_time=float(rng.uniform(0, 0.01)), wrench=wrench)
    meas = scale * rng.normal(size=(4, 3))
    for k in range(3):
        tau = ctrl.step(q, dq, 0.005 * k, measured_forces=meas)
        assert tau.shape == (hand.n_joints,)
        assert np.all(np.isfinite(tau))
        assert np.all(np.abs(tau) <= hand.torque_limit)
        assert np.all(np.isfinite(ctrl.last.forces))


def test_target_ramp_is_minimum_jerk(hand):
    q = hand.posture("pre_grasp")
    n = grasp_geometry(hand, q)
    ctrl = GraspForceController(hand, ramp_time=0.1)
    dq = np.zeros(hand.n_joints)
    ctrl.set_targets(0.2 * n, None, n, np.ones(4, bool), ramp_time=0.0)
    ctrl.step(q, dq, 1.0)
    ctrl.set_targets(0.6 * n, None, n, np.ones(4, bool))
    for dt in (0.0, 0.025, 0.05, 0.1, 0.2):
        ctrl.step(q, dq, 1.0 + dt)
        s = minimum_jerk(dt / 0.1)
        np.testing.assert_allclose(ctrl.last.targets, (0.2 + 0.4 * s) * n, atol=1e-12)
    assert minimum_jerk(0.5) == pytest.approx(0.5)
    h = 1e-6
    assert (minimum_jerk(h) - minimum_jerk(0.0)) / h == pytest.approx(0.0, abs=1e-6)
    assert (minimum_jerk(1.0) - minimum_jerk(1.0 - h)) / h == pytest.approx(0.0, abs=1e-6)


def test_release_ramps_force_down_then_follows_posture(hand):
    q = hand.posture("pre_grasp")
    n = grasp_geometry(hand, q)
    dq = np.zeros(hand.n_joints)
    ctrl = GraspForceController(hand, kp=0.2, kd=0.01, ramp_time=0.05)
    ctrl.set_targets(0.3 * n, None, n, np.ones(4, bool), ramp_time=0.0)
    ctrl.step(q, dq, 0.0)
    release = np.array([True, True, True, False])  # thumb lets go
    ctrl.set_targets(np.where(release[:, None], 0.3 * n, 0.0), None, n, release)
    ctrl.step(q, dq, 0.01)  # the ramp starts at the first step after set_targets
    ctrl.step(q, dq, 0.035)
    assert ctrl.last.active[3]  # still ramping its force down: half way (minimum jerk s(0.5) = 0.5)
    assert np.linalg.norm(ctrl.last.targets[3]) == pytest.approx(0.15, rel=1e-12)
    assert np.linalg.norm(ctrl.last.forces[3]) == pytest.approx(0.15, rel=1e-5)
    ctrl.step(q, dq, 0.06)
    ctrl.step(q, dq, 0.07)
    assert not ctrl.last.active[3]
    np.testing.assert_allclose(ctrl.last.forces[3], 0.0, atol=1e-12)
    # the thumb's joints now get exactly gravity + posture PD
    thumb = hand.finger_joints[3]
    q_des = np.clip(hand.posture("open"), hand.lower, hand.upper)
    ctrl.set_posture(q_des, kp=0.2, kd=0.01)
    dq = np.full(hand.n_joints, 0.1)
    tau = ctrl.step(q, dq, 0.08)
    expected = hand.gravity(q) + 0.2 * (q_des - q) - 0.01 * dq
    np.testing.assert_allclose(tau[thumb], np.clip(expected, -0.7, 0.7)[thumb], atol=1e-12)


def test_posture_term_acts_in_the_contact_null_space(hand):
    q = hand.posture("pre_grasp") + 0.05
    n = grasp_geometry(hand, q)
    dq = np.zeros(hand.n_joints)
    base = GraspForceController(hand, kp=0.0, kd=0.0)
    with_posture = GraspForceController(hand, kp=0.3, kd=0.0, posture=hand.posture("open"))
    for c in (base, with_posture):
        c.set_targets(0.3 * n, None, n, np.ones(4, bool), ramp_time=0.0)
    t0, t1 = base.step(q, dq, 0.0), with_posture.step(q, dq, 0.0)
    extra = t1 - t0
    assert np.linalg.norm(extra) > 1e-3
    # the extra torque produces no static contact force: J · Δτ ≈ 0 for every contact
    for j, frame in enumerate(hand.fingertips):
        jac = material_point_jacobian_fd(hand, q, frame, base.last.contact_points[j])
        f_equiv = np.linalg.lstsq(jac.T, extra, rcond=None)[0]
        assert np.linalg.norm(f_equiv) < 1e-5  # [N]; leak of the damped projector (λ = 1e-5) ∝ λ²


def test_force_feedback_adds_jacobian_transpose_of_error(hand):
    q = hand.posture("pre_grasp")
    n = grasp_geometry(hand, q)
    dq = np.zeros(hand.n_joints)
    ff = GraspForceController(hand, kp=0.0, kd=0.0)
    fb = GraspForceController(hand, kp=0.0, kd=0.0, force_gain=0.5)
    for c in (ff, fb):
        c.set_targets(0.3 * n, None, n, np.ones(4, bool), ramp_time=0.0)
    measured = np.full((4, 3), np.nan)
    measured[0] = 0.1 * n[0]
    t_ff = ff.step(q, dq, 0.0)
    t_fb = fb.step(q, dq, 0.0, measured_forces=measured)
    jac = material_point_jacobian_fd(hand, q, hand.fingertips[0], ff.last.contact_points[0])
    np.testing.assert_allclose(t_fb - t_ff, 0.5 * jac.T @ (ff.last.forces[0] - measured[0]), atol=1e-7)


@pytest.mark.parametrize(("solver", "fast_path"), [("osqp", True), ("daqp", False), ("clarabel", True)])
def test_solvers_agree(hand, solver, fast_path):
    q = hand.posture("pre_grasp")
    n = grasp_geometry(hand, q)
    dq = np.zeros(hand.n_joints)
    ref = GraspForceController(hand, kp=0.0, kd=0.0)
    other = GraspForceController(hand, kp=0.0, kd=0.0, solver=solver, fast_path=fast_path)
    for c in (ref, other):
        c.set_targets(100.0 * n, None, n, np.ones(4, bool), ramp_time=0.0)  # torque-limited: active rows
    t_ref, t_other = ref.step(q, dq, 0.0), other.step(q, dq, 0.0)
    assert other.last.status in ("optimal", "inaccurate")
    np.testing.assert_allclose(other.last.forces, ref.last.forces, atol=2e-3)
    np.testing.assert_allclose(t_other, t_ref, atol=2e-4)


def test_bad_arguments(hand):
    with pytest.raises(ConfigError, match="installed solvers"):
        GraspForceController(hand, solver="nope")
    ctrl = GraspForceController(hand)
    with pytest.raises(ValueError, match=r"\(4, 3\)"):
        ctrl.set_targets(np.zeros((3, 3)), None, np.zeros((3, 3)))
    with pytest.raises(ValueError, match="zero normal"):
        ctrl.set_targets(np.ones((4, 3)), None, np.zeros((4, 3)), np.ones(4, bool))


def test_closed_loop_mujoco_grasp_tracks_commanded_forces(hand):
    """In MuJoCo, the fingertip forces on the prism follow the commanded forces and the prism is held."""
    import mujoco

    from pbd.control import optimal_contact_forces
    from pbd.robot.grasp_posture import ContactSpec, contact_targets, grasp_posture
    from pbd.robot.scene import build_scene
    from pbd.sensing import matsuo_prism

    layout = matsuo_prism()
    scene = build_scene(hand, layout, fixture="free")
    # a grasp known to balance at the hand's cage pose (fingers on top, thumb under their centroid)
    contacts = [ContactSpec(f, p) for f, p in zip(hand.fingers, ("f4p7", "f4p5", "f4p3", "f1p5"), strict=True)]
    q0 = grasp_posture(hand, scene, contacts)
    fingers, points, outward, _ = contact_targets(hand, scene, contacts)
    order = np.argsort(fingers)
    points, normals = points[order], -outward[order]
    start = scene.object_pose[:3].copy()
    weight = np.array([0.0, 0.0, layout.object["mass"] * 9.81, 0.0, 0.0, 0.0])
    targets = optimal_contact_forces(points, normals, 0.5, weight, f_min=1.0, origin=start).forces
    scene.set_q(q0)
    ctrl = GraspForceController(hand, mu=0.8, posture=q0, ramp_time=0.2)
    ctrl.set_targets(targets, points, normals, np.ones(4, bool))
    m, d = scene.model, scene.data
    ix = scene._ix
    for _ in range(500):
        scene.forward()
        tips = scene.fingertip_contacts()
        measured_points = np.where(tips.in_contact[:, None], tips.points, np.nan)
        d.ctrl[ix.act] = ctrl.step(d.qpos[ix.qpos], d.qvel[ix.dof], d.time, contact_points=measured_points)
        mujoco.mj_step(m, d)
    scene.forward()
    tips = scene.fingertip_contacts()
    assert tips.in_contact.all()
    assert ctrl.n_fallbacks == 0 and ctrl.last.status == "optimal"
    # the commanded forces still hold the prism's weight (targets within the torque limits)
    assert ctrl.last.forces[:, 2].sum() == pytest.approx(weight[2], rel=0.02)
    # measured force on the object vs command: same direction and size within 0.5 N (≈ 10 % of the total)
    assert np.max(np.linalg.norm(tips.forces - ctrl.last.forces, axis=1)) < 0.5
    assert np.linalg.norm(scene.object_pose[:3] - start) < 0.01  # held: moved less than 1 cm in 0.5 s


def test_first_targets_need_normals(hand):
    ctrl = GraspForceController(hand)
    with pytest.raises(ValueError, match="needs normals"):
        ctrl.set_targets(np.ones((4, 3)))
    ctrl.set_targets(np.zeros((4, 3)))  # nothing active: posture only, fine
    tau = ctrl.step(hand.posture("pre_grasp"), np.zeros(hand.n_joints), 0.0)
    assert not ctrl.last.active.any() and np.all(np.abs(tau) <= hand.torque_limit)


def test_qp_problem_reproduces_the_step_with_an_independent_solver(hand):
    import qpsolvers
    import scipy.sparse as sp

    q = hand.posture("pre_grasp")
    n = grasp_geometry(hand, q)
    ctrl = GraspForceController(hand)
    ctrl.set_targets(100.0 * n, None, n, np.ones(4, bool), ramp_time=0.0)  # torque-limited
    ctrl.step(q, np.zeros(hand.n_joints), 0.0)
    problem = ctrl.qp_problem()
    problem = qpsolvers.Problem(sp.csc_matrix(problem.P), problem.q, sp.csc_matrix(problem.G), problem.h)
    x = qpsolvers.solve_problem(problem, solver="clarabel").x
    np.testing.assert_allclose(x.reshape(4, 3), ctrl.last.forces, atol=1e-5)


def test_soft_wrench_term_approaches_the_grasp_force_qp(hand):
    """Zero force targets + a heavy soft wrench term -> the minimum-norm forces with G f = w (GFO)."""
    from pbd.control import grasp_matrix, optimal_contact_forces

    q = hand.posture("pre_grasp")
    n = grasp_geometry(hand, q)
    points = hand.fingertip_positions(q) + hand.tip_radius * n
    origin = points.mean(axis=0)
    wrench = np.array([0.0, 0.0, 0.3, 0.0, 0.0, 0.0])
    exact = optimal_contact_forces(points, n, 0.8, wrench, facets=8, origin=origin).forces
    errors = []
    for rho in (1e2, 1e4):
        ctrl = GraspForceController(hand, kp=0.0, kd=0.0, mu=0.8, wrench_weight=rho)
        ctrl.set_targets(np.zeros((4, 3)), points, n, np.ones(4, bool), ramp_time=0.0, wrench=wrench, origin=origin)
        ctrl.step(q, np.zeros(hand.n_joints), 0.0)
        assert ctrl.last.status == "optimal" and not ctrl.last.saturated
        errors.append(np.abs(ctrl.last.forces - exact).max())
        achieved = grasp_matrix(points, origin) @ ctrl.last.forces.reshape(-1)
        assert np.abs(achieved - wrench).max() < 1.0 / rho
    assert errors[1] < 1e-4 and errors[1] < errors[0] / 50  # converges as O(1/ρ)
    # repeated steps at the same state give the same forces (the QP data is rebuilt, not accumulated)
    for solver in ("daqp", "osqp"):
        ctrl = GraspForceController(hand, kp=0.0, kd=0.0, mu=0.8, wrench_weight=1e2, solver=solver)
        ctrl.set_targets(np.zeros((4, 3)), points, n, np.ones(4, bool), ramp_time=0.0, wrench=wrench, origin=origin)
        first = [ctrl.step(q, np.zeros(hand.n_joints), 0.001 * k) for k in range(10)]
        np.testing.assert_allclose(first[-1], first[0], atol=1e-6)
    # targets that already apply the wrench are left alone
    ctrl = GraspForceController(hand, kp=0.0, kd=0.0, mu=0.8, wrench_weight=1e3)
    ctrl.set_targets(exact, points, n, np.ones(4, bool), ramp_time=0.0, wrench=wrench, origin=origin)
    ctrl.step(q, np.zeros(hand.n_joints), 0.0)
    np.testing.assert_allclose(ctrl.last.forces, exact, atol=1e-5)


def test_reset_forgets_targets_and_counters(hand):
    q = hand.posture("pre_grasp")
    n = grasp_geometry(hand, q)
    ctrl = GraspForceController(hand, f_min=40.0)
    ctrl.set_targets(45.0 * n, None, n, np.ones(4, bool), ramp_time=0.0)
    ctrl.step(q, np.zeros(hand.n_joints), 0.0)
    assert ctrl.n_fallbacks == 1
    ctrl.reset()
    assert ctrl.n_fallbacks == 0 and ctrl.n_steps == 0 and ctrl.last is None and not ctrl.active.any()
    tau = ctrl.step(q, np.zeros(hand.n_joints), 0.0)
    assert ctrl.last.status == "optimal" and not ctrl.last.active.any()
    np.testing.assert_allclose(tau, np.clip(hand.gravity(q) + ctrl.kp * (ctrl.posture - q), -0.7, 0.7), atol=1e-12)


def test_inactive_rows_may_be_nan(hand):
    q = hand.posture("pre_grasp")
    n = grasp_geometry(hand, q)
    forces, normals = 0.3 * n, n.copy()
    forces[2] = np.nan
    normals[2] = np.nan
    ctrl = GraspForceController(hand)
    ctrl.set_targets(forces, None, normals)  # default active: finite, non-zero rows
    np.testing.assert_array_equal(ctrl.active, [True, True, False, True])
    tau = ctrl.step(q, np.zeros(hand.n_joints), 0.0)
    assert np.all(np.isfinite(tau)) and np.all(ctrl.last.forces[2] == 0.0)
    with pytest.raises(ValueError, match="not finite"):
        ctrl.set_targets(forces, None, normals, np.ones(4, bool))


def test_wrong_state_shape_raises(hand):
    ctrl = GraspForceController(hand)
    with pytest.raises(ValueError, match=r"\(16,\)"):
        ctrl.step(np.zeros(9), np.zeros(9), 0.0)


def test_last_is_one_record_overwritten_by_each_step(hand):
    q = hand.posture("pre_grasp")
    n = grasp_geometry(hand, q)
    ctrl = GraspForceController(hand, ramp_time=0.1)
    ctrl.set_targets(0.4 * n, None, n, np.ones(4, bool))
    dq = np.zeros(hand.n_joints)
    tau0 = ctrl.step(q, dq, 0.0)
    first = ctrl.last
    snapshot = first.copy()
    tau1 = ctrl.step(q, dq, 0.05)
    assert ctrl.last is first  # same object, new contents
    assert snapshot.t == 0.0 and ctrl.last.t == 0.05
    np.testing.assert_array_equal(snapshot.tau, tau0)
    np.testing.assert_array_equal(ctrl.last.tau, tau1)
    np.testing.assert_allclose(snapshot.targets, 0.0, atol=1e-15)  # ramp start
    np.testing.assert_allclose(ctrl.last.targets, minimum_jerk(0.5) * 0.4 * n, atol=1e-12)
    assert not np.shares_memory(snapshot.forces, ctrl.last.forces)
    assert tau0 is not tau1  # the returned torque is a new array every step


def test_jacobians_property_is_the_contact_point_jacobian(hand):
    q = hand.posture("pre_grasp") + 0.03
    n = grasp_geometry(hand, q)
    ctrl = GraspForceController(hand)
    active = np.array([True, False, True, True])
    ctrl.set_targets(0.3 * n, None, n, active, ramp_time=0.0)
    ctrl.step(q, np.zeros(hand.n_joints), 0.0)
    jac = ctrl.jacobians
    assert jac.shape == (4, 3, hand.n_joints) and not jac.flags.writeable
    for j, frame in enumerate(hand.fingertips):
        expected = material_point_jacobian_fd(hand, q, frame, ctrl.last.contact_points[j]) if active[j] else 0.0
        np.testing.assert_allclose(jac[j], expected, atol=1e-7)
    with pytest.raises(ValueError):
        jac[0, 0, 0] = 1.0


def test_integral_force_feedback_accumulates_clamps_and_resets(hand):
    """z ← clip(z + K_i Δt (f_cmd − f_meas), ±(b + b_rel |f|)); τ gains Jᵀ z; resets as documented."""
    q = hand.posture("pre_grasp")
    n = grasp_geometry(hand, q)
    dq = np.zeros(hand.n_joints)
    target = 0.5 * n
    ki, dt = 100.0, 1e-3
    ctrl = GraspForceController(
        hand, kp=0.0, kd=0.0, force_integral_gain=ki, integral_bound=0.05, integral_bound_rel=0.1
    )
    plain = GraspForceController(hand, kp=0.0, kd=0.0)
    for c in (ctrl, plain):
        c.set_targets(target, None, n, np.ones(4, bool), ramp_time=0.0)
    measured = 0.9 * target  # the contacts deliver 10 % less than commanded
    tau_first = ctrl.step(q, dq, 0.0, measured_forces=measured)  # nothing to integrate yet
    np.testing.assert_array_equal(tau_first, plain.step(q, dq, 0.0))
    f_cmd = ctrl.last.forces.copy()
    ctrl.step(q, dq, dt, measured_forces=measured)
    np.testing.assert_allclose(ctrl.integral, ki * dt * (f_cmd - measured), rtol=1e-12)
    tau = ctrl.step(q, dq, 2 * dt, measured_forces=measured)
    z = ctrl.integral
    np.testing.assert_allclose(z, 2 * ki * dt * (f_cmd - measured), rtol=1e-9)
    extra = sum(ctrl.jacobians[j].T @ z[j] for j in range(4))
    np.testing.assert_allclose(tau - plain.step(q, dq, 2 * dt), extra, atol=1e-9)
    # anti-windup: each component bounded by b + b_rel |f| (|f| = 0.5 N here)
    for k in range(3, 200):
        ctrl.step(q, dq, k * dt, measured_forces=measured)
    bound = 0.05 + 0.1 * 0.5
    assert np.abs(ctrl.integral).max() == pytest.approx(bound, rel=1e-12)
    # contact loss (NaN row = not measured) resets that contact only
    lost = measured.copy()
    lost[1] = np.nan
    ctrl.step(q, dq, 0.2, measured_forces=lost)
    assert np.all(ctrl.integral[1] == 0.0) and np.abs(ctrl.integral[0]).max() > 0
    # re-expressing the same targets keeps it; releasing a contact or reset_integral=True clears it
    ctrl.set_targets(target, None, n, np.ones(4, bool), ramp_time=0.0)
    assert np.abs(ctrl.integral[0]).max() > 0
    ctrl.set_targets(target, None, n, np.array([False, True, True, True]), ramp_time=0.0)
    assert np.all(ctrl.integral[0] == 0.0) and np.abs(ctrl.integral[2]).max() > 0
    ctrl.set_targets(target, None, n, np.array([False, True, True, True]), ramp_time=0.0, reset_integral=True)
    assert np.all(ctrl.integral == 0.0)
    ctrl.reset()
    assert np.all(ctrl.integral == 0.0)
    with pytest.raises(ValueError, match="force_integral_gain"):
        GraspForceController(hand, force_integral_gain=-1.0)


@pytest.mark.parametrize("friction", [True, False])
def test_integral_force_feedback_removes_the_joint_friction_error_in_mujoco(hand, friction):
    """Prism fixed in the world, Allegro pressing it: joint friction (MuJoCo frictionloss 0.01 N·m)
    leaves a steady force error under feed-forward control; the integral term removes it."""
    import mujoco

    from pbd.control import optimal_contact_forces
    from pbd.robot.grasp_posture import ContactSpec, contact_targets, grasp_posture
    from pbd.robot.scene import build_scene
    from pbd.sensing import matsuo_prism

    layout = matsuo_prism()
    scene = build_scene(hand, layout, fixture="fixed")
    # a grasp known to balance at the hand's cage pose (fingers on top, thumb under their centroid)
    contacts = [ContactSpec(f, p) for f, p in zip(hand.fingers, ("f4p7", "f4p5", "f4p3", "f1p5"), strict=True)]
    q0 = grasp_posture(hand, scene, contacts)
    fingers, points, outward, _ = contact_targets(hand, scene, contacts)
    order = np.argsort(fingers)
    points, normals = points[order], -outward[order]
    weight = np.array([0.0, 0.0, layout.object["mass"] * 9.81, 0.0, 0.0, 0.0])
    targets = optimal_contact_forces(points, normals, 0.5, weight, f_min=2.0, origin=scene.object_pose[:3]).forces
    m, d = scene.model, scene.data
    ix = scene._ix
    assert np.all(m.dof_frictionloss[ix.dof] == pytest.approx(0.01))
    if not friction:
        m.dof_frictionloss[ix.dof] = 0.0
    steady = {}
    for ki in (0.0, 100.0):
        scene.reset()
        scene.set_q(q0)
        ctrl = GraspForceController(hand, mu=0.8, posture=q0, ramp_time=0.1, force_integral_gain=ki)
        ctrl.set_targets(targets, points, normals, np.ones(4, bool))
        errors = []
        for k in range(400):
            scene.forward()  # contact forces of the previous command at the current state
            tips = scene.fingertip_contacts()
            if k >= 250:
                rel = np.linalg.norm(tips.forces - ctrl.last.forces, axis=1) / np.linalg.norm(ctrl.last.forces, axis=1)
                errors.append(rel)
            pts = np.where(tips.in_contact[:, None], tips.points, np.nan)
            d.ctrl[ix.act] = ctrl.step(
                d.qpos[ix.qpos], d.qvel[ix.dof], d.time, measured_forces=tips.forces, contact_points=pts
            )
            mujoco.mj_step(m, d)
        assert ctrl.n_fallbacks == 0
        steady[ki] = float(np.max(errors))  # worst fingertip, worst step of the last 0.15 s
    if friction:
        assert steady[0.0] > 0.02  # measured 3.6 %: the friction error
        assert steady[100.0] < 0.2 * steady[0.0]  # measured 0.42 %
    else:
        assert steady[0.0] < 0.005  # measured 0.13 %: without joint friction there is little to remove
