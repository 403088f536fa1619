"""CFI matching (pbd.targets.cfi_matching): closed forms, gradients, invariances, constraints."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pbd.control import cone_violation, grasp_matrix, optimal_contact_forces
from pbd.errors import InfeasibleTargetError
from pbd.primitives import Primitive
from pbd.sensing import matsuo_prism
from pbd.targets import cfi_from_moments, cfi_relative_error, match_cfi, target_moments
from pbd.targets.cfi_matching import _Objective as _Problem

MU = 0.8
MU_INNER = MU * math.cos(math.pi / 8)


def _svd_cfi(points: np.ndarray, forces: np.ndarray, lam: float) -> np.ndarray:
    """Independent CFI: singular values of W_f and W_t (Matsuo eq. 3-8), zero-padded."""
    w_f = forces.T
    w_t = (lam * np.cross(points, forces)).T
    sv = [np.pad(np.linalg.svd(w, compute_uv=False), (0, 3))[:3] for w in (w_f, w_t)]
    return np.concatenate(sv)


def _moments(points: np.ndarray, forces: np.ndarray, lam: float) -> tuple[np.ndarray, np.ndarray]:
    t = lam * np.cross(points, forces)
    return forces.T @ forces, t.T @ t


_TETRA = np.array([[1.0, 1.0, 1.0], [1.0, -1.0, -1.0], [-1.0, 1.0, -1.0], [-1.0, -1.0, 1.0]]) / math.sqrt(3.0)


def _random_contacts(rng: np.random.Generator, m: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """M points on a sphere of radius 0.05 m, inward normals: a randomly turned, jittered tetrahedron
    (force closure) plus random extra points."""
    v = _TETRA @ Rotation.random(random_state=int(rng.integers(1 << 30))).as_matrix().T
    v = np.vstack([v, rng.normal(size=(max(m - 4, 0), 3))])[:m] + 0.1 * rng.normal(size=(m, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    return 0.05 * v, -v


def _forces_in_cone(rng: np.random.Generator, normals: np.ndarray, mu: float, scale: float = 5.0) -> np.ndarray:
    out = []
    for n in normals:
        t = rng.normal(size=3)
        t -= (t @ n) * n
        t /= np.linalg.norm(t)
        fn = rng.uniform(0.5, 1.5) * scale
        out.append(fn * n + rng.uniform(0.0, 0.8) * mu * fn * t)
    return np.array(out)


def test_cfi_from_moments_equals_svd() -> None:
    rng = np.random.default_rng(3)
    p, _ = _random_contacts(rng, 5)
    f = rng.normal(size=(5, 3)) * 4.0
    lam = 1.0 / 0.0959
    np.testing.assert_allclose(cfi_from_moments(*_moments(p, f, lam)), _svd_cfi(p, f, lam), atol=1e-9)


def test_relative_error_definition() -> None:
    assert cfi_relative_error([3.0, 4.0, 0, 0, 0, 0], [3.0, 4.0, 0, 0, 0, 0]) == 0.0
    assert cfi_relative_error([3.0, 0, 0, 0, 0, 0], [3.0, 4.0, 0, 0, 0, 0]) == pytest.approx(0.8)
    assert cfi_relative_error(np.zeros(6), np.zeros(6)) == 0.0
    assert math.isinf(cfi_relative_error(np.ones(6), np.zeros(6)))


@pytest.mark.parametrize("match", ["moments", "singular_values"])
@pytest.mark.parametrize("beta", [0.0, 1.0])
def test_objective_gradient_finite_difference(match: str, beta: float) -> None:
    rng = np.random.default_rng(7)
    p, n = _random_contacts(rng)
    s_f, s_t = _moments(p, _forces_in_cone(rng, n, MU), 10.0)
    prob = _Problem(p, n, s_f, s_t, 10.0, match, 1e-2, beta, 3.0)
    x = rng.normal(size=12)
    _, grad = prob.fun_grad(x)
    h = 1e-6
    fd = np.array([(prob.fun_grad(x + h * e)[0] - prob.fun_grad(x - h * e)[0]) / (2 * h) for e in np.eye(12)])
    np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-8)


@pytest.mark.parametrize("match", ["moments", "singular_values"])
def test_reachable_target_is_recovered(match: str) -> None:
    """Target made by forces at the robot's own contacts: the optimum reaches zero error."""
    rng = np.random.default_rng(11)
    lam = 1.0 / 0.06
    for _ in range(3):
        p, n = _random_contacts(rng)
        f_true = _forces_in_cone(rng, n, MU_INNER)
        w = grasp_matrix(p) @ f_true.reshape(-1)
        s_f, s_t = _moments(p, f_true, lam)
        res = match_cfi(p, n, s_f, s_t, mu=MU, lam=lam, wrench=w, match=match, tangential_weight=0.0, n_starts=8)
        assert res.rel_error < 1e-3, res
        np.testing.assert_allclose(res.cfi_target, _svd_cfi(p, f_true, lam), atol=1e-9)
        np.testing.assert_allclose(res.cfi_achieved, _svd_cfi(p, res.forces, lam), atol=1e-9)
        if match == "moments":  # the full matrices are reproduced, not only their spectra
            s_f2, s_t2 = _moments(p, res.forces, lam)
            assert np.linalg.norm(s_f2 - s_f) < 1e-3 * np.linalg.norm(s_f)
            assert np.linalg.norm(s_t2 - s_t) < 1e-3 * np.linalg.norm(s_t)


