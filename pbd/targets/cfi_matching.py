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

The problem is built once (:func:`build_cfi_match`: checks, scaling, constraints, a
:class:`CfiMatchProblem`) and solved from its starts (:func:`solve_cfi_match`); :func:`match_cfi` does both.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import minimize

from pbd.errors import ConfigError, InfeasibleTargetError, unknown_choice
from pbd.features import contact_force_index
from pbd.primitives import Primitive
from pbd.targets.params import CONE_MODES, MATCH_MODES, ConeMode, MatchMode


class TargetsInputError(ConfigError, ValueError):
    """An invalid argument of the target mapping: a user error (one CLI line) and a ``ValueError``."""


__all__ = [
    "CfiMatch",
    "CfiMatchProblem",
    "MatchMode",
    "build_cfi_match",
    "cfi_from_moments",
    "cfi_relative_error",
    "contact_cfi",
    "match_cfi",
    "solve_cfi_match",
    "target_moments",
]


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
class _Objective:
    """The scaled matching objective and its gradient: variables x = f / φ, (3M,)."""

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
        from pbd.control.grasp_matrix import skew  # pbd.control loads Pinocchio: imported when first needed

        self.m = arm.shape[0]
        self.n = normals
        self.a = lam * skew(arm)  # (M, 3, 3): λ t_j = A_j f_j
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
        """Objective value and gradient (3M,) at the scaled forces ``x``."""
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


