r"""Grasp force optimisation (GFO): the contact forces that apply a wrench to an object.

.. math::

    \min_f \; \|f - f_\mathrm{ref}\|^2_W + \varepsilon \|f\|^2
    \quad\text{s.t.}\quad G f = w,\;
    a_{jk}\cdot f_j \le 0 \;(\text{inner friction pyramid}),\;
    f_\min \le n_j\cdot f_j \le f_\max ,

with :math:`G` the grasp matrix (:mod:`pbd.control.grasp_matrix`) and the pyramid rows of
:class:`pbd.control.FrictionPyramid`. Building the QP (:func:`build_grasp_force_problem`, a
``qpsolvers.Problem``) is separate from solving it (:func:`solve_grasp_force_problem`, solver named
explicitly); :func:`optimal_contact_forces` does both.

When the cones cannot produce the wrench, :class:`pbd.errors.InfeasibleTargetError` is raised; it
carries the problem and the *least-violation* forces: the pyramid-feasible ``f`` minimising
:math:`\|Gf - w\|^2` (ties broken by the objective), always finite.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import qpsolvers
import scipy.sparse as sp

from pbd.control.backends import check_solver
from pbd.control.contact_forces import ContactForces
from pbd.control.friction import FrictionPyramid
from pbd.control.grasp_matrix import grasp_matrix
from pbd.control.input_error import ControlInputError, float_array
from pbd.errors import InfeasibleTargetError

__all__ = [
    "build_grasp_force_problem",
    "least_violation_forces",
    "optimal_contact_forces",
    "solve_grasp_force_problem",
]

#: Relative wrench residual above which a returned solution is not accepted as solving ``G f = w``.
RESIDUAL_TOL = 1e-6


def _as_contacts(positions: np.ndarray, normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    p = float_array(positions, "positions")
    n = float_array(normals, "normals")
    if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] == 0:
        raise ControlInputError(f"positions must have shape (M, 3) with M >= 1, got {p.shape}")
    if n.shape != p.shape:
        raise ControlInputError(f"normals must have the shape of positions {p.shape}, got {n.shape}")
    if not (np.all(np.isfinite(p)) and np.all(np.isfinite(n))):
        raise ControlInputError("positions and normals must be finite")
    norm = np.linalg.norm(n, axis=1)
    bad = np.flatnonzero(np.abs(norm - 1.0) > 1e-6)
    if bad.size:
        raise ControlInputError(f"normals must be unit vectors; contact {int(bad[0])} has norm {norm[bad[0]]:.6g}")
    return p, n


def _per_contact_mu(mu: float | np.ndarray, m: int) -> np.ndarray:
    try:
        mus = np.broadcast_to(float_array(mu, "mu"), (m,)).copy()
    except ValueError as exc:  # a shape that does not broadcast to (M,)
        if isinstance(exc, ControlInputError):
            raise
        mus = np.full(m, np.nan)
    if not np.all(np.isfinite(mus) & (mus > 0)):
        raise ControlInputError(f"mu must be positive and finite (scalar or (M,)={m}), got {mu!r}")
    return mus


def _newtons(value: float, name: str) -> float:
    """A force bound as a float [N] (:class:`ControlInputError` if it is not a number)."""
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ControlInputError(f"{name} must be a number of newtons, got {value!r}") from None


def _weights(weights: np.ndarray | None, m: int) -> np.ndarray:
    if weights is None:
        return np.ones(3 * m)
    w = float_array(weights, "weights")
    if w.shape == (m,):
        w = np.repeat(w, 3)
    elif w.shape in ((m, 3), (3 * m,)):
        w = w.reshape(3 * m)
    else:
        raise ControlInputError(f"weights must have shape (M,), (M, 3) or (3M,) with M={m}, got {w.shape}")
    if not np.all(np.isfinite(w) & (w >= 0)):
        raise ControlInputError("weights must be finite and non-negative")
    return w


def friction_rows(normals: np.ndarray, mu: np.ndarray, facets: int) -> np.ndarray:
    """Block-diagonal inner-pyramid constraint matrix ``(M k, 3M)``: ``rows @ f <= 0``."""
    m = normals.shape[0]
    a = np.empty((m, facets, 3))
    for mu_value in np.unique(mu):
        sel = mu == mu_value
        a[sel] = FrictionPyramid(float(mu_value), facets).facet_rows(normals[sel])
    rows = np.zeros((m, facets, m, 3))
    idx = np.arange(m)
    rows[idx, :, idx, :] = a
    return rows.reshape(m * facets, 3 * m)


def normal_rows(normals: np.ndarray) -> np.ndarray:
    """``(M, 3M)`` rows picking the normal components ``n_j · f_j``."""
    m = normals.shape[0]
    rows = np.zeros((m, m, 3))
    idx = np.arange(m)
    rows[idx, idx, :] = normals
    return rows.reshape(m, 3 * m)


def build_grasp_force_problem(
    positions: np.ndarray,
    normals: np.ndarray,
    mu: float | np.ndarray,
    wrench: np.ndarray,
    *,
    f_min: float = 0.0,
    f_max: float = np.inf,
    facets: int = 8,
    reference: np.ndarray | None = None,
    weights: np.ndarray | None = None,
    regularization: float = 1e-6,
    origin: np.ndarray | None = None,
) -> qpsolvers.Problem:
    r"""Build the grasp-force QP (see module docstring) as a ``qpsolvers.Problem``.

    Variables are the stacked forces ``x = (f_1, …, f_M)`` ``(3M,)`` [N]; qpsolvers' form is
    :math:`\min \tfrac12 x^T P x + q^T x` s.t. :math:`Gx \le h,\ Ax = b` with
    :math:`P = 2(W + \varepsilon I)`, :math:`q = -2 W f_\mathrm{ref}`, ``A`` the grasp matrix and
    ``b`` the wrench.

    Parameters
    ----------
    positions:
        ``(M, 3)`` [m] contact points, world frame.
    normals:
        ``(M, 3)`` unit normals pointing *into* the object (direction of a pushing finger's force).
    mu:
        Friction coefficient(s) of the true cones, scalar or ``(M,)``.
    wrench:
        ``(6,)`` what the contacts must apply to the object: force [N], then torque about
        ``origin`` [N·m], e.g. ``(0, 0, m g, 0, 0, 0)`` to hold it against gravity.
    f_min, f_max:
        Bounds on every normal force ``n_j · f_j`` [N].
    facets:
        Sides of the inner friction pyramid.
    reference:
        ``(M, 3)`` [N] forces to stay close to (default zero: minimum-norm forces).
    weights:
        Diagonal of ``W``: ``(M,)``, ``(M, 3)`` or ``(3M,)`` (default ones).
    regularization:
        ``ε`` ≥ 0, keeps ``P`` positive definite when ``W`` has zeros.
    origin:
        ``(3,)`` [m] point the torques are taken about (default world origin).

    Returns
    -------
    ``qpsolvers.Problem`` with dense matrices.
    """
    p, n = _as_contacts(positions, normals)
    m = p.shape[0]
    mus = _per_contact_mu(mu, m)
    w = float_array(wrench, "wrench").reshape(-1)
    if w.shape != (6,) or not np.all(np.isfinite(w)):
        raise ControlInputError(f"wrench must be a finite (6,) vector (force, torque), got shape {w.shape}")
    f_min, f_max = _newtons(f_min, "f_min"), _newtons(f_max, "f_max")
    if not (np.isfinite(f_min) and f_min >= 0):
        raise ControlInputError(f"f_min must be finite and >= 0 [N], got {f_min!r}")
    if np.isnan(f_max):
        raise ControlInputError("f_max must be a number of newtons (or inf for no bound), got nan")
    if f_max < f_min:
        raise InfeasibleTargetError(
            f"grasp force bounds are empty: f_min={f_min} N > f_max={f_max} N; need f_min <= f_max"
        )
    if regularization < 0:
        raise ControlInputError(f"regularization must be >= 0, got {regularization!r}")
    wdiag = _weights(weights, m)
    ref = np.zeros(3 * m) if reference is None else float_array(reference, "reference").reshape(-1)
    if ref.shape != (3 * m,) or not np.all(np.isfinite(ref)):
        raise ControlInputError(f"reference must be finite with shape (M, 3)=({m}, 3)")
    if np.any(wdiag + regularization <= 0):
        raise ControlInputError("weights + regularization must be > 0 for every force component")

    big_p = np.diag(2.0 * (wdiag + regularization))
    q = -2.0 * wdiag * ref
    nrows = normal_rows(n)
    g_rows = [friction_rows(n, mus, facets), -nrows]
    h_rows = [np.zeros(m * facets), np.full(m, -float(f_min))]
    if np.isfinite(f_max):
        g_rows.append(nrows)
        h_rows.append(np.full(m, float(f_max)))
    return qpsolvers.Problem(big_p, q, np.vstack(g_rows), np.concatenate(h_rows), grasp_matrix(p, origin), w)


def _check_solver(solver: str) -> None:
    check_solver(solver, where="solver")


def _solve(problem: qpsolvers.Problem, solver: str, initvals: np.ndarray | None) -> np.ndarray | None:
    if solver in qpsolvers.sparse_solvers and solver not in qpsolvers.dense_solvers:
        problem = qpsolvers.Problem(
            sp.csc_matrix(problem.P),
            problem.q,
            None if problem.G is None else sp.csc_matrix(problem.G),
            problem.h,
            None if problem.A is None else sp.csc_matrix(problem.A),
            problem.b,
            problem.lb,
            problem.ub,
        )
    kwargs: dict[str, Any] = {"eps_abs": 1e-9, "eps_rel": 1e-9, "polishing": True} if solver == "osqp" else {}
    sol = qpsolvers.solve_problem(problem, solver=solver, initvals=initvals, **kwargs)
    if not sol.found or sol.x is None or not np.all(np.isfinite(sol.x)):
        return None
    return np.asarray(sol.x, dtype=float)


def _parts(problem: qpsolvers.Problem) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(G, h, A, b)`` of a grasp-force problem (inequalities and the wrench equality)."""
    if problem.G is None or problem.h is None or problem.A is None or problem.b is None:
        raise ControlInputError(
            "not a grasp-force problem: it needs friction inequalities (G, h) and the wrench equality (A, b); "
            "build it with build_grasp_force_problem"
        )
    return np.asarray(problem.G), np.asarray(problem.h), np.asarray(problem.A), np.asarray(problem.b)


def _residual(problem: qpsolvers.Problem, x: np.ndarray) -> float:
    _, _, a, b = _parts(problem)
    return float(np.max(np.abs(a @ x - b)))


def _objective(problem: qpsolvers.Problem, x: np.ndarray) -> float:
    return float(0.5 * x @ problem.P @ x + problem.q @ x)


def least_violation_forces(problem: qpsolvers.Problem, *, solver: str = "daqp") -> np.ndarray | None:
    r"""The friction-feasible forces closest to satisfying ``G f = w``.

    Solves :math:`\min \|Gf - w\|^2 + 10^{-6}(\tfrac12 f^T P f + q^T f)` under the inequality
    constraints of ``problem`` only (always feasible when ``f_min <= f_max``).

    Returns
    -------
    ``(3M,)`` [N], or ``None`` if even the inequalities cannot be met.
    """
    _check_solver(solver)
    delta = 1e-6
    g, h, a, b = _parts(problem)
    big_p = 2.0 * a.T @ a + delta * problem.P
    q = -2.0 * a.T @ b + delta * problem.q
    slack = qpsolvers.Problem(big_p, q, g, h)
    return _solve(slack, solver, None)


def solve_grasp_force_problem(
    problem: qpsolvers.Problem,
    *,
    solver: str = "daqp",
    initvals: np.ndarray | None = None,
    cost_offset: float = 0.0,
) -> ContactForces:
    """Solve a problem from :func:`build_grasp_force_problem` with the solver named.

    Parameters
    ----------
    problem:
        The grasp-force QP.
    solver:
        A qpsolvers solver name (``qpsolvers.available_solvers``), e.g. ``"daqp"``, ``"osqp"``,
        ``"clarabel"``.
    initvals:
        ``(3M,)`` warm-start guess (used by solvers that support it).
    cost_offset:
        Constant added to the QP objective to report the full cost (``‖f_ref‖²_W``).

    Raises
    ------
    InfeasibleTargetError
        The solver found no solution, or its wrench residual exceeds ``1e-6·max(1, ‖w‖_∞)``; the
        error carries ``problem`` and ``best_effort`` = least-violation forces ``(M, 3)`` [N].
    """
    _check_solver(solver)
    g, h, _, b = _parts(problem)
    m = problem.P.shape[0] // 3
    x = _solve(problem, solver, initvals)
    tol = RESIDUAL_TOL * max(1.0, float(np.max(np.abs(b))))
    if x is not None and _residual(problem, x) <= tol and np.all(g @ x <= h + 1e-6):
        return ContactForces(
            x.reshape(m, 3), "optimal", _residual(problem, x), _objective(problem, x) + cost_offset, solver
        )
    best = least_violation_forces(problem, solver=solver)
    if best is None:
        best = least_violation_forces(problem, solver="clarabel") if "clarabel" in qpsolvers.available_solvers else None
    if best is None:
        raise InfeasibleTargetError(
            f"grasp force QP ({m} contacts) is infeasible and no least-violation solution was found "
            f"by {solver!r}: the friction/normal-force bounds themselves cannot be met",
            problem=problem,
        )
    res = _residual(problem, best)
    raise InfeasibleTargetError(
        f"the {m} contacts cannot apply wrench {np.array2string(b, precision=4)} within their "
        f"friction pyramids and normal-force bounds (solver {solver!r}); the closest achievable wrench "
        f"misses it by {res:.4g} (max abs); add contacts, raise mu or f_max, or lower the wrench",
        problem=problem,
        best_effort=best.reshape(m, 3),
    )


def optimal_contact_forces(
    positions: np.ndarray,
    normals: np.ndarray,
    mu: float | np.ndarray,
    wrench: np.ndarray,
    *,
    f_min: float = 0.0,
    f_max: float = np.inf,
    facets: int = 8,
    reference: np.ndarray | None = None,
    weights: np.ndarray | None = None,
    solver: str = "daqp",
    regularization: float = 1e-6,
    origin: np.ndarray | None = None,
) -> ContactForces:
    """Contact forces ``(M, 3)`` [N] applying ``wrench`` within inner friction pyramids.

    Builds the QP with :func:`build_grasp_force_problem` (same parameters) and solves it with
    :func:`solve_grasp_force_problem`.

    Raises
    ------
    InfeasibleTargetError
        When no forces in the pyramids and bounds apply ``wrench``; ``err.best_effort`` holds the
        least-violation forces ``(M, 3)`` [N] and ``err.problem`` the QP.
    """
    problem = build_grasp_force_problem(
        positions,
        normals,
        mu,
        wrench,
        f_min=f_min,
        f_max=f_max,
        facets=facets,
        reference=reference,
        weights=weights,
        regularization=regularization,
        origin=origin,
    )
    m = np.asarray(positions).shape[0]
    ref = np.zeros(3 * m) if reference is None else np.asarray(reference, dtype=float).reshape(-1)
    offset = float(ref @ (_weights(weights, m) * ref))
    return solve_grasp_force_problem(problem, solver=solver, cost_offset=offset)
