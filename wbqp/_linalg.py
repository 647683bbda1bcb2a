"""Small dense linear-algebra helpers shared by the laws, tasks and the cascade."""

from __future__ import annotations

import numpy as np
from scipy.linalg.lapack import dpotrf

#: Relative rank threshold: singular values below ``RANK_RTOL * sigma_max`` count as zero.
#: The closed-form laws and the cascade use the same value, so they agree on ranks.
RANK_RTOL = 1e-9
_TINY = float(np.finfo(float).tiny)


def fro(A: np.ndarray) -> float:
    """Frobenius (or Euclidean) norm, without ``np.linalg.norm``'s per-call overhead."""
    return float(np.sqrt(np.vdot(A, A)))


def relative_violation(Cx: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> np.ndarray:
    """Each row's violation of ``lb <= Cx <= ub``, each side relative to ``1 + |bound|``
    (positive: violated; negative: the relative slack of the nearer side).  The one
    definition behind ``last.max_violation``, ``Hierarchy.violation`` and the checks."""
    return np.maximum((Cx - ub) / (1.0 + np.abs(ub)), (lb - Cx) / (1.0 + np.abs(lb)))


def cutoff(s_max: float, rtol: float, ref: float | None) -> float:
    """Singular values at or below this count as zero.

    ``ref`` is the scale the matrix would have without the projection that may have
    cancelled it (e.g. ``||W^(1/2) J2||`` for ``W^(1/2) J2 N1``): without it, a product
    that is zero up to round-off would be inverted at its own noise level.
    """
    return rtol * max(s_max, ref or 0.0, _TINY)


#: ``(threshold, lam)``: singular values below ``threshold * sigma_max`` are damped.
Damping = tuple[float, float]


def check_damping(damping: object, error: type[Exception]) -> Damping | None:
    """Validate a ``damping = (eps, lam)`` option (``None``: no damping).

    Raises:
        error: not a pair of numbers, or one of them outside ``(0, 1]``.
    """
    if damping is None:
        return None
    try:
        eps, lam = (float(x) for x in damping)  # type: ignore[attr-defined]
    except (TypeError, ValueError):
        raise error(
            f"damping must be a pair (eps, lam) of numbers in (0, 1]; got {damping!r}"
        ) from None
    if not (0 < eps <= 1 and 0 < lam <= 1):
        raise error(f"damping = (eps, lam) must both lie in (0, 1]; got {damping!r}")
    return (eps, lam)


def damped_gain(s: np.ndarray, scale: float, damping: Damping | None) -> np.ndarray:
    """``s * damped_inverse(s)``: 1 above the threshold, ``s^2 / (s^2 + l^2)`` below it."""
    if damping is None:
        return np.ones_like(s)
    return s * damped_inverse(s, scale, damping)


def damped_inverse(s: np.ndarray, s_max: float, damping: Damping | None) -> np.ndarray:
    """``1 / s``, or with ``damping = (eps, lam)`` the damped least-squares inverse
    ``s / (s^2 + l^2)`` below ``eps * s_max``, with ``l^2 = (lam s_max)^2 (1 - (s / (eps
    s_max))^2)``: continuous at the threshold (no damping there), bounded by ``1 / (2 l)``
    and vanishing as ``s -> 0`` (a variable damping in the manner of Maciejewski & Klein)."""
    if damping is None or damping[1] <= 0.0 or damping[0] <= 0.0:
        return 1.0 / s
    eps, lam = float(damping[0]) * s_max, float(damping[1]) * s_max
    out = 1.0 / s
    low = s < eps
    l2 = lam**2 * (1.0 - (s[low] / eps) ** 2)
    out[low] = s[low] / (s[low] ** 2 + l2)
    return out


def pinv(
    A: np.ndarray,
    rtol: float = RANK_RTOL,
    ref: float | None = None,
    damping: Damping | None = None,
) -> np.ndarray:
    """Moore-Penrose pseudo-inverse with a relative singular-value threshold (:func:`cutoff`);
    with ``damping``, a damped least-squares inverse near singularity (:func:`damped_inverse`)."""
    A = np.asarray(A, dtype=float)
    if A.size == 0:
        return np.zeros((A.shape[1], A.shape[0]))
    U, s, Vt = np.linalg.svd(A, full_matrices=False)
    keep = s > cutoff(s[0], rtol, ref)
    inv = damped_inverse(s[keep], max(s[0], ref or 0.0), damping)
    return (Vt[keep].T * inv) @ U[:, keep].T


def sqrtm_spd(W: np.ndarray) -> np.ndarray:
    """Symmetric square root of a symmetric positive (semi)definite matrix."""
    w, V = np.linalg.eigh(0.5 * (W + W.T))
    return (V * np.sqrt(np.clip(w, 0.0, None))) @ V.T


def pinv_spd(
    S: np.ndarray,
    rtol: float = RANK_RTOL,
    ref: float | None = None,
    damping: Damping | None = None,
) -> np.ndarray:
    """Pseudo-inverse of a symmetric positive semidefinite matrix (eigenvalue threshold);
    with ``damping``, eigenvalues near zero are damped (:func:`damped_inverse`)."""
    w, V = np.linalg.eigh(0.5 * (S + S.T))
    wmax = float(w[-1]) if w.size else 0.0
    keep = w > cutoff(wmax, rtol, ref)
    inv = damped_inverse(w[keep], max(wmax, ref or 0.0), damping)
    return (V[:, keep] * inv) @ V[:, keep].T


def weight_factor(
    W: np.ndarray, cache: dict[int, tuple[np.ndarray, np.ndarray, bool]] | None = None
) -> tuple[np.ndarray, bool]:
    """``(L, is_identity)`` with ``W = L L^T``.  With a ``cache``, the factor of the same
    weight array as last time (a task's fixed ``W``; task parameters are read-only) is
    reused."""
    if cache is not None:
        hit = cache.get(id(W))
        if hit is not None and hit[0] is W:
            return hit[1], hit[2]
    n = W.shape[0]
    identity = bool(np.array_equal(W, np.eye(n)))
    if identity:
        L = W
    else:
        # LAPACK directly: numpy's cholesky costs ~10x more on these small matrices.
        L, info = dpotrf(W, lower=1, clean=1)
        if info != 0:
            L = sqrtm_spd(W)
    if cache is not None:
        if len(cache) > 64:
            cache.clear()
        cache[id(W)] = (W, L, identity)  # holding W keeps its id from being reused
    return L, identity
