"""ProxQP (proxsuite) dense backend: one persistent ``proxqp.dense.QP``, warm-started."""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import proxsuite

from .base import FAILED, INFEASIBLE, MAX_ITER, SOLVED, QPResult, QPSolver, clip_bounds

_proxqp = proxsuite.proxqp
_STATUS = {
    _proxqp.QPSolverOutput.PROXQP_SOLVED: SOLVED,
    _proxqp.QPSolverOutput.PROXQP_MAX_ITER_REACHED: MAX_ITER,
    _proxqp.QPSolverOutput.PROXQP_PRIMAL_INFEASIBLE: INFEASIBLE,
}


#: Inner (proximal) iterations per outer step.
_MAX_ITER_IN = 50


class ProxQPSolver(QPSolver):
    """The default backend (proxsuite's dense ProxQP)."""

    name = "proxqp"

    def __init__(self, *, eps_abs: float = 1e-10, max_iter: int = 2000) -> None:
        super().__init__(eps_abs=eps_abs, max_iter=max_iter)
        self._qp: Any = None  # proxsuite.proxqp.dense.QP
        self._dims: tuple[int, int] = (-1, -1)

    def _new(self, n: int, m: int) -> Any:
        qp = _proxqp.dense.QP(n, 0, m)
        s = qp.settings
        s.eps_abs = self.eps_abs
        s.eps_rel = 0.0
        s.max_iter = self.max_iter
        # (the inner loop has its own cap, 1500 per outer step by default: without a small one
        # a hard problem ran 900,000 inner iterations against max_iter = 2000)
        s.max_iter_in = _MAX_ITER_IN
        s.verbose = False
        # Without the duality-gap test ProxQP can report "solved" at a point whose
        # multipliers hold an inactive constraint (seen on the arm: 2e-3 off the optimum).
        s.check_duality_gap = True
        s.eps_duality_gap_abs = self.eps_abs
        s.eps_duality_gap_rel = 0.0
        # The default (1e-4) reports "primal infeasible" on feasible problems whose feasible
        # set is a thin sliver around the previous level's solution; a real infeasibility
        # still ends the solve (max_iter at worst) and the cascade then measures it.
        s.eps_primal_inf = 1e-9
        s.initial_guess = _proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        return qp

    def solve(
        self, H: np.ndarray, g: np.ndarray, C: np.ndarray, lb: np.ndarray, ub: np.ndarray
    ) -> QPResult:
        n, m = H.shape[0], C.shape[0]
        lb, ub = clip_bounds(lb, ub)
        Cm = C if m else None
        lm = lb if m else None
        um = ub if m else None
        t0 = time.perf_counter()
        if self._qp is None or self._dims != (n, m):
            self._qp = self._new(n, m)
            self._qp.init(H, g, None, None, Cm, lm, um)
            self._dims = (n, m)
        else:
            self._qp.update(H=H, g=g, C=Cm, l=lm, u=um, update_preconditioner=True)
        self._qp.solve()
        dt = time.perf_counter() - t0
        info = self._qp.results.info
        status = _STATUS.get(info.status, FAILED)
        x = np.array(self._qp.results.x)
        if status == SOLVED and not np.all(np.isfinite(x)):
            status = FAILED
        dual = np.array(self._qp.results.z) if m else np.zeros(0)
        return QPResult(x, status, str(info.status).split(".")[-1], int(info.iter), dt, dual)
