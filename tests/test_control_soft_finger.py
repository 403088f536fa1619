"""Tests of the soft-finger contact model of the grasp-force QP against an exact SOCP (Clarabel)."""

from __future__ import annotations

import math

import clarabel
import numpy as np
import pytest
import scipy.sparse as sp

from pbd.control import (
    SCENE_TORSIONAL_FRICTION,
    FrictionPyramid,
    SoftFingerPyramid,
    optimal_contact_forces,
    soft_cone_violation,
    soft_grasp_matrix,
    tangent_basis,
)
from pbd.errors import ConfigError, InfeasibleTargetError

G0 = 9.81


def socp_min_norm_soft(positions, normals, mu, gamma, wrench):
    """min ‖(f, m)‖² s.t. Σ f = F, Σ p×f + m n = T, √((‖f_t‖/μ)² + (m/γ)²) ≤ n·f (exact cones).

    Returns ``(forces (M, 3), moments (M,), cost)``.
    """
    p = np.asarray(positions, float)
    n = np.asarray(normals, float)
    m = p.shape[0]
    # equality rows written out independently of pbd.control
    eq = np.zeros((6, 4 * m))
    for j in range(m):
        eq[:3, 4 * j : 4 * j + 3] = np.eye(3)
        for axis in range(3):
            e = np.zeros(3)
            e[axis] = 1.0
            eq[3:, 4 * j + axis] = np.cross(p[j], e)
        eq[3:, 4 * j + 3] = n[j]
    rows, b, cones = [eq], [np.asarray(wrench, float)], [clarabel.ZeroConeT(6)]
    for j in range(m):
        a = np.array([1.0, 0, 0]) if abs(n[j, 0]) < 0.9 else np.array([0, 1.0, 0])
        t1 = np.cross(n[j], a)
        t1 /= np.linalg.norm(t1)
        t2 = np.cross(n[j], t1)
        block = np.zeros((4, 4 * m))
        block[0, 4 * j : 4 * j + 3] = -n[j]
        block[1, 4 * j : 4 * j + 3] = -t1 / mu
        block[2, 4 * j : 4 * j + 3] = -t2 / mu
        block[3, 4 * j + 3] = -1.0 / gamma
        rows.append(block)
        b.append(np.zeros(4))
        cones.append(clarabel.SecondOrderConeT(4))
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = 1e-10
    solver = clarabel.DefaultSolver(
        sp.csc_matrix(2.0 * np.eye(4 * m)),
        np.zeros(4 * m),
        sp.csc_matrix(np.vstack(rows)),
        np.concatenate(b),
        cones,
        settings,
    )
    sol = solver.solve()
    assert str(sol.status) in ("Solved", "SolverStatus.Solved"), sol.status
    x = np.asarray(sol.x).reshape(m, 4)
    return x[:, :3], x[:, 3], float(np.sum(x * x))


