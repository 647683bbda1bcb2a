"""Step 6, last resort: the levels solved one by one as QPs by a backend.

Level ``k`` is posed in the null space of the levels above, ``x = x_{k-1} + Z_{k-1} z``,
where the columns of ``Z_{k-1}`` are an orthonormal basis of ``{x : B_i x = B_i x_{k-1},
i < k}`` (the rows each earlier level achieved stay achieved exactly).  With
``A = B_k Z_{k-1} = U S V^T`` (SVD, rank ``r``; ``V = [V_r V_f]``), the level solves::

    min_z  || B_k (x_{k-1} + Z z) - c_k ||^2 + mu || V_f^T z ||^2
    s.t.   lb <= C (x_{k-1} + Z z) <= ub          (every hard row)

in the scaled coordinates ``z = V_r S_r^-1 y_r + V_f mu^(-1/2) y_f``, where it becomes a
least-distance problem ``min 1/2 ||y - y0||^2`` with an identity Hessian: every backend
sees a perfectly conditioned QP, however rank-deficient the level is.  ``y0`` is the
level's unconstrained minimum-norm least-squares solution, so with no inequality active
the result is exactly the closed-form law (Eq. 15).  ``V_f`` spans the directions the
level leaves free for the levels below; ``mu = null_weight * sigma_max^2`` (default 1e-6)
only breaks the tie among them; under active inequalities the free directions are
re-centred where the last solve put them (proximal-point steps) until the level's rows
stop moving, so the tie-breaker does not bias the level.  Each backend answer is polished
on its active set into an exact KKT point when it can be (:func:`wbqp.cascade.certify._polish`).
Lower levels may exceed a bound that the levels above hold exactly by ``WIDEN`` (1e-9,
relative): the room the backends need to see a sliver as feasible.  What the stack leaves
free at the end goes to a final minimum-norm level (``min ||x||^2``).

The QPs see only the rows that bind or nearly bind at the unconstrained answer (screening),
grown until every row holds.  A level that fails below the first keeps the levels above's
answer and hands its own directions down unchanged (safe degradation).
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._linalg import cutoff, damped_gain, fro, relative_violation
from ..errors import SolverError
from ..problem import NO_BOUND
from ..solvers import available_solvers, make_solver
from ..solvers.base import INFEASIBLE, QPSolver
from ..solvers.proxqp import ProxQPSolver
from . import active_set
from .certify import _exact_level, _inside, _polish, _vertex
from .infeasibility import least_violation, raise_infeasible
from .reports import LevelReport, active_rows
from .settings import CascadeSettings
from .tolerances import EXACT_TRIES, HELD, SCREEN, SCREEN_ROUNDS, VIOLATION_TOL, WIDEN


@dataclass
class _ScaledLevel:
    """One level's QP in its scaled coordinates: ``min 1/2 ||y - y0||^2`` s.t.
    ``lo <= Cy y <= hi`` (unit rows, unit-sized ``y``); ``z = D (sy y)``."""

    rank: int
    V_null: np.ndarray
    D: np.ndarray
    y0: np.ndarray
    Cy: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    sy: float
    held: np.ndarray


class QPLevels:
    """The levels as QPs, with one persistent backend per level (and a DAQP fallback per
    level for an iterative backend that stalls).

    Args:
        settings: the cascade's settings (shared; read at every solve).
        names: the levels' names.
        contact_level: whether level 1 is the contact level (never damped).
    """

    def __init__(self, settings: CascadeSettings, names: list[str], contact_level: bool) -> None:
        self.settings, self.names, self.contact_level = settings, names, contact_level
        self.solvers: list[QPSolver] = [self._make() for _ in range(len(names) + 1)]
        self.daqp_solvers: list[QPSolver] = []
        #: The tick's wall-time deadline (``time.perf_counter()``), or ``None``.
        self.deadline: float | None = None

    def _make(self) -> QPSolver:
        return make_solver(self.settings.solver, **self.settings.solver_settings)

    def _solver(self, k: int) -> QPSolver:
        """The persistent backend of level ``k`` (one more for the final minimum-norm level)."""
        while len(self.solvers) < k:
            self.solvers.append(self._make())
        return self.solvers[k - 1]

    def _fallback(self, k: int) -> QPSolver | None:
        """Level ``k``'s DAQP fallback (``None`` when DAQP is the backend or not installed)."""
        if self.settings.solver == "daqp" or "daqp" not in available_solvers():
            return None
        while len(self.daqp_solvers) < k:
            self.daqp_solvers.append(make_solver("daqp"))
        fallback = self.daqp_solvers[k - 1]
        return None if fallback is self.solvers[k - 1] else fallback

    @contextmanager
    def daqp_instead(self) -> Iterator[None]:
        """Every level on DAQP (an exact active-set method) inside the block."""
        own = self.solvers
        while len(self.daqp_solvers) < len(own):
            self.daqp_solvers.append(make_solver("daqp"))
        self.solvers = self.daqp_solvers
        try:
            yield
        finally:
            self.solvers = own

    # ------------------------------------------------------------------ the cascade
    def screened(
        self,
        B: np.ndarray,
        c: np.ndarray,
        breaks: np.ndarray,
        C: np.ndarray,
        lb: np.ndarray,
        ub: np.ndarray,
        labels: list[str],
        slack: np.ndarray,
    ) -> tuple[np.ndarray, list[LevelReport], np.ndarray]:
        """The constrained cascade on a working set of rows, grown until every row holds.

        The QPs see only the rows that bind or nearly bind at the unconstrained solution
        (``slack`` below ``SCREEN``), plus any row a later answer violates.  A lexicographic
        optimum of fewer rows that meets all of them is the optimum with all of them (each
        level's optimal value can only rise with more rows, and this point attains the
        lower one), so the result is the same as with every row, with far smaller QPs.

        Returns ``x``, the level reports (time and iterations over every round) and each
        row's relative violation at ``x``.
        """
        work = slack < SCREEN
        spent: list[tuple[float, int]] = []  # each level's time and iterations, every round

        def tally(reports: list[LevelReport]) -> list[LevelReport]:
            """Add the earlier rounds' time and iterations to each level's report."""
            for k, rep in enumerate(reports):
                if k < len(spent):
                    rep.time_s += spent[k][0]
                    rep.iterations += spent[k][1]
                    spent[k] = (rep.time_s, rep.iterations)
                else:
                    spent.append((rep.time_s, rep.iterations))
            return reports

        for _ in range(SCREEN_ROUNDS):
            idx = np.flatnonzero(work)
            x, reports = self.solve(
                B, c, breaks, C[idx], lb[idx], ub[idx], [labels[i] for i in idx]
            )
            tally(reports)
            viol = relative_violation(C @ x, lb, ub)
            missing = (viol > WIDEN) & ~work
            if not missing.any():
                return x, reports, viol
            work |= missing | (viol > -SCREEN)
        x, reports = self.solve(B, c, breaks, C, lb, ub, labels)
        return x, tally(reports), relative_violation(C @ x, lb, ub)

    def solve(
        self,
        B: np.ndarray,
        c: np.ndarray,
        breaks: np.ndarray,
        C: np.ndarray,
        lb: np.ndarray,
        ub: np.ndarray,
        labels: list[str],
    ) -> tuple[np.ndarray, list[LevelReport]]:
        """Every level in priority order, then the final minimum-norm level."""
        nx = B.shape[1]
        x = np.zeros(nx)
        Z = np.eye(nx)
        reports: list[LevelReport] = []
        for k, name in enumerate(self.names, start=1):
            r0, r1 = breaks[k - 1], breaks[k]
            x, Z, rep = self.level(k, name, B[r0:r1], c[r0:r1], x, Z, C, lb, ub, labels)
            reports.append(rep)
        if Z.shape[1]:
            # The final minimum-norm level: min ||x||^2 over what the stack leaves free.
            k = len(reports) + 1
            x_in = x
            x, _, rep = self.level(
                k, "minimum norm", np.eye(nx), np.zeros(nx), x, Z, C, lb, ub, labels
            )
            if rep.status != "solved":
                # what remains must not keep arbitrary values: its exact least-distance point
                exact = min_norm_exact(x_in, Z, C, lb, ub)
                if exact is not None:
                    x = exact
                    rep.status, rep.certified = "solved", True
                    rep.backend_status += "; exact least-distance point (Lawson-Hanson LDP)"
                    rep.residual = fro(x)
                    rep.active = active_rows(C @ x, lb, ub, labels)
            reports.append(rep)
        return x, reports

    # ------------------------------------------------------------------ one level
    def _scaled(
        self,
        k: int,
        name: str,
        A_full: np.ndarray,
        b_full: np.ndarray,
        x: np.ndarray,
        Z: np.ndarray,
        C: np.ndarray,
        lb: np.ndarray,
        ub: np.ndarray,
        labels: list[str],
    ) -> _ScaledLevel:
        """Level ``k``'s QP in the scaled coordinates of the module docstring."""
        s_ = self.settings
        n_free = Z.shape[1]
        A = A_full @ Z
        b = b_full - A_full @ x
        U, s, Vt = np.linalg.svd(A, full_matrices=True)
        tol = cutoff(s[0] if s.size else 0.0, s_.rank_rtol, fro(A_full))
        rank = int(np.sum(s > tol))
        V_null = Vt[rank:].T
        # Scaled coordinates z = D y: the level's QP is min 1/2 ||y - y0||^2.
        c_free = 1.0 / np.sqrt(s_.null_weight * (s[0] ** 2 if rank else 1.0))
        D = np.hstack([Vt[:rank].T / s[:rank], c_free * V_null])
        y0 = np.concatenate([U[:, :rank].T @ b, np.zeros(n_free - rank)])
        if s_.damping is not None and rank and not (k == 1 and self.contact_level):
            # the damped level optimum (as in the unconstrained kernel): the QP aims there
            y0[:rank] *= damped_gain(s[:rank], max(float(s[0]), fro(A_full)), s_.damping)
        Cq = C @ x
        lo, hi = lb - Cq, ub - Cq
        if k > 1:
            # z = 0 (the level above's solution) must stay feasible, with a sliver of
            # interior: a bound that the previous solve met only to within its
            # tolerance, or holds exactly, is widened to WIDEN (relative) beyond it.
            slack = WIDEN * (1.0 + np.abs(Cq))
            lo = np.minimum(lo, -slack)
            hi = np.maximum(hi, slack)
        # Unit rows: the backend's tolerances become distances in y, whatever the scaling.
        Cy = (C @ Z) @ D
        norms = np.linalg.norm(Cy, axis=1)
        # A row with no reach into this level's space (up to round-off, relative to the row
        # and to the largest scale in D) is a constant: check it, then leave it out.
        d_max = max(1.0 / s[rank - 1] if rank else 0.0, c_free if rank < n_free else 0.0)
        dead = norms <= np.maximum(1e-12 * np.linalg.norm(C, axis=1) * d_max, 1e-300)
        if np.any(dead & ((lo > 0) | (hi < 0))):
            self._fail(k, name, "infeasible", "constant row", C, lb, ub, labels)
        norms[dead] = 1.0
        Cy[dead] = 0.0
        lo[dead], hi[dead] = -1.0, 1.0
        # ... and a unit-sized problem (y = sy * y'), so absolute tolerances act relatively.
        sy = max(1.0, float(np.abs(y0).max()))
        Cy /= norms[:, None]
        lo /= norms * sy
        hi /= norms * sy
        y0 /= sy
        # Rows that pass through y = 0 (held by the levels above), judged in this unit-sized
        # problem's distances, where they matter.
        held = (hi <= HELD) | (lo >= -HELD) if k > 1 else np.zeros(lo.shape, dtype=bool)
        return _ScaledLevel(rank, V_null, D, y0, Cy, lo, hi, sy, held)

    def level(
        self,
        k: int,
        name: str,
        A_full: np.ndarray,
        b_full: np.ndarray,
        x: np.ndarray,
        Z: np.ndarray,
        C: np.ndarray,
        lb: np.ndarray,
        ub: np.ndarray,
        labels: list[str],
    ) -> tuple[np.ndarray, np.ndarray, LevelReport]:
        """One level: ``min ||A_full x - b_full||^2`` over ``x + Z z`` under the hard rows.

        Returns the new ``x``, the null-space basis left for the next level, and the report.
        """
        rows, n_free = A_full.shape[0], Z.shape[1]
        if n_free == 0:
            residual = fro(A_full @ x - b_full)
            return x, Z, LevelReport(k, name, rows, 0, 0, residual, "no freedom")
        p = self._scaled(k, name, A_full, b_full, x, Z, C, lb, ub, labels)
        rank, y0, Cy, lo, hi, held = p.rank, p.y0, p.Cy, p.lo, p.hi, p.held
        solver = self._solver(k)
        H = np.eye(n_free)
        iters, t, backend, status = 0, 0.0, "", "solved"
        y: np.ndarray | None = None
        # whether y is proven to be the level's optimum (its KKT conditions hold): the
        # vertex or exact certificate, or a certified QP answer with no free directions (the
        # QP is then the level's own problem) or with no row near a bound (y = y0)
        optimal = False
        if k > 1:
            # When the levels above leave no real room (a sliver around z = 0, common with
            # several torque limits active), the optimum is usually the projection of y0
            # onto the rows held at z = 0: certify that first, without a backend call.
            cand, certified = _vertex(y0, Cy, lo, hi, held)
            if certified and rank < n_free:
                # the vertex holds the tie-breaker's bias on the free directions: remove it
                cand, certified = _exact_level(cand, y0, Cy, lo, hi, rank, held)
            if certified:
                y, backend = cand, "certified at the levels above's solution"
                optimal = True
        w_prev = None
        exact_tries = 0
        for _ in range(self.settings.prox_iterations if y is None else 0):
            if self.deadline is not None and time.perf_counter() > self.deadline:
                # the tick's time budget is spent: keep what is certified so far
                if y is not None:
                    break
                if k == 1:
                    raise SolverError(
                        f"the tick's time limit ({self.settings.time_limit_s:g} s) was reached "
                        f"before level 1 ({name!r}) was solved; no torque returned",
                        solver=self.settings.solver,
                        status="time limit",
                        level=1,
                    )
                y = np.zeros(n_free)
                status = "unsolved (time limit): kept the levels above's solution"
                break
            res = solver.solve(H, -y0, Cy, lo, hi)
            iters, t, backend = iters + res.iterations, t + res.time_s, res.backend_status
            cand, Cy_y, certified = _polish(res.x, res.dual, y0, Cy, lo, hi, held)
            usable = certified or _inside(res, Cy_y, lo, hi)
            fallback = self._fallback(k) if not usable else None
            if fallback is not None and fallback is not solver:
                # an iterative backend that stalls on a thin or degenerate level: DAQP, an
                # exact active-set method, gets the same unit problem once
                res = fallback.solve(H, -y0, Cy, lo, hi)
                iters, t = iters + res.iterations, t + res.time_s
                backend = f"{backend}; daqp fallback: {res.backend_status}"
                cand, Cy_y, certified = _polish(res.x, res.dual, y0, Cy, lo, hi, held)
                usable = certified or _inside(res, Cy_y, lo, hi)
                if usable:  # the level's remaining proximal steps go to DAQP too (the
                    solver = fallback  # stalled backend would spend its cap on each)
            if not usable:
                why = res.status if not res.ok else "answer outside the constraints"
                if y is not None:  # an earlier proximal step was solved: keep it
                    break
                if k == 1:
                    self._fail(k, name, why, res.backend_status, C, lb, ub, labels)
                # Below level 1, z = 0 (the levels above's solution) is feasible and exact
                # for them: keep it, and say so in the report.
                y = np.zeros(n_free)
                status = f"unsolved ({why}): kept the levels above's solution"
                break
            y = cand
            optimal = certified and rank == n_free
            if rank < n_free and exact_tries < EXACT_TRIES:
                exact_tries += 1
                exact, exact_ok = _exact_level(y, y0, Cy, lo, hi, rank, held)
                if exact_ok:  # the unbiased level optimum: no more proximal steps
                    y, backend, optimal = exact, backend + "; exact on its active set", True
                    break
            w = y[:rank]
            near = np.any(Cy_y >= hi - 1e-6) or np.any(Cy_y <= lo + 1e-6)
            optimal = optimal or (certified and not near)
            if not near or (
                w_prev is not None
                and np.linalg.norm(w - w_prev) <= 1e-11 * (1.0 + np.linalg.norm(w))
            ):
                break
            # Proximal-point step: re-centre the free directions where they are now, so
            # their tie-breaking weight does not bias the level's own rows.
            y0[rank:] = y[rank:]
            w_prev = w
        y_final = y if y is not None else np.zeros(n_free)
        x = x + Z @ (p.D @ (p.sy * y_final))
        report = LevelReport(
            level=k,
            name=name,
            rows=rows,
            freedom=n_free,
            rank=rank,
            residual=fro(A_full @ x - b_full),
            status=status,
            backend_status=backend,
            iterations=iters,
            time_s=t,
            active=active_rows(C @ x, lb, ub, labels),
            certified=optimal and status == "solved",
        )
        if status != "solved":
            # Safe degradation: the level keeps the levels above's solution and hands its own
            # directions on unset, so the levels below and the final minimum-norm level decide
            # them (none is left at the value a tie-breaker or a failed solve gave it).
            return x, Z, report
        return x, Z @ p.V_null, report

    def _fail(
        self,
        level: int,
        name: str,
        status: str,
        backend_status: str,
        C: np.ndarray,
        lb: np.ndarray,
        ub: np.ndarray,
        labels: list[str],
    ) -> None:
        """Raise the right error for a failed level: infeasible constraints, or the solver."""
        res, _ = nearest_feasible(C, lb, ub, np.zeros(C.shape[1]))
        violation, _slack = least_violation(C, lb, ub)
        if (res.status == INFEASIBLE and violation > 0.0) or violation > VIOLATION_TOL:
            raise_infeasible(C, lb, ub, labels, level, name)
        note = (
            f" although the constraints can be met (least violation {violation:.2g})"
            if status == INFEASIBLE
            else ""
        )
        raise SolverError(
            f"solver {self.settings.solver!r} did not solve level {level} ({name!r}): status "
            f"{status} ({backend_status}){note}; no torque returned",
            solver=self.settings.solver,
            status=status,
            level=level,
        )


