"""An independent reference for binding ticks: the lexicographic problem solved from its raw
rows with a generic QP solver, sharing no code with wbqp.

The problem (what ``CascadeQP.problem()`` returns): levels ``k = 1..K`` of rows
``B_k x ~ c_k`` in priority order, hard rows ``lb <= C x <= ub``, and a final level
``min ||x||^2``.  Its lexicographic optimum is found level by level:

- level ``k`` minimises ``||B_k x - c_k||^2`` over ``x = x_{k-1} + N z``, where the columns of
  ``N`` span the directions the levels above leave (their rows, and the hard rows they hold
  with a positive multiplier, are equalities below them), under every hard row;
- the reduced QP is solved by quadprog (Goldfarb & Idnani's dual active-set method), which
  needs a positive-definite Hessian: ``eps = 1e-13 (||B_k N||^2 + 1)`` times the identity is
  added, which moves the level's optimal value by at most ``eps ||z||^2``;
- the hard rows' multipliers of each level come from quadprog; a row with a positive one holds
  at its bound at every optimum of the level (complementary slackness), so it becomes an
  equality below.

:func:`kkt_residuals` checks a given point on its own terms (no solve): for each level, the
multipliers of the rows at a bound (``lambda >= 0`` on each row's outward normal) and of the
levels above's rows (free) that best explain the level's gradient, by bounded least squares
(SciPy's ``lsq_linear``); a small residual proves the point lexicographically optimal.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import quadprog
from scipy.optimize import lsq_linear

BIG = 1e299  # bounds beyond this are absent (wbqp stores a missing side as 1e300)


@dataclass
class OracleResult:
    x: np.ndarray
    values: list[float]  # ||B_k x - c_k|| per level, then ||x||
    ok: bool
    message: str = ""


def _null(A: np.ndarray, n: int, rtol: float) -> np.ndarray:
    if A.shape[0] == 0:
        return np.eye(n)
    _, s, Vt = np.linalg.svd(A, full_matrices=True)
    if s.size == 0 or s[0] == 0.0:
        return np.eye(n)
    r = int(np.sum(s > rtol * s[0]))
    return Vt[r:].T


def _qp(P: np.ndarray, q: np.ndarray, G: np.ndarray, lo: np.ndarray, hi: np.ndarray):
    """``min 1/2 z'Pz + q'z`` s.t. ``lo <= G z <= hi`` by quadprog; returns ``(z, dual)`` with
    the dual positive on an upper bound and negative on a lower one (per row of ``G``)."""
    up = hi < BIG
    low = lo > -BIG
    rows = np.vstack([-G[up], G[low]])  # quadprog: rows' z >= b
    b = np.concatenate([-hi[up], lo[low]])
    norms = np.linalg.norm(rows, axis=1)
    keep = norms > 0.0
    if np.any(~keep & (b > 0.0)):
        raise ValueError("a constant row excludes the feasible set")
    rows, b, norms = rows[keep], b[keep], norms[keep]
    rows, b = rows / norms[:, None], b / norms
    if rows.shape[0] == 0:
        z = np.linalg.solve(P, -q)
        return z, np.zeros(G.shape[0])
    z, _, _, _, lag, iact = quadprog.solve_qp(P, -q, rows.T, b, 0)
    lag = lag / norms
    # the rows quadprog holds (its active set, degenerate ones included) get a nonzero mark
    held = np.zeros(lag.size, dtype=bool)
    held[np.asarray(iact, dtype=int)[np.asarray(iact, dtype=int) > 0] - 1] = True
    lag = np.where(held & (lag == 0.0), 1e-300, lag)
    lag_full = np.zeros(keep.size)
    lag_full[keep] = lag
    nu = int(up.sum())
    dual = np.zeros(G.shape[0])
    dual[np.flatnonzero(up)] += lag_full[:nu]
    dual[np.flatnonzero(low)] -= lag_full[nu:]
    return z, dual


def lexicographic_optimum(
    B: np.ndarray,
    c: np.ndarray,
    breaks: np.ndarray,
    C: np.ndarray,
    lb: np.ndarray,
    ub: np.ndarray,
    *,
    rank_rtol: float = 1e-9,
    widen: float = 1e-10,
) -> OracleResult:
    """The lexicographic optimum, level by level (see the module docstring).

    ``widen``: below the first level, the bounds get this much room (relative) beyond what
    the levels above's answer holds, so round-off in that answer cannot make a level
    infeasible; the values then compare to within that."""
    n = B.shape[1]
    x = np.zeros(n)
    N = np.eye(n)
    values: list[float] = []
    nlev = len(breaks) - 1
    for k in range(nlev + 1):
        if k < nlev:
            Bk, ck = B[breaks[k] : breaks[k + 1]], c[breaks[k] : breaks[k + 1]]
        else:
            Bk, ck = np.eye(n), np.zeros(n)
        if N.shape[1] == 0:
            values.append(float(np.linalg.norm(Bk @ x - ck)))
            continue
        A = Bk @ N
        r = ck - Bk @ x
        eps = 1e-13 * (float(np.sum(A * A)) + 1.0)
        P = A.T @ A + eps * np.eye(N.shape[1])
        CN, Cx = C @ N, C @ x
        lo, hi = lb - Cx, ub - Cx
        if k:
            room = widen * (1.0 + np.abs(Cx))
            lo = np.where(lb > -BIG, np.minimum(lo, -room), -np.inf)
            hi = np.where(ub < BIG, np.maximum(hi, room), np.inf)
        else:
            lo = np.where(lb > -BIG, lo, -np.inf)
            hi = np.where(ub < BIG, hi, np.inf)
        reach = np.linalg.norm(CN, axis=1) > 1e-12 * np.maximum(np.linalg.norm(C, axis=1), 1e-300)
        try:
            z, dual_r = _qp(P, -A.T @ r, CN[reach], lo[reach], hi[reach])
        except ValueError as exc:
            return OracleResult(x, values, False, f"level {k + 1}: {exc}")
        x = x + N @ z
        values.append(float(np.linalg.norm(Bk @ x - ck)))
        if k == nlev:
            break
        dual = np.zeros(C.shape[0])
        dual[reach] = dual_r
        # the level's rows, and its hard rows with a positive multiplier, fix directions below
        # (a multiplier counts against the size of the level's gradient: ||A|| ||r||)
        scale = float(np.linalg.norm(A)) * float(np.linalg.norm(r))
        big = np.abs(dual) > 1e-8 * max(scale, 1e-300)
        fixed = [A]
        if big.any():
            Cf = CN[big]
            fixed.append(Cf / np.linalg.norm(Cf, axis=1)[:, None])
        N = N @ _null(np.vstack(fixed), N.shape[1], rank_rtol)
    return OracleResult(x, values, True)


def level_optima(
    B: np.ndarray,
    c: np.ndarray,
    breaks: np.ndarray,
    C: np.ndarray,
    lb: np.ndarray,
    ub: np.ndarray,
    x: np.ndarray,
    *,
    rank_rtol: float = 1e-9,
    widen: float = 1e-12,
    regularization: tuple[float, np.ndarray] | None = None,
    first_regularised: int = 0,
) -> list[tuple[float, float]]:
    """Each level's optimal value given the values the levels above reach at ``x``, bracketed.

    Level ``k``'s optimum over ``{y : B_j y = B_j x, j < k}`` within the hard rows (the optimal
    set of the levels above, when ``x`` reaches their optima), by quadprog on ``y = x + N z``
    (``N`` spanning the null space of the rows above); the final entry is the minimum-norm
    level's.  Returns ``(lower, upper)`` per level: ``lower`` the optimum with every hard row
    relaxed by ``widen`` (relative; quadprog needs the room on a degenerate vertex, and a
    relaxed optimum can only be lower), ``upper`` the value at that answer made exact on its
    active set when that point meets every row exactly (an attained value; ``inf`` when it
    does not).  The optimum lies in between; a lexicographic optimum's value at each level lies
    there too.  This is well conditioned where the sequential optimum
    (:func:`lexicographic_optimum`) is not: where the levels above leave a sliver (rows nearly
    implied by their equalities), a lower level's sequential optimum moves far when the levels
    above move by round-off.

    With ``regularization = (mu, x_u)``, task level ``k >= first_regularised`` minimises
    ``||B_k y - c_k||^2 + (mu s)^2 ||N^T (y - x_u)||^2`` instead (``s`` the larger of
    ``sigma_max(B_k N)`` and ``||B_k||_F``): strictly convex, so its ``B_k y`` is unique, and
    the bracket is that level's own residual ``||B_k y - c_k||`` at its optimum."""
    n = B.shape[1]
    Cx = C @ x
    nlev = len(breaks) - 1
    out: list[tuple[float, float]] = []
    for k in range(nlev + 1):
        if k < nlev:
            Bk, ck = B[breaks[k] : breaks[k + 1]], c[breaks[k] : breaks[k + 1]]
        else:
            Bk, ck = np.eye(n), np.zeros(n)
        N = _null(B[: breaks[k]], n, rank_rtol)
        if N.shape[1] == 0:
            v = float(np.linalg.norm(Bk @ x - ck))
            out.append((v, v))
            continue
        A = Bk @ N
        r = ck - Bk @ x
        eps = 1e-13 * (float(np.sum(A * A)) + 1.0)
        A_obj, r_obj = A, r
        if regularization is not None and first_regularised <= k < nlev:
            mu, x_u = regularization
            sig = np.linalg.svd(A, compute_uv=False)
            w = mu * max(float(sig[0]) if sig.size else 0.0, float(np.linalg.norm(Bk)))
            # ||A z - r||^2 + w^2 ||N^T (x - x_u) + z||^2: stacked least squares
            A_obj = np.vstack([A, w * np.eye(N.shape[1])])
            r_obj = np.concatenate([r, -w * (N.T @ (x - x_u))])
        CN = C @ N
        reach = np.linalg.norm(CN, axis=1) > 1e-12 * np.maximum(np.linalg.norm(C, axis=1), 1e-300)
        lo0 = np.where(lb > -BIG, lb - Cx, -np.inf)[reach]
        hi0 = np.where(ub < BIG, ub - Cx, np.inf)[reach]
        # (quadprog's dual method can stop on a degenerate vertex, "constraints are
        # inconsistent": a little more room then)
        for room_rel in (widen, 100 * widen, 1e4 * widen, 1e6 * widen):
            room = (room_rel * (1.0 + np.abs(Cx)))[reach]
            lo, hi = np.minimum(lo0, -room), np.maximum(hi0, room)
            P = A_obj.T @ A_obj + eps * np.eye(N.shape[1])
            try:
                z, dual = _qp(P, -A_obj.T @ r_obj, CN[reach], lo, hi)
            except ValueError:
                continue
            lower = float(np.linalg.norm(A @ z - r))
            zp = _polish(A_obj, r_obj, CN[reach], lo0, hi0, z, dual)
            Gz = CN[reach] @ zp
            tol = 1e-11 * (1.0 + np.abs(Cx[reach]))
            exact = bool(np.all(Gz <= hi0 + tol) and np.all(Gz >= lo0 - tol))
            upper = float(np.linalg.norm(A @ zp - r)) if exact else np.inf
            out.append((min(lower, upper), upper))
            break
        else:
            raise ValueError(f"level {k + 1}: quadprog found no solution with {room_rel:g} room")
    return out


