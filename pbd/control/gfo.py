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

With ``contact_model="soft"`` each contact also transmits a torsional moment :math:`m_j` about its
normal (:mod:`pbd.control.soft_finger`): the unknowns are ``x = (f_1, m_1, …, f_M, m_M)`` ``(4M,)``,
the equality uses the soft-finger grasp matrix and the pyramid rows are those of
:class:`pbd.control.soft_finger.SoftFingerPyramid`; the default ``"point"`` is the model above.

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
from pbd.control.soft_finger import SCENE_TORSIONAL_FRICTION, SoftFingerPyramid, soft_grasp_matrix
from pbd.errors import InfeasibleTargetError, unknown_choice

__all__ = [
    "CONTACT_MODELS",
    "build_grasp_force_problem",
    "least_violation_forces",
    "optimal_contact_forces",
    "solve_grasp_force_problem",
]

#: Relative wrench residual above which a returned solution is not accepted as solving ``G f = w``.
RESIDUAL_TOL = 1e-6

#: Contact models of the grasp-force QP: unknowns per contact (force, then torsional moment).
CONTACT_MODELS = {"point": 3, "soft": 4}


def unknowns_per_contact(contact_model: str, *, where: str = "contact_model") -> int:
    """3 for ``"point"``, 4 for ``"soft"`` contacts; :class:`ControlInputError` for anything else."""
    if not isinstance(contact_model, str) or contact_model not in CONTACT_MODELS:
        raise ControlInputError(unknown_choice("contact model", contact_model, sorted(CONTACT_MODELS), where=where))
    return CONTACT_MODELS[contact_model]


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


def _per_contact_mu(mu: float | np.ndarray, m: int, name: str = "mu") -> np.ndarray:
    try:
        mus = np.broadcast_to(float_array(mu, name), (m,)).copy()
    except ValueError as exc:  # a shape that does not broadcast to (M,)
        if isinstance(exc, ControlInputError):
            raise
        mus = np.full(m, np.nan)
    if not np.all(np.isfinite(mus) & (mus > 0)):
        raise ControlInputError(f"{name} must be positive and finite (scalar or (M,)={m}), got {mu!r}")
    return mus


def _newtons(value: float, name: str) -> float:
    """A force bound as a float [N] (:class:`ControlInputError` if it is not a number)."""
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ControlInputError(f"{name} must be a number of newtons, got {value!r}") from None


def _weights(weights: np.ndarray | None, m: int, dim: int = 3) -> np.ndarray:
    if weights is None:
        return np.ones(dim * m)
    w = float_array(weights, "weights")
    if w.shape == (m,):
        w = np.repeat(w, dim)
    elif w.shape in ((m, dim), (dim * m,)):
        w = w.reshape(dim * m)
    else:
        raise ControlInputError(f"weights must have shape (M,), (M, {dim}) or ({dim}M,) with M={m}, got {w.shape}")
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


def soft_friction_rows(normals: np.ndarray, mu: np.ndarray, gamma: np.ndarray, facets: int) -> np.ndarray:
    """Block-diagonal soft-finger pyramid constraint matrix ``(M K, 4M)``: ``rows @ x <= 0``."""
    m = normals.shape[0]
    blocks = [
        SoftFingerPyramid(float(mu[j]), float(gamma[j]), facets).facet_rows(normals[j : j + 1])[0] for j in range(m)
    ]
    k = blocks[0].shape[0]
    rows = np.zeros((m, k, m, 4))
    for j, block in enumerate(blocks):
        rows[j, :, j, :] = block
    return rows.reshape(m * k, 4 * m)


def normal_rows(normals: np.ndarray, dim: int = 3) -> np.ndarray:
    """``(M, dim M)`` rows picking the normal components ``n_j · f_j`` (``dim`` unknowns per contact)."""
    m = normals.shape[0]
    rows = np.zeros((m, m, dim))
    idx = np.arange(m)
    rows[idx, idx, :3] = normals
    return rows.reshape(m, dim * m)


