r"""Persistent QP workspaces for the controller's per-step contact-force QP.

The controller solves, every control step, a QP of fixed size

.. math::  \min_x \tfrac12 x^T H x + c^T x \quad\text{s.t.}\quad l \le A x \le u ,

with ``H`` constant and ``c``, ``A``, ``l``, ``u`` refilled in place. A backend is set up once
and then only updated, which keeps the solver's memory and its warm start (active set / primal–
dual iterate) from the previous step.

Backends (selected by qpsolvers' solver name):

* ``"daqp"`` (default, fast path) — ``daqp.Model``: dense dual active-set, warm-started from the
  previous active set. Called directly rather than through ``qpsolvers.solve_problem``: the
  qpsolvers route re-validates and repacks the matrices on every call, a large share of a 1 kHz
  control budget (measurements: docs/control.md, "Solvers: why a fast path";
  ``bench/controller_step.py`` prints both).
* ``"osqp"`` (fast path) — persistent ``osqp.OSQP`` problem with a fixed sparsity pattern; each
  step updates ``q``, ``l``, ``u`` and the values ``Ax`` (warm-started ADMM).
* any other installed qpsolvers name — :class:`QpsolversBackend`, through
  ``qpsolvers.solve_problem`` (one-sided ``Gx ≤ h`` form, warm start via ``initvals``).
"""

from __future__ import annotations

import time
from typing import Any, Protocol

import numpy as np
import qpsolvers
import scipy.sparse as sp

from pbd.errors import ConfigError, unknown_choice

__all__ = ["DaqpBackend", "OsqpBackend", "QpBackend", "QpsolversBackend", "check_solver", "make_backend"]

#: Stand-in for an absent bound (DAQP's own infinity is 1e30).
INF = 1e30


class QpBackend(Protocol):
    """Interface of a persistent QP workspace."""

    name: str

    def solve(
        self,
        c: np.ndarray,
        a: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        h: np.ndarray | None = None,
        c_changed: bool = True,
    ) -> tuple[np.ndarray | None, str, float]:
        """Solve with new data (``h``: new Hessian, else the last one); ``(x or None, status, time [s])``.

        ``c_changed=False`` promises that ``c`` equals the previous call's (a backend may skip it).
        """
        ...


