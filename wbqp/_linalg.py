"""Small dense linear-algebra helpers shared by the laws, tasks and the cascade."""

from __future__ import annotations

import numpy as np

#: Relative rank threshold: singular values below ``RANK_RTOL * sigma_max`` count as zero.
#: The closed-form laws and the cascade use the same value, so they agree on ranks.
RANK_RTOL = 1e-9
_TINY = float(np.finfo(float).tiny)


def fro(A: np.ndarray) -> float:
    """Frobenius (or Euclidean) norm, without ``np.linalg.norm``'s per-call overhead."""
    return float(np.sqrt(np.vdot(A, A)))


def cutoff(s_max: float, rtol: float, ref: float | None) -> float:
    """Singular values at or below this count as zero.

    ``ref`` is the scale the matrix would have without the projection that may have
    cancelled it (e.g. ``||W^(1/2) J2||`` for ``W^(1/2) J2 N1``): without it, a product
    that is zero up to round-off would be inverted at its own noise level.
    """
    return rtol * max(s_max, ref or 0.0, _TINY)


def pinv(A: np.ndarray, rtol: float = RANK_RTOL, ref: float | None = None) -> np.ndarray:
    """Moore-Penrose pseudo-inverse with a relative singular-value threshold (:func:`cutoff`)."""
    A = np.asarray(A, dtype=float)
    if A.size == 0:
        return np.zeros((A.shape[1], A.shape[0]))
    U, s, Vt = np.linalg.svd(A, full_matrices=False)
    keep = s > cutoff(s[0], rtol, ref)
    return (Vt[keep].T / s[keep]) @ U[:, keep].T


def sqrtm_spd(W: np.ndarray) -> np.ndarray:
    """Symmetric square root of a symmetric positive (semi)definite matrix."""
    w, V = np.linalg.eigh(0.5 * (W + W.T))
    return (V * np.sqrt(np.clip(w, 0.0, None))) @ V.T


def pinv_spd(S: np.ndarray, rtol: float = RANK_RTOL, ref: float | None = None) -> np.ndarray:
    """Pseudo-inverse of a symmetric positive semidefinite matrix (eigenvalue threshold)."""
    w, V = np.linalg.eigh(0.5 * (S + S.T))
    wmax = float(w[-1]) if w.size else 0.0
    keep = w > cutoff(wmax, rtol, ref)
    return (V[:, keep] / w[keep]) @ V[:, keep].T
