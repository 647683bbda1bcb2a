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

A level that does not converge within its iteration cap (cycling on a degenerate vertex, in
practice never seen) keeps the best feasible point found; the levels below it are not solved,
and the final minimum-norm level makes the answer unique over what the certified levels
above leave: no direction is left at an arbitrary value.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_triangular
from scipy.optimize import nnls

from .._linalg import cutoff, fro
from ..problem import NO_BOUND  # (a missing side of a hard row, as a huge finite bound)

#: Working-set changes per level before the level counts as unsolved: this many, plus four
#: per hard row (each row may enter and leave the working set more than once on a level; the
#: fuzz census's hardest case, 27 joints and 54 rows, needs 204 at its first level).
MAX_CHANGES = 200
#: A unit row whose part in the free space is below this counts as dependent on the rows that
#: fix it (the equalities and the working set).
_DEPENDENT = 1e-8


@dataclass
class LevelResult:
    """One level of :func:`solve`.

    Attributes:
        freedom: dimension of the space the levels above leave (before this level's rows).
        rank: rank of the level's rows within that space, at the working set it ended on.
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


def nearest_feasible(
    C: np.ndarray, lb: np.ndarray, ub: np.ndarray, x0: np.ndarray
) -> tuple[np.ndarray, dict[int, int]]:
    """The point of ``lb <= C x <= ub`` nearest ``x0`` (rows of unit norm), exactly.

    Lawson & Hanson's least-distance programming (*Solving Least Squares Problems*, ch. 23):
    with ``u = x - x0`` the rows read ``G u >= h``; the NNLS problem ``min ||E w - e||``,
    ``E = [G^T; h^T]``, ``e = (0, ..., 0, 1)``, gives ``u = -r[:n] / r[n]`` from its
    residual ``r = E w - e``, or proves the rows infeasible when ``r = 0``.  The rows with
    ``w > 0`` hold at their bounds.

    Returns ``(x, rows held at a bound -> side)``.

    Raises:
        Infeasible: the rows have no common point.
    """
    n = C.shape[1]
    Cx = C @ x0
    up = ub < NO_BOUND
    lo = lb > -NO_BOUND
    iu, il = np.flatnonzero(up), np.flatnonzero(lo)
    G = np.vstack([-C[iu], C[il]])
    h = np.concatenate([Cx[iu] - ub[iu], lb[il] - Cx[il]])
    if h.size == 0 or h.max() <= 0.0:
        return x0.copy(), {}
    scale = float(np.abs(h).max())
    E = np.vstack([G.T, (h / scale)[None, :]])
    e = np.zeros(n + 1)
    e[n] = 1.0
    try:
        w = nnls(E, e, maxiter=50 * E.shape[1])[0]
    except RuntimeError:  # (its iteration cap: no certificate either way)
        raise Infeasible("NNLS did not converge on the least-distance problem") from None
    r = E @ w - e
    if abs(r[n]) <= 1e-12:
        raise Infeasible("the hard rows have no common point")
    u = -scale * r[:n] / r[n]
    held: dict[int, int] = {}
    m_up = iu.size
    for j in np.flatnonzero(w > 0.0).tolist():
        held[int(iu[j] if j < m_up else il[j - m_up])] = 1 if j < m_up else -1
    return x0 + u, held


def _null(A: np.ndarray, n: int) -> np.ndarray:
    """An orthonormal basis (columns) of ``{d : A d = 0}`` for ``A`` of independent rows
    (a complete QR of ``A^T``)."""
    if A.shape[0] == 0:
        return np.eye(n)
    Q = np.linalg.qr(A.T, mode="complete")[0]
    return Q[:, A.shape[0] :]


def _orth_rows(A: np.ndarray, tol: float) -> np.ndarray:
    """An orthonormal basis (rows) of ``A``'s row space."""
    if A.shape[0] == 0:
        return A
    _, s, Vt = np.linalg.svd(A, full_matrices=False)
    return Vt[: int(np.sum(s > tol))]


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
) -> HierarchyResult:
    """The lexicographic optimum of the levels ``B[breaks[k]:breaks[k+1]]`` under the hard rows.

    Args:
        B, c: every level's (weighted) rows, level by level; ``breaks[k]:breaks[k+1]`` are
            level ``k``'s.
        C, lb, ub: the hard rows (a missing side as ``±NO_BOUND``).
        x_start: where the feasible start is sought from (the unconstrained solution).
        rtol: the rank rule's relative threshold (:func:`wbqp._linalg.cutoff`).
        damping: ``(eps, lam)``: the levels from ``first_damped`` on are damped near their
            singular directions as the unconstrained kernels damp them (see :func:`_level`).
        first_damped: the first level that may be damped (the contact level never is).
        max_changes: working-set changes allowed per level (default ``MAX_CHANGES`` plus four
            per hard row).

    Raises:
        Infeasible: the hard rows have no common point.
    """
    t0 = time.perf_counter()
    n = B.shape[1]
    norms = np.linalg.norm(C, axis=1)
    live = norms > 0.0
    if not np.all(live):  # a row with no coefficients is a constant: 0 must lie in its range
        dead = ~live
        if np.any((lb[dead] > 0.0) | (ub[dead] < 0.0)):
            raise Infeasible("a hard row without coefficients excludes zero")
    idx = np.flatnonzero(live)
    Cn = C[idx] / norms[idx, None]
    lbn = np.where(lb[idx] > -NO_BOUND, lb[idx] / norms[idx], -np.inf)
    ubn = np.where(ub[idx] < NO_BOUND, ub[idx] / norms[idx], np.inf)
    x, held = nearest_feasible(
        Cn,
        np.where(np.isfinite(lbn), lbn, -NO_BOUND),
        np.where(np.isfinite(ubn), ubn, NO_BOUND),
        x_start,
    )
    cap = MAX_CHANGES + 4 * Cn.shape[0] if max_changes is None else max_changes
    W: dict[int, int] = dict(held)  # working set: row (of Cn) -> side
    E = np.zeros((0, n))  # orthonormal rows: directions fixed by the levels above
    nlev = len(breaks) - 1
    levels: list[LevelResult] = []
    failed: int | None = None
    eye = np.eye(n)
    for k in range(nlev + 1):
        if k < nlev:
            Bk, ck = B[breaks[k] : breaks[k + 1]], c[breaks[k] : breaks[k + 1]]
        else:
            Bk, ck = eye, np.zeros(n)
        if failed is not None and k < nlev:
            levels.append(LevelResult(freedom=n - E.shape[0]))
            continue
        damped = first_damped <= k < nlev
        x, W, E, res = _level(
            Bk,
            ck,
            x,
            W,
            E,
            Cn,
            lbn,
            ubn,
            rtol,
            cap,
            k == nlev,
            damping if damped else None,
            regularization if damped else None,
            x_start if x_ref is None else x_ref,
        )
        levels.append(res)
        if not res.solved and failed is None:
            failed = k
    # (a row nearly implied by the equalities and the working set moves by round-off along
    # the faces: where that left the answer outside a row by more than round-off, the exact
    # nearest point of the rows takes its place)
    Cx = Cn @ x
    over = np.maximum(Cx - ubn, lbn - Cx) / (1.0 + np.minimum(np.abs(lbn), np.abs(ubn)))
    if over.max(initial=-np.inf) > 1e-12:
        x, _ = nearest_feasible(
            Cn,
            np.where(np.isfinite(lbn), lbn, -NO_BOUND),
            np.where(np.isfinite(ubn), ubn, NO_BOUND),
            x,
        )
    active = {int(idx[j]): s for j, s in W.items()}
    return HierarchyResult(x, levels, active, failed, time.perf_counter() - t0)


