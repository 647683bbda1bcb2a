"""DAQP backend: a dual active-set solver; one persistent ``daqp.Model``, warm-started."""

from __future__ import annotations

import time

import daqp
import numpy as np

from .base import FAILED, INFEASIBLE, MAX_ITER, SOLVED, QPResult, QPSolver, clip_bounds

# DAQP's own exit flags (https://darnstrom.github.io/daqp/parameters).
_STATUS = {1: SOLVED, 2: SOLVED, -1: INFEASIBLE, -4: MAX_ITER}
_DAQP_INF = 1e30


class DAQPSolver(QPSolver):
    """DAQP (exact active-set): well suited to the small dense QPs of each level."""

    name = "daqp"

    def __init__(self, *, eps_abs: float = 1e-10, max_iter: int = 10000) -> None:
        super().__init__(eps_abs=eps_abs, max_iter=max_iter)
        self._model: daqp.Model | None = None
        self._dims: tuple[int, int] = (-1, -1)

    def solve(
        self, H: np.ndarray, g: np.ndarray, C: np.ndarray, lb: np.ndarray, ub: np.ndarray
    ) -> QPResult:
        n, m = H.shape[0], C.shape[0]
        lb, ub = clip_bounds(lb, ub)
        lb = np.where(lb <= -1e20, -_DAQP_INF, lb)
        ub = np.where(ub >= 1e20, _DAQP_INF, ub)
        H = np.ascontiguousarray(H, dtype=float)
        C = np.ascontiguousarray(C if m else np.zeros((0, n)), dtype=float)
        t0 = time.perf_counter()
        if self._model is None or self._dims != (n, m):
            self._model = daqp.Model()
            self._model.settings = {"primal_tol": self.eps_abs, "iter_limit": self.max_iter}
            code = self._model.setup(H, g, C, ub, lb, np.zeros(m, dtype=np.intc))
            self._dims = (n, m)
        else:
            code = self._model.update(H=H, f=g, A=C, bupper=ub, blower=lb)
        flag0 = int(code[0] if isinstance(code, tuple) else code)
        if flag0 < 0:
            # setup/update refused the data (crossed bounds: infeasible; or a Hessian that is
            # not positive definite): the model is not usable, set it up afresh next time
            self._model, self._dims = None, (-1, -1)
            status = INFEASIBLE if flag0 == -1 else FAILED
            dt = time.perf_counter() - t0
            return QPResult(np.full(n, np.nan), status, f"setup exitflag {flag0}", 0, dt, None)
        x, _fval, flag, info = self._model.solve()
        dt = time.perf_counter() - t0
        status = _STATUS.get(int(flag), FAILED)
        x = np.array(x, dtype=float)
        if status == SOLVED and not np.all(np.isfinite(x)):
            status = FAILED
        lam = info.get("lam")
        dual = np.array(lam, dtype=float)[:m] if lam is not None else None
        return QPResult(
            x, status, f"exitflag {int(flag)}", int(info.get("iterations", 0)), dt, dual
        )
