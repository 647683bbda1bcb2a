"""The paper's closed-form laws as pure functions of matrices (no robot needed).

Notation (conventions page): ``M qdd = u + tau``, actuator torque ``tau_a = u + eta``.
Each task ``i`` asks for ``J_i qdd = a_i`` with ``a_i = Omega_i^-1 (f_i - f_i*) - dJ_i v``.
Every function returns the command ``u`` (add ``eta`` for the actuator torque).

Pseudo-inverses use a relative singular-value threshold ``rtol`` (default
:data:`wbqp._linalg.RANK_RTOL`), relative to the unprojected factor's (Frobenius) norm
for projected products, so that rank-deficient products such as ``J2 N1`` are handled
as the paper's ``(.)^+`` and a product that vanishes up to round-off counts as zero.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.linalg.lapack import dpotrf

from ._linalg import RANK_RTOL, Damping, check_damping, pinv, pinv_spd, sqrtm_spd
from ._params import number_param
from .errors import InvalidStateError, InvalidTaskError

#: Relative tolerance of the symmetry check of ``M`` and the weights.
_SYM_RTOL = 1e-9

#: One argument of a law: ``(name, value, dims, optional)``; ``dims`` names each axis
#: (``"n"`` joints, ``"m1"``/``"m2"``/``"m"`` task rows); axes of the same name must have
#: the same size.  Square arguments named in ``spd`` must be symmetric positive definite.
_Arg = tuple[str, Any, tuple[str, ...], bool]


def _checked(
    args: Sequence[_Arg], rtol: Any, damping: Any, spd: tuple[str, ...] = ("M", "W", "W1")
) -> tuple[list[Any], float, Damping | None]:
    """Validate a law's inputs; return the arrays (as float arrays, ``None`` for an absent
    optional one), ``rtol`` and ``damping``.

    Cheap on valid input (a few microseconds per array): finiteness is probed with one
    dot product (an exact check only if that overflows), symmetry with a Frobenius norm
    (``||A - A^T|| <= 1e-9 ||A||``), definiteness with a Cholesky factorisation.

    Raises:
        InvalidStateError: an array that is not numeric, of the wrong shape (the message
            names the argument that fixed the size it disagrees with), non-finite, or, for
            ``spd``, not symmetric positive definite.
        InvalidTaskError: ``rtol`` not a number in ``(0, 1)``, a bad ``damping``.
    """
    if type(rtol) is not float or not 0.0 < rtol < 1.0:
        rtol = number_param(rtol, "rtol", low=0.0, high=1.0, low_open=True, high_open=True)
    damping = check_damping(damping, InvalidTaskError)
    sizes: dict[str, tuple[int, str]] = {}  # axis name -> (size, argument that fixed it)

    def shape_of(dims: tuple[str, ...]) -> str:
        items = [str(sizes[d][0]) if d in sizes else d for d in dims]
        return f"({items[0]},)" if len(items) == 1 else f"({', '.join(items)})"

    out: list[Any] = []
    for name, value, dims, optional in args:
        if value is None and optional:
            out.append(None)
            continue
        arr = value if isinstance(value, np.ndarray) else np.asarray(value)
        if arr.dtype.kind not in "iuf":
            raise InvalidStateError(
                f"{name} must be an array of floats of shape {shape_of(dims)}; got {value!r:.80}"
            )
        if arr.ndim != len(dims):
            raise InvalidStateError(
                f"{name} has shape {arr.shape}, expected {shape_of(dims)}: {name} must be "
                f"{'a vector' if len(dims) == 1 else 'a matrix'} of floats"
            )
        for d, k in zip(dims, arr.shape, strict=True):
            if d not in sizes:
                sizes[d] = (k, name)
            elif sizes[d][0] != k:
                size, src = sizes[d]
                raise InvalidStateError(
                    f"{name} has shape {arr.shape}, expected {shape_of(dims)}: {d} = {size} "
                    f"is fixed by {src} (the sizes of {name} and {src} disagree)"
                )
        if arr.dtype.kind != "f":
            arr = arr.astype(float)
        sq = float(np.vdot(arr, arr))
        if not math.isfinite(sq) and not np.isfinite(arr).all():
            raise InvalidStateError(
                f"{name} has non-finite entries (nan or inf): {name} must be finite"
            )
        if name in spd and arr.size:
            D = arr - arr.T
            if float(np.vdot(D, D)) > _SYM_RTOL**2 * sq:
                raise InvalidStateError(
                    f"{name} is not symmetric: {name} must be a symmetric positive definite "
                    f"{shape_of(dims)} matrix"
                )
            if dpotrf(arr, lower=1, clean=0)[1] != 0:
                eig_min = float(np.linalg.eigvalsh(0.5 * (arr + arr.T))[0])
                raise InvalidStateError(
                    f"{name} is not positive definite (smallest eigenvalue {eig_min:.3g}): "
                    f"{name} must be a symmetric positive definite {shape_of(dims)} matrix"
                )
        out.append(arr)
    return out, rtol, damping


@dataclass
class DualPriorityProjectors:
    """The matrices of Eq. 8-16.

    Attributes:
        J1_pinv: ``J1^+`` (weighted by ``W1`` when given: ``(W1^(1/2) J1)^+ W1^(1/2)``).
        N1: ``I - J1^+ J1``.
        J2_hat: ``(W^(1/2) J2 N1)^+ W^(1/2)`` (Eq. 12).
        N2_hat: ``I - J2_hat J2`` (Eq. 16).
    """

    J1_pinv: np.ndarray
    N1: np.ndarray
    J2_hat: np.ndarray
    N2_hat: np.ndarray


def dual_priority_projectors(
    J1: np.ndarray,
    J2: np.ndarray,
    W: np.ndarray | None = None,
    *,
    W1: np.ndarray | None = None,
    rtol: float = RANK_RTOL,
    damping: Damping | None = None,
) -> DualPriorityProjectors:
    """``J1^+``, ``N1``, ``J2hat`` (Eq. 12) and ``N2hat`` (Eq. 16).

    With ``damping = (eps, lam)`` the two inverses are damped least-squares inverses near
    singularity (singular values below ``eps sigma_max``; see
    :func:`wbqp._linalg.damped_inverse`): bounded accelerations through a singular
    configuration, at the price of exactness there (``N1`` then is no exact projector).

    Raises:
        InvalidStateError: a non-numeric, non-finite or mis-sized array, or a weight
            that is not symmetric positive definite.
        InvalidTaskError: ``rtol`` or ``damping`` out of range.
    """
    (J1, J2, W, W1), rtol, damping = _checked(
        [
            ("J1", J1, ("m1", "n"), False),
            ("J2", J2, ("m2", "n"), False),
            ("W", W, ("m2", "m2"), True),
            ("W1", W1, ("m1", "m1"), True),
        ],
        rtol,
        damping,
    )
    return _projectors(J1, J2, W, W1, rtol, damping)


def _projectors(
    J1: np.ndarray,
    J2: np.ndarray,
    W: np.ndarray | None,
    W1: np.ndarray | None,
    rtol: float,
    damping: Damping | None,
) -> DualPriorityProjectors:
    """:func:`dual_priority_projectors` on validated inputs."""
    n = J1.shape[1]
    if W1 is None:
        J1p = pinv(J1, rtol, damping=damping)
    else:
        S1 = sqrtm_spd(W1)
        J1p = pinv(S1 @ J1, rtol, damping=damping) @ S1
    N1 = np.eye(n) - J1p @ J1
    S = np.eye(J2.shape[0]) if W is None else sqrtm_spd(W)
    SJ2 = S @ J2
    J2_hat = pinv(SJ2 @ N1, rtol, ref=float(np.linalg.norm(SJ2)), damping=damping) @ S
    N2_hat = np.eye(n) - J2_hat @ J2
    return DualPriorityProjectors(J1p, N1, J2_hat, N2_hat)


def dual_priority_acceleration(
    J1: np.ndarray,
    J2: np.ndarray,
    a1: np.ndarray,
    a2: np.ndarray,
    W: np.ndarray | None = None,
    beta: np.ndarray | None = None,
    *,
    W1: np.ndarray | None = None,
    rtol: float = RANK_RTOL,
    damping: Damping | None = None,
) -> np.ndarray:
    """Eq. 15: ``qdd = N2hat J1^+ a1 + J2hat a2 + N1 N2hat N1 beta``.

    Raises:
        InvalidStateError, InvalidTaskError: as :func:`dual_priority_projectors`.
    """
    (J1, J2, a1, a2, W, beta, W1), rtol, damping = _checked(
        [
            ("J1", J1, ("m1", "n"), False),
            ("J2", J2, ("m2", "n"), False),
            ("a1", a1, ("m1",), False),
            ("a2", a2, ("m2",), False),
            ("W", W, ("m2", "m2"), True),
            ("beta", beta, ("n",), True),
            ("W1", W1, ("m1", "m1"), True),
        ],
        rtol,
        damping,
    )
    return _acceleration(J1, J2, a1, a2, W, beta, W1, rtol, damping)


def _acceleration(
    J1: np.ndarray,
    J2: np.ndarray,
    a1: np.ndarray,
    a2: np.ndarray,
    W: np.ndarray | None,
    beta: np.ndarray | None,
    W1: np.ndarray | None,
    rtol: float,
    damping: Damping | None,
) -> np.ndarray:
    """:func:`dual_priority_acceleration` on validated inputs."""
    P = _projectors(J1, J2, W, W1, rtol, damping)
    qdd = P.N2_hat @ (P.J1_pinv @ a1) + P.J2_hat @ a2
    if beta is not None:
        qdd = qdd + P.N1 @ (P.N2_hat @ (P.N1 @ beta))
    return qdd


def platt_dual_priority(
    M: np.ndarray,
    J1: np.ndarray,
    J2: np.ndarray,
    a1: np.ndarray,
    a2: np.ndarray,
    f1: np.ndarray | None = None,
    f2: np.ndarray | None = None,
    W: np.ndarray | None = None,
    beta: np.ndarray | None = None,
    *,
    W1: np.ndarray | None = None,
    rtol: float = RANK_RTOL,
    damping: Damping | None = None,
) -> np.ndarray:
    """Eq. 18, the dual-priority law with force feedback.

    ``u = M qdd - J1^T f1 - J2^T f2`` with ``qdd`` from Eq. 15.  ``a_i`` already
    contains the measured loads (``a_i = Omega_i^-1 (f_i - f_i*) - dJ_i v``); ``f1``,
    ``f2`` (sized like ``J1``, ``J2`` rows) are those loads, cancelled in joint space.
    ``W`` is the level-2 weight (Eq. 6), ``beta`` the free term.  ``W1`` (not in the
    paper) weights level 1 and only matters when ``J1`` loses row rank.

    Raises:
        InvalidStateError: a non-numeric, non-finite or mis-sized array, or ``M``, ``W``
            or ``W1`` not symmetric positive definite.
        InvalidTaskError: ``rtol`` or ``damping`` out of range.
    """
    (M, J1, J2, a1, a2, f1, f2, W, beta, W1), rtol, damping = _checked(
        [
            ("M", M, ("n", "n"), False),
            ("J1", J1, ("m1", "n"), False),
            ("J2", J2, ("m2", "n"), False),
            ("a1", a1, ("m1",), False),
            ("a2", a2, ("m2",), False),
            ("f1", f1, ("m1",), True),
            ("f2", f2, ("m2",), True),
            ("W", W, ("m2", "m2"), True),
            ("beta", beta, ("n",), True),
            ("W1", W1, ("m1", "m1"), True),
        ],
        rtol,
        damping,
    )
    u = M @ _acceleration(J1, J2, a1, a2, W, beta, W1, rtol, damping)
    if f1 is not None:
        u = u - J1.T @ f1
    if f2 is not None:
        u = u - J2.T @ f2
    return u


def platt_zero_force(
    M: np.ndarray,
    J1: np.ndarray,
    J2: np.ndarray,
    f1_star: np.ndarray,
    f2_star: np.ndarray,
    dJ1v: np.ndarray,
    dJ2v: np.ndarray,
    W: np.ndarray | None = None,
    gamma: np.ndarray | None = None,
    *,
    W1: np.ndarray | None = None,
    rtol: float = RANK_RTOL,
    damping: Damping | None = None,
) -> np.ndarray:
    """Eq. 26, the "zero-force" law (passive inertias, no force sensing).

    ``u = -M N2hat J1^+ (Lambda1^-1 f1* + dJ1 v) - M J2hat (Lambda2^-1 f2* + dJ2 v)
    + M N2hat N1 gamma`` with ``Lambda_i^-1 = J_i M^-1 J_i^T``.

    Raises:
        InvalidStateError, InvalidTaskError: as :func:`platt_dual_priority`.
    """
    (M, J1, J2, f1_star, f2_star, dJ1v, dJ2v, W, gamma, W1), rtol, damping = _checked(
        [
            ("M", M, ("n", "n"), False),
            ("J1", J1, ("m1", "n"), False),
            ("J2", J2, ("m2", "n"), False),
            ("f1_star", f1_star, ("m1",), False),
            ("f2_star", f2_star, ("m2",), False),
            ("dJ1v", dJ1v, ("m1",), False),
            ("dJ2v", dJ2v, ("m2",), False),
            ("W", W, ("m2", "m2"), True),
            ("gamma", gamma, ("n",), True),
            ("W1", W1, ("m1", "m1"), True),
        ],
        rtol,
        damping,
    )
    M_inv = np.linalg.inv(M)
    P = _projectors(J1, J2, W, W1, rtol, damping)
    L1_inv = J1 @ M_inv @ J1.T
    L2_inv = J2 @ M_inv @ J2.T
    qdd = -P.N2_hat @ (P.J1_pinv @ (L1_inv @ f1_star + dJ1v)) - P.J2_hat @ (L2_inv @ f2_star + dJ2v)
    if gamma is not None:
        qdd = qdd + P.N2_hat @ (P.N1 @ gamma)
    return M @ qdd


def sentis_khatib(
    M: np.ndarray,
    J1: np.ndarray,
    J2: np.ndarray,
    a1: np.ndarray,
    a2: np.ndarray,
    beta: np.ndarray | None = None,
    *,
    rtol: float = RANK_RTOL,
    damping: Damping | None = None,
) -> np.ndarray:
    """Eq. 22 as printed: ``u = J1^T Lambda1 a1 + J21^T Lambda21 a2``.

    ``J21 = J2 N_M``, ``N_M = I - M^-1 J1^T Lambda1 J1``, ``Lambda21 = (J21 M^-1 J21^T)^+``
    (a pseudo-inverse where ``J21`` loses rank).

    ``beta`` (not in Eq. 22) adds a joint-space posture acceleration at a third level in
    the same printed pattern, ``N^T Lambda3 beta`` with ``N`` the dynamically consistent
    null-space projector of both tasks and ``Lambda3 = (N M^-1 N^T)^+``; it leaves both
    tasks' accelerations untouched.

    Raises:
        InvalidStateError: a non-numeric, non-finite or mis-sized array, or ``M`` not
            symmetric positive definite.
        InvalidTaskError: ``rtol`` or ``damping`` out of range.
    """
    (M, J1, J2, a1, a2, beta), rtol, damping = _checked(
        [
            ("M", M, ("n", "n"), False),
            ("J1", J1, ("m1", "n"), False),
            ("J2", J2, ("m2", "n"), False),
            ("a1", a1, ("m1",), False),
            ("a2", a2, ("m2",), False),
            ("beta", beta, ("n",), True),
        ],
        rtol,
        damping,
    )
    n = M.shape[0]
    M_inv = np.linalg.inv(M)
    L1 = pinv_spd(J1 @ M_inv @ J1.T, rtol, damping=damping)
    N_M = np.eye(n) - M_inv @ J1.T @ L1 @ J1
    J21 = J2 @ N_M
    L21 = pinv_spd(
        J21 @ M_inv @ J21.T, rtol, ref=float(np.linalg.norm(J2 @ M_inv @ J2.T)), damping=damping
    )
    u = J1.T @ (L1 @ a1) + J21.T @ (L21 @ a2)
    if beta is not None:
        Jp = np.vstack([J1, J2])
        Lp = pinv_spd(Jp @ M_inv @ Jp.T, rtol, damping=damping)
        N = np.eye(n) - M_inv @ Jp.T @ Lp @ Jp
        L3 = pinv_spd(N @ M_inv @ N.T, rtol, ref=float(np.linalg.norm(M_inv)), damping=damping)
        u = u + N.T @ (L3 @ beta)
    return u


def single_priority(
    M: np.ndarray,
    J: np.ndarray,
    f_star: np.ndarray,
    dJv: np.ndarray,
    Bj: np.ndarray | None = None,
    v: np.ndarray | None = None,
    *,
    rtol: float = RANK_RTOL,
    damping: Damping | None = None,
) -> np.ndarray:
    """Eq. 29 with its signs corrected: ``u = -J^T f* - M J^+ dJ v - M N Bj v``.

    ``J`` stacks every task's rows, ``N = I - J^+ J``.  With ``M qdd = u + J^T f_s``
    and ``J`` of full row rank, the closed loop is ``Lambda_s xdd_s + f_s* = f_s``
    (the printed Eq. 29 has ``+`` on all three terms, which makes the springs push
    away from the reference and the damping inject energy).  ``J^+`` uses the
    relative rank threshold ``rtol``, needed because the stacked Jacobian of the
    paper's scenario is rank-deficient.  ``Bj`` (joint damping) acts in the null space.

    Raises:
        InvalidStateError: a non-numeric, non-finite or mis-sized array, ``M`` not
            symmetric positive definite, or ``Bj`` without ``v``.
        InvalidTaskError: ``rtol`` or ``damping`` out of range.
    """
    (M, J, f_star, dJv, Bj, v), rtol, damping = _checked(
        [
            ("M", M, ("n", "n"), False),
            ("J", J, ("m", "n"), False),
            ("f_star", f_star, ("m",), False),
            ("dJv", dJv, ("m",), False),
            ("Bj", Bj, ("n", "n"), True),
            ("v", v, ("n",), True),
        ],
        rtol,
        damping,
    )
    Jp = pinv(J, rtol, damping=damping)
    u = -J.T @ f_star - M @ (Jp @ dJv)
    if Bj is not None:
        if v is None:
            raise InvalidStateError("single_priority: Bj needs the joint velocity v")
        N = np.eye(M.shape[0]) - Jp @ J
        u = u - M @ (N @ (Bj @ v))
    return u


__all__ = [
    "DualPriorityProjectors",
    "dual_priority_acceleration",
    "dual_priority_projectors",
    "platt_dual_priority",
    "platt_zero_force",
    "prioritized",
    "sentis_khatib",
    "single_priority",
]


def prioritized(
    levels: Sequence[tuple[Any, Any] | tuple[Any, Any, Any]],
    beta: np.ndarray | None = None,
    *,
    rtol: float = RANK_RTOL,
    damping: Damping | None = None,
) -> np.ndarray:
    """Eq. 15 generalised by recursion to any number of weighted equality levels.

    Each level is ``(J_k, a_k)`` or ``(J_k, a_k, W_k)`` (``W_k`` SPD, identity by default):
    the level asks for ``J_k x = a_k`` in the norm ``W_k``, strictly below the levels before
    it.  With ``P_0 = I`` and ``x_0 = 0``::

        Jhat_k = (W_k^(1/2) J_k P_(k-1))^+ W_k^(1/2)                    (Eq. 12 for level k)
        x_k    = x_(k-1) + Jhat_k (a_k - J_k x_(k-1))                    (Eq. 15's terms)
        P_k    = P_(k-1) - (J_k P_(k-1))^+ (J_k P_(k-1))                 (N1, then N1 N2hat N1)

    and ``x = x_K + P_K beta``.  For two levels with ``W_1 = I`` this is Eq. 15 exactly
    (``N2hat J1^+ a1 + J2hat a2 + N1 N2hat N1 beta``); ``x`` may be any vector (``qdd``, or
    ``(qdd, f)`` with contact forces).  Pseudo-inverses use ``rtol`` (relative to the larger
    of ``sigma_max`` and ``||W^(1/2) J_k||``) and, with ``damping``, damped inverses.

    Raises:
        InvalidStateError: a level that is not 2 or 3 arrays of matching sizes, non-finite
            entries, or a weight that is not symmetric positive definite.
        InvalidTaskError: ``rtol`` or ``damping`` out of range.
    """
    if isinstance(levels, np.ndarray) or not isinstance(levels, (list, tuple)) or not levels:
        raise InvalidStateError(
            "levels must be a non-empty list of (J, a) or (J, a, W) tuples, highest first"
        )
    checked: list[tuple[np.ndarray, np.ndarray, np.ndarray | None]] = []
    n: int | None = None
    for k, level in enumerate(levels, start=1):
        if not isinstance(level, (list, tuple)) or len(level) not in (2, 3):
            raise InvalidStateError(
                f"levels[{k - 1}] must be a (J, a) or (J, a, W) tuple; got {type(level).__name__}"
            )
        J, a = level[0], level[1]
        W = level[2] if len(level) == 3 else None
        args: list[_Arg] = [
            (f"J{k}", J, (f"m{k}", "n"), False),
            (f"a{k}", a, (f"m{k}",), False),
            (f"W{k}", W, (f"m{k}", f"m{k}"), True),
        ]
        if n is not None:
            args.insert(0, ("x", np.zeros(n), ("n",), False))
        arrays, rtol, damping = _checked(args, rtol, damping, spd=(f"W{k}",))
        if n is not None:
            arrays = arrays[1:]
        Jk, ak, Wk = arrays
        n = Jk.shape[1]
        checked.append((np.asarray(Jk, dtype=float), np.asarray(ak, dtype=float), Wk))
    if n is None:  # (not reached: levels is not empty)
        raise InvalidStateError("levels must not be empty")
    if beta is not None:
        (beta,), rtol, damping = _checked([("beta", beta, ("n",), False)], rtol, damping)
        if np.shape(beta) != (n,):
            raise InvalidStateError(f"beta has shape {np.shape(beta)}, expected ({n},)")
    x = np.zeros(n)
    P = np.eye(n)
    for J, a, W in checked:
        S = np.eye(J.shape[0]) if W is None else sqrtm_spd(W)
        SJ = S @ J
        A = SJ @ P
        ref = float(np.linalg.norm(SJ))
        Jhat = pinv(A, rtol, ref, damping) @ S
        x = x + Jhat @ (a - J @ x)
        # the null space of the weighted rows, with the rank rule of Jhat (the same space as
        # that of J P for an invertible W, but decided the same way as the step)
        P = P - pinv(A, rtol, ref) @ A
    if beta is not None:
        x = x + P @ np.asarray(beta, dtype=float)
    return x