def test_constraints_hold() -> None:
    """G f = w (< 1e-6), forces in the inscribed cone of the inner pyramid, normal-force bounds."""
    rng = np.random.default_rng(5)
    lam = 1.0 / 0.06
    for k in range(4):
        p, n = _random_contacts(rng)
        target = _forces_in_cone(rng, -n, 1.0, scale=8.0)  # arbitrary, generally unreachable
        s_f, s_t = _moments(p, target, lam)
        w = np.array([0.0, 0.0, 2.5, 0.01, 0.0, 0.0])
        f_max = 9.0 if k % 2 else math.inf
        res = match_cfi(p, n, s_f, s_t, mu=MU, lam=lam, wrench=w, f_min=0.5, f_max=f_max, n_starts=4, seed=k)
        assert np.max(np.abs(grasp_matrix(p) @ res.forces.reshape(-1) - w)) < 1e-6
        assert res.residual < 1e-6
        assert np.all(cone_violation(res.forces, n, MU_INNER) <= 1e-6)
        fn = np.einsum("ij,ij->i", res.forces, n)
        assert np.all(fn >= 0.5 - 1e-6) and np.all(fn <= f_max + 1e-6)
        assert res.cone_margin >= -1e-6


def test_exact_cone_allows_more_friction() -> None:
    rng = np.random.default_rng(2)
    p, n = _random_contacts(rng)
    f_true = _forces_in_cone(rng, n, MU)
    s_f, s_t = _moments(p, f_true, 10.0)
    res = match_cfi(p, n, s_f, s_t, mu=MU, lam=10.0, cone="exact", n_starts=4)
    assert np.all(cone_violation(res.forces, n, MU) <= 1e-6)


def test_rotating_target_only_changes_nothing_for_singular_values() -> None:
    """The spectral distance only sees the target's σ's: a rotated target gives the same forces."""
    rng = np.random.default_rng(4)
    p, n = _random_contacts(rng)
    s_f, s_t = _moments(p, _forces_in_cone(rng, -n, 1.0), 15.0)
    r = Rotation.from_rotvec([0.3, -1.1, 0.5]).as_matrix()
    a = match_cfi(p, n, s_f, s_t, mu=MU, lam=15.0, n_starts=3)
    b = match_cfi(p, n, r @ s_f @ r.T, r @ s_t @ r.T, mu=MU, lam=15.0, n_starts=3)
    np.testing.assert_allclose(a.forces, b.forces, atol=1e-6)


@pytest.mark.parametrize("match", ["moments", "singular_values"])
def test_rotating_everything_rotates_forces(match: str) -> None:
    """Rotate contacts, target moments and wrench together: R f solves the rotated problem as well."""
    rng = np.random.default_rng(8)
    lam = 1.0 / 0.06
    p, n = _random_contacts(rng)
    f_true = _forces_in_cone(rng, n, MU_INNER)
    w = grasp_matrix(p) @ f_true.reshape(-1)
    s_f, s_t = _moments(p, f_true, lam)
    r = Rotation.from_rotvec([0.7, 0.2, -0.4]).as_matrix()
    rw = np.concatenate([r @ w[:3], r @ w[3:]])
    a = match_cfi(p, n, s_f, s_t, mu=MU, lam=lam, wrench=w, match=match, tangential_weight=0.0, n_starts=8)
    b = match_cfi(
        p @ r.T,
        n @ r.T,
        r @ s_f @ r.T,
        r @ s_t @ r.T,
        mu=MU,
        lam=lam,
        wrench=rw,
        match=match,
        tangential_weight=0.0,
        n_starts=8,
    )
    np.testing.assert_allclose(a.cfi_achieved, b.cfi_achieved, atol=1e-3 * np.max(a.cfi_target))
    s_fa, s_ta = _moments(p, a.forces, lam)
    s_fb, s_tb = _moments(p @ r.T, b.forces, lam)
    if match == "moments":  # both reach the unique target matrices: b's moments are a's rotated
        np.testing.assert_allclose(s_fb, r @ s_fa @ r.T, atol=1e-3 * np.linalg.norm(s_f))
        np.testing.assert_allclose(s_tb, r @ s_ta @ r.T, atol=1e-3 * np.linalg.norm(s_t))
    # R f_a is feasible for the rotated problem and has the same CFI
    np.testing.assert_allclose(grasp_matrix(p @ r.T) @ (a.forces @ r.T).reshape(-1), rw, atol=1e-9)
    np.testing.assert_allclose(_svd_cfi(p @ r.T, a.forces @ r.T, lam), a.cfi_achieved, atol=1e-9)


