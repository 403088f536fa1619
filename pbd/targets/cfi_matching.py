r"""CFI matching: robot contact forces whose contact force index reproduces a primitive's.

The CFI (Matsuo et al. 2009, eqs. 3-8) depends on the forces only through the two 3×3 second
moments

.. math::

    S_f = W_f W_f^T = \sum_j f_j f_j^T, \qquad
    S_t = W_t W_t^T = \lambda^2 \sum_j t_j t_j^T, \quad t_j = (p_j - o) \times f_j ,

whose eigenvalues are the squared singular values :math:`\sigma^2`. Given targets
:math:`S_f^*, S_t^*` (from a primitive, :func:`target_moments`) and M robot contacts at
:math:`p_j` with inward normals :math:`n_j`, :func:`match_cfi` solves the small non-convex
problem (3M unknowns)

.. math::

    \min_f \; \frac{D(S_f, S_f^*) + D(S_t, S_t^*)}{\|S_f^*\|_F^2 + \|S_t^*\|_F^2}
              + \beta\,\frac{D(S_f^n, S_f^*) + D(S_t^n, S_t^*)}{\|S_f^*\|_F^2 + \|S_t^*\|_F^2}
              + \rho \frac{\sum_j \|f_j - (n_j\cdot f_j) n_j\|^2}{\operatorname{tr} S_f^*}
    \quad \text{s.t.} \quad (G f)_k = w_k \;(k \notin \text{free}),\;
    \|f_{j,t}\| \le \mu_c\, n_j\cdot f_j,\; f_\min \le n_j\cdot f_j \le f_\max ,

where :math:`S^n` are the moments of the normal parts :math:`(n_j\cdot f_j) n_j` alone (what pads
under the contacts measure; ``normal_weight`` β) and ``free`` lists wrench components the
environment reacts (e.g. a hinge about the prism axis),
with two choices of the distance ``D`` (``match=``):

* ``"moments"``: :math:`D = \|S - S^*\|_F^2`, directions *and* σ's (the full matrices);
* ``"singular_values"``: :math:`D = \sum_i (\lambda_i(S) - \lambda_i(S^*))^2` over sorted
  eigenvalues, which equals :math:`\min_R \|S - R S^* R^T\|_F^2` (Hoffman-Wielandt): only the σ's,
  invariant to rotating the target, which is all the CFI itself is.

The cone is either the exact Coulomb cone (``cone="exact"``, :math:`\mu_c = \mu`) or the cone
inscribed in the controller's inner ``facets``-sided pyramid (``cone="inner"``,
:math:`\mu_c = \mu\cos(\pi/k)`, the default), so every target is a force the grasp-force QP of
:mod:`pbd.control` can reproduce, times an optional ``friction_margin`` ≤ 1. It is imposed smoothly as
:math:`(1+\mu_c^2)(n\cdot f)^2 - \|f\|^2 \ge 0` together with :math:`n\cdot f \ge f_\min`.
The ``ρ`` term prefers near-normal forces: the human's CFI is computed from normal forces only,
and so is the one of the robot measured through the replica's pads.

SLSQP (analytic gradients, variables scaled by :math:`\sqrt{\operatorname{tr}S_f^*}`, equality rows
orthonormalised) runs from several feasible starts: the grasp-force QP solution near equal normal
forces of the target's scale, and QP projections of random force patterns with random tangential
parts; the best feasible result wins.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import minimize

from pbd.errors import ConfigError, InfeasibleTargetError
from pbd.features import contact_force_index
from pbd.primitives import Primitive


class TargetsInputError(ConfigError, ValueError):
    """An invalid argument of the target mapping: a user error (one CLI line) and a ``ValueError``."""


__all__ = [
    "CfiMatch",
    "MatchMode",
    "cfi_from_moments",
    "cfi_relative_error",
    "contact_cfi",
    "match_cfi",
    "target_moments",
]

MatchMode = Literal["moments", "singular_values"]
ConeMode = Literal["exact", "inner"]
_MATCH_MODES = ("moments", "singular_values")
_CONE_MODES = ("exact", "inner")


class CfiMatch(NamedTuple):
    """Result of :func:`match_cfi`.

    Attributes
    ----------
    forces : ndarray (M, 3)
        Contact forces applied ON the object [N], object frame.
    cfi_target, cfi_achieved : ndarray (6,)
        σ_f1..3, σ_t1..3 [N] of the target and of ``forces``.
    rel_error : float
        ``‖cfi_achieved − cfi_target‖ / ‖cfi_target‖`` (:func:`cfi_relative_error`).
    objective : float
        Normalised objective at ``forces`` (dimensionless).
    residual : float
        ``‖G f − w‖_∞`` [N, N·m] over the constrained (not ``free``) components.
    cone_margin : float
        ``min_j (μ_c n_j·f_j − ‖f_{j,t}‖)`` [N]: ≥ 0 when every force is in the cone used.
    match : str
        The distance used ("moments" or "singular_values").
    n_starts : int
        Starts tried.
    cfi_normal : ndarray (6,)
        CFI of the normal components ``(n_j·f_j) n_j`` alone [N]: what pads under the contacts
        measure (normal force only, like the demonstration's).
    rel_error_normal : float
        Relative error of ``cfi_normal`` to the target.
    """

    forces: NDArray[np.float64]
    cfi_target: NDArray[np.float64]
    cfi_achieved: NDArray[np.float64]
    rel_error: float
    objective: float
    residual: float
    cone_margin: float
    match: str
    n_starts: int
    cfi_normal: NDArray[np.float64]
    rel_error_normal: float


# ---------------------------------------------------------------------------- CFI of a contact set
def contact_cfi(
    forces: ArrayLike, points: ArrayLike, *, origin: ArrayLike = (0.0, 0.0, 0.0), lam: float
) -> NDArray[np.float64]:
    """CFI (6,) [N] of forces (M, 3) [N] at points (M, 3) [m] with the demo's λ [1/m] and torque origin.

    :func:`pbd.features.contact_force_index` (any number of contacts).
    """
    f = np.asarray(forces, dtype=np.float64).reshape(-1, 3)
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    return contact_force_index(f, p, torque_origin=np.asarray(origin, dtype=np.float64), radius=1.0 / lam)


def cfi_from_moments(force_moment: ArrayLike, torque_moment: ArrayLike) -> NDArray[np.float64]:
    """CFI (6,) = square roots of the eigenvalues of S_f and S_t, each descending [N]."""
    out = np.empty(6)
    for k, s in enumerate((force_moment, torque_moment)):
        sym = np.asarray(s, dtype=np.float64)
        ev = np.linalg.eigvalsh(0.5 * (sym + sym.T))[::-1]
        out[3 * k : 3 * k + 3] = np.sqrt(np.clip(ev, 0.0, None))
    return out


def cfi_relative_error(achieved: ArrayLike, target: ArrayLike) -> float:
    """``‖a − t‖₂ / ‖t‖₂`` of two CFI vectors (6,); 0 if both are zero, inf if only the target is."""
    a, t = np.asarray(achieved, dtype=np.float64), np.asarray(target, dtype=np.float64)
    den = float(np.linalg.norm(t))
    num = float(np.linalg.norm(a - t))
    if den == 0.0:
        return 0.0 if num == 0.0 else math.inf
    return num / den


def target_moments(primitive: Primitive) -> tuple[NDArray[np.float64], ...]:
    """Target moments ``S_f* = U_f Σ_f² U_fᵀ``, ``S_t* = U_t Σ_t² U_tᵀ`` (3, 3) [N²] and CFI (6,).

    The σ's are the primitive's mean CFI (``cfi_mean``), the directions its representative
    frame's ``U_f``, ``U_t`` (object frame; λ and torque origin are the demo layout's, already
    inside ``U_t``/σ_t). Without ``U_f``/``U_t`` the directions come from ``force_moment`` /
    ``torque_moment``; without those, the axes of the object frame.

    Returns
    -------
    S_f, S_t : (3, 3), cfi : (6,)
    """
    if primitive.cfi_mean is None:
        raise InfeasibleTargetError(
            f"primitive {primitive.id} ({primitive.kind}) has no cfi_mean; a CFI target needs the primitive's "
            "mean contact force index (segment with method='cfi')"
        )
    cfi = np.abs(np.asarray(primitive.cfi_mean, dtype=np.float64))
    out = []
    for sig, u, moment in (
        (cfi[:3], primitive.U_f, primitive.force_moment),
        (cfi[3:], primitive.U_t, primitive.torque_moment),
    ):
        if u is None and moment is not None:
            _, vec = np.linalg.eigh(0.5 * (moment + moment.T))
            u = vec[:, ::-1]
        uu = np.eye(3) if u is None else np.asarray(u, dtype=np.float64)
        order = np.argsort(-sig)
        sig_sorted = sig[order]
        out.append((uu[:, order] * sig_sorted**2) @ uu[:, order].T)
    return out[0], out[1], cfi


# ---------------------------------------------------------------------------- the optimisation
def _skew(v: NDArray[np.float64]) -> NDArray[np.float64]:
    out = np.zeros((*v.shape[:-1], 3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


class _Problem:
    """The scaled matching problem: variables x = f / φ, (3M,)."""

    def __init__(
        self,
        arm: NDArray[np.float64],
        normals: NDArray[np.float64],
        s_f: NDArray[np.float64],
        s_t: NDArray[np.float64],
        lam: float,
        match: str,
        tangential_weight: float,
        normal_weight: float,
        scale: float,
    ) -> None:
        self.m = arm.shape[0]
        self.n = normals
        self.a = lam * _skew(arm)  # (M, 3, 3): λ t_j = A_j f_j
        self.phi = scale
        self.sf = s_f / scale**2
        self.st = s_t / scale**2
        self.match = match
        self.norm = float(np.sum(self.sf**2) + np.sum(self.st**2))
        self.ev_f = np.linalg.eigvalsh(self.sf)
        self.ev_t = np.linalg.eigvalsh(self.st)
        self.rho = tangential_weight / max(float(np.trace(self.sf)), 1e-12)
        self.nn = normals[:, :, None] * normals[:, None, :]  # (M, 3, 3): f -> normal part
        self.proj = np.eye(3)[None] - self.nn  # (M, 3, 3): f -> tangential part
        self.beta = normal_weight

    def _dist(
        self, s: NDArray[np.float64], target: NDArray[np.float64], ev_target: NDArray[Any]
    ) -> tuple[float, NDArray[np.float64]]:
        """Distance D(S, S*) and its gradient dD/dS (3, 3) (symmetric)."""
        if self.match == "moments":
            e = s - target
            return float(np.sum(e * e)), 2.0 * e
        ev, vec = np.linalg.eigh(s)
        d = ev - ev_target
        return float(d @ d), (vec * (2.0 * d)) @ vec.T

    def _moments_term(self, f: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
        t = np.einsum("mij,mj->mi", self.a, f)
        df, gf = self._dist(f.T @ f, self.sf, self.ev_f)
        dt, gt = self._dist(t.T @ t, self.st, self.ev_t)
        grad = 2.0 * f @ gf + np.einsum("mji,mj->mi", self.a, 2.0 * t @ gt)
        return (df + dt) / self.norm, grad / self.norm

    def fun_grad(self, x: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
        f = x.reshape(self.m, 3)
        val, grad = self._moments_term(f)
        if self.beta > 0.0:  # the CFI of the normal parts: what the object's pads measure
            fn = np.einsum("mij,mj->mi", self.nn, f)
            val_n, grad_n = self._moments_term(fn)
            val += self.beta * val_n
            grad = grad + self.beta * np.einsum("mij,mj->mi", self.nn, grad_n)
        ft = np.einsum("mij,mj->mi", self.proj, f)
        val += self.rho * float(np.sum(ft * ft))
        grad = grad + 2.0 * self.rho * ft
        return val, grad.reshape(-1)


def _grasp_matrix(arm: NDArray[np.float64]) -> NDArray[np.float64]:
    m = arm.shape[0]
    g = np.empty((6, m, 3))
    g[:3] = np.eye(3)[:, None, :]
    g[3:] = np.moveaxis(_skew(arm), 0, 1)
    return g.reshape(6, 3 * m)


def _starts(
    positions: NDArray[np.float64],
    normals: NDArray[np.float64],
    mu_c: float,
    wrench: NDArray[np.float64],
    origin: NDArray[np.float64],
    f_min: float,
    f_max: float,
    level: float,
    n_starts: int,
    rng: np.random.Generator,
    facets: int,
    solver: str,
    free: tuple[int, ...] = (),
) -> list[NDArray[np.float64]]:
    """Feasible starts (M, 3): grasp-force QP solutions near normal-force patterns of the target's scale."""
    from pbd.control import optimal_contact_forces  # the control engineer's grasp-force QP

    m = positions.shape[0]
    # tangent bases: random starts carry random tangential parts (a start with none sits on a
    # symmetric stationary point where the objective's gradient has no tangential component)
    helper = np.where(np.abs(normals[:, 2:3]) < 0.9, np.array([[0.0, 0.0, 1.0]]), np.array([[1.0, 0.0, 0.0]]))
    t1 = np.cross(normals, helper)
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    t2 = np.cross(normals, t1)
    patterns: list[tuple[NDArray[np.float64], NDArray[np.float64]]] = [(np.ones(m), np.zeros((m, 2)))]
    for _ in range(max(n_starts - 1, 0)):
        tang = rng.normal(size=(m, 2))
        tang *= (0.8 * mu_c * rng.uniform(0.0, 1.0, size=(m, 1))) / np.linalg.norm(tang, axis=1, keepdims=True)
        patterns.append((np.asarray(rng.uniform(0.1, 1.9, size=m), dtype=np.float64), tang))
    starts = []
    for u, tang in patterns:
        mags = np.clip(level * u * math.sqrt(m / float(u @ u)), f_min, f_max)
        ref = mags[:, None] * (normals + tang[:, :1] * t1 + tang[:, 1:] * t2)
        w_start = wrench.copy()
        if free:  # components the environment reacts: take the reference's own
            w_start[list(free)] = (_grasp_matrix(positions - origin) @ ref.reshape(-1))[list(free)]
        try:
            sol = optimal_contact_forces(
                positions,
                normals,
                mu_c,
                w_start,
                f_min=f_min,
                f_max=f_max,
                facets=facets,
                reference=ref,
                solver=solver,
                origin=origin,
            )
        except InfeasibleTargetError:
            continue
        starts.append(np.asarray(sol.forces, dtype=np.float64))
    return starts