def _tangent_bases(normals: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Two unit tangents (M, 3) each, orthogonal to the unit ``normals`` (M, 3) and to each other."""
    helper = np.where(np.abs(normals[:, 2:3]) < 0.9, np.array([[0.0, 0.0, 1.0]]), np.array([[1.0, 0.0, 0.0]]))
    t1 = np.cross(normals, helper)
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    return t1, np.cross(normals, t1)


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
    from pbd.control import grasp_matrix, optimal_contact_forces  # the control engineer's grasp-force QP

    m = positions.shape[0]
    # tangent bases: random starts carry random tangential parts (a start with none sits on a
    # symmetric stationary point where the objective's gradient has no tangential component)
    t1, t2 = _tangent_bases(normals)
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
            w_start[list(free)] = (grasp_matrix(positions, origin) @ ref.reshape(-1))[list(free)]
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


def _equality_rows(
    gmat: NDArray[np.float64], w_s: NDArray[np.float64], m: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``G f = w`` as orthonormal rows ``a_eq x = b_eq`` of G's row space.

    SLSQP fails on dependent rows (e.g. two antipodal contacts); the starts satisfy the dropped,
    dependent combinations already.
    """
    if not gmat.shape[0]:
        return np.zeros((0, 3 * m)), np.zeros(0)
    u_g, s_g, vt_g = np.linalg.svd(gmat, full_matrices=False)
    rank = int(np.sum(s_g > 1e-10 * s_g[0]))
    return vt_g[:rank], (u_g[:, :rank].T @ w_s) / s_g[:rank]


@dataclass(frozen=True, eq=False)
class CfiMatchProblem:
    """A CFI matching problem built once (:func:`build_cfi_match`), solved by :func:`solve_cfi_match`.

    Variables are the scaled forces ``x = f / scale`` (3M,), ``scale = sqrt(tr S_f*)`` (1 for a zero
    target). Constraints (module docstring), all on ``x``: ``a_eq x = b_eq`` (the imposed wrench
    rows, orthonormalised), the smooth cones ``c2 (n·f)² − ‖f‖² ≥ 0``, ``lo ≤ N x ≤ hi`` (normal
    forces) and ``a_lin x ≥ b_lin`` (the optional linear bounds, both sides stacked).

    Attributes
    ----------
    points, normals : ndarray (M, 3)
        Contact points [m] and unit inward normals, object frame.
    origin : ndarray (3,) [m]
        Torque origin.
    wrench : ndarray (6,)
        Task wrench [N, N m]; ``rows`` are its imposed components (not ``free``).
    lam : float [1/m]
        λ of the CFI.
    cfi_target : ndarray (6,)
        CFI of the target moments [N].
    mu_c : float
        Friction coefficient of the cone used (inner cone and margin applied).
    f_min, f_max : float [N]
        Normal-force bounds.
    level : float [N]
        Equal normal force of the target's scale, ``sqrt(tr S_f* / M)`` (the starts' level).
    scale : float [N]
        Variable scale φ.
    zero_target : bool
        The target is (numerically) zero: the least forces that do the task are the answer.
    objective : _Objective
        Objective and gradient in the scaled variables.
    """

    points: NDArray[np.float64]
    normals: NDArray[np.float64]
    origin: NDArray[np.float64]
    wrench: NDArray[np.float64]
    free: tuple[int, ...]
    rows: list[int]
    lam: float
    match: str
    cfi_target: NDArray[np.float64]
    mu_c: float
    facets: int
    f_min: float
    f_max: float
    level: float
    scale: float
    zero_target: bool
    objective: _Objective
    gmat: NDArray[np.float64]
    w_s: NDArray[np.float64]
    a_eq: NDArray[np.float64]
    b_eq: NDArray[np.float64]
    nrows: NDArray[np.float64]
    a_lin: NDArray[np.float64]
    b_lin: NDArray[np.float64]
    lin_tol: float

    @property
    def n_contacts(self) -> int:
        """Number of contacts M."""
        return int(self.points.shape[0])

    def cone(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """Smooth cone constraints (M,) ``c2 (n·f)² − ‖f‖²`` (≥ 0 inside), ``c2 = 1 + μ_c²``."""
        f = x.reshape(self.n_contacts, 3)
        fn = np.einsum("mj,mj->m", f, self.normals)
        return (1.0 + self.mu_c**2) * fn**2 - np.einsum("mj,mj->m", f, f)

    def cone_jacobian(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """Jacobian (M, 3M) of :meth:`cone` (block diagonal)."""
        m = self.n_contacts
        f = x.reshape(m, 3)
        fn = np.einsum("mj,mj->m", f, self.normals)
        rows = 2.0 * (1.0 + self.mu_c**2) * fn[:, None] * self.normals - 2.0 * f
        jac = np.zeros((m, m, 3))
        jac[np.arange(m), np.arange(m)] = rows
        return jac.reshape(m, 3 * m)

    def constraints(self) -> list[dict[str, Any]]:
        """The constraints in :func:`scipy.optimize.minimize`'s SLSQP form."""
        a_eq, b_eq, nrows = self.a_eq, self.b_eq, self.nrows
        lo, hi = self.f_min / self.scale, self.f_max / self.scale
        out: list[dict[str, Any]] = [
            {"type": "eq", "fun": lambda x: a_eq @ x - b_eq, "jac": lambda x: a_eq},
            {"type": "ineq", "fun": self.cone, "jac": self.cone_jacobian},
            {"type": "ineq", "fun": lambda x: nrows @ x - lo, "jac": lambda x: nrows},
        ]
        if math.isfinite(self.f_max):
            out.append({"type": "ineq", "fun": lambda x: hi - nrows @ x, "jac": lambda x: -nrows})
        if self.a_lin.shape[0]:
            a_lin, b_lin = self.a_lin, self.b_lin
            out.append({"type": "ineq", "fun": lambda x: a_lin @ x - b_lin, "jac": lambda x: a_lin})
        return out

    def feasible(self, x: NDArray[np.float64]) -> bool:
        """``x`` satisfies every constraint (within the solver's tolerances)."""
        tol = 1e-7
        lo, hi = self.f_min / self.scale, self.f_max / self.scale
        w_s = self.w_s
        return bool(
            np.max(np.abs(self.gmat @ x - w_s), initial=0.0) <= tol * max(1.0, float(np.max(np.abs(w_s), initial=0.0)))
            and np.min(self.cone(x)) >= -1e-7
            and np.min(self.nrows @ x - lo) >= -1e-8
            and (not math.isfinite(self.f_max) or np.max(self.nrows @ x - hi) <= 1e-8)
            and np.min(self.a_lin @ x - self.b_lin, initial=0.0) >= -self.lin_tol
        )

    def starts(self, n_starts: int, seed: int, solver: str) -> list[NDArray[np.float64]]:
        """Feasible starts (M, 3) [N] (:func:`_starts`); InfeasibleTargetError when there is none."""
        rng = np.random.default_rng(seed)
        p, n, w, o = self.points, self.normals, self.wrench, self.origin
        out = _starts(
            p, n, self.mu_c, w, o, self.f_min, self.f_max, self.level, n_starts, rng, self.facets, solver, self.free
        )
        if not out:
            raise InfeasibleTargetError(
                f"{self.n_contacts} contacts cannot apply wrench {np.array2string(w, precision=4)} within friction "
                f"cones (mu={self.mu_c:.3g}) and normal-force bounds [{self.f_min}, {self.f_max}] N; move the "
                "contacts, raise mu or f_max"
            )
        return out

    def result(self, x: NDArray[np.float64], objective: float, n_starts: int) -> CfiMatch:
        """The :class:`CfiMatch` of the scaled forces ``x``."""
        forces = x.reshape(self.n_contacts, 3) * self.scale
        p, n, o, lam = self.points, self.normals, self.origin, self.lam
        achieved = contact_cfi(forces, p, origin=o, lam=lam)
        fn = np.einsum("mj,mj->m", forces, n)
        ft = np.linalg.norm(forces - fn[:, None] * n, axis=1)
        cfi_normal = contact_cfi(fn[:, None] * n, p, origin=o, lam=lam)
        return CfiMatch(
            forces=forces,
            cfi_target=self.cfi_target,
            cfi_achieved=achieved,
            rel_error=cfi_relative_error(achieved, self.cfi_target),
            objective=float(objective),
            residual=float(np.max(np.abs(self.gmat @ forces.reshape(-1) - self.wrench[self.rows]), initial=0.0)),
            cone_margin=float(np.min(self.mu_c * fn - ft)),
            match=self.match,
            n_starts=n_starts,
            cfi_normal=cfi_normal,
            rel_error_normal=cfi_relative_error(cfi_normal, self.cfi_target),
        )


def _check_inputs(match: str, cone: str, friction_margin: float) -> None:
    """The modes and the friction margin (ConfigError naming the argument and what is valid)."""
    if match not in MATCH_MODES:
        raise TargetsInputError(unknown_choice("match", match, MATCH_MODES, where="match_cfi"))
    if cone not in CONE_MODES:
        raise TargetsInputError(unknown_choice("cone", cone, CONE_MODES, where="match_cfi"))
    if not (0.0 < friction_margin <= 1.0):
        raise TargetsInputError(f"match_cfi: friction_margin must be in (0, 1], got {friction_margin!r}")


def _linear_bounds(
    linear_bounds: tuple[ArrayLike, ArrayLike, ArrayLike] | None, scale: float, m: int
) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """``lower ≤ A f ≤ upper`` as ``A_s x ≥ b`` on the scaled variables, and its feasibility tolerance."""
    if linear_bounds is None:
        return np.zeros((0, 3 * m)), np.zeros(0), 0.0
    a_lin = scale * np.asarray(linear_bounds[0], dtype=np.float64).reshape(-1, 3 * m)
    lin_lo = np.asarray(linear_bounds[1], dtype=np.float64).reshape(-1)
    lin_hi = np.asarray(linear_bounds[2], dtype=np.float64).reshape(-1)
    a_both = np.vstack([a_lin, -a_lin])
    b_both = np.concatenate([lin_lo, -lin_hi])
    return a_both, b_both, 1e-8 * max(1.0, float(np.max(np.abs(b_both))))


def build_cfi_match(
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
) -> CfiMatchProblem:
    """The matching problem of :func:`match_cfi` (same arguments but the solver's), checked and scaled.

    Raises
    ------
    TargetsInputError
        An unknown ``match``/``cone``, ``friction_margin`` outside (0, 1], points and normals not
        both (M, 3), or ``free`` components outside 0..5 (a :class:`~pbd.errors.ConfigError`).
    """
    from pbd.control.grasp_matrix import grasp_matrix  # pbd.control loads Pinocchio: imported when first needed

    _check_inputs(match, cone, friction_margin)
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    n = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
    if n.shape != p.shape or p.shape[0] == 0:
        raise TargetsInputError(f"points and normals must both be (M, 3) with M >= 1, got {p.shape} and {n.shape}")
    n = n / np.linalg.norm(n, axis=1, keepdims=True)
    o = np.asarray(origin, dtype=np.float64).reshape(3)
    w = np.asarray(wrench, dtype=np.float64).reshape(6)
    free_rows = tuple(sorted({int(k) for k in free}))
    if any(k < 0 or k > 5 for k in free_rows):
        raise TargetsInputError(f"free wrench components must be in 0..5, got {free_rows}")
    s_f = np.asarray(force_moment, dtype=np.float64).reshape(3, 3)
    s_t = np.asarray(torque_moment, dtype=np.float64).reshape(3, 3)
    s_f, s_t = 0.5 * (s_f + s_f.T), 0.5 * (s_t + s_t.T)
    m = p.shape[0]
    mu_c = friction_margin * (mu * math.cos(math.pi / facets) if cone == "inner" else float(mu))
    level = math.sqrt(max(float(np.trace(s_f)), 0.0) / m)
    scale = level * math.sqrt(m)
    zero_target = scale <= 1e-9
    if zero_target:  # a zero target: the least forces that do the task (the first QP start)
        scale = 1.0
    rows = [k for k in range(6) if k not in free_rows]
    gmat = grasp_matrix(p, o)[rows]
    w_s = w[rows] / scale
    a_eq, b_eq = _equality_rows(gmat, w_s, m)
    blocks = np.zeros((m, m, 3))
    blocks[np.arange(m), np.arange(m)] = n
    a_lin, b_lin, lin_tol = _linear_bounds(linear_bounds, scale, m)
    return CfiMatchProblem(
        points=p,
        normals=n,
        origin=o,
        wrench=w,
        free=free_rows,
        rows=rows,
        lam=lam,
        match=match,
        cfi_target=cfi_from_moments(s_f, s_t),
        mu_c=mu_c,
        facets=facets,
        f_min=f_min,
        f_max=f_max,
        level=level,
        scale=scale,
        zero_target=zero_target,
        objective=_Objective(p - o, n, s_f, s_t, lam, match, tangential_weight, normal_weight, scale),
        gmat=gmat,
        w_s=w_s,
        a_eq=a_eq,
        b_eq=b_eq,
        nrows=blocks.reshape(m, 3 * m),
        a_lin=a_lin,
        b_lin=b_lin,
        lin_tol=lin_tol,
    )


def solve_cfi_match(
    problem: CfiMatchProblem, *, n_starts: int = 6, seed: int = 0, maxiter: int = 300, solver: str = "daqp"
) -> CfiMatch:
    """SLSQP from feasible starts (module docstring); the best feasible result wins.

    Parameters
    ----------
    problem : CfiMatchProblem
        From :func:`build_cfi_match`.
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
        No forces in the cones and bounds apply the wrench (no feasible start).
    """
    starts = problem.starts(n_starts, seed, solver)
    if problem.zero_target:
        starts, n_run = starts[:1], 0
    else:
        n_run = len(starts)
    scale, fun_grad = problem.scale, problem.objective.fun_grad
    constraints = problem.constraints()
    best_x, best_val = None, math.inf
    for f0 in starts[:n_run]:
        x0 = f0.reshape(-1) / scale
        val0 = fun_grad(x0)[0]
        if val0 < best_val and problem.feasible(x0):
            best_x, best_val = x0, val0
        res = minimize(
            fun_grad, x0, jac=True, method="SLSQP", constraints=constraints, options={"maxiter": maxiter, "ftol": 1e-12}
        )
        x = np.asarray(res.x, dtype=np.float64)
        if np.all(np.isfinite(x)) and problem.feasible(x):
            val = fun_grad(x)[0]
            if val < best_val:
                best_x, best_val = x, val
    if best_x is None:  # zero target, or every SLSQP run ended infeasible: the first (feasible QP) start
        best_x = starts[0].reshape(-1) / scale
        best_val = fun_grad(best_x)[0] if problem.objective.norm > 0 else math.nan
    return problem.result(best_x, best_val, n_run)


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

    :func:`build_cfi_match` then :func:`solve_cfi_match`.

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
    problem = build_cfi_match(
        points,
        normals,
        force_moment,
        torque_moment,
        mu=mu,
        lam=lam,
        wrench=wrench,
        origin=origin,
        free=free,
        linear_bounds=linear_bounds,
        f_min=f_min,
        f_max=f_max,
        match=match,
        cone=cone,
        facets=facets,
        friction_margin=friction_margin,
        tangential_weight=tangential_weight,
        normal_weight=normal_weight,
    )
    return solve_cfi_match(problem, n_starts=n_starts, seed=seed, maxiter=maxiter, solver=solver)