class DaqpBackend:
    """``daqp.Model`` kept across steps (warm start from the previous active set)."""

    name = "daqp"

    def __init__(self, h: np.ndarray, n_rows: int, **settings: float) -> None:
        import daqp

        self._daqp = daqp
        self._h = np.array(h, dtype=float, order="C")  # own copy: updated in place below
        self._n_rows = n_rows
        self._settings = settings
        self._model: Any = None

    def _setup(self, c: np.ndarray, a: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> None:
        model = self._daqp.Model()
        sense = np.zeros(self._n_rows, dtype=np.intc)
        model.setup(self._h, c, a, upper, lower, sense)
        if self._settings:
            model.settings = dict(self._settings)
        self._model = model

    def solve(
        self,
        c: np.ndarray,
        a: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        h: np.ndarray | None = None,
        c_changed: bool = True,
    ) -> tuple[np.ndarray | None, str, float]:
        """Update the DAQP model in place and solve (see :meth:`QpBackend.solve`)."""
        t0 = time.perf_counter()
        if h is not None:
            self._h[:] = h
        if self._model is None:
            self._setup(c, a, lower, upper)
        elif h is None:
            if c_changed:
                self._model.update(f=c, A=a, bupper=upper, blower=lower)
            else:  # same linear term: DAQP keeps it (one conversion less)
                self._model.update(A=a, bupper=upper, blower=lower)
        else:
            self._model.update(H=self._h, f=c, A=a, bupper=upper, blower=lower)
        x, _, flag, _ = self._model.solve()
        dt = time.perf_counter() - t0
        if flag >= 1:
            return x, "optimal", dt
        # a failed solve can leave a poor active set behind: start the next one from scratch
        self._model = None
        return None, f"daqp_exitflag_{int(flag)}", dt


class OsqpBackend:
    """Persistent ``osqp.OSQP`` problem with a fixed sparsity pattern (warm-started ADMM).

    Parameters
    ----------
    h:
        ``(n, n)`` constant Hessian.
    pattern:
        ``(m, n)`` bool: entries of ``A`` that may be non-zero (structural pattern).
    """

    name = "osqp"

    def __init__(self, h: np.ndarray, pattern: np.ndarray, **settings: float) -> None:
        import osqp

        self._osqp = osqp
        # full upper triangle as the pattern of P, so that a new Hessian can be written into Px
        self._p = sp.csc_matrix(np.triu(np.ones(h.shape)))
        self._p.sort_indices()
        self._p_index = (self._p.indices.copy(), np.repeat(np.arange(h.shape[1]), np.diff(self._p.indptr)))
        self._p.data[:] = np.asarray(h, dtype=float)[self._p_index]
        mask = sp.csc_matrix(pattern.astype(float))
        mask.sort_indices()
        cols = np.repeat(np.arange(mask.shape[1]), np.diff(mask.indptr))
        self._index = (mask.indices.copy(), cols)
        self._a = mask
        self._settings = {
            "verbose": False,
            "eps_abs": 1e-6,
            "eps_rel": 1e-6,
            "polishing": False,
            "warm_starting": True,
            "max_iter": 4000,
        }
        self._settings.update(settings)
        self._solver: Any = None

    def solve(
        self,
        c: np.ndarray,
        a: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        h: np.ndarray | None = None,
        c_changed: bool = True,
    ) -> tuple[np.ndarray | None, str, float]:
        """Update the OSQP problem's vectors and matrix values and solve (see :meth:`QpBackend.solve`)."""
        t0 = time.perf_counter()
        values = a[self._index]
        if h is not None:
            self._p.data[:] = h[self._p_index]
        if self._solver is None:
            self._a.data[:] = values
            solver = self._osqp.OSQP()
            solver.setup(self._p, c, self._a, lower, upper, **self._settings)
            self._solver = solver
        elif h is None:
            self._solver.update(q=c, l=lower, u=upper, Ax=values)
        else:
            self._solver.update(q=c, l=lower, u=upper, Ax=values, Px=self._p.data)
        res = self._solver.solve(raise_error=False)
        dt = time.perf_counter() - t0
        status = str(res.info.status).lower()
        if status in ("solved", "solved inaccurate") and res.x is not None and np.all(np.isfinite(res.x)):
            return np.asarray(res.x), "optimal" if status == "solved" else "inaccurate", dt
        return None, f"osqp_{status.replace(' ', '_')}", dt


class QpsolversBackend:
    """Any qpsolvers solver, through ``qpsolvers.solve_problem`` (generic, slower)."""

    def __init__(self, h: np.ndarray, solver: str) -> None:
        self.name = solver
        self._h = np.array(h, dtype=float)
        self._x: np.ndarray | None = None
        self._sparse = solver in qpsolvers.sparse_solvers and solver not in qpsolvers.dense_solvers

    def solve(
        self,
        c: np.ndarray,
        a: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        h: np.ndarray | None = None,
        c_changed: bool = True,
    ) -> tuple[np.ndarray | None, str, float]:
        """Solve through ``qpsolvers.solve_problem``, warm-started from the last solution."""
        t0 = time.perf_counter()
        if h is not None:
            self._h = np.array(h, dtype=float)
        up, lo = upper < INF, lower > -INF
        g = np.vstack([a[up], -a[lo]])
        hv = np.concatenate([upper[up], -lower[lo]])
        h = self._h
        if self._sparse:
            h, g = sp.csc_matrix(h), sp.csc_matrix(g)
        sol = qpsolvers.solve_problem(qpsolvers.Problem(h, c, g, hv), solver=self.name, initvals=self._x)
        dt = time.perf_counter() - t0
        if sol.found and sol.x is not None and np.all(np.isfinite(sol.x)):
            self._x = np.asarray(sol.x)
            return self._x, "optimal", dt
        self._x = None
        return None, f"{self.name}_not_found", dt


def check_solver(solver: object, *, where: str | None = None) -> str:
    """``solver`` if it names an installed qpsolvers solver, else a :class:`ConfigError` listing them."""
    installed = sorted(qpsolvers.available_solvers)
    if not isinstance(solver, str) or solver not in installed:
        raise ConfigError(f"{unknown_choice('QP solver', solver, installed, where=where)} (installed solvers)")
    return solver


def make_backend(solver: str, h: np.ndarray, pattern: np.ndarray, *, fast_path: bool = True) -> QpBackend:
    """Backend for the qpsolvers solver name ``solver`` (see module docstring).

    Parameters
    ----------
    solver:
        An installed qpsolvers solver name (else :class:`~pbd.errors.ConfigError`).
    h:
        ``(N, N)`` constant Hessian.
    pattern:
        ``(R, N)`` bool structural pattern of the constraint matrix.
    fast_path:
        Use the persistent DAQP / OSQP workspaces (else every solver goes through qpsolvers).
    """
    check_solver(solver)
    if fast_path and solver == "daqp":
        return DaqpBackend(h, pattern.shape[0])
    if fast_path and solver == "osqp":
        return OsqpBackend(h, pattern)
    return QpsolversBackend(h, solver)
