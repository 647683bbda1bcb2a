"""The exact hierarchical active set: every level of a binding tick in one primal method.

The problem of a tick (the levels' weighted rows ``B_k x ~ c_k`` in priority order, the hard
rows ``lb <= C x <= ub``) has a lexicographic optimum: level ``k`` minimises
``||B_k x - c_k||^2`` over the optimal set ``F_{k-1}`` of the levels above, and a final level
minimises ``||x||^2`` over what is left.  Two facts make a primal active-set method exact
for it:

- A least-squares level's optimal set over a polyhedron has one value of ``B_k x`` (its
  objective is strictly convex in ``B_k x``), so ``F_k = F_{k-1} ∩ {B_k x = B_k x_k}``: after
  level ``k``, its rows' directions become equalities for every level below.
- A primal method needs no interior: every iterate is feasible and a step that would leave a
  row stops on it.  Rows that the levels above hold with positive multipliers make the
  optimal set ``F_k`` a sliver (no interior), on which iterative QP solvers stall and dual
  ones report infeasibility; here they simply stay in the working set.  (They are not fixed
  as equalities: at a level solved to round-off, a multiplier positive by round-off would
  over-constrain the levels below.)

The method (a null-space primal active set, as in Nocedal & Wright, Alg. 16.3, level by
level as in Kanoun, Lamiraux & Wieber 2011 and Escande, Mansard & Wieber 2014):

1. *A feasible start*: the point of the hard rows nearest the unconstrained lexicographic
   solution ``x_u``, a least-distance problem solved exactly by Lawson & Hanson's LDP
   (one NNLS, a finite active-set method); it proves infeasibility when there is no point.
2. *Each level*, from the current point ``x`` and working set ``W`` (rows held at a bound):
   the minimum-norm step ``d`` of the level's least squares in the null space of the
   equalities and ``W``; a ratio test stops it at the first row it would cross, which joins
   ``W``.  At a stationary point the multipliers of ``W`` (unique: ``W`` stays independent of
   the equalities) certify the level, or the row with the most negative one leaves ``W``.
   Every iterate meets every hard row, and the level's value never rises.
3. The rank rule of each level is the unconstrained kernels' (:func:`wbqp._linalg.cutoff`),
   so with no row binding the answer is theirs, the closed-form law.

The method runs compiled (:func:`wbqp._kernels.hier_active_set`, with its own Lawson-Hanson
NNLS, Householder QRs and one-sided Jacobi SVDs) on a workspace kept across calls
(:class:`Workspace`).  Each level works in its reduced coordinates, an orthonormal basis
``Z`` of what the levels above leave (``Z`` shrinks level by level); a working set's step
is the minimum-norm least squares of ``B_k Z N`` (``N``: the null space of the working set's
rows in those coordinates), by a Householder QR when it certifies full rank above the
cut-off, else by the SVD.  A level's rank and row space come from a Householder QR of its
rows with column pivoting when that certifies the rank (a clear gap around the cut-off),
else from the SVD; a regularised level with fewer rows than moves takes its step as a ridge
regression in the dimension of its rows.

A level that does not converge within its iteration cap (cycling on a degenerate vertex, in
practice never seen) keeps the best feasible point found; the levels below it are not solved,
and the final minimum-norm level makes the answer unique over what the certified levels
above leave: no direction is left at an arbitrary value.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from .. import _kernels as kernels
from ..problem import NO_BOUND  # (a missing side of a hard row, as a huge finite bound)

#: Working-set changes per level before the level counts as unsolved: this many, plus four
#: per hard row (each row may enter and leave the working set more than once on a level; the
#: fuzz census's hardest case, 27 joints and 54 rows, needs 204 at its first level).
MAX_CHANGES = 200


@dataclass
class LevelResult:
    """One level of :func:`solve`.

    Attributes:
        freedom: dimension of the space the levels above leave (before this level's rows).
        rank: rank of the level's rows within that space.
        residual: ``||B_k x - c_k||`` at the final ``x``.
        solved: whether the level's KKT conditions hold (the multipliers of the rows it
            holds at a bound have the signs of an optimum).
        changes: working-set changes (rows added or dropped) in this level.
    """

    freedom: int
    rank: int = 0
    residual: float = 0.0
    solved: bool = False
    changes: int = 0


@dataclass
class HierarchyResult:
    """The answer of :func:`solve`.

    Attributes:
        x: the solution (meets every hard row).
        levels: one result per task level, then the final minimum-norm level.
        active: indices of the hard rows held at a bound at ``x`` (the final working set),
            with their sides (+1 upper, -1 lower).
        failed_level: the first level that did not converge (``None``: all did).
        time_s: wall time.
    """

    x: np.ndarray
    levels: list[LevelResult]
    active: dict[int, int]
    failed_level: int | None
    time_s: float


class Infeasible(Exception):
    """The hard rows have no common point (Lawson & Hanson's LDP certifies it)."""


_FAILURES = {
    kernels.HIER_INFEASIBLE: "the hard rows have no common point",
    kernels.HIER_NNLS_CAP: "NNLS did not converge on the least-distance problem",
    kernels.HIER_DEAD_ROW: "a hard row without coefficients excludes zero",
}


class Workspace:
    """The compiled active set's buffers, kept across calls (grown when the sizes grow)."""

    def __init__(self) -> None:
        self._key: tuple[int, int, int, int] | None = None
        self._breaks: np.ndarray | None = None  # (the last levels' layout, and its largest)
        self._ml = 0
        self.fw = np.zeros(0)
        self.iw = np.zeros(0, dtype=np.int64)
        self.x = np.zeros(0)
        self.lev = np.zeros((0, 4), dtype=np.int64)
        self.order = np.zeros(0, dtype=np.int64)
        self.side = np.zeros(0, dtype=np.int64)

    @property
    def sizes(self) -> tuple[int, int, int, int] | None:
        """``(n, nr, ml, nlev)`` the buffers were last fitted to (``None``: not yet)."""
        return self._key

    def fit(self, n: int, nr: int, ml: int, nlev: int) -> None:
        """Make the buffers fit ``n`` variables, ``nr`` hard rows, ``nlev`` levels of at most
        ``ml`` rows."""
        key = (n, nr, ml, nlev)
        if key == self._key:
            return
        nf, ni = kernels.hier_workspace_size(n, nr, ml)
        if self.fw.size < nf:
            self.fw = np.zeros(nf)
        if self.iw.size < ni:
            self.iw = np.zeros(ni, dtype=np.int64)
        self.x = np.zeros(n)
        self.lev = np.zeros((nlev + 1, 4), dtype=np.int64)
        self.order = np.zeros(max(nr, 1), dtype=np.int64)
        self.side = np.zeros(max(nr, 1), dtype=np.int64)
        self._key = key

    def run(
        self,
        B: np.ndarray,
        c: np.ndarray,
        breaks: np.ndarray,
        C: np.ndarray,
        lb: np.ndarray,
        ub: np.ndarray,
        x_start: np.ndarray,
        rtol: float,
        damping: tuple[float, float] | None,
        first_damped: int,
        regularization: float | None,
        x_ref: np.ndarray,
        max_changes: int | None,
    ) -> int:
        """One compiled solve (:func:`wbqp._kernels.hier_active_set`): ``self.x``, the level
        table ``self.lev`` and the working set; returns its size.

        Raises:
            Infeasible: the hard rows have no common point.
        """
        B, c, breaks, C, lb, ub = as_rows(B, c, breaks, C, lb, ub)
        n = B.shape[1]
        nlev = breaks.shape[0] - 1
        if self._breaks is None or not np.array_equal(self._breaks, breaks):
            self._breaks = breaks.copy()
            self._ml = int(np.max(np.diff(breaks))) if nlev else 0
        self.fit(n, C.shape[0], self._ml, nlev)
        return self.rerun(
            (B, c, breaks, C, lb, ub),
            x_start,
            rtol,
            damping,
            first_damped,
            regularization,
            x_ref,
            max_changes,
        )

    def rerun(
        self,
        rows: tuple[np.ndarray, ...],
        x_start: np.ndarray,
        rtol: float,
        damping: tuple[float, float] | None,
        first_damped: int,
        regularization: float | None,
        x_ref: np.ndarray,
        max_changes: int | None,
    ) -> int:
        """:meth:`run` on ``rows = (B, c, breaks, C, lb, ub)`` that a :meth:`run` took
        before (the same arrays, their values changed in place: a fused tick's rows), without
        checking them again."""
        B, c, breaks, C, lb, ub = rows
        cap = MAX_CHANGES + 4 * C.shape[0] if max_changes is None else max_changes
        deps, dlam = damping if damping is not None else (0.0, 0.0)
        code = int(
            kernels.hier_active_set(
                B,
                c,
                breaks,
                C,
                lb,
                ub,
                x_start,
                x_ref,
                rtol,
                deps,
                dlam,
                first_damped,
                -1.0 if regularization is None else regularization,
                cap,
                self.x,
                self.lev,
                self.order,
                self.side,
                self.fw,
                self.iw,
            )
        )
        if code == -kernels.HIER_WORKSPACE:  # (cannot happen: fit sized it)
            raise RuntimeError("hier_active_set: workspace too small")
        if code < 0:
            raise Infeasible(_FAILURES[-code])
        return code

    @property
    def projected(self) -> bool:
        """Whether the last solve's levels ended outside a hard row by more than round-off, so
        that the nearest point of the rows replaced their answer (feasible; the levels'
        optimum not certified: the kernel's ``iw[-1]``)."""
        return bool(self.iw.size and self.iw[-1])

    def failed_level(self) -> int | None:
        """The first level of the last :meth:`run` that did not converge (``None``: all did)."""
        for k, solved in enumerate(self.lev[:, kernels.LEV_SOLVED].tolist()):
            if not solved:
                return k
        return None


def as_rows(
    B: np.ndarray, c: np.ndarray, breaks: np.ndarray, C: np.ndarray, lb: np.ndarray, ub: np.ndarray
) -> tuple[np.ndarray, ...]:
    f64 = np.float64
    return (
        np.ascontiguousarray(B, dtype=f64),
        np.ascontiguousarray(c, dtype=f64),
        np.ascontiguousarray(breaks, dtype=np.int64),
        np.ascontiguousarray(C, dtype=f64).reshape(-1, B.shape[1]),
        np.ascontiguousarray(lb, dtype=f64),
        np.ascontiguousarray(ub, dtype=f64),
    )


def nearest_feasible(
    C: np.ndarray, lb: np.ndarray, ub: np.ndarray, x0: np.ndarray
) -> tuple[np.ndarray, dict[int, int]]:
    """The point of ``lb <= C x <= ub`` nearest ``x0`` (rows of unit norm), exactly.

    Lawson & Hanson's least-distance programming (*Solving Least Squares Problems*, ch. 23),
    compiled (:func:`wbqp._kernels.ldp`): with ``u = x - x0`` the rows read ``G u >= h``; the
    NNLS problem ``min ||E w - e||``, ``E = [G^T; h^T]``, ``e = (0, ..., 0, 1)``, gives
    ``u = -r[:n] / r[n]`` from its residual ``r = E w - e``, or proves the rows infeasible
    when ``r = 0``.  The rows with ``w > 0`` hold at their bounds.

    Returns ``(x, rows held at a bound -> side)``.

    Raises:
        Infeasible: the rows have no common point.
    """
    C = np.ascontiguousarray(C, dtype=np.float64)
    nr, n = C.shape
    lbn = np.where(lb > -NO_BOUND, lb, -np.inf).astype(np.float64)
    ubn = np.where(ub < NO_BOUND, ub, np.inf).astype(np.float64)
    x = np.zeros(n)
    held = np.zeros(2 * max(nr, 1), dtype=np.int64)
    nheld = np.zeros(1, dtype=np.int64)
    fw = np.zeros((n + 1) * (2 * nr + 2 * n + 6) + 2 * nr + 8)
    iw = np.zeros(4 * nr + n + 4, dtype=np.int64)
    live = np.ones(max(nr, 1), dtype=np.int64)
    x0 = np.ascontiguousarray(x0, dtype=np.float64)
    code = int(kernels.ldp(C, lbn, ubn, live, nr, n, x0, x, held, nheld, fw, iw))
    if code:
        raise Infeasible(_FAILURES[code])
    k = int(nheld[0])
    return x, {int(held[a]): int(held[nr + a]) for a in range(k)}


def solve(
    B: np.ndarray,
    c: np.ndarray,
    breaks: np.ndarray,
    C: np.ndarray,
    lb: np.ndarray,
    ub: np.ndarray,
    x_start: np.ndarray,
    rtol: float,
    *,
    damping: tuple[float, float] | None = None,
    first_damped: int = 0,
    regularization: float | None = None,
    x_ref: np.ndarray | None = None,
    max_changes: int | None = None,
    workspace: Workspace | None = None,
) -> HierarchyResult:
    """The lexicographic optimum of the levels ``B[breaks[k]:breaks[k+1]]`` under the hard rows.

    Args:
        B, c: every level's (weighted) rows, level by level; ``breaks[k]:breaks[k+1]`` are
            level ``k``'s.
        C, lb, ub: the hard rows (a missing side as ``±NO_BOUND``).
        x_start: where the feasible start is sought from (the unconstrained solution).
        rtol: the rank rule's relative threshold (:func:`wbqp._linalg.cutoff`).
        damping: ``(eps, lam)``: the levels from ``first_damped`` on are damped near their
            singular directions as the unconstrained kernels damp them: a direction whose
            singular value ``s`` (of ``B_k`` on the space the levels above leave) lies below
            ``eps`` times the largest gets the objective term ``l^2 |d|^2``, ``l^2 = (lam
            s_max)^2 (1 - (s / (eps s_max))^2)`` (with no row at a bound this is the damped
            step ``s / (s^2 + l^2)`` exactly; under binding rows one fixed convex objective).
        first_damped: the first level that may be damped (the contact level never is).
        regularization: ``mu``: those levels also pay ``(mu s_max)^2 |x - x_ref|^2`` on the
            space the levels above leave (nothing when no row binds).
        x_ref: the regularisation's reference (default ``x_start``).
        max_changes: working-set changes allowed per level (default ``MAX_CHANGES`` plus four
            per hard row).
        workspace: buffers to reuse (default: fresh ones).

    Raises:
        Infeasible: the hard rows have no common point.
    """
    t0 = time.perf_counter()
    B, c, breaks, C, lb, ub = as_rows(B, c, breaks, C, lb, ub)
    ws = Workspace() if workspace is None else workspace
    x_start = np.ascontiguousarray(x_start, dtype=np.float64)
    ref = x_start if x_ref is None else np.ascontiguousarray(x_ref, dtype=np.float64)
    nw = ws.run(
        B,
        c,
        breaks,
        C,
        lb,
        ub,
        x_start,
        rtol,
        damping,
        first_damped,
        regularization,
        ref,
        max_changes,
    )
    x = ws.x.copy()
    nlev = breaks.shape[0] - 1
    levels = []
    for k in range(nlev + 1):
        f, r, ok, ch = (int(v) for v in ws.lev[k])
        res = (
            float(np.linalg.norm(B[breaks[k] : breaks[k + 1]] @ x - c[breaks[k] : breaks[k + 1]]))
            if k < nlev
            else float(np.linalg.norm(x))
        )
        levels.append(LevelResult(freedom=f, rank=r, residual=res, solved=bool(ok), changes=ch))
    active = {int(j): int(ws.side[j]) for j in ws.order[:nw]}
    return HierarchyResult(x, levels, active, ws.failed_level(), time.perf_counter() - t0)