def _level(
    Bk: np.ndarray,
    ck: np.ndarray,
    x: np.ndarray,
    W: dict[int, int],
    E: np.ndarray,
    C: np.ndarray,
    lb: np.ndarray,
    ub: np.ndarray,
    rtol: float,
    max_changes: int,
    identity: bool,
    damping: tuple[float, float] | None,
    regularization: float | None = None,
    x_ref: np.ndarray | None = None,
) -> tuple[np.ndarray, dict[int, int], np.ndarray, LevelResult]:
    """One level: ``min ||Bk x - ck||^2 (+ ||L x||^2)`` over ``x + null(E)`` under the hard rows
    (unit rows ``C``), by a primal active set from the feasible ``x`` with working set ``W``
    (``identity``: ``Bk`` is the identity, the final minimum-norm level).

    With ``damping = (eps, lam)``, ``L`` damps the level's directions whose singular value
    ``s`` (of ``Bk`` on the space the levels above leave) lies below ``eps`` times the
    largest, by ``l^2 = (lam s_max)^2 (1 - (s / (eps s_max))^2)``: with no row at a bound this
    is the unconstrained kernels' damped step ``s / (s^2 + l^2)`` exactly (the levels above's
    solution has no component in those directions), and under binding rows it is one fixed
    convex objective, so the active set converges to its unique optimum.

    Returns the new point, working set, equality rows for the levels below, and the result.
    """
    n = x.shape[0]
    NE = _null(E, n)  # the space the levels above leave
    res = LevelResult(freedom=NE.shape[1])
    ref = fro(Bk)
    if NE.shape[1] == 0:
        res.residual, res.solved = fro(Bk @ x - ck), True
        return x, W, E, res
    # the level's own directions in that space (they become equalities below it) and the
    # rows of the terms added to its objective: ||L x - t||^2
    L: np.ndarray | None = None
    t = np.zeros(0)
    if identity:
        dirs = NE.T
    else:
        _, s, Vt = np.linalg.svd(Bk @ NE, full_matrices=False)
        tol = cutoff(s[0] if s.size else 0.0, rtol, ref)
        rank_E = int(np.sum(s > tol))
        dirs = Vt[:rank_E] @ NE.T
        scale = max(float(s[0]) if s.size else 0.0, ref)
        terms: list[np.ndarray] = []
        targets: list[np.ndarray] = []
        if damping is not None and rank_E:
            eps, lam = damping
            low = np.flatnonzero(s[:rank_E] < eps * scale)
            if low.size:
                l2 = (lam * scale) ** 2 * (1.0 - (s[low] / (eps * scale)) ** 2)
                terms.append(np.sqrt(l2)[:, None] * dirs[low])
                targets.append(np.zeros(low.size))
        if regularization is not None and rank_E and x_ref is not None:
            # every move away from the unconstrained answer costs (mu s_max)^2 |d|^2: nothing
            # when no row binds (the answer is then x_ref itself), and no excursion along a
            # direction the level's rows barely see (a whip) when binding rows close the others
            R_reg = (regularization * scale) * NE.T
            terms.append(R_reg)
            targets.append(R_reg @ x_ref)
        if terms:
            L, t = np.vstack(terms), np.concatenate(targets)
    res.rank = dirs.shape[0]
    # rows of W implied by E (constant on the space left) leave it; the rest stay independent
    W = _independent(W, C, NE)
    nE = E.shape[0]
    for _ in range(max_changes + 1):
        rows = list(W)
        sides = np.array([W[j] for j in rows], dtype=float)
        # one complete QR of [E^T, (D C_W)^T] gives both the moves that keep E and the working
        # set (its last columns) and the multipliers' factor (its first ones)
        M = np.hstack([E.T, (C[rows] * sides[:, None]).T]) if rows else E.T
        q = M.shape[1]
        if q > n:  # (cannot happen: W stays independent of E; no step, no certificate)
            break
        Q, R = np.linalg.qr(M, mode="complete") if q else (np.eye(n), np.zeros((n, 0)))
        N = Q[:, q:]
        r = ck - Bk @ x
        if identity:  # the final minimum-norm level: B = I, its step is a projection
            d = N @ (N.T @ r)
        elif N.shape[1]:
            G = Bk @ N
            if L is not None:  # the damped objective: stacked least squares
                G = np.vstack([G, L @ N])
                r = np.concatenate([r, t - L @ x])
            U, sv, Vt = np.linalg.svd(G, full_matrices=False)
            tol = cutoff(sv[0] if sv.size else 0.0, rtol, ref)
            rank = int(np.sum(sv > tol))
            d = N @ (Vt[:rank].T @ ((U[:, :rank].T @ r) / sv[:rank]))
        else:
            d = np.zeros(n)
        if fro(d) > 1e-14 * (1.0 + fro(x)):
            alpha, block, side = _ratio(x, d, C, lb, ub, W, N)
            x = x + alpha * d
            if block >= 0:
                W[block] = side
                res.changes += 1
                continue
        # stationary on this working set: the multipliers of W (E's are free)
        if not rows:
            res.solved = True
            break
        r_k = Bk @ x - ck
        g = Bk.T @ r_k
        # the multipliers' scale: the gradient's (the residual's, through the rows), with a
        # round-off floor from the level's size (a level asking for 2e4 and missing it by
        # 0.4 has multipliers of the residual's size: measured against the level's size they
        # looked like zero, and its optimum, 0.27, was missed)
        scale_r = ref * fro(r_k)
        scale_g = ref * (fro(Bk @ x) + fro(ck))
        if L is not None:
            Lx = L @ x - t
            g = g + L.T @ Lx
            scale_r += fro(L) * fro(Lx)
            scale_g += fro(L) * fro(Lx)
        dual_tol = 1e-10 * scale_r + 1e-14 * scale_g + 1e-300
        lam_w = solve_triangular(R[:q], -(Q[:, :q].T @ g))[nE:]
        worst = int(np.argmin(lam_w))
        if lam_w[worst] < -dual_tol:
            del W[rows[worst]]
            res.changes += 1
            continue
        res.solved = True
        break
    res.residual = fro(Bk @ x - ck)
    if not res.solved:
        return x, W, E, res
    # below this level its rows' directions (within what was left) are equalities
    E = _orth_rows(np.vstack([E, dirs]), 1e-10)
    return x, W, E, res


