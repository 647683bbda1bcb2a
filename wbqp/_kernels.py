"""Compiled kernels of the per-tick hot path (numba).

``lexicographic_ls`` is the cascade without inequalities: each level's minimum-norm
least-squares step inside the null space of the levels above, with the same rank rule as
the SVD path (a singular value counts when it exceeds ``rtol * max(sigma_max, ||B_k||_F)``).
Singular values come from one-sided (Hestenes) Jacobi rotations, which, like LAPACK's SVD,
are accurate to about ``eps * ||A||``, so the rank decisions agree with the SVD path; the
null space is carried as an orthogonal projector ``P`` (updated with the row-space basis).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def _row_svd(A: np.ndarray, m: int, n: int, Wt: np.ndarray, V: np.ndarray, s: np.ndarray) -> None:
    """One-sided Jacobi on ``A^T`` (n x m): ``A^T V = Wt`` with orthogonal columns.

    On return ``s[i] = ||Wt[:, i]||`` are the singular values of ``A`` (unsorted), the columns
    of ``Wt / s`` span its row space, and ``V`` (m x m) holds its left singular vectors.
    """
    for i in range(n):
        for j in range(m):
            Wt[i, j] = A[j, i]
    for i in range(m):
        for j in range(m):
            V[i, j] = 1.0 if i == j else 0.0
    for _sweep in range(60):
        rotated = False
        for p in range(m - 1):
            for q in range(p + 1, m):
                alpha = 0.0
                beta = 0.0
                gamma = 0.0
                for i in range(n):
                    alpha += Wt[i, p] * Wt[i, p]
                    beta += Wt[i, q] * Wt[i, q]
                    gamma += Wt[i, p] * Wt[i, q]
                if gamma == 0.0 or abs(gamma) <= 1e-15 * np.sqrt(alpha * beta):
                    continue
                rotated = True
                zeta = (beta - alpha) / (2.0 * gamma)
                t = (1.0 if zeta >= 0.0 else -1.0) / (abs(zeta) + np.sqrt(1.0 + zeta * zeta))
                c = 1.0 / np.sqrt(1.0 + t * t)
                sn = c * t
                for i in range(n):
                    wp = Wt[i, p]
                    wq = Wt[i, q]
                    Wt[i, p] = c * wp - sn * wq
                    Wt[i, q] = sn * wp + c * wq
                for i in range(m):
                    vp = V[i, p]
                    vq = V[i, q]
                    V[i, p] = c * vp - sn * vq
                    V[i, q] = sn * vp + c * vq
        if not rotated:
            break
    for j in range(m):
        acc = 0.0
        for i in range(n):
            acc += Wt[i, j] * Wt[i, j]
        s[j] = np.sqrt(acc)


@njit(cache=True)
def lexicographic_ls(
    B: np.ndarray,
    c: np.ndarray,
    breaks: np.ndarray,
    rtol: float,
    x: np.ndarray,
    P: np.ndarray,
    A: np.ndarray,
    Wt: np.ndarray,
    V: np.ndarray,
    s: np.ndarray,
    rank: np.ndarray,
    freedom: np.ndarray,
    identity: np.ndarray,
) -> int:
    """The unconstrained cascade: ``x`` = the lexicographic minimum-norm solution.

    Args:
        B, c: the stacked weighted rows ``L^T J`` and right-hand sides ``L^T a`` of all levels.
        breaks: level k owns rows ``breaks[k]:breaks[k+1]``.
        rtol: the relative rank threshold.
        x, P, A, Wt, V, s: workspace (outputs ``x`` and the final projector ``P``).
        rank, freedom: per level, its rank and the dimension left to it by the levels above.
        identity: per level, 1 if its rows are the identity (a joint task with W = I): then
            the step is ``P (c - x)`` and nothing is left free (no SVD needed).

    Returns the dimension left free after the last level.
    """
    n = B.shape[1]
    for i in range(n):
        x[i] = 0.0
        for j in range(n):
            P[i, j] = 1.0 if i == j else 0.0
    free = n
    for k in range(breaks.shape[0] - 1):
        r0 = breaks[k]
        m = breaks[k + 1] - r0
        freedom[k] = free
        rank[k] = 0
        if free == 0 or m == 0:
            continue
        if identity[k] and m == n:
            for i in range(n):
                acc = 0.0
                for j in range(n):
                    acc += P[i, j] * (c[r0 + j] - x[j])
                A[0, i] = acc
            for i in range(n):
                x[i] += A[0, i]
                for j in range(n):
                    P[i, j] = 0.0
            rank[k] = free
            free = 0
            continue
        ref = 0.0
        for i in range(m):
            for j in range(n):
                ref += B[r0 + i, j] * B[r0 + i, j]
        ref = np.sqrt(ref)
        for i in range(m):  # A = B_k P
            for j in range(n):
                acc = 0.0
                for l in range(n):
                    acc += B[r0 + i, l] * P[l, j]
                A[i, j] = acc
        _row_svd(A, m, n, Wt, V, s)
        smax = 0.0
        for j in range(m):
            smax = max(smax, s[j])
        tol = rtol * max(smax, ref, 1e-300)
        for j in range(m):
            if s[j] <= tol:
                continue
            rank[k] += 1
            # u = Wt[:, j] / s_j (unit, in the row space); step along u: (V_j . r) / s_j
            vr = 0.0
            for i in range(m):
                ri = c[r0 + i]
                for l in range(n):
                    ri -= B[r0 + i, l] * x[l]
                vr += V[i, j] * ri
            inv2 = 1.0 / (s[j] * s[j])
            for l in range(n):
                x[l] += Wt[l, j] * vr * inv2
            for a in range(n):
                wa = Wt[a, j] * inv2
                for b in range(n):
                    P[a, b] -= wa * Wt[b, j]
        free -= rank[k]
    return free
