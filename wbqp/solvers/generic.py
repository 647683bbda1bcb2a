"""Any other solver known to qpsolvers (no persistent object; warm-started through ``initvals``)."""

from __future__ import annotations

import time

import numpy as np
import qpsolvers

from .base import FAILED, SOLVED, QPResult, QPSolver

_FINITE = 1e19

# Tolerance keywords of the solvers whose names qpsolvers passes through; others keep their
# defaults (the cascade rejects an answer that is not feasible to its own tolerance).
_TOLERANCES = {
    "proxqp": lambda eps: {"eps_abs": eps, "eps_rel": 0.0},
    "osqp": lambda eps: {"eps_abs": eps, "eps_rel": eps, "polishing": False, "max_iter": 50000},
    "daqp": lambda eps: {"primal_tol": eps},
    "clarabel": lambda eps: {"tol_feas": eps, "tol_gap_abs": eps, "tol_gap_rel": eps},
    "piqp": lambda eps: {"eps_abs": eps, "eps_rel": 0.0},
}


class QpsolversSolver(QPSolver):
    """A generic fallback through ``qpsolvers.solve_problem``."""

    def __init__(self, solver: str, *, eps_abs: float = 1e-10, max_iter: int = 10000) -> None:
        super().__init__(eps_abs=eps_abs, max_iter=max_iter)
        self.solver = solver
        self._x: np.ndarray | None = None

    @property
    def name(self) -> str:  # type: ignore[override]
        return self.solver

    def solve(
        self, H: np.ndarray, g: np.ndarray, C: np.ndarray, lb: np.ndarray, ub: np.ndarray
    ) -> QPResult:
        n = H.shape[0]
        up = ub < _FINITE
        lo = lb > -_FINITE
        G = np.vstack([C[up], -C[lo]]) if (up.any() or lo.any()) else None
        h = np.concatenate([ub[up], -lb[lo]]) if G is not None else None
        problem = qpsolvers.Problem(P=H, q=g, G=G, h=h)
        x0 = self._x if self._x is not None and self._x.shape == (n,) else None
        t0 = time.perf_counter()
        tol = _TOLERANCES.get(self.solver, lambda eps: {})(self.eps_abs)
        sol = qpsolvers.solve_problem(problem, solver=self.solver, initvals=x0, **tol)
        dt = time.perf_counter() - t0
        if sol.found and sol.x is not None and np.all(np.isfinite(sol.x)):
            self._x = np.array(sol.x, dtype=float)
            return QPResult(self._x.copy(), SOLVED, "found", 0, dt)
        return QPResult(np.full(n, np.nan), FAILED, "not found", 0, dt)