def _independent(W: dict[int, int], C: np.ndarray, NE: np.ndarray) -> dict[int, int]:
    """The rows of ``W`` whose normals, projected on the free space ``NE``, are independent
    (in order; Gram-Schmidt with one reorthogonalisation); the others are constant there
    (implied by the equalities) or by the rows kept."""
    out: dict[int, int] = {}
    basis = np.zeros((0, NE.shape[1]))
    for j, side in W.items():
        v = NE.T @ C[j]
        for _ in range(2):
            if basis.shape[0]:
                v = v - basis.T @ (basis @ v)
        nv = fro(v)
        if nv > _DEPENDENT:
            basis = np.vstack([basis, v / nv])
            out[j] = side
    return out


def _ratio(
    x: np.ndarray,
    d: np.ndarray,
    C: np.ndarray,
    lb: np.ndarray,
    ub: np.ndarray,
    W: dict[int, int],
    N: np.ndarray,
) -> tuple[float, int, int]:
    """The longest step ``alpha <= 1`` along ``d`` (in the span of ``N``) that keeps every row
    outside ``W`` inside its bounds; the blocking row (``-1``: none; the first of equals) and
    the side it reaches.  A row whose normal has no part in ``N``'s span (up to round-off) is
    constant along every move the working set allows: it does not block (and never joins ``W``
    dependent on it)."""
    Cd = C @ d
    Cx = C @ x
    reach = np.sqrt(np.einsum("ij,ij->i", C @ N, C @ N))
    moving = (np.abs(Cd) > 1e-12 * fro(d)) & (reach > _DEPENDENT)
    if W:
        moving[list(W)] = False
    if not moving.any():
        return 1.0, -1, 0
    with np.errstate(invalid="ignore", divide="ignore"):
        room = np.where(Cd > 0.0, ub - Cx, Cx - lb)
        alphas = np.where(moving, np.maximum(room, 0.0) / np.abs(Cd), np.inf)
    i = int(np.argmin(alphas))
    if alphas[i] >= 1.0:
        return 1.0, -1, 0
    return float(alphas[i]), i, 1 if Cd[i] > 0.0 else -1
