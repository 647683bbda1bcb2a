"""OSQP backend: one persistent ``osqp.OSQP`` with a dense sparsity pattern, updated in place."""

from __future__ import annotations

import time

import numpy as np
import osqp
from scipy import sparse

from .base import FAILED, INFEASIBLE, MAX_ITER, SOLVED, QPResult, QPSolver, clip_bounds

_S = osqp.SolverStatus
_STATUS = {
    _S.OSQP_SOLVED: SOLVED,
    _S.OSQP_PRIMAL_INFEASIBLE: INFEASIBLE,
    _S.OSQP_MAX_ITER_REACHED: MAX_ITER,
}


def _dense_csc(A: np.ndarray, upper: bool = False) -> sparse.csc_matrix:
    """A CSC matrix that stores every entry (or every upper-triangular one), zeros included."""
    n_rows, n_cols = A.shape
    indices: list[int] = []
    indptr: list[int] = [0]
    data: list[float] = []
    for j in range(n_cols):
        rows = range(j + 1) if upper else range(n_rows)
        indices.extend(rows)
        data.extend(A[i, j] for i in rows)
        indptr.append(len(indices))
    return sparse.csc_matrix(
        (np.asarray(data, dtype=np.float64), np.asarray(indices), np.asarray(indptr)),
        shape=A.shape,
    )


def _upper_values(H: np.ndarray) -> np.ndarray:
    """Upper-triangular entries of H in CSC (column-major) order."""
    iu = np.triu_indices(H.shape[0])
    order = np.lexsort((iu[0], iu[1]))
    return H[iu[0][order], iu[1][order]]


class OSQPSolver(QPSolver):
    """OSQP (ADMM) with tight tolerances and warm starts (a first-order method: slower here)."""

    name = "osqp"

    def __init__(self, *, eps_abs: float = 1e-9, max_iter: int = 50000) -> None:
        super().__init__(eps_abs=eps_abs, max_iter=max_iter)
        self._prob: osqp.OSQP | None = None
        self._dims: tuple[int, int] = (-1, -1)

    def solve(
        self, H: np.ndarray, g: np.ndarray, C: np.ndarray, lb: np.ndarray, ub: np.ndarray
    ) -> QPResult:
        n, m = H.shape[0], C.shape[0]
        if m == 0:  # OSQP wants at least one row: add a free one.
            C = np.zeros((1, n))
            lb, ub = np.array([-np.inf]), np.array([np.inf])
        lb, ub = clip_bounds(lb, ub)
        t0 = time.perf_counter()
        if self._prob is None or self._dims != (n, m):
            self._prob = osqp.OSQP()
            self._prob.setup(
                _dense_csc(H, upper=True),
                g,
                _dense_csc(C),
                lb,
                ub,
                eps_abs=self.eps_abs,
                eps_rel=self.eps_abs,
                max_iter=self.max_iter,
                # Polishing stays off: in OSQP 1.x it prints to stdout on every solve with no
                # active set whatever `verbose` says (osqp issue #785), and it can accept a
                # polished point far outside the tolerances while reporting "solved" (#790).
                polishing=False,
                verbose=False,
                warm_starting=True,
            )
            self._dims = (n, m)
        else:
            self._prob.update(Px=_upper_values(H), q=g, Ax=C.flatten(order="F"), l=lb, u=ub)
        res = self._prob.solve(raise_error=False)
        dt = time.perf_counter() - t0
        status = _STATUS.get(res.info.status_val, FAILED)
        x = np.array(res.x, dtype=float) if res.x is not None else np.full(n, np.nan)
        if status == SOLVED and not np.all(np.isfinite(x)):
            status = FAILED
        dual = np.array(res.y, dtype=float)[:m] if res.y is not None else None
        return QPResult(x, status, str(res.info.status), int(res.info.iter), dt, dual)
