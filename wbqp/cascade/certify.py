"""Certifying a level's answer: from a backend's (or a guess's) active set to an exact KKT
point of the level's least-distance problem, or proof that it is not one.

A level of the cascade is, in its scaled coordinates, ``min 1/2 ||y - y0||^2`` under
``lo <= C y <= hi`` (see :mod:`wbqp.cascade.qp_levels`).  Its optimum is the projection of ``y0`` on
the polyhedron: on the active set (the rows held at their bounds) it is ``y0`` minus a
combination of those rows whose multipliers have the signs of their sides (found by an
NNLS), which certifies it.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.optimize import nnls

from .._linalg import relative_violation

#: ``_exact_level``: active-set corrections per call, calls per level (its proximal steps
#: converge to the same optimum without it; these bound the work of a hard tick).
_EXACT_CORRECTIONS = 12
#: An uncertified backend answer must meet every row to this (relative, unit-row) tolerance.
_FEASIBLE_TOL = 1e-8


def _nnls(A: np.ndarray, b: np.ndarray) -> np.ndarray | None:
    """SciPy's NNLS, or ``None`` when it stops at its iteration cap (no certificate then)."""
    try:
        return nnls(A, b)[0]
    except RuntimeError:
        return None


def _inside(res: Any, Cy_y: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> bool:
    """Whether an uncertified backend answer is solved and inside the unit rows."""
    return bool(
        res.ok
        and np.all(Cy_y <= hi + _FEASIBLE_TOL * (1.0 + np.abs(hi)))
        and np.all(Cy_y >= lo - _FEASIBLE_TOL * (1.0 + np.abs(lo)))
    )


def _vertex(
    y0: np.ndarray, C: np.ndarray, lo: np.ndarray, hi: np.ndarray, held: np.ndarray
) -> tuple[np.ndarray, bool]:
    """The optimum near ``y = 0`` when the rows ``held`` by the levels above pass through it.

    The feasible directions at ``y = 0`` form the cone ``{d : As d <= 0}`` of the held rows
    (outward normals ``As``); the least-distance step is ``y0``'s projection onto it,
    ``d = y0 - As^T lam`` with ``lam = NNLS(As^T, y0)`` (Moreau).  If ``d`` is negligible the
    levels above left no room and ``y = 0`` is the optimum; if ``d`` meets every row it is
    the optimum.  Returns ``(y, certified)``.
    """
    if not held.any():
        return y0, False
    A = C[held]
    up = (np.abs(hi) <= np.abs(lo))[held]
    As = np.where(up, 1.0, -1.0)[:, None] * A
    lam = _nnls(As.T, y0)
    if lam is None:
        return y0, False
    d = y0 - As.T @ lam
    if np.linalg.norm(d) <= 1e-9 * (1.0 + np.linalg.norm(y0)):
        return np.zeros_like(y0), True
    Cd = C @ d
    if np.all(Cd <= hi + 1e-10 * (1.0 + np.abs(hi))) and np.all(
        Cd >= lo - 1e-10 * (1.0 + np.abs(lo))
    ):
        return d, True
    return y0, False


def _polish(
    y: np.ndarray,
    dual: np.ndarray | None,
    y0: np.ndarray,
    C: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    held: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, bool]:
    """Exact solution of ``min 1/2 ||y - y0||^2, lo <= C y <= hi`` on a guessed active set.

    The rows that the guess ``y`` holds at a bound (nonzero multiplier in ``dual``, within a
    small distance, or ``held`` by the levels above) are taken as the active set, each at
    its nearer bound, and the least-distance problem on them is solved exactly: a point
    of their affine set, then the projection onto their polyhedral cone (NNLS).  If the
    result is feasible and its multipliers have the right signs, it satisfies the KKT
    conditions: it is the exact optimum, and the third value is ``True``.  Otherwise the
    guess is returned unchanged with ``False``.  This makes iterative backends (ProxQP,
    OSQP) as exact as an active-set one when their active set is right, and certifies
    (or not) an answer whatever the backend's status says.
    """
    Cy = C @ y
    near = (Cy >= hi - 1e-7) | (Cy <= lo + 1e-7)
    candidates = [near]
    if held is not None and held.any():
        candidates.append(near | held)
    if dual is not None and dual.shape == lo.shape and np.all(np.isfinite(dual)):
        candidates.insert(0, np.abs(dual) > 1e-9 * max(1.0, float(np.abs(dual).max(initial=0.0))))
    for act in candidates:
        if not act.any():
            cand = y0
        else:
            up = (np.abs(hi - Cy) <= np.abs(Cy - lo))[act]
            A = C[act]
            bA = np.where(up, hi[act], lo[act])
            # A point on the active rows' affine set, nearest y0 ...
            yp = y0 + np.linalg.lstsq(A, bA - A @ y0, rcond=1e-12)[0]
            if np.abs(A @ yp - bA).max() > 1e-9 * (1.0 + np.abs(bA).max()):
                continue  # the guessed rows cannot all be held at once
            # ... then project y0 onto the polyhedral cone of those rows at yp (outward
            # normals As, multipliers >= 0 by NNLS): exact even when the rows are dependent.
            As = np.where(up, 1.0, -1.0)[:, None] * A
            lam = _nnls(As.T, y0 - yp)
            if lam is None:
                continue  # (NNLS did not converge: no certificate from this guess)
            cand = y0 - As.T @ lam
        Cc = C @ cand
        if (
            np.all(np.isfinite(cand))
            and np.all(Cc <= hi + 1e-10 * (1.0 + np.abs(hi)))
            and np.all(Cc >= lo - 1e-10 * (1.0 + np.abs(lo)))
        ):
            return cand, Cc, True
    return y, Cy, False


def _exact_level(
    y: np.ndarray,
    y0: np.ndarray,
    C: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    rank: int,
    held: np.ndarray,
) -> tuple[np.ndarray, bool]:
    """The level's own optimum, without the tie-breaker, on the active set of ``y``.

    In scaled coordinates the level's problem is ``min 1/2 ||y_r - y0_r||^2`` over
    ``lo <= C y <= hi``, with the ``n - rank`` free coordinates ``y_f`` unweighted (the
    QPs weight them by 1 only to stay strictly convex, and the proximal steps remove that
    weight's bias in the limit).  On the rows active at ``y`` (or held by the levels above),
    each at its nearer bound, this solves the KKT system
    ``[G A^T; A 0] [y; lam] = [g; b_A]`` with ``G = diag(I_r, 0)``, ``g = [y0_r; 0]``
    (least squares, for dependent rows) and certifies the result when it is consistent,
    feasible, and the multipliers have the signs of an optimum (``lam >= 0`` on upper
    bounds, ``<= 0`` on lower ones): then it is the exact level optimum (KKT conditions of a
    convex problem).  Returns ``(y, certified)``; ``y`` unchanged when not certified.
    """
    n = y.shape[0]
    Cy = C @ y
    act = (Cy >= hi - 1e-7) | (Cy <= lo + 1e-7) | held
    up_all = np.abs(hi - Cy) <= np.abs(Cy - lo)
    g = np.concatenate([y0[:rank], np.zeros(n - rank)])
    # A few active-set corrections from this guess: drop the row whose multiplier has the
    # wrong sign, or add the most violated row, until the KKT conditions hold (a bounded
    # number: each is a dense least-squares solve, and a tick has a time budget).
    for _ in range(min(2 * C.shape[0] + 2, _EXACT_CORRECTIONS)):
        idx = np.flatnonzero(act)
        m = idx.size
        up = up_all[idx]
        A = C[idx]
        bA = np.where(up, hi[idx], lo[idx])
        K = np.zeros((n + m, n + m))
        K[np.arange(rank), np.arange(rank)] = 1.0
        K[:n, n:] = A.T
        K[n:, :n] = A
        rhs = np.concatenate([g, bA])
        sol = np.linalg.lstsq(K, rhs, rcond=1e-12)[0]
        if not np.all(np.isfinite(sol)) or np.abs(K @ sol - rhs).max() > 1e-9 * (
            1.0 + np.abs(rhs).max()
        ):
            return y, False
        cand, lam = sol[:n], sol[n:]
        wrong = np.where(up, -lam, lam)
        tol = 1e-9 * max(1.0, float(np.abs(lam).max(initial=0.0)))
        if m and wrong.max() > tol:
            act[idx[int(np.argmax(wrong))]] = False
            continue
        Cc = C @ cand
        over = relative_violation(Cc, lo, hi)
        if over.max(initial=-np.inf) <= 1e-10:
            return cand, True
        j = int(np.argmax(over))
        if act[j]:
            return y, False
        act[j] = True
        up_all[j] = Cc[j] > hi[j]
    return y, False
