"""Tests of the parts GraspForceController composes, each against an independent computation,
and of the controller's promise that a step allocates nothing that stays."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from pbd.control import FrictionPyramid, GraspForceController, grasp_matrix
from pbd.control.backends import INF
from pbd.control.force_qp import ContactForceQP
from pbd.control.integral_feedback import IntegralForceFeedback
from pbd.control.soft_wrench import SoftWrenchTerm
from pbd.control.step_record import ControllerStep
from pbd.control.torque_law import TorqueLaw
from pbd.errors import PbdError
from pbd.robot import load_hand


@pytest.fixture(scope="module")
def hand():
    return load_hand("allegro_right")


def _unit(rng, m):
    n = rng.normal(size=(m, 3))
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def test_contact_force_qp_rows_and_bounds():
    rng = np.random.default_rng(0)
    m, n, k = 3, 5, 6
    pyramid = FrictionPyramid(0.7, k)
    tau_bound = rng.uniform(0.5, 1.0, n)
    qp = ContactForceQP(m, n, pyramid, tau_bound, 1e-6, "daqp", True)
    normals = _unit(rng, m)
    qp.set_normal_rows(normals, np.arange(m))
    qp.set_mode_bounds(np.array([True, False, True]), 0.5, 4.0)
    jstack = rng.normal(size=(3 * m, n))
    g = rng.normal(scale=0.3, size=n)
    qp.set_torque_rows(jstack, g)
    assert qp.set_targets(np.ones((m, 3)), final=True) and not qp.set_targets(np.zeros((m, 3)), final=True)
    np.testing.assert_array_equal(qp.c, -2.0)  # frozen once final, until unfreeze
    qp.unfreeze()
    assert qp.set_targets(np.zeros((m, 3)), final=False)
    facets = pyramid.facet_rows(normals)
    for j in range(m):
        block = qp.a[j * k : (j + 1) * k]
        np.testing.assert_array_equal(block[:, 3 * j : 3 * j + 3], facets[j])
        assert not np.delete(block, np.s_[3 * j : 3 * j + 3], axis=1).any()
        np.testing.assert_array_equal(qp.a[m * k + j, 3 * j : 3 * j + 3], normals[j])
    np.testing.assert_array_equal(qp.a[m * k + m :], jstack.T)
    np.testing.assert_array_equal(qp.lower[m * k : m * k + m], [0.5, 0.0, 0.5])
    np.testing.assert_array_equal(qp.upper[m * k : m * k + m], 4.0)
    assert np.all(qp.lower[: m * k] == -INF) and np.all(qp.upper[: m * k] == 0.0)
    np.testing.assert_array_equal(qp.lower_tau, np.minimum(-tau_bound - g, 0.0))
    np.testing.assert_array_equal(qp.upper_tau, np.maximum(tau_bound - g, 0.0))
    # the solve agrees with an independent solver on the exported problem
    import qpsolvers

    x, status, _ = qp.solve(None, True)
    assert status == "optimal"
    ref = qpsolvers.solve_problem(qp.problem(), solver="clarabel").x
    np.testing.assert_allclose(x, ref, atol=1e-4)  # interior point vs active set


def test_soft_wrench_term_is_rho_norm_of_the_scaled_wrench_error():
    rng = np.random.default_rng(1)
    m, rho, length = 4, 30.0, 0.05
    h = 2.0 * np.eye(3 * m)
    term = SoftWrenchTerm(m, rho, length, h)
    points, origin = rng.normal(scale=0.05, size=(m, 3)), rng.normal(scale=0.05, size=3)
    w = rng.normal(size=6)
    term.set(w, origin, 0.0, np.zeros((m, 3)), points)
    assert term.on
    active = np.array([True, True, False, True])
    c0 = rng.normal(size=3 * m)
    c = c0.copy()
    hess = term.add_to(c, points, active, 0.0)
    # independent: ρ‖S(G_a f − w)‖² = ρ fᵀ G_sᵀ G_s f − 2ρ (S w)ᵀ G_s f + const, G_s = S G diag(active)
    s = np.diag([1, 1, 1, 1 / length, 1 / length, 1 / length])
    gs = s @ grasp_matrix(points, origin) @ np.diag(np.repeat(active, 3).astype(float))
    np.testing.assert_allclose(hess, h + 2 * rho * gs.T @ gs, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(c, c0 - 2 * rho * gs.T @ (s @ w), rtol=1e-12, atol=1e-12)
    term.set(None, None, 0.0, np.zeros((m, 3)), points)
    assert not term.on
    assert not SoftWrenchTerm(m, 0.0, length, h).on  # ρ = 0: never on


def test_soft_wrench_ramp_starts_from_the_wrench_of_the_current_forces():
    rng = np.random.default_rng(2)
    m = 3
    term = SoftWrenchTerm(m, 1.0, 1.0, np.eye(3 * m))
    points, forces = rng.normal(size=(m, 3)), rng.normal(size=(m, 3))
    start = grasp_matrix(points) @ forces.reshape(-1)
    term.set(np.zeros(6), None, 1.0, forces, points)
    c = np.zeros(3 * m)
    term.add_to(c, points, np.ones(m, bool), 0.0)  # ramp at s = 0: the start wrench
    gs = grasp_matrix(points)
    np.testing.assert_allclose(c, -2.0 * gs.T @ start, rtol=1e-12, atol=1e-12)


def test_torque_law_matches_the_closed_form():
    rng = np.random.default_rng(3)
    m, n = 2, 6
    limit = np.full(n, 100.0)
    kp, kd, kf, damping, lam = 0.7, 0.05, 0.3, 0.02, 1e-2
    law = TorqueLaw(
        m, limit, -np.ones(n), np.ones(n), kp=kp, kd=kd, force_gain=kf, joint_damping=damping, singular_damping=lam
    )
    q_des = rng.uniform(-0.5, 0.5, n)
    law.set_posture(q_des)
    q, dq, g = rng.normal(size=n), rng.normal(size=n), rng.normal(size=n)
    jstack, f = rng.normal(size=(3 * m, n)), rng.normal(size=(m, 3))
    meas = f + rng.normal(scale=0.1, size=(m, 3))
    meas[1] = np.nan  # not measured: no proportional feedback on contact 1
    z = rng.normal(scale=0.1, size=3 * m)
    active = np.ones(m, bool)
    tau = law.torque(q, dq, g, (jstack, f), meas, active, z)
    tau_p = kp * (q_des - q) - kd * dq
    null = np.eye(n) - jstack.T @ np.linalg.solve(jstack @ jstack.T + lam**2 * np.eye(3 * m), jstack)
    err = (f - meas).reshape(-1)
    err[3:] = 0.0
    expected = g + jstack.T @ f.reshape(-1) + null @ tau_p + kf * jstack.T @ err + jstack.T @ z - damping * dq
    np.testing.assert_allclose(tau, expected, rtol=1e-10, atol=1e-12)
    # no contact: gravity + posture PD − damping
    np.testing.assert_allclose(law.torque(q, dq, g, None, None, active, None), g + tau_p - damping * dq, atol=1e-15)
    clipped, saturated = law.clip(np.array([150.0, -150.0, 1.0, 0.0, 0.0, 0.0]))
    np.testing.assert_array_equal(clipped, [100.0, -100.0, 1.0, 0.0, 0.0, 0.0])
    assert saturated and law.clip(np.full(n, np.nan)) is None
    assert law.clip(np.ones(n))[1] is False


def test_integral_feedback_update_clamp_and_resets():
    m, gain = 2, 50.0
    integ = IntegralForceFeedback(m, gain, bound=0.1, bound_rel=0.5)
    goal = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    integ.set_bounds(np.zeros((m, 3)), goal)  # bounds 0.1 + 0.5 |f| = 0.6 and 0.1 N
    prev = ControllerStep(
        0.0, np.zeros(3), goal.copy(), goal.copy(), np.zeros((m, 3)), np.ones(m, bool), "", False, 0, False
    )
    measured = np.array([[0.9, 0.0, 0.0], [0.0, 0.0, -0.5]])
    active = np.ones(m, bool)
    integ.integrate(0.0, measured, prev, active, steady=True)  # first call: only the time
    assert not integ.any and integ.time == 0.0
    integ.integrate(0.002, measured, prev, active, steady=True)
    np.testing.assert_allclose(integ.z, [[0.1 * 0.1, 0, 0], [0, 0, 0.1 * 0.5]], rtol=1e-12)
    for k in range(2, 100):
        integ.integrate(0.002 * k, measured, prev, active, steady=True)
    np.testing.assert_allclose(integ.z, [[0.6, 0, 0], [0, 0, 0.1]], rtol=1e-12)  # clamped per contact
    lost = measured.copy()
    lost[0] = np.nan
    integ.integrate(0.1, lost, prev, active, steady=True)
    assert np.all(integ.z[0] == 0.0) and integ.z[1, 2] == pytest.approx(0.1)
    integ.idle(0.2)
    assert not integ.any and np.all(integ.z == 0.0)


def _allocation_growth(ctrl, q, dq, measured, points, n_warm=300, n_steps=1500):
    """Bytes still allocated after ``n_steps`` more steps than after ``n_warm`` (tracemalloc)."""
    for k in range(n_warm):
        ctrl.step(q, dq, 1e-3 * k, measured_forces=measured, contact_points=points)
    tracemalloc.start()
    try:
        before = tracemalloc.get_traced_memory()[0]
        for k in range(n_warm, n_warm + n_steps):
            ctrl.step(q, dq, 1e-3 * k, measured_forces=measured, contact_points=points)
        after = tracemalloc.get_traced_memory()[0]
    finally:
        tracemalloc.stop()
    return after - before


@pytest.mark.parametrize(
    ("case", "params"),
    [
        ("feed-forward", {"force_integral_gain": 0.0}),
        ("measured + integral", {}),
        ("soft wrench + force gain", {"wrench_weight": 100.0, "force_gain": 0.2}),
        ("osqp", {"solver": "osqp"}),
        ("no contact", {}),
    ],
)
def test_steps_allocate_nothing_that_stays(hand, case, params):
    q = hand.posture("pre_grasp")
    tips = hand.fingertip_positions(q)
    n = tips.mean(axis=0) + np.array([0.02, 0.0, 0.0]) - tips
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    ctrl = GraspForceController(hand, **params)
    active = np.zeros(4, bool) if case == "no contact" else np.ones(4, bool)
    wrench = np.array([0.0, 0.0, 0.5, 0.0, 0.0, 0.0]) if "wrench" in case else None
    ctrl.set_targets(0.3 * n, None, n, active, ramp_time=0.05, wrench=wrench)
    measured = None if case == "feed-forward" else 0.28 * n
    points = None if case == "feed-forward" else tips + 0.01 * n
    growth = _allocation_growth(ctrl, q, np.zeros(hand.n_joints), measured, points)
    assert ctrl.n_fallbacks == 0
    # a leak of one array per step would keep >= 1500 * 100 B; a few live temporaries (the solver's) are fine
    assert growth < 16384, f"{case}: {growth} bytes kept after 1500 steps"


def test_bad_inputs_are_one_line_control_input_errors(hand):
    from pbd.control import ControlInputError

    q = hand.posture("pre_grasp")
    n = np.tile([1.0, 0.0, 0.0], (4, 1))
    ctrl = GraspForceController(hand, force_gain=0.5, wrench_weight=1.0)
    cases = [
        (lambda: ctrl.set_targets("lots", None, n), "forces must be a numeric array"),
        (lambda: ctrl.set_targets(n, np.zeros(5), n), r"points must be a \(4, 3\) array \[m\]"),
        (lambda: ctrl.set_targets(n, None, n, ramp_time=-1.0), "ramp_time must be a number of seconds >= 0"),
        (lambda: ctrl.set_targets(n, None, n, ramp_time="slow"), "ramp_time"),
        (
            lambda: ctrl.set_targets(n, None, n, wrench=np.zeros(6), origin=np.zeros(2)),
            r"origin must be a \(3,\) array",
        ),
        (lambda: ctrl.set_targets(n, None, n, wrench="up"), "wrench must be a numeric array"),
        (lambda: ctrl.set_posture([0.0, 1.0]), r"posture must be a finite \(16,\) vector"),
        (lambda: ctrl.set_posture("closed_fist"), "no posture 'closed_fist'"),
        (lambda: ctrl.set_posture(q, kp=np.ones(2)), "kp must be finite and >= 0"),
        (lambda: grasp_matrix(np.zeros((2, 3)), out=np.zeros((6, 5))), r"out must be a C-contiguous \(6, 6\) array"),
    ]
    for call, message in cases:
        with pytest.raises(PbdError, match=message) as info:
            call()
        assert "\n" not in str(info.value)
    ctrl.set_targets(0.3 * n, None, n, np.ones(4, bool), ramp_time=0.0)
    with pytest.raises(ControlInputError, match=r"contact_points must be a \(4, 3\) array \[m\], got shape \(5,\)"):
        ctrl.step(q, np.zeros(hand.n_joints), 0.0, contact_points=np.zeros(5))
    with pytest.raises(ControlInputError, match=r"measured_forces must be a \(4, 3\) array \[N\]"):
        ctrl.step(q, np.zeros(hand.n_joints), 0.0, measured_forces=np.zeros(7))