def nearest_feasible(
    C: np.ndarray, lb: np.ndarray, ub: np.ndarray, x: np.ndarray, E: np.ndarray | None = None
) -> tuple[Any, np.ndarray | None]:
    """``d`` minimising ``||d||`` with ``lb <= C (x + d) <= ub`` (rows normalised, aimed a
    little inside the rows that have room) and, with ``E``, ``E d = 0`` (rows the move must
    not change: the contact level's physics), solved by DAQP (an exact active-set method, so
    an ``"infeasible"`` status is a proof) or ProxQP when DAQP is not installed.

    Returns the backend's result and ``d`` (``None`` unless solved and finite).
    """
    norms = np.linalg.norm(C, axis=1)
    norms = np.where(norms > 0.0, norms, 1.0)
    Cn = C / norms[:, None]
    Cx = Cn @ x
    # a missing side (stored as a huge bound) is no bound
    lb = np.where(lb <= -NO_BOUND, -np.inf, lb)
    ub = np.where(ub >= NO_BOUND, np.inf, ub)
    unit = max(1.0, float(np.abs(x).max(initial=0.0)))
    lo, hi = (lb / norms - Cx) / unit, (ub / norms - Cx) / unit
    with np.errstate(invalid="ignore"):
        inset = np.minimum(1e-10 * (1.0 + np.abs(lb / norms) / unit), 0.25 * (hi - lo))
    inset = np.where(np.isfinite(inset), np.maximum(inset, 0.0), 0.0)
    lo = np.where(np.isfinite(lo), lo + inset, -np.inf)
    hi = np.where(np.isfinite(hi), hi - inset, np.inf)
    n = C.shape[1]
    if E is not None and E.shape[0]:
        en = np.linalg.norm(E, axis=1)
        keep = en > 0.0
        Cn = np.vstack([Cn, E[keep] / en[keep, None]])
        zero = np.zeros(int(keep.sum()))
        lo, hi = np.concatenate([lo, zero]), np.concatenate([hi, zero])
    solver = make_solver("daqp", eps_abs=1e-12) if "daqp" in available_solvers() else ProxQPSolver()
    res = solver.solve(np.eye(n), np.zeros(n), Cn, lo, hi)
    if not (res.ok and np.all(np.isfinite(res.x))):
        return res, None
    return res, unit * res.x