def random_convex_grasp(rng, m, mu_in, gamma_in):
    """Contacts on a random ellipsoid, inward normals, a wrench made by (f, m) inside the cone (mu_in, gamma_in)."""
    axes = rng.uniform(0.02, 0.06, 3)
    d = rng.normal(size=(m, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    p = d * axes  # on the ellipsoid Σ (x_i / a_i)² = 1
    n = -p / axes**2
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    t1, t2 = tangent_basis(n)
    fn = rng.uniform(1.0, 5.0, m)
    # (f_t/μ, m/γ) uniformly in direction, 0.9 of the cone's radius at most
    y = rng.normal(size=(m, 3))
    y *= (0.9 * rng.uniform(0, 1, m) / np.linalg.norm(y, axis=1))[:, None]
    ft = mu_in * fn[:, None] * y[:, :2]
    moments = gamma_in * fn * y[:, 2]
    f0 = fn[:, None] * n + ft[:, :1] * t1 + ft[:, 1:] * t2
    x0 = np.column_stack([f0, moments])
    return p, n, soft_grasp_matrix(p, n) @ x0.reshape(-1)


@pytest.mark.parametrize("seed", range(12))
def test_random_grasps_against_exact_socp(seed):
    rng = np.random.default_rng(300 + seed)
    mu, gamma, k = 0.7, 0.005, 8
    r = SoftFingerPyramid(mu, gamma, k).inradius
    m = int(rng.integers(3, 6))
    p, n, w = random_convex_grasp(rng, m, r * mu, r * gamma)
    sol = optimal_contact_forces(p, n, mu, w, facets=k, regularization=0.0, contact_model="soft", gamma=gamma)
    assert sol.status == "optimal"
    assert sol.forces.shape == (m, 3) and sol.moments is not None and sol.moments.shape == (m,)
    x = np.column_stack([sol.forces, sol.moments])
    # wrench residual with the independently written grasp map of the SOCP
    p_cross = np.stack([np.cross(p[j], sol.forces[j]) for j in range(m)])
    torque = p_cross.sum(axis=0) + (sol.moments[:, None] * n).sum(axis=0)
    assert np.max(np.abs(np.concatenate([sol.forces.sum(axis=0), torque]) - w)) < 1e-6
    assert sol.residual < 1e-6
    # inside the TRUE (elliptic condim-4) cone
    assert np.all(soft_cone_violation(sol.forces, sol.moments, n, mu, gamma) <= 1e-7)
    # sandwich: exact cone (μ, γ) ⊇ pyramid ⊇ exact cone (r μ, r γ), so the costs are ordered
    _, _, cost_outer = socp_min_norm_soft(p, n, mu, gamma, w)
    _, _, cost_inner = socp_min_norm_soft(p, n, r * mu, r * gamma, w)
    assert cost_outer - 1e-6 <= sol.cost <= cost_inner + 1e-6
    assert sol.cost == pytest.approx(float(np.sum(x * x)), rel=1e-9, abs=1e-12)
    # normal forces: never more in total (2-norm) than the inscribed exact cone needs
    fn = np.einsum("ij,ij->i", sol.forces, n)
    assert np.linalg.norm(fn) <= math.sqrt(cost_inner) + 1e-6


def test_pyramid_is_inscribed_and_its_untwisted_slice_is_the_point_pyramid():
    mu, gamma, k = 0.6, 0.005, 8
    pyr = SoftFingerPyramid(mu, gamma, k)
    a = pyr.unit_facets
    np.testing.assert_allclose(np.linalg.norm(a[:, :3], axis=1), 1.0, atol=1e-12)
    assert np.all(a[:, 3] <= 1.0 + 1e-12) and pyr.inradius == pytest.approx(np.min(a[:, 3]))
    assert math.cos(math.pi / k) ** 2 <= pyr.inradius < math.cos(math.pi / k)
    # at m_n = 0 the largest ‖f_t‖/f_n per tangential direction is the point pyramid's
    point = FrictionPyramid(mu, k)
    for psi in np.linspace(0, 2 * np.pi, 37):
        e = np.array([math.cos(psi), math.sin(psi)])
        dots = a[:, :2] @ e
        s = np.min(a[dots > 1e-12, 3] / dots[dots > 1e-12])
        assert mu * s == pytest.approx(float(point.max_tangential_ratio(psi)), rel=1e-9)
    # random (f, m) admitted by the pyramid are inside the exact cone
    rng = np.random.default_rng(5)
    nrm = np.repeat([[0.0, 0.0, 1.0]], 2000, axis=0)
    f = np.column_stack([rng.uniform(-1, 1, (2000, 2)) * mu, np.ones(2000)])
    mom = rng.uniform(-1, 1, 2000) * gamma
    inside = pyr.contains(f, mom, nrm)
    assert inside.sum() > 100
    assert np.all(soft_cone_violation(f[inside], mom[inside], nrm[inside], mu, gamma) <= 1e-12)


def test_pure_torsion_pinch_closed_form_and_point_contacts_cannot():
    # two fingers on the x axis: a torque about x only the torsional moments can apply
    p = np.array([[-0.03, 0.0, 0.0], [0.03, 0.0, 0.0]])
    n = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
    tau, gamma = 0.004, 0.005
    w = np.array([0.0, 0.0, 0.0, tau, 0.0, 0.0])
    sol = optimal_contact_forces(p, n, 0.6, w, regularization=0.0, contact_model="soft", gamma=gamma)
    np.testing.assert_allclose(sol.moments, [tau / 2, -tau / 2], atol=1e-9)
    # the pole of the polytope is a vertex: |m_n| <= γ f_n exactly, hence f_n = τ / (2γ)
    np.testing.assert_allclose(sol.forces, [[tau / (2 * gamma), 0, 0], [-tau / (2 * gamma), 0, 0]], atol=1e-8)
    with pytest.raises(InfeasibleTargetError):
        optimal_contact_forces(p, n, 0.6, w)


@pytest.mark.parametrize("seed", range(4))
def test_vanishing_torsional_friction_gives_the_point_contact_solution(seed):
    rng = np.random.default_rng(400 + seed)
    mu, k = 0.7, 8
    p, n, w = random_convex_grasp(rng, int(rng.integers(3, 6)), 0.8 * mu, 0.0)
    point = optimal_contact_forces(p, n, mu, w, facets=k)
    assert point.moments is None
    scale = max(1.0, float(np.abs(point.forces).max()))
    # DAQP (default): the difference to the point solution shrinks linearly with γ
    gaps = []
    for gamma in (1e-3, 1e-4, 1e-5):
        soft = optimal_contact_forces(p, n, mu, w, facets=k, contact_model="soft", gamma=gamma)
        assert soft.moments is not None
        assert np.all(np.abs(soft.moments) <= gamma * np.einsum("ij,ij->i", soft.forces, n) + 1e-12)
        gaps.append(float(np.abs(soft.forces - point.forces).max()))
    assert gaps[1] <= 0.2 * gaps[0] + 1e-9 and gaps[2] <= 0.2 * gaps[1] + 1e-9
    assert gaps[2] <= 1e-2 * scale
    # the interior-point solver also copes with γ -> 0 itself (DAQP's active set degenerates there)
    soft = optimal_contact_forces(p, n, mu, w, facets=k, contact_model="soft", gamma=1e-7, solver="clarabel")
    assert soft.moments is not None and np.max(np.abs(soft.moments)) <= 1e-6 * scale
    np.testing.assert_allclose(soft.forces, point.forces, atol=1e-4 * scale)


def test_scene_torsional_friction_is_the_condim4_tips():
    from pbd.robot.replica import DEFAULT_FRICTION
    from pbd.robot.scene import CONTACT_SETTINGS

    assert DEFAULT_FRICTION[1] == SCENE_TORSIONAL_FRICTION
    assert CONTACT_SETTINGS.friction[1] == SCENE_TORSIONAL_FRICTION
    assert CONTACT_SETTINGS.tip_condim == 4


def test_bad_soft_inputs_are_pbd_errors():
    p = np.array([[-0.03, 0.0, 0.0], [0.03, 0.0, 0.0]])
    n = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
    w = np.zeros(6)
    with pytest.raises(ConfigError, match="unknown contact model 'hard'; valid: point, soft"):
        optimal_contact_forces(p, n, 0.6, w, contact_model="hard")
    with pytest.raises(ConfigError, match="gamma must be positive"):
        optimal_contact_forces(p, n, 0.6, w, contact_model="soft", gamma=0.0)
    with pytest.raises(ConfigError, match=r"reference must be finite with shape \(M, 4\)"):
        optimal_contact_forces(p, n, 0.6, w, contact_model="soft", reference=np.zeros((2, 3)))
    with pytest.raises(ConfigError, match="gamma must be a positive finite number"):
        SoftFingerPyramid(0.6, -1.0)


def test_controller_params_contact_model_is_validated_and_point_by_default():
    from pbd.control import ControllerParams, GraspForceController
    from pbd.robot import load_hand

    assert ControllerParams().contact_model == "point"
    assert ControllerParams(contact_model="soft").contact_model == "soft"
    with pytest.raises(
        ConfigError, match=r"ControllerParams.contact_model: unknown contact model 'flat'; valid: point, soft"
    ):
        ControllerParams(contact_model="flat")
    # the closed-loop controller models point contacts only (for now): it says so instead of ignoring it
    with pytest.raises(ConfigError, match="not supported by GraspForceController"):
        GraspForceController(load_hand("allegro_right"), contact_model="soft")


def test_solving_with_the_wrong_contact_model_is_a_pbd_error():
    from pbd.control import build_grasp_force_problem, solve_grasp_force_problem

    p = np.array([[-0.03, 0.0, 0.0], [0.03, 0.0, 0.0], [0.0, 0.03, 0.0]])
    n = -p / np.linalg.norm(p, axis=1, keepdims=True)
    problem = build_grasp_force_problem(p, n, 0.6, np.zeros(6), contact_model="soft")  # 12 unknowns
    assert problem.P.shape == (12, 12)
    with pytest.raises(ConfigError, match="not 3 per contact"):
        solve_grasp_force_problem(build_grasp_force_problem(p[:2], n[:2], 0.6, np.zeros(6), contact_model="soft"))