def _polish(
    A: np.ndarray, r: np.ndarray, G: np.ndarray, lo: np.ndarray, hi: np.ndarray, z, dual
) -> np.ndarray:
    """quadprog's regularised answer made exact on its active set: the minimum-norm solution
    of ``min ||A z - r||`` with the rows it holds (nonzero multiplier) at their exact bounds;
    a row that point violates joins them (at the bound it passes), a few times over.  Returns
    the regularised answer when the rows cannot all be held."""
    side = np.where(dual > 0.0, 1, np.where(dual < 0.0, -1, 0))
    for _ in range(12):
        act = side != 0
        Gz = G[act]
        bz = np.where(side[act] > 0, hi[act], lo[act])
        # z = z_p + M w: a point of the rows, then the least squares in their null space
        zp = np.linalg.lstsq(Gz, bz, rcond=None)[0] if Gz.shape[0] else np.zeros(A.shape[1])
        if Gz.shape[0] and np.abs(Gz @ zp - bz).max() > 1e-12 * (1.0 + np.abs(bz).max()):
            return z
        M = _null(Gz, A.shape[1], 1e-12)
        w = np.linalg.lstsq(A @ M, r - A @ zp, rcond=1e-12)[0] if M.shape[1] else np.zeros(0)
        cand = zp + M @ w
        Gc = G @ cand
        scale = 1.0 + np.abs(Gc)
        over = np.maximum((Gc - hi) / scale, (lo - Gc) / scale)
        j = int(np.argmax(over))
        if over[j] <= 1e-13 or side[j] != 0:
            return cand
        side[j] = 1 if Gc[j] > hi[j] else -1
    return cand