def min_norm_exact(
    x: np.ndarray, Z: np.ndarray, C: np.ndarray, lb: np.ndarray, ub: np.ndarray
) -> np.ndarray | None:
    """The point of ``x + span(Z)`` (``Z`` orthonormal columns) nearest the origin within the
    hard rows, exactly (Lawson & Hanson's LDP, :func:`wbqp.cascade.active_set.nearest_feasible`);
    the rows that ``x`` holds get the lower levels' sliver of room (``WIDEN``).  ``None``
    when there is no such point."""
    CZ, Cx = C @ Z, C @ x
    norms = np.linalg.norm(CZ, axis=1)
    live = norms > 1e-12 * np.maximum(np.linalg.norm(C, axis=1), 1e-300)
    room = WIDEN * (1.0 + np.abs(Cx))
    lo = np.minimum(lb - Cx, -room)[live] / norms[live]
    hi = np.maximum(ub - Cx, room)[live] / norms[live]
    lo = np.where(lb[live] <= -NO_BOUND, -NO_BOUND, lo)
    hi = np.where(ub[live] >= NO_BOUND, NO_BOUND, hi)
    try:
        z, _ = active_set.nearest_feasible(CZ[live] / norms[live, None], lo, hi, -(Z.T @ x))
    except active_set.Infeasible:
        return None
    return x + Z @ z
