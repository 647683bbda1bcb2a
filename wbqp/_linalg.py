"""Small dense linear-algebra helpers shared by the laws, tasks and the cascade."""

from __future__ import annotations

import numpy as np

#: Relative rank threshold: singular values below ``RANK_RTOL * sigma_max`` count as zero.
#: The closed-form laws and the cascade use the same value, so they agree on ranks.
RANK_RTOL = 1e-9


def pinv(A: np.ndarray, rtol: float = RANK_RTOL) -> np.ndarray:
    """Moore-Penrose pseudo-inverse with a relative singular-value threshold."""
    A = np.asarray(A, dtype=float)
    if A.size == 0:
        return np.zeros((A.shape[1], A.shape[0]))
    U, s, Vt = np.linalg.svd(A, full_matrices=False)
    keep = s > rtol * s[0] if s.size and s[0] > 0 else np.zeros_like(s, dtype=bool)
    return (Vt[keep].T / s[keep]) @ U[:, keep].T


def sqrtm_spd(W: np.ndarray) -> np.ndarray:
    """Symmetric square root of a symmetric positive (semi)definite matrix."""
    w, V = np.linalg.eigh(0.5 * (W + W.T))
    return (V * np.sqrt(np.clip(w, 0.0, None))) @ V.T


def pinv_spd(S: np.ndarray, rtol: float = RANK_RTOL) -> np.ndarray:
    """Pseudo-inverse of a symmetric positive semidefinite matrix (eigenvalue threshold)."""
    w, V = np.linalg.eigh(0.5 * (S + S.T))
    wmax = w[-1] if w.size else 0.0
    keep = w > rtol * wmax if wmax > 0 else np.zeros_like(w, dtype=bool)
    return (V[:, keep] / w[keep]) @ V[:, keep].T


def null_space(A: np.ndarray, rtol: float = RANK_RTOL) -> np.ndarray:
    """Orthonormal basis (columns) of the null space of ``A``."""
    n = A.shape[1]
    if A.shape[0] == 0:
        return np.eye(n)
    _, s, Vt = np.linalg.svd(A, full_matrices=True)
    rank = int(np.sum(s > rtol * s[0])) if s.size and s[0] > 0 else 0
    return Vt[rank:].T.copy()