def _check_bounds(f_min: float, f_max: float, regularization: float) -> tuple[float, float]:
    """Validated normal-force bounds ``(f_min, f_max)`` [N] (and ``regularization`` >= 0)."""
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
    return f_min, f_max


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
    contact_model: str = "point",
    gamma: float | np.ndarray = SCENE_TORSIONAL_FRICTION,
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
    contact_model:
        ``"point"`` (default; unknowns ``(3M,)`` forces) or ``"soft"`` (unknowns ``(4M,)``: force
        and torsional moment [N·m] of each contact; ``reference`` then ``(M, 4)``, ``weights``
        ``(M,)``, ``(M, 4)`` or ``(4M,)``; see :mod:`pbd.control.soft_finger`).
    gamma:
        Torsional friction coefficient(s) [m] of the soft-finger cones, scalar or ``(M,)``
        (default the scene's, :data:`~pbd.control.soft_finger.SCENE_TORSIONAL_FRICTION`); unused
        for point contacts.

    Returns
    -------
    ``qpsolvers.Problem`` with dense matrices.
    """
    p, n = _as_contacts(positions, normals)
    m = p.shape[0]
    dim = unknowns_per_contact(contact_model)
    mus = _per_contact_mu(mu, m)
    w = float_array(wrench, "wrench").reshape(-1)
    if w.shape != (6,) or not np.all(np.isfinite(w)):
        raise ControlInputError(f"wrench must be a finite (6,) vector (force, torque), got shape {w.shape}")
    f_min, f_max = _check_bounds(f_min, f_max, regularization)
    wdiag = _weights(weights, m, dim)
    ref = np.zeros(dim * m) if reference is None else float_array(reference, "reference").reshape(-1)
    if ref.shape != (dim * m,) or not np.all(np.isfinite(ref)):
        raise ControlInputError(f"reference must be finite with shape (M, {dim})=({m}, {dim})")
    if np.any(wdiag + regularization <= 0):
        raise ControlInputError("weights + regularization must be > 0 for every force component")

    big_p = np.diag(2.0 * (wdiag + regularization))
    q = -2.0 * wdiag * ref
    nrows = normal_rows(n, dim)
    if dim == 3:
        cone_rows, grasp = friction_rows(n, mus, facets), grasp_matrix(p, origin)
    else:
        gammas = _per_contact_mu(gamma, m, "gamma")
        cone_rows, grasp = soft_friction_rows(n, mus, gammas, facets), soft_grasp_matrix(p, n, origin)
    g_rows = [cone_rows, -nrows]
    h_rows = [np.zeros(cone_rows.shape[0]), np.full(m, -float(f_min))]
    if np.isfinite(f_max):
        g_rows.append(nrows)
        h_rows.append(np.full(m, float(f_max)))
    return qpsolvers.Problem(big_p, q, np.vstack(g_rows), np.concatenate(h_rows), grasp, w)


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
    contact_model: str = "point",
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
    contact_model:
        The model the problem was built with (``"point"`` or ``"soft"``); with ``"soft"`` the
        result's ``moments`` ``(M,)`` [N·m] hold the torsional moments.

    Raises
    ------
    InfeasibleTargetError
        The solver found no solution, or its wrench residual exceeds ``1e-6·max(1, ‖w‖_∞)``; the
        error carries ``problem`` and ``best_effort`` = least-violation forces ``(M, 3)`` [N] (for
        soft contacts without their moments).
    """
    _check_solver(solver)
    g, h, _, b = _parts(problem)
    dim = unknowns_per_contact(contact_model)
    if problem.P.shape[0] % dim:
        raise ControlInputError(
            f"the problem has {problem.P.shape[0]} unknowns, not {dim} per contact: build it with "
            f"build_grasp_force_problem(..., contact_model={contact_model!r})"
        )
    m = problem.P.shape[0] // dim
    x = _solve(problem, solver, initvals)
    tol = RESIDUAL_TOL * max(1.0, float(np.max(np.abs(b))))
    if x is not None and _residual(problem, x) <= tol and np.all(g @ x <= h + 1e-6):
        xs = x.reshape(m, dim)
        return ContactForces(
            xs[:, :3] if dim == 4 else xs,
            "optimal",
            _residual(problem, x),
            _objective(problem, x) + cost_offset,
            solver,
            xs[:, 3].copy() if dim == 4 else None,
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
        best_effort=best.reshape(m, dim)[:, :3],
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
    contact_model: str = "point",
    gamma: float | np.ndarray = SCENE_TORSIONAL_FRICTION,
) -> ContactForces:
    """Contact forces ``(M, 3)`` [N] applying ``wrench`` within inner friction pyramids.

    Builds the QP with :func:`build_grasp_force_problem` (same parameters) and solves it with
    :func:`solve_grasp_force_problem`. With ``contact_model="soft"`` the result's ``moments``
    ``(M,)`` [N·m] are the torsional moments (within the soft-finger pyramids of ``mu``, ``gamma``).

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
        contact_model=contact_model,
        gamma=gamma,
    )
    m = np.asarray(positions).shape[0]
    dim = CONTACT_MODELS[contact_model]
    ref = np.zeros(dim * m) if reference is None else np.asarray(reference, dtype=float).reshape(-1)
    offset = float(ref @ (_weights(weights, m, dim) * ref))
    return solve_grasp_force_problem(problem, solver=solver, cost_offset=offset, contact_model=contact_model)