def match_cfi(
    points: ArrayLike,
    normals: ArrayLike,
    force_moment: ArrayLike,
    torque_moment: ArrayLike,
    *,
    mu: float,
    lam: float,
    wrench: ArrayLike = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    origin: ArrayLike = (0.0, 0.0, 0.0),
    free: Sequence[int] = (),
    linear_bounds: tuple[ArrayLike, ArrayLike, ArrayLike] | None = None,
    f_min: float = 0.2,
    f_max: float = math.inf,
    match: MatchMode = "singular_values",
    cone: ConeMode = "inner",
    facets: int = 8,
    friction_margin: float = 1.0,
    tangential_weight: float = 1e-3,
    normal_weight: float = 0.0,
    n_starts: int = 6,
    seed: int = 0,
    maxiter: int = 300,
    solver: str = "daqp",
) -> CfiMatch:
    r"""Contact forces at M robot contacts whose CFI reproduces target moments (module docstring).

    Parameters
    ----------
    points : (M, 3) [m]
        Contact points on the object surface, object frame.
    normals : (M, 3)
        Unit INWARD normals (direction of a pushing finger's force).
    force_moment, torque_moment : (3, 3) [N²]
        Targets S_f*, S_t* (S_t* includes λ²), e.g. from :func:`target_moments`.
    mu : float
        Coulomb friction coefficient of the true cone.
    lam : float [1/m]
        λ = 1/r of the demonstration's layout (compare like with like).
    wrench : (6,) [N, N·m]
        Net wrench the contacts must apply to the object (force, torque about ``origin``),
        object frame; e.g. weight compensation.
    origin : (3,) [m]
        Torque origin of the demonstration's layout.
    free : sequence of int
        Wrench components (0-2 force, 3-5 torque, object frame) left unconstrained because the
        environment reacts them, e.g. ``(5,)``: the torque about the prism axis z that a screw (or
        a hinge about that axis) takes up. ``G f = w`` holds on the other rows.
    linear_bounds : (A (r, 3M), lower (r,), upper (r,)), optional
        Extra linear constraints ``lower ≤ A f ≤ upper`` on the stacked forces (e.g. joint torque
        limits at a grasp posture: ``A = Jᵀ R``, bounds ``±τ_max − g``).
    f_min, f_max : float [N]
        Bounds on every normal force ``n_j·f_j``.
    match : {"singular_values", "moments"}
        Distance between moments (module docstring). Default ``"singular_values"``.
    cone : {"inner", "exact"}
        ``"inner"``: μ_c = μ cos(π/facets), inside the controller's inner pyramid (default);
        ``"exact"``: μ_c = μ.
    facets : int
        Sides of the controller's friction pyramid.
    friction_margin : float
        0 < m ≤ 1: the targets use at most this share of the cone (μ_c ← m μ_c), leaving the
        controller room for tracking errors before a contact slips.
    tangential_weight : float
        ρ ≥ 0, weight of the penalty on tangential force components.
    normal_weight : float
        β ≥ 0, weight of a second matching term on the CFI of the forces' normal parts (what the
        replica's pads measure).
    n_starts : int
        Number of starts (the first is the QP solution near equal normal forces).
    seed : int
        Seed of the random starts.
    maxiter : int
        SLSQP iterations per start.
    solver : str
        QP solver (qpsolvers name) for the starts.

    Returns
    -------
    CfiMatch

    Raises
    ------
    InfeasibleTargetError
        No forces in the cones and bounds apply ``wrench`` (no feasible start).
    """
    if match not in _MATCH_MODES:
        raise TargetsInputError(f"match must be one of {_MATCH_MODES}, got {match!r}")
    if cone not in _CONE_MODES:
        raise TargetsInputError(f"cone must be one of {_CONE_MODES}, got {cone!r}")
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    n = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
    if n.shape != p.shape or p.shape[0] == 0:
        raise TargetsInputError(f"points and normals must both be (M, 3) with M >= 1, got {p.shape} and {n.shape}")
    n = n / np.linalg.norm(n, axis=1, keepdims=True)
    o = np.asarray(origin, dtype=np.float64).reshape(3)
    w = np.asarray(wrench, dtype=np.float64).reshape(6)
    free = tuple(sorted({int(k) for k in free}))
    if any(k < 0 or k > 5 for k in free):
        raise TargetsInputError(f"free wrench components must be in 0..5, got {free}")
    s_f = np.asarray(force_moment, dtype=np.float64).reshape(3, 3)
    s_t = np.asarray(torque_moment, dtype=np.float64).reshape(3, 3)
    s_f, s_t = 0.5 * (s_f + s_f.T), 0.5 * (s_t + s_t.T)
    cfi_target = cfi_from_moments(s_f, s_t)
    m = p.shape[0]
    if not (0.0 < friction_margin <= 1.0):
        raise TargetsInputError(f"friction_margin must be in (0, 1], got {friction_margin!r}")
    mu_c = friction_margin * (mu * math.cos(math.pi / facets) if cone == "inner" else float(mu))
    arm = p - o
    level = math.sqrt(max(float(np.trace(s_f)), 0.0) / m)
    rng = np.random.default_rng(seed)
    starts = _starts(p, n, mu_c, w, o, f_min, f_max, level, n_starts, rng, facets, solver, free)
    if not starts:
        raise InfeasibleTargetError(
            f"{m} contacts cannot apply wrench {np.array2string(w, precision=4)} within friction cones "
            f"(mu={mu_c:.3g}) and normal-force bounds [{f_min}, {f_max}] N; move the contacts, raise mu or f_max"
        )
    scale = level * math.sqrt(m)
    if scale <= 1e-9:  # a zero target: the least forces that do the task (the first QP start)
        scale = 1.0
        starts, n_starts_run = starts[:1], 0
    else:
        n_starts_run = len(starts)
    prob = _Problem(arm, n, s_f, s_t, lam, match, tangential_weight, normal_weight, scale)
    rows = [k for k in range(6) if k not in free]
    gfull = _grasp_matrix(arm)
    gmat = gfull[rows]
    w_s = w[rows] / scale
    c2 = 1.0 + mu_c**2
    lo, hi = f_min / scale, f_max / scale

    def cone_fun(x: NDArray[np.float64]) -> NDArray[np.float64]:
        f = x.reshape(m, 3)
        fn = np.einsum("mj,mj->m", f, n)
        return c2 * fn**2 - np.einsum("mj,mj->m", f, f)

    def cone_jac(x: NDArray[np.float64]) -> NDArray[np.float64]:
        f = x.reshape(m, 3)
        fn = np.einsum("mj,mj->m", f, n)
        rows = 2.0 * c2 * fn[:, None] * n - 2.0 * f
        jac = np.zeros((m, m, 3))
        jac[np.arange(m), np.arange(m)] = rows
        return jac.reshape(m, 3 * m)

    blocks = np.zeros((m, m, 3))
    blocks[np.arange(m), np.arange(m)] = n
    nrows = blocks.reshape(m, 3 * m)
    # equalities as orthonormal rows of G's row space: SLSQP fails on dependent rows (e.g. two
    # antipodal contacts); the starts satisfy the dropped (dependent) combinations already
    if gmat.shape[0]:
        u_g, s_g, vt_g = np.linalg.svd(gmat, full_matrices=False)
        rank = int(np.sum(s_g > 1e-10 * s_g[0]))
        a_eq, b_eq = vt_g[:rank], (u_g[:, :rank].T @ w_s) / s_g[:rank]
    else:
        a_eq, b_eq = np.zeros((0, 3 * m)), np.zeros(0)
    constraints = [
        {"type": "eq", "fun": lambda x: a_eq @ x - b_eq, "jac": lambda x: a_eq},
        {"type": "ineq", "fun": cone_fun, "jac": cone_jac},
        {"type": "ineq", "fun": lambda x: nrows @ x - lo, "jac": lambda x: nrows},
    ]
    if math.isfinite(f_max):
        constraints.append({"type": "ineq", "fun": lambda x: hi - nrows @ x, "jac": lambda x: -nrows})
    if linear_bounds is not None:
        a_lin = scale * np.asarray(linear_bounds[0], dtype=np.float64).reshape(-1, 3 * m)
        lin_lo = np.asarray(linear_bounds[1], dtype=np.float64).reshape(-1)
        lin_hi = np.asarray(linear_bounds[2], dtype=np.float64).reshape(-1)
        a_both = np.vstack([a_lin, -a_lin])
        b_both = np.concatenate([lin_lo, -lin_hi])
        constraints.append({"type": "ineq", "fun": lambda x: a_both @ x - b_both, "jac": lambda x: a_both})
        lin_tol = 1e-8 * max(1.0, float(np.max(np.abs(b_both))))
    else:
        a_both, b_both, lin_tol = np.zeros((0, 3 * m)), np.zeros(0), 0.0

    def feasible(x: NDArray[np.float64]) -> bool:
        tol = 1e-7
        return bool(
            np.max(np.abs(gmat @ x - w_s), initial=0.0) <= tol * max(1.0, float(np.max(np.abs(w_s), initial=0.0)))
            and np.min(cone_fun(x)) >= -1e-7
            and np.min(nrows @ x - lo) >= -1e-8
            and (not math.isfinite(f_max) or np.max(nrows @ x - hi) <= 1e-8)
            and np.min(a_both @ x - b_both, initial=0.0) >= -lin_tol
        )

    best_x, best_val = None, math.inf
    for f0 in starts[:n_starts_run]:
        x0 = f0.reshape(-1) / scale
        val0 = prob.fun_grad(x0)[0]
        if val0 < best_val and feasible(x0):
            best_x, best_val = x0, val0
        res = minimize(
            prob.fun_grad,
            x0,
            jac=True,
            method="SLSQP",
            constraints=constraints,
            options={"maxiter": maxiter, "ftol": 1e-12},
        )
        x = np.asarray(res.x, dtype=np.float64)
        if np.all(np.isfinite(x)) and feasible(x):
            val = prob.fun_grad(x)[0]
            if val < best_val:
                best_x, best_val = x, val
    if best_x is None:  # zero target, or every SLSQP run ended infeasible: the first (feasible QP) start
        best_x = starts[0].reshape(-1) / scale
        best_val = prob.fun_grad(best_x)[0] if prob.norm > 0 else math.nan
    forces = best_x.reshape(m, 3) * scale
    achieved = contact_cfi(forces, p, origin=o, lam=lam)
    fn = np.einsum("mj,mj->m", forces, n)
    ft = np.linalg.norm(forces - fn[:, None] * n, axis=1)
    cfi_normal = contact_cfi(fn[:, None] * n, p, origin=o, lam=lam)
    return CfiMatch(
        forces=forces,
        cfi_target=cfi_target,
        cfi_achieved=achieved,
        rel_error=cfi_relative_error(achieved, cfi_target),
        objective=float(best_val),
        residual=float(np.max(np.abs(gmat @ forces.reshape(-1) - w[rows]), initial=0.0)),
        cone_margin=float(np.min(mu_c * fn - ft)),
        match=match,
        n_starts=n_starts_run,
        cfi_normal=cfi_normal,
        rel_error_normal=cfi_relative_error(cfi_normal, cfi_target),
    )
