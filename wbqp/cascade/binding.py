"""Step 6: a tick where a hard row binds, by the exact hierarchical active set
(:mod:`wbqp.cascade.active_set`), warm-started from the last tick's answer."""

from __future__ import annotations

import time

import numpy as np

from .. import _kernels as kernels
from .._fused_tick import FusedTick, WholeBodyTick
from .._linalg import fro
from . import active_set
from .infeasibility import raise_infeasible
from .reports import LevelReport
from .rows import ProblemRows
from .settings import CascadeSettings
from .tolerances import CONTACT_TOL, VIOLATION_TOL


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
        #: the fused tick's rows as the last run took them (checked once: the same arrays)
        self._kept_rows: tuple[np.ndarray, ...] | None = None
        self._kept_sizes: tuple[int, int, int, int] | None = None

    def _start_from(self, x_u: np.ndarray) -> np.ndarray:
        """Where this tick's feasible start is sought from: the last answer when the rows'
        layout is the same, else the unconstrained one."""
        same = self._start is not None and self._layout == self.rows.layout()
        return self._start if same else x_u  # type: ignore[return-value]

    def _keep(self, x: np.ndarray) -> None:
        """Keep ``x`` as the next tick's start (in place once there is one of its size)."""
        if self._start is not None and self._start.shape == x.shape:
            self._start[:] = x
        else:
            self._start = x.copy()
        self._layout = self.rows.layout()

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
        """The lexicographic optimum ``x`` and the level reports (without their active rows),
        from the unconstrained answer ``x_u``; ``None`` (the QPs take the tick) when a level
        did not converge.

        Raises:
            InfeasibleError: the hard rows have no common point (names the rows that must
                give way).
        """
        t0 = time.perf_counter()
        names = self.rows.names
        ws = self._ws
        fd = 1 if self.rows.contact_level else 0
        try:
            self._run((B, c, breaks, C, lb, ub), x_u, fd, reuse=False)
        except active_set.Infeasible:
            # (found before the first level is solved: it is the first level's problem)
            raise_infeasible(C, lb, ub, labels, 1, names[0])
            raise  # (not reached: raise_infeasible raises)
        if ws.failed_level() is not None:
            return None
        x = ws.x.copy()
        self.rows.zero_released_forces(x)
        self._keep(x)
        residuals = [
            fro(B[breaks[k] : breaks[k + 1]] @ x - c[breaks[k] : breaks[k + 1]])
            for k in range(len(breaks) - 1)
        ] + [fro(x)]
        reports = level_reports(
            names, breaks, ws.lev, residuals, self.rows.nx, self.kind, [], time.perf_counter() - t0
        )
        return x, reports  # (the caller sets each report's active rows)

    def _run(
        self, rows: tuple[np.ndarray, ...], x_u: np.ndarray, first_damped: int, reuse: bool
    ) -> None:
        """The compiled solve on ``rows = (B, c, breaks, C, lb, ub)`` from the last answer (else
        from ``x_u``).  ``reuse`` (a fused tick's rows): while they are the same arrays as the
        last solve's and the buffers were not resized since, they are not checked again.

        Should the levels' answer from the last tick's end outside a row, so that the nearest
        point of the rows took its place off the levels' optimum (once in a few thousand
        binding ticks near several limits), the tick is solved again from ``x_u``.

        Raises:
            active_set.Infeasible: the rows have no common point.
        """
        s = self.settings
        ws = self._ws
        start = self._start_from(x_u)
        rtol, damping, reg = s.rank_rtol, s.damping, s.regularization
        kept = self._kept_rows
        if not (
            reuse
            and kept is not None
            and kept[0] is rows[0]
            and kept[3] is rows[3]
            and ws.sizes == self._kept_sizes
        ):
            kept = active_set.as_rows(*rows)
            B, c, breaks, C, lb, ub = kept
            ws.run(B, c, breaks, C, lb, ub, start, rtol, damping, first_damped, reg, x_u, None)
            same = all(k is r for k, r in zip(kept, rows, strict=True))
            self._kept_rows = kept if reuse and same else None
            self._kept_sizes = ws.sizes
        else:  # (the same arrays as the last fused tick's, their values new)
            ws.rerun(kept, start, rtol, damping, first_damped, reg, x_u, None)
        if ws.projected and start is not x_u:
            ws.rerun(kept, x_u, rtol, damping, first_damped, reg, x_u, None)

    def _solve_kept(self, rows: tuple[np.ndarray, ...], x_u: np.ndarray, first_damped: int) -> bool:
        """:meth:`_run` on a fused tick's rows; ``False`` when the rows have no common point or
        a level did not converge."""
        try:
            self._run(rows, x_u, first_damped, reuse=True)
        except active_set.Infeasible:
            return False
        return self._ws.failed_level() is None

    def solve_fused(self, fused: FusedTick, x_u: np.ndarray) -> bool:
        """A fixed base's binding tick on its fused tick's own rows: the exact active set from
        the last answer (else from the unconstrained one, ``x_u``), its answer taken by the
        fused tick (torque, slacks, residuals: :meth:`FusedTick.finish`).  ``False`` when a
        level did not converge or the rows have no common point (then the general path
        takes the tick: it names the rows, or goes to the QPs).  The reports are built when
        read (:meth:`kernel_reports`)."""
        C, lb, ub = fused.hard_matrix()
        if not self._solve_kept((fused.Bw, fused.cw, fused.breaks, C, lb, ub), x_u, 0):
            return False
        fused.finish(self._ws.x)
        if -fused.out[0] > VIOLATION_TOL:  # (outside a row: the general path restores it, or
            return False  # proves the rows marginally infeasible)
        self._keep(self._ws.x)
        return True

    def solve_wholebody(self, wb: WholeBodyTick, x_u: np.ndarray) -> bool:
        """A whole body's binding tick on its fused tick's own rows (:meth:`solve_fused`'s
        counterpart): the exact active set over ``x = (qdd, f)`` under
        :meth:`WholeBodyTick.hard_matrix`'s rows, its answer taken by the fused tick
        (:meth:`WholeBodyTick.finish`).  ``False`` when a level did not converge, the rows
        have no common point, the answer is outside a row or the contact level is not held
        (then the general path takes the tick: it names the rows, restores, or raises)."""
        C, lb, ub = wb.hard_matrix()
        if not self._solve_kept((wb.B, wb.c, wb.breaks_all, C, lb, ub), x_u, 1):
            return False
        wb.finish(self._ws.x)
        if -wb.wout[0] > VIOLATION_TOL or wb.wout[2] > CONTACT_TOL * wb.wout[3]:
            return False
        self._keep(wb.x)
        return True

    def kernel_reports(
        self,
        breaks: np.ndarray,
        residuals: np.ndarray,
        nx: int,
        names: list[str],
        active: list[str],
    ) -> list[LevelReport]:
        """The level reports of the last :meth:`solve_fused` or :meth:`solve_wholebody`, from
        its level table and the fused tick's levels (``breaks``) and residuals."""
        return level_reports(
            names, breaks, self._ws.lev, list(residuals), nx, self.kind, active, 0.0
        )