def kkt_residuals(
    B: np.ndarray,
    c: np.ndarray,
    breaks: np.ndarray,
    C: np.ndarray,
    lb: np.ndarray,
    ub: np.ndarray,
    x: np.ndarray,
    *,
    active_tol: float = 1e-9,
) -> list[float]:
    """For each level (then the minimum-norm level): the relative residual of its KKT
    conditions at ``x`` with the best multipliers of the right signs, relative to the size
    of the level's terms (``||B_k|| (||B_k x|| + ||c_k||)``; ``||x||`` for the last level).

    Level ``k``'s conditions over the levels above's optimal set ``{B_j x = B_j x*, j < k}``
    within the hard rows: ``g_k + sum_j B_j^T mu_j + sum_i s_i C_i^T lambda_i = 0`` with
    ``lambda_i >= 0`` for the rows at a bound (``s_i = +1`` at an upper bound, ``-1`` at a
    lower one), ``mu`` free; ``g_k`` is the level's gradient."""
    n = B.shape[1]
    Cx = C @ x
    norms = np.maximum(np.linalg.norm(C, axis=1), 1e-300)
    up = (ub < BIG) & (ub - Cx <= active_tol * (1.0 + np.abs(ub)))
    low = (lb > -BIG) & (Cx - lb <= active_tol * (1.0 + np.abs(lb)))
    out_normals = np.vstack([(C[up] / norms[up, None]), -(C[low] / norms[low, None])])
    nlev = len(breaks) - 1
    out: list[float] = []
    for k in range(nlev + 1):
        if k < nlev:
            Bk, ck = B[breaks[k] : breaks[k + 1]], c[breaks[k] : breaks[k + 1]]
            g = Bk.T @ (Bk @ x - ck)
            size = float(np.linalg.norm(Bk)) * (
                float(np.linalg.norm(Bk @ x)) + float(np.linalg.norm(ck))
            )
        else:
            g = x.copy()
            size = float(np.linalg.norm(x))
        gn = float(np.linalg.norm(g))
        if gn <= 1e-13 * size or gn == 0.0:
            out.append(gn / max(size, 1e-300))
            continue
        above = B[: breaks[k]] if k <= nlev else B
        # free multipliers: an orthonormal basis of the levels above's rows
        if above.shape[0]:
            _, s, Vt = np.linalg.svd(above, full_matrices=False)
            Q = Vt[: int(np.sum(s > 1e-9 * max(s[0], 1e-300)))]
        else:
            Q = np.zeros((0, n))
        A = np.hstack([Q.T, out_normals.T])
        nq = Q.shape[0]
        if A.shape[1] == 0:
            out.append(1.0)
            continue
        lo = np.concatenate([np.full(nq, -np.inf), np.zeros(out_normals.shape[0])])
        hi = np.full(A.shape[1], np.inf)
        sol = lsq_linear(A, -g / gn, bounds=(lo, hi), method="bvls", tol=1e-14)
        out.append(float(np.linalg.norm(A @ sol.x + g / gn)) * gn / max(size, 1e-300))
    return out
