"""Step 5: the levels solved in priority order with no inequality, exactly.

Level ``k`` minimises ``||B_k x - c_k||^2`` over the optimal set of the levels above,
``x = x_{k-1} + Z_{k-1} z`` (Eq. 15 of the paper by recursion; the rank rule of
:func:`wbqp._linalg.cutoff`), and a final level takes the minimum norm of what is left.
The compiled kernels do the work (:func:`wbqp._kernels.lexicographic_ls` with projectors
for a fixed base, :func:`wbqp._kernels.lexicographic_ls_basis` with null-space bases for
the many variables of a whole body).  When this answer meets every hard row with room, it
is the constrained lexicographic optimum too.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from .._kernels import lexicographic_ls, lexicographic_ls_basis
from .._linalg import fro
from .reports import LevelReport
from .settings import CascadeSettings

#: The backend status of a level the unconstrained kernel solved.
UNCONSTRAINED = "unconstrained (compiled kernel)"
#: ... and of every level when that answer also meets every hard row with room.
MEETS_EVERY_ROW = "unconstrained optimum meets every constraint"


def kernel_reports(
    names: Sequence[str],
    breaks: np.ndarray,
    nx: int,
    rank: Any,
    freedom: Any,
    residual: Any,
    free: int,
) -> list[LevelReport]:
    """Level reports of the unconstrained cascade (ranks, freedoms, residuals per level;
    ``residual[len(names)]`` is ``||x||``, the final minimum-norm level's, reported when
    ``free`` directions were left to it)."""
    reports = []
    for k, name in enumerate(names):
        f = int(freedom[k])
        reports.append(
            LevelReport(
                level=k + 1,
                name=name,
                rows=int(breaks[k + 1] - breaks[k]),
                freedom=f,
                rank=int(rank[k]),
                residual=float(residual[k]),
                status="solved" if f else "no freedom",
                backend_status=UNCONSTRAINED,
            )
        )
    if free:
        reports.append(
            LevelReport(
                len(reports) + 1,
                "minimum norm",
                nx,
                int(free),
                int(free),
                float(residual[len(names)]),
                "solved",
                UNCONSTRAINED,
            )
        )
    return reports


class Unconstrained:
    """The unconstrained lexicographic least squares on the general path, with its
    workspace kept across ticks."""

    def __init__(
        self,
        settings: CascadeSettings,
        names: Sequence[str],
        nx: int,
        max_rows: int,
        contact_level: bool,
    ) -> None:
        self.settings, self.names, self.nx = settings, list(names), nx
        self.contact_level = contact_level
        nlev = len(self.names)
        self.x = np.zeros(nx)
        self.rank = np.zeros(nlev, dtype=np.int64)
        self.freedom = np.zeros(nlev, dtype=np.int64)
        self._P = np.zeros((nx, nx))
        self._A = np.zeros((max_rows, nx))
        self._Wt = np.zeros((nx, max_rows))
        self._V = np.zeros((max_rows, max_rows))
        self._s = np.zeros(max_rows)
        self._no_ps = np.zeros((1, 1, 1))

    def solve(
        self, B: np.ndarray, c: np.ndarray, breaks: np.ndarray, identity: np.ndarray
    ) -> tuple[np.ndarray, list[LevelReport]]:
        """``x`` and the level reports.  ``identity[k]``: level ``k``'s rows are ``I qdd``
        with ``W = I`` (no SVD needed)."""
        s = self.settings
        deps, dlam = s.damping_pair
        if self.contact_level:  # many variables (qdd and forces): the null-space basis form
            free = lexicographic_ls_basis(
                B, c, breaks, s.rank_rtol, self.x, self.rank, self.freedom, deps, dlam, 1
            )  # (1: the contact level is physics, never damped)
        else:
            free = lexicographic_ls(
                B,
                c,
                breaks,
                s.rank_rtol,
                self.x,
                self._P,
                self._A,
                self._Wt,
                self._V,
                self._s,
                self.rank,
                self.freedom,
                identity,
                self._no_ps,
                False,
                self._no_ps,
                False,
                deps,
                dlam,
            )
        x = self.x.copy()
        res = B @ x - c
        norms = [fro(res[breaks[k] : breaks[k + 1]]) for k in range(len(self.names))]
        return x, kernel_reports(
            self.names, breaks, self.nx, self.rank, self.freedom, [*norms, fro(x)], free
        )