def level_reports(
    names: list[str],
    breaks: np.ndarray,
    lev: np.ndarray,
    residuals: list[float],
    nx: int,
    kind: str,
    active: list[str],
    time_s: float,
) -> list[LevelReport]:
    """One report per level of an exact active-set answer, then the final minimum-norm level
    when it had freedom: ``lev`` is the compiled solve's level table (freedom, rank, solved,
    working-set changes; :data:`wbqp._kernels.LEV_FREEDOM`, ...), ``residuals`` each level's
    ``||B_k x - c_k||`` and then ``||x||``."""
    F, R, CH = kernels.LEV_FREEDOM, kernels.LEV_RANK, kernels.LEV_CHANGES
    nlev = len(breaks) - 1
    changes = int(lev[: nlev + 1, CH].sum())
    status = f"{kind} ({changes} working-set changes)"
    reports: list[LevelReport] = []
    for k, name in enumerate(names):
        freedom = int(lev[k, F])
        reports.append(
            LevelReport(
                level=k + 1,
                name=name,
                rows=int(breaks[k + 1] - breaks[k]),
                freedom=freedom,
                rank=int(lev[k, R]),
                residual=float(residuals[k]),
                status="solved" if freedom else "no freedom",
                backend_status=status,
                iterations=int(lev[k, CH]),
                time_s=time_s if k == 0 else 0.0,
                active=list(active),
            )
        )
    last = int(lev[nlev, F])
    if last:
        reports.append(
            LevelReport(
                nlev + 1,
                "minimum norm",
                nx,
                last,
                last,
                float(residuals[nlev]),
                "solved",
                status,
                iterations=int(lev[nlev, CH]),
                active=list(active),
            )
        )
    return reports
