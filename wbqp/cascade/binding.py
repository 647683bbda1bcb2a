"""Step 6: a tick where a hard row binds, by the exact hierarchical active set
(:mod:`wbqp.cascade.active_set`), warm-started from the last tick's answer."""

from __future__ import annotations

import numpy as np

from .._linalg import fro
from . import active_set
from .infeasibility import raise_infeasible
from .reports import LevelReport, active_rows
from .rows import ProblemRows
from .settings import CascadeSettings


class WarmActiveSet:
    """The exact active set of a controller, with the last answer it found.

    Its feasible start is sought from the last tick's answer when the rows' layout is the
    same (fewer working-set changes; the answer does not depend on the start), else from
    the unconstrained solution.
    """

    def __init__(self, settings: CascadeSettings, rows: ProblemRows) -> None:
        self.settings, self.rows = settings, rows
        self._start: np.ndarray | None = None
        self._layout: tuple[bool, ...] | None = None
        self._ws = active_set.Workspace()  # (the compiled solve's buffers, kept across ticks)

    @property
    def kind(self) -> str:
        """The path's name (``CascadeReport.path``)."""
        exact = self.settings.regularization is None
        return "exact active set" if exact else "regularised active set"

    def solve(
        self,
        B: np.ndarray,
        c: np.ndarray,
        breaks: np.ndarray,
        C: np.ndarray,
        lb: np.ndarray,
        ub: np.ndarray,
        x_u: np.ndarray,
        labels: list[str],
    ) -> tuple[np.ndarray, list[LevelReport]] | None:
        """The lexicographic optimum ``x`` and the level reports, from the unconstrained
        answer ``x_u``; ``None`` (the QPs take the tick) when a level did not converge.

        Raises:
            InfeasibleError: the hard rows have no common point (names the rows that must
                give way).
        """
        s, names = self.settings, self.rows.names
        layout = self.rows.layout()
        start = self._start if self._layout == layout else None
        try:
            result = active_set.solve(
                B,
                c,
                breaks,
                C,
                lb,
                ub,
                x_u if start is None else start,
                s.rank_rtol,
                damping=s.damping,
                first_damped=1 if self.rows.contact_level else 0,
                regularization=s.regularization,
                x_ref=x_u,
                workspace=self._ws,
            )
        except active_set.Infeasible:
            # (found before the first level is solved: it is the first level's problem)
            raise_infeasible(C, lb, ub, labels, 1, names[0])
            raise  # (not reached: raise_infeasible raises)
        if result.failed_level is not None:
            return None
        x = result.x
        self.rows.zero_released_forces(x)
        self._start, self._layout = x.copy(), layout
        at = active_rows(C @ x, lb, ub, labels)
        changes = sum(r.changes for r in result.levels)
        status = f"{self.kind} ({changes} working-set changes)"
        reports: list[LevelReport] = []
        nlev = len(breaks) - 1
        for k, name in enumerate(names):
            lev = result.levels[k]
            r0, r1 = breaks[k], breaks[k + 1]
            reports.append(
                LevelReport(
                    level=k + 1,
                    name=name,
                    rows=int(r1 - r0),
                    freedom=lev.freedom,
                    rank=lev.rank,
                    residual=fro(B[r0:r1] @ x - c[r0:r1]),
                    status="solved" if lev.freedom else "no freedom",
                    backend_status=status,
                    iterations=lev.changes,
                    time_s=result.time_s if k == 0 else 0.0,
                    active=list(at),
                )
            )
        last = result.levels[nlev]
        if last.freedom:
            reports.append(
                LevelReport(
                    nlev + 1,
                    "minimum norm",
                    self.rows.nx,
                    last.freedom,
                    last.freedom,
                    fro(x),
                    "solved",
                    status,
                    iterations=last.changes,
                    active=list(at),
                )
            )
        return x.copy(), reports