def test_free_components_are_not_imposed() -> None:
    """free=(5,): a torque about z is allowed (a screw/hinge reacts it); the other rows still hold."""
    lay = matsuo_prism()
    idx = [lay.index(k) for k in ("f0p5", "f3p5")]
    p, n = lay.positions[idx], -lay.normals[idx]
    # target: an antipodal pinch plus a twisting couple (tangential forces along the faces)
    tau = np.cross([0.0, 0.0, 1.0], lay.normals[idx])
    f_true = 6.0 * n + 2.0 * tau
    lam = 1.0 / lay.radius
    s_f, s_t = _moments(p, f_true, lam)
    balanced = match_cfi(p, n, s_f, s_t, mu=MU, lam=lam, tangential_weight=0.0, n_starts=6)
    twisting = match_cfi(p, n, s_f, s_t, mu=MU, lam=lam, free=(5,), tangential_weight=0.0, n_starts=6)
    assert twisting.rel_error < 1e-3 < balanced.rel_error
    g = grasp_matrix(p) @ twisting.forces.reshape(-1)
    np.testing.assert_allclose(g[:5], 0.0, atol=1e-6)
    assert abs(g[5]) > 0.01


def test_infeasible_wrench_raises() -> None:
    rng = np.random.default_rng(1)
    p, n = _random_contacts(rng, 3)
    s_f, s_t = _moments(p, _forces_in_cone(rng, n, 0.5), 10.0)
    with pytest.raises(InfeasibleTargetError, match="cannot apply wrench"):
        match_cfi(p, n, s_f, s_t, mu=MU, lam=10.0, wrench=[0, 0, 500.0, 0, 0, 0], f_max=5.0, n_starts=2)


def test_target_moments_from_primitive() -> None:
    rng = np.random.default_rng(0)
    u_f = Rotation.random(random_state=1).as_matrix()
    u_t = Rotation.random(random_state=2).as_matrix()
    cfi = np.array([9.0, 4.0, 1.0, 3.0, 2.0, 0.5])
    prim = Primitive(id=3, kind="contact", cfi_mean=cfi, U_f=u_f, U_t=u_t)
    s_f, s_t, c = target_moments(prim)
    np.testing.assert_allclose(s_f, u_f @ np.diag(cfi[:3] ** 2) @ u_f.T, atol=1e-12)
    np.testing.assert_allclose(s_t, u_t @ np.diag(cfi[3:] ** 2) @ u_t.T, atol=1e-12)
    np.testing.assert_allclose(cfi_from_moments(s_f, s_t), cfi, atol=1e-9)
    np.testing.assert_array_equal(c, cfi)
    del rng
    with pytest.raises(InfeasibleTargetError, match="cfi_mean"):
        target_moments(Primitive(id=0, kind="contact"))


def test_zero_target_gives_the_least_forces() -> None:
    """No force to reproduce: the forces are the grasp-force QP's closest to normal forces at f_min."""
    rng = np.random.default_rng(9)
    p, n = _random_contacts(rng)
    res = match_cfi(p, n, np.zeros((3, 3)), np.zeros((3, 3)), mu=MU, lam=10.0, f_min=0.5)
    qp = optimal_contact_forces(p, n, MU_INNER, np.zeros(6), f_min=0.5, reference=0.5 * n)
    np.testing.assert_allclose(res.forces, qp.forces, atol=1e-9)
    assert res.n_starts == 0 and math.isinf(res.rel_error) and math.isnan(res.objective)
