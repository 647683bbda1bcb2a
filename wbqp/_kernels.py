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
from numba import njit, types

# LAPACK's QR through numba's own bindings (the symbols behind ``np.linalg.qr`` in compiled
# code; unlike ctypes pointers they keep the kernels cacheable): ``geqrf`` and ``orgqr``
_GEQRF = types.ExternalFunction(
    "numba_ez_geqrf",
    types.intc(
        types.char,
        types.intp,
        types.intp,
        types.CPointer(types.float64),
        types.intp,
        types.CPointer(types.float64),
    ),
)
_ORGQR = types.ExternalFunction(
    "numba_ez_xxgqr",
    types.intc(
        types.char,
        types.intp,
        types.intp,
        types.intp,
        types.CPointer(types.float64),
        types.intp,
        types.CPointer(types.float64),
    ),
)
_KIND_D = ord("d")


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
    _jacobi_sweeps(m, n, Wt, V, s)


@njit(cache=True)
def _row_svd_from(
    A: np.ndarray, m: int, n: int, Wt: np.ndarray, V: np.ndarray, s: np.ndarray, V0: np.ndarray
) -> None:
    """:func:`_row_svd` started from the orthogonal ``V0`` (m x m, the last tick's ``V``):
    ``Wt = A^T V0``, then the same rotations until the columns are orthogonal.  Any
    orthogonal start gives the same singular values and spaces (the rotations keep ``V``
    orthogonal); one near the answer needs fewer sweeps."""
    for i in range(n):
        for j in range(m):
            acc = 0.0
            for k in range(m):
                acc += A[k, i] * V0[k, j]
            Wt[i, j] = acc
    for i in range(m):
        for j in range(m):
            V[i, j] = V0[i, j]
    _jacobi_sweeps(m, n, Wt, V, s)


@njit(cache=True)
def _keep_orthonormal(V: np.ndarray, m: int, out: np.ndarray) -> None:
    """``out[:m, :m]`` = ``V``'s columns re-orthonormalised (modified Gram-Schmidt, so that
    rounding does not build up from tick to tick), or the identity when ``V`` is not finite
    or not of full rank: a start for :func:`_row_svd_from`."""
    ok = True
    for j in range(m):
        for i in range(m):
            out[i, j] = V[i, j]
        for k in range(j):
            d = 0.0
            for i in range(m):
                d += out[i, k] * out[i, j]
            for i in range(m):
                out[i, j] -= d * out[i, k]
        nrm = 0.0
        for i in range(m):
            nrm += out[i, j] * out[i, j]
        if not (nrm > 0.25):  # (a column of an orthogonal V has norm 1; NaN fails too)
            ok = False
            break
        nrm = 1.0 / np.sqrt(nrm)
        for i in range(m):
            out[i, j] *= nrm
    if not ok:
        for i in range(m):
            for j in range(m):
                out[i, j] = 1.0 if i == j else 0.0


@njit(cache=True)
def _jacobi_sweeps(m: int, n: int, Wt: np.ndarray, V: np.ndarray, s: np.ndarray) -> None:
    """The rotations of :func:`_row_svd` on ``Wt`` (n x m) and ``V`` (m x m), then ``s``."""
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
def _copy_square(src: np.ndarray, dst: np.ndarray) -> None:
    """``dst[:, :] = src`` as loops: a slice assignment from an array compiles numba's
    shape-mismatch message (string formatting, about 3 s of every cold compile)."""
    for i in range(src.shape[0]):
        for j in range(src.shape[1]):
            dst[i, j] = src[i, j]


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
    Ps: np.ndarray,
    save: bool,
    Vw: np.ndarray,
    warm: bool,
    deps: float = 0.0,
    dlam: float = 0.0,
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
        Ps, save: with ``save``, ``Ps[k]`` receives the projector onto the null space of the
            levels above level ``k`` (``Ps[nlev]``: of every level); shape (nlev+1, n, n).
        Vw, warm: with ``warm``, level ``k``'s Jacobi SVD starts from ``Vw[k]`` (its left
            singular vectors at the last call, orthogonal; the identity at first) and leaves
            this call's there: from tick to tick they barely move, and the rotations
            converge in fewer sweeps (the same singular values and spaces, to rounding).
        deps, dlam: with ``deps > 0``, a level's step along a singular value ``s`` below
            ``deps * scale`` (``scale = max(sigma_max, ||B_k||)``) is damped: ``1 / s`` becomes
            ``s / (s^2 + l^2)``, ``l^2 = (dlam scale)^2 (1 - (s / (deps scale))^2)``, as in
            ``wbqp._linalg.damped_inverse``; the projectors stay undamped.

    Returns the dimension left free after the last level.
    """
    n = B.shape[1]
    for i in range(n):
        x[i] = 0.0
        for j in range(n):
            P[i, j] = 1.0 if i == j else 0.0
    free = n
    nlev = breaks.shape[0] - 1
    for k in range(nlev):
        if save:
            _copy_square(P, Ps[k])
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
        if warm:
            _row_svd_from(A, m, n, Wt, V, s, Vw[k])
            _keep_orthonormal(V, m, Vw[k])
        else:
            _row_svd(A, m, n, Wt, V, s)
        smax = 0.0
        for j in range(m):
            smax = max(smax, s[j])
        tol = rtol * max(smax, ref, 1e-300)
        dscale = max(smax, ref)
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
            step = inv2
            if deps > 0.0 and s[j] < deps * dscale:
                r = s[j] / (deps * dscale)
                step = 1.0 / (s[j] * s[j] + (dlam * dscale) ** 2 * (1.0 - r * r))
            for l in range(n):
                x[l] += Wt[l, j] * vr * step
            for a in range(n):
                wa = Wt[a, j] * inv2
                for b in range(n):
                    P[a, b] -= wa * Wt[b, j]
        free -= rank[k]
    if save:
        _copy_square(P, Ps[nlev])
    return free


# --------------------------------------------------------------------------------------
# The fused tick: task rows, weights, the unconstrained cascade, the constraint check and
# the closed-form law of Eq. 15, on one flat workspace (see wbqp._fused_tick for the layout).
# Every quantity here has a reference implementation in plain numpy (the tasks' ``rows``,
# the constraints' ``inequalities``, ``wbqp.laws``); the tests hold the two to each other.
# --------------------------------------------------------------------------------------

# The workspace: every field of the float buffer ``fb`` and of the integer buffer ``ib``,
# defined here and nowhere else.  ``wbqp._fused_tick.FusedTick`` gives each float field its shape
# and packs the parameters; a kernel reads field ``k`` at ``fb[lay[k]:]`` (``_f1``/``_f2``/
# ``_f3``) and integer array ``k`` at ``ib[ib[k]:]`` (``_i1``/``_i2``).  Sizes: ``nv``/``nq``
# the robot's, ``nf`` frame slots, ``nt`` tasks, ``mm = max(6, task dims)``, ``mt`` task rows
# in all, ``ml`` the largest level, ``nlev`` levels, ``nb`` box rows, ``nr`` hard rows
# (``nv`` torque rows when there are torque limits, then the box rows), ``ma = max(ml, nv)``.

# Float fields (indices into ``lay``, which holds their offsets).
# -- the state, from pinocchio
F_MASS = 0  # nv x nv: the symmetric mass matrix M (from data.M's upper triangle)
F_MASS_CHOL = 1  # nv x nv: the lower Cholesky factor L of M (M = L L^T)
F_ETA = 2  # nv: the nonlinear effects eta (data.nle)
F_FRAME_JAC = 3  # nf x 6 x nv: each frame slot's LOCAL_WORLD_ALIGNED Jacobian
F_FRAME_POSE = 4  # nf x 4 x 4: each frame slot's world pose (homogeneous)
F_FRAME_DRIFT = 5  # nf x 6: each frame slot's drift dJ v (classical acceleration)
F_FRAME_SUPPORT = 6  # nf x nv: 1.0 where velocity column j moves the slot's frame, else 0.0
# -- the tasks' parameters (packed by FusedTick._pack; task t in [t, :dim, :dim])
F_TASK_K = 7  # nt x mm x mm: stiffness K
F_TASK_B = 8  # nt x mm x mm: damping B
F_TASK_OMEGA_INV = 9  # nt x mm x mm: inverse desired inertia Omega^-1 (unused when passive)
F_TASK_WEIGHT_FACTOR = 10  # nt x mm x mm: F with F^T F = W (a fixed, non-identity weight)
F_TASK_TARGET_POS = 11  # nt x 3: a Cartesian task's target position
F_TASK_TARGET_ROT = 12  # nt x 3 x 3: a Cartesian task's target rotation
F_TASK_TARGET_Q = 13  # nt x nq: a joint task's target configuration
# -- the task rows, all tasks stacked in stack order
F_ROWS_J = 14  # mt x nv: the task Jacobians J
F_ROWS_A = 15  # mt: the desired task accelerations a = Omega^-1 (f - f*) - dJ v
F_WEIGHTED_J = 16  # mt x nv: the weighted rows F J (the cascade's B)
F_WEIGHTED_A = 17  # mt: the weighted right-hand sides F a (the cascade's c)
F_ROWS_ERROR = 18  # mt: the task errors x_err (joint tasks with nq != nv: written by Python)
F_ROWS_LOAD = 19  # mt: the measured loads f on the task rows (input; zero without loads)
F_TAU_EXT = 20  # nv: the measured external joint torque tau_ext (input)
# -- the answer
F_QDD = 21  # nv: the solution qdd (unconstrained cascade, then the active set's)
F_LS_PROJECTOR = 22  # nv x nv: lexicographic_ls's running null-space projector P
F_LEVEL_SVD_A = 23  # ml x nv: tick_cascade's B_k P of one level (lexicographic_ls's A)
F_LEVEL_SVD_WT = 24  # nv x ml: Jacobi SVD's rotated columns Wt (tick_cascade; tick_platt)
F_LEVEL_SVD_V = 25  # ml x ml: Jacobi SVD's left vectors V (tick_cascade; tick_platt)
F_LEVEL_SVD_S = 26  # ml: Jacobi SVD's singular values (tick_cascade; tick_platt)
F_TASK_LAMBDA_INV = 27  # mm x mm: J M^-1 J^T of the task being formed (+ d I, passive W)
F_TASK_LINV_JT = 28  # nv x mm: L^-1 J^T of the task being formed (L: F_MASS_CHOL)
F_TASK_TWIST = 29  # max(mm, nv): the task being formed's velocity J v
F_TASK_NET_FORCE = 30  # max(mm, nv): the task being formed's f - f*, f* = B J v + K x_err
F_ROWS_SOLVE = 31  # max(mm, nv): tick_rows' triangular-solve vector (L^-1 J^T, M^-1, R^-1)
F_LEVEL_RESIDUAL = 32  # nlev + 1: each level's ||F_k (J_k qdd - a_k)||, then ||qdd||
F_TAU_MIN = 33  # nv: lower torque limits on every coordinate (-inf where none)
F_TAU_MAX = 34  # nv: upper torque limits on every coordinate (+inf where none)
F_BOX_PARAMS = 35  # nb x 4: per box row (v_max, A, -, dt), (q_min, q_max, A, dt), (a_max, ...)
F_TAU = 36  # nv: the torque tau = M qdd + eta - tau_ext (output)
F_TICK_STATUS = 37  # 4: smallest slack, its row, free dimension, outside flags (1 q, 2 v)
F_PLATT_J1_PINV = 38  # nv x ml: tick_platt's (F1 J1)^+
F_PLATT_J2HAT = 39  # nv x ml: tick_platt's (F2 J2 N1)^+
F_PLATT_N1 = 40  # nv x nv: tick_platt's N1 = I - (F1 J1)^+ (F1 J1)
F_PLATT_N2HAT = 41  # nv x nv: tick_platt's N2hat = I - (F2 J2 N1)^+ (F2 J2)
F_PLATT_J2N1 = 42  # ml x nv: tick_platt's F2 J2 N1
F_SCRATCH_NV_1 = 43  # nv, shared: tick_platt's J1^+ a1 and N1 beta; _level_multipliers' slots
F_SCRATCH_NV_2 = 44  # nv, shared: tick_platt's N2hat N1 beta; the active set's one hard row
F_PASSIVE_W_CHOL = 45  # mm x mm: R with J M^-1 J^T + d I = R R^T (passive weight, F = R^-1)
F_ORIENTATION_ERROR = 46  # 12: R R_ref^T (3 x 3, the first 9) and its log3 (the last 3)
F_HARD_LB = 47  # nr: lower bounds of the hard rows on qdd (torque rows, then box rows)
F_HARD_UB = 48  # nr: upper bounds of the hard rows on qdd
F_HARD_CX = 49  # nr: C qdd of the hard rows at the kernel's last answer
F_NULL_PROJECTORS = 50  # (nlev + 1) x nv x nv: projectors onto the null space above level k
F_ACTIVE_B = 51  # (nv + mt) x nv: the active set's rows (active hard rows on top of F J)
F_ACTIVE_C = 52  # nv + mt: their right-hand sides (the active rows' bounds, then F a)
F_MULT_GRADIENT = 53  # nv: _level_multipliers' level gradient g (then its multipliers u)
F_MULT_PROJ_GRADIENT = 54  # nv: _level_multipliers' -Q g
F_MULT_PROJ_ROWS = 55  # nv x nv: _level_multipliers' rows Q C_j of the reaching active rows
F_MULT_SVD_WT = 56  # nv x nv: _level_multipliers' Jacobi SVD rotated columns Wt
F_MULT_SVD_V = 57  # nv x nv: _level_multipliers' Jacobi SVD left vectors V
F_MULT_SVD_S = 58  # nv: _level_multipliers' Jacobi SVD singular values
F_ACTIVE_MULTIPLIERS = 59  # nv: the multipliers w of the active rows (one level's)
F_ACTIVE_SVD_A = 60  # ma x nv: tick_active_set's B_k P of one level (lexicographic_ls's A)
F_ACTIVE_SVD_WT = 61  # nv x ma: tick_active_set's Jacobi SVD rotated columns Wt
F_ACTIVE_SVD_V = 62  # ma x ma: tick_active_set's Jacobi SVD left vectors V
F_ACTIVE_SVD_S = 63  # ma: tick_active_set's Jacobi SVD singular values
F_LEVEL_SVD_V_WARM = 64  # nlev x ml x ml: each level's last V, tick_cascade's Jacobi start
N_FLOAT_FIELDS = 65

# Integer header of ``ib`` (sizes and flags, set by FusedTick; the last three by the kernels).
I_NV = 0  # nv
I_NQ = 1  # nq
I_N_FRAMES = 2  # nf: frame slots (the tasks' and contacts' frames, then the centre of mass)
I_N_TASKS = 3  # nt: tasks
I_MAX_TASK_DIM = 4  # mm = max(6, task dims)
I_N_LEVELS = 5  # nlev: priority levels
I_N_TASK_ROWS = 6  # mt: task rows of all levels
I_HAS_TORQUE = 7  # 1 when torque limits give the first nv hard rows, else 0
I_N_BOX = 8  # nb: box rows (velocity, position and acceleration limits on single qdd)
I_Q_IS_V = 9  # 1 when nq == nv (written by FusedTick; no kernel reads it)
I_MAX_LEVEL_DIM = 10  # ml: rows of the largest level
I_N_ACTIVE = 11  # the active set's working-set size (kept from tick to tick)
I_ACTIVE_SET_SOLVES = 12  # working sets the last tick_active_set solved
I_N_KERNEL_FRAMES = 13  # the first frame slots, whose Jacobians tick_rows forms from data.J
I_DRIFT_FROM_DJ = 14  # 1: tick_rows forms those slots' drifts from data.dJ (else they are given)
# offsets (in ib) of the integer arrays
I_TASK_TABLE = 16  # nt x TASK_COLS: the task table (columns T_*)
I_LEVEL_BREAKS = 17  # nlev + 1: level k owns task rows breaks[k]:breaks[k+1]
I_LEVEL_RANK = 18  # nlev: each level's rank in the unconstrained cascade
I_LEVEL_FREEDOM = 19  # nlev: the dimension the levels above leave to each level
I_LEVEL_IDENTITY = 20  # nlev: 1 when the level is one joint task with W = I on all nv
I_BOX_ROWS = 21  # nb x 3: per box row (BOX_* kind, velocity index, configuration index)
I_ACTIVE_ROWS = 22  # nv: the working set's hard-row indices
I_ACTIVE_SIDES = 23  # nv: their sides (+1 upper bound, -1 lower bound)
I_ACTIVE_BREAKS = 24  # nlev + 2: the active set's level breaks (the active rows first)
I_ACTIVE_RANK = 25  # nlev + 1: the active set's rank per level
I_ACTIVE_FREEDOM = 26  # nlev + 1: the active set's freedom per level
I_ACTIVE_IDENTITY = 27  # nlev + 1: I_LEVEL_IDENTITY shifted by the active rows' level
N_INT_HEADER = 32
# Columns of the task table (one row per task).
T_KIND = 0  # KIND_CARTESIAN, KIND_JOINT or KIND_GIVEN
T_FRAME_SLOT = 1  # a Cartesian task's frame slot (the centre of mass: the last slot)
T_FIRST_AXIS = 2  # a Cartesian task's first row of the 6-row frame Jacobian (0, or 3)
T_DIM = 3  # the task's rows
T_PASSIVE_INERTIA = 4  # 1 when Omega is the robot's own (Omega^-1 formed every tick)
T_WEIGHT_KIND = 5  # W_IDENTITY, W_FIXED (F_TASK_WEIGHT_FACTOR) or W_PASSIVE
T_FIRST_ROW = 6  # the task's first row in the stacked task rows
T_ERROR_GIVEN = 7  # 1: a joint task's error comes from Python (pin.difference, nq != nv)
T_FIRST_COLUMN = 8  # a joint task's first velocity coordinate (n_base on a floating base)
TASK_COLS = 9
KIND_CARTESIAN, KIND_JOINT = 0, 1
#: A task whose rows Python wrote into F_ROWS_J/F_ROWS_A/F_WEIGHTED_J/F_WEIGHTED_A before the
#: call (its own ``rows()``: a task type without a kernel spec); tick_rows leaves them.
KIND_GIVEN = 2
W_IDENTITY, W_FIXED, W_PASSIVE = 0, 1, 2
BOX_VELOCITY, BOX_POSITION, BOX_ACCELERATION = 0, 1, 2

#: Relative damping of the passive weight (the same as wbqp.tasks.base.PASSIVE_W_DAMPING).
_PASSIVE_D = 1e-9
_NO_BOUND = 1e300


@njit(cache=True)
def _f1(fb, lay, k, n):  # type: ignore[no-untyped-def]
    o = lay[k]
    return fb[o : o + n]


@njit(cache=True)
def _f2(fb, lay, k, r, c):  # type: ignore[no-untyped-def]
    o = lay[k]
    return fb[o : o + r * c].reshape((r, c))


@njit(cache=True)
def _f3(fb, lay, k, a, r, c):  # type: ignore[no-untyped-def]
    o = lay[k]
    return fb[o : o + a * r * c].reshape((a, r, c))


@njit(cache=True)
def _i2(ib, k, r, c):  # type: ignore[no-untyped-def]
    o = ib[k]
    return ib[o : o + r * c].reshape((r, c))


@njit(cache=True)
def _i1(ib, k, n):  # type: ignore[no-untyped-def]
    o = ib[k]
    return ib[o : o + n]


@njit(cache=True)
def cholesky(A: np.ndarray, n: int, L: np.ndarray) -> bool:
    """``A = L L^T`` (lower ``L``) of the leading ``n x n`` block; ``False`` if not PD."""
    for j in range(n):
        d = A[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        if not d > 0.0:
            return False
        d = np.sqrt(d)
        L[j, j] = d
        for i in range(j + 1, n):
            acc = A[i, j]
            for k in range(j):
                acc -= L[i, k] * L[j, k]
            L[i, j] = acc / d
        for i in range(j):
            L[i, j] = 0.0
    return True


@njit(cache=True)
def _lsolve(L: np.ndarray, n: int, b: np.ndarray) -> None:
    """``b <- L^-1 b`` (forward substitution)."""
    for i in range(n):
        acc = b[i]
        for k in range(i):
            acc -= L[i, k] * b[k]
        b[i] = acc / L[i, i]


@njit(cache=True)
def _ltsolve(L: np.ndarray, n: int, b: np.ndarray) -> None:
    """``b <- L^-T b`` (back substitution)."""
    for i in range(n - 1, -1, -1):
        acc = b[i]
        for k in range(i + 1, n):
            acc -= L[k, i] * b[k]
        b[i] = acc / L[i, i]


@njit(cache=True)
def log3(R: np.ndarray, out: np.ndarray) -> None:
    """``out = log3(R)``, the rotation vector of ``R`` (as ``pin.log3``), robust near 0 and pi."""
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    cos_t = min(1.0, max(-1.0, 0.5 * (tr - 1.0)))
    theta = np.arccos(cos_t)
    ax = R[2, 1] - R[1, 2]
    ay = R[0, 2] - R[2, 0]
    az = R[1, 0] - R[0, 1]
    if theta < 1e-4:
        f = 0.5 + theta * theta / 12.0  # theta / (2 sin theta)
        out[0], out[1], out[2] = f * ax, f * ay, f * az
        return
    if np.pi - theta > 1e-3:
        f = theta / (2.0 * np.sin(theta))
        out[0], out[1], out[2] = f * ax, f * ay, f * az
        return
    # near pi: the axis from the symmetric part, R + R^T = 2 cos I + 2 (1 - cos) n n^T
    s = 1.0 - cos_t
    d0 = max(0.0, (R[0, 0] - cos_t) / s)
    d1 = max(0.0, (R[1, 1] - cos_t) / s)
    d2 = max(0.0, (R[2, 2] - cos_t) / s)
    if d0 >= d1 and d0 >= d2:
        n0 = np.sqrt(d0)
        n1 = (R[0, 1] + R[1, 0]) / (2.0 * s * n0)
        n2 = (R[0, 2] + R[2, 0]) / (2.0 * s * n0)
        sgn = ax
        lead = n0
    elif d1 >= d2:
        n1 = np.sqrt(d1)
        n0 = (R[0, 1] + R[1, 0]) / (2.0 * s * n1)
        n2 = (R[1, 2] + R[2, 1]) / (2.0 * s * n1)
        sgn = ay
        lead = n1
    else:
        n2 = np.sqrt(d2)
        n0 = (R[0, 2] + R[2, 0]) / (2.0 * s * n2)
        n1 = (R[1, 2] + R[2, 1]) / (2.0 * s * n2)
        sgn = az
        lead = n2
    # the antisymmetric part is 2 sin(theta) n: it fixes the sign of the axis
    if sgn * lead < 0.0:
        n0, n1, n2 = -n0, -n1, -n2
    nn = np.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
    out[0], out[1], out[2] = theta * n0 / nn, theta * n1 / nn, theta * n2 / nn


@njit(cache=True)
def _upper_acc(D: float, v: float, dt: float, A: float) -> float:
    """Largest acceleration over ``dt`` that keeps the joint stoppable before its limit.

    ``D`` is the distance to the limit, ``A`` the deceleration the joint can count on.
    The step is predicted as a semi-implicit Euler step (``v1 = v + dt a``,
    ``q1 = q + dt v1``: the integrator of ``wbqp.sim`` and of most simulators), for which
    the bound is exact: the joint never passes its limit.  Under exact continuous-time
    integration of a held acceleration the joint can pass it by about ``A dt^2 / 2``; with
    the torque held (substeps) 0.4 ``A dt^2`` at moderate speeds, and more for fast motions
    of strongly coupled joints (docs/reference/joint_position_limits.md gives the measured
    figures); a ``margin`` covers that.  We require ``q1 <= q_max``, i.e.
    ``v1 <= D / dt``, and that the joint can still brake at ``A`` from the next state:
    ``v1^2 <= 2 A (q_max - q1)``, i.e. ``v1 <= -A dt + sqrt(A^2 dt^2 + 2 A D)``.  A joint
    already past its limit (``D < 0``) is brought back:
    ``v1 <= -min(sqrt(2 A |D|), |D| / dt)``, the speed from which braking at ``A`` covers
    the overshoot.  The required deceleration never exceeds ``A`` (the bound is at least
    ``-A``), so a joint that cannot stop in time is asked to brake at ``A``.
    """
    if D >= 0.0:
        v1 = min(D / dt, -A * dt + np.sqrt((A * dt) ** 2 + 2.0 * A * D))
    else:  # past the limit: come back from it
        v1 = -min(np.sqrt(-2.0 * A * D), -D / dt)
    return max((v1 - v) / dt, -A)


@njit(cache=True)
def _velocity_bounds(v: float, v_max: float, A: float, dt: float) -> tuple[float, float]:
    """``(lb, ub)`` on a joint's ``qdd`` that keep ``|v + dt qdd| <= v_max`` after one
    period, never asking more than ``A`` of braking of a joint already beyond ``v_max``."""
    return min((-v_max - v) / dt, A), max((v_max - v) / dt, -A)


@njit(cache=True)
def velocity_limit_bounds(v, v_max, A, dt, lb, ub) -> None:  # type: ignore[no-untyped-def]
    """``JointVelocityLimits``' rows on the numpy path: ``lb, ub`` on ``qdd`` of each joint
    (:func:`_velocity_bounds`, as the fused tick's)."""
    for i in range(v.shape[0]):
        lb[i], ub[i] = _velocity_bounds(v[i], v_max[i], A[i], dt)


@njit(cache=True)
def position_limit_bounds(q, v, q_min, q_max, A, dt, lb, ub) -> None:  # type: ignore[no-untyped-def]
    """``JointPositionLimits``' rows on the numpy path: ``lb, ub`` on ``qdd`` of each joint
    (:func:`_upper_acc` for both sides)."""
    for i in range(q.shape[0]):
        ub[i] = _upper_acc(q_max[i] - q[i], v[i], dt, A[i])
        lb[i] = -_upper_acc(q[i] - q_min[i], -v[i], dt, A[i])


@njit(cache=True)
def _frame_drift(Jj, dJj, v, fmask, f, px, py, pz, fD, nv):  # type: ignore[no-untyped-def]
    """Frame slot ``f``'s world-aligned classical drift at point ``p`` (see
    :func:`tick_rows`) from ``data.J`` and ``data.dJ`` over its supporting columns."""
    vo0 = vo1 = vo2 = w0 = w1 = w2 = 0.0
    ao0 = ao1 = ao2 = al0 = al1 = al2 = 0.0
    for j in range(nv):
        if fmask[f, j] == 0.0:
            continue
        vj = v[j]
        vo0 += Jj[0, j] * vj
        vo1 += Jj[1, j] * vj
        vo2 += Jj[2, j] * vj
        w0 += Jj[3, j] * vj
        w1 += Jj[4, j] * vj
        w2 += Jj[5, j] * vj
        ao0 += dJj[0, j] * vj
        ao1 += dJj[1, j] * vj
        ao2 += dJj[2, j] * vj
        al0 += dJj[3, j] * vj
        al1 += dJj[4, j] * vj
        al2 += dJj[5, j] * vj
    # p' = v_O + w x p
    pd0 = vo0 + w1 * pz - w2 * py
    pd1 = vo1 + w2 * px - w0 * pz
    pd2 = vo2 + w0 * py - w1 * px
    fD[f, 0] = ao0 + al1 * pz - al2 * py + w1 * pd2 - w2 * pd1
    fD[f, 1] = ao1 + al2 * px - al0 * pz + w2 * pd0 - w0 * pd2
    fD[f, 2] = ao2 + al0 * py - al1 * px + w0 * pd1 - w1 * pd0
    fD[f, 3] = al0
    fD[f, 4] = al1
    fD[f, 5] = al2


@njit(cache=True)
def tick_rows(fb, lay, ib, q, v, Jj, dJj, Mu, nle) -> int:  # type: ignore[no-untyped-def]
    """Every task's rows ``J``, ``a``, weighted rows ``F J``, ``F a`` and errors.

    Inputs: pinocchio's ``data.M`` (upper triangle, ``Mu``), ``data.nle``, and ``data.J``
    (``Jj``: world frame, joint columns ``[v_O; w]``), from which each frame's
    world-aligned Jacobian is formed, ``J_lin = v_O + w x p`` on the frame's supporting
    joints; in the workspace: frame poses, drifts and masks, task parameters, measured
    loads.  Writes the symmetric ``M`` and ``eta`` to the workspace.

    With ``ib[I_DRIFT_FROM_DJ]`` set, ``dJj`` is ``data.dJ`` (the time derivative of
    ``data.J``, ``pin.computeJointJacobiansTimeVariation``) and each of those frames'
    drifts (classical accelerations at ``qdd = 0``, world-aligned) is formed here too, by
    differentiating ``J_lin v = v_O + w x p`` with ``p' = v_O + w x p``:
    ``[a_O + alpha x p + w x p'; alpha]`` with ``a_O, alpha = dJj v`` and
    ``v_O, w = Jj v``, both over the frame's supporting joints; else ``dJj`` is unused.

    Returns 0, or 2 for a mass matrix that is not positive definite, 3 for non-finite rows.
    """
    nv, nq, nf, nt, mm = ib[I_NV], ib[I_NQ], ib[I_N_FRAMES], ib[I_N_TASKS], ib[I_MAX_TASK_DIM]
    mt = ib[I_N_TASK_ROWS]
    M = _f2(fb, lay, F_MASS, nv, nv)
    eta = _f1(fb, lay, F_ETA, nv)
    for i in range(nv):
        eta[i] = nle[i]
        for j in range(i, nv):
            M[i, j] = Mu[i, j]
            M[j, i] = Mu[i, j]
    Lm = _f2(fb, lay, F_MASS_CHOL, nv, nv)
    if not cholesky(M, nv, Lm):
        return 2
    Jf = _f3(fb, lay, F_FRAME_JAC, nf, 6, nv)
    fH = _f3(fb, lay, F_FRAME_POSE, nf, 4, 4)
    fD = _f2(fb, lay, F_FRAME_DRIFT, nf, 6)
    fmask = _f2(fb, lay, F_FRAME_SUPPORT, nf, nv)
    drift_here = ib[I_DRIFT_FROM_DJ] == 1
    for f in range(ib[I_N_KERNEL_FRAMES]):
        px, py, pz = fH[f, 0, 3], fH[f, 1, 3], fH[f, 2, 3]
        if drift_here:
            _frame_drift(Jj, dJj, v, fmask, f, px, py, pz, fD, nv)
        for j in range(nv):
            if fmask[f, j] == 0.0:
                for r in range(6):
                    Jf[f, r, j] = 0.0
                continue
            wx, wy, wz = Jj[3, j], Jj[4, j], Jj[5, j]
            Jf[f, 0, j] = Jj[0, j] + wy * pz - wz * py
            Jf[f, 1, j] = Jj[1, j] + wz * px - wx * pz
            Jf[f, 2, j] = Jj[2, j] + wx * py - wy * px
            Jf[f, 3, j] = wx
            Jf[f, 4, j] = wy
            Jf[f, 5, j] = wz
    T = _i2(ib, I_TASK_TABLE, nt, TASK_COLS)
    Kt = _f3(fb, lay, F_TASK_K, nt, mm, mm)
    Bt = _f3(fb, lay, F_TASK_B, nt, mm, mm)
    Oi = _f3(fb, lay, F_TASK_OMEGA_INV, nt, mm, mm)
    Fw = _f3(fb, lay, F_TASK_WEIGHT_FACTOR, nt, mm, mm)
    tp = _f2(fb, lay, F_TASK_TARGET_POS, nt, 3)
    tR = _f3(fb, lay, F_TASK_TARGET_ROT, nt, 3, 3)
    qref = _f2(fb, lay, F_TASK_TARGET_Q, nt, nq)
    J = _f2(fb, lay, F_ROWS_J, mt, nv)
    a = _f1(fb, lay, F_ROWS_A, mt)
    Bw = _f2(fb, lay, F_WEIGHTED_J, mt, nv)
    cw = _f1(fb, lay, F_WEIGHTED_A, mt)
    err = _f1(fb, lay, F_ROWS_ERROR, mt)
    force = _f1(fb, lay, F_ROWS_LOAD, mt)
    S = _f2(fb, lay, F_TASK_LAMBDA_INV, mm, mm)
    X = _f2(fb, lay, F_TASK_LINV_JT, nv, mm)
    t1 = _f1(fb, lay, F_TASK_TWIST, max(mm, nv))
    t2 = _f1(fb, lay, F_TASK_NET_FORCE, max(mm, nv))
    t3 = _f1(fb, lay, F_ROWS_SOLVE, max(mm, nv))
    small = _f1(fb, lay, F_ORIENTATION_ERROR, 12)
    Re = small[:9].reshape((3, 3))
    rv = small[9:12]
    Rf = _f2(fb, lay, F_PASSIVE_W_CHOL, mm, mm)
    for t in range(nt):
        kind, slot, sel0, m = T[t, T_KIND], T[t, T_FRAME_SLOT], T[t, T_FIRST_AXIS], T[t, T_DIM]
        pinert, wkind, r0 = T[t, T_PASSIVE_INERTIA], T[t, T_WEIGHT_KIND], T[t, T_FIRST_ROW]
        if kind == KIND_GIVEN:
            continue
        if kind == KIND_CARTESIAN:
            for i in range(m):
                for j in range(nv):
                    J[r0 + i, j] = Jf[slot, sel0 + i, j]
            for i in range(m):  # twist
                acc = 0.0
                for j in range(nv):
                    acc += J[r0 + i, j] * v[j]
                t1[i] = acc
            off = 0
            if sel0 == 0:  # position rows
                for i in range(3):
                    err[r0 + i] = fH[slot, i, 3] - tp[t, i]
                off = 3
            if m == 6 or sel0 == 3:  # orientation rows: log3(R R_ref^T)
                for i in range(3):
                    for j in range(3):
                        acc = 0.0
                        for k in range(3):
                            acc += fH[slot, i, k] * tR[t, j, k]
                        Re[i, j] = acc
                log3(Re, rv)
                for i in range(3):
                    err[r0 + off + i] = rv[i]
        else:
            c0 = T[t, T_FIRST_COLUMN]
            for i in range(m):
                for j in range(nv):
                    J[r0 + i, j] = 1.0 if j == c0 + i else 0.0
                t1[i] = v[c0 + i]
            if T[t, T_ERROR_GIVEN] == 0:
                for i in range(m):
                    err[r0 + i] = q[i] - qref[t, i]
        # f_star = B xd + K x_err, then g = f - f_star (t2)
        for i in range(m):
            acc = force[r0 + i]
            for j in range(m):
                acc -= Bt[t, i, j] * t1[j] + Kt[t, i, j] * err[r0 + j]
            t2[i] = acc
        need_s = kind == KIND_CARTESIAN and (pinert == 1 or wkind == W_PASSIVE)
        if need_s:  # S = J M^-1 J^T = X^T X with X = Lm^-1 J^T
            for i in range(m):
                for j in range(nv):
                    t3[j] = J[r0 + i, j]
                _lsolve(Lm, nv, t3)
                for j in range(nv):
                    X[j, i] = t3[j]
            for i in range(m):
                for k in range(i + 1):
                    acc = 0.0
                    for j in range(nv):
                        acc += X[j, i] * X[j, k]
                    S[i, k] = acc
                    S[k, i] = acc
        # a = Omega^-1 (f - f_star) - drift
        if pinert == 1 and kind == KIND_JOINT:  # (M^-1)[sel, sel] (f - f_star)
            c0 = T[t, T_FIRST_COLUMN]
            for i in range(nv):
                t3[i] = 0.0
            for i in range(m):
                t3[c0 + i] = t2[i]
            _lsolve(Lm, nv, t3)
            _ltsolve(Lm, nv, t3)
            for i in range(m):
                a[r0 + i] = t3[c0 + i]
        else:
            for i in range(m):
                acc = 0.0
                for j in range(m):
                    acc += (S[i, j] if pinert == 1 else Oi[t, i, j]) * t2[j]
                a[r0 + i] = acc
        if kind == KIND_CARTESIAN:
            for i in range(m):
                a[r0 + i] -= fD[slot, sel0 + i]
        # weighted rows: F J and F a, with F^T F = W
        if wkind == W_IDENTITY:
            for i in range(m):
                for j in range(nv):
                    Bw[r0 + i, j] = J[r0 + i, j]
                cw[r0 + i] = a[r0 + i]
        elif wkind == W_FIXED:
            for i in range(m):
                for j in range(nv):
                    acc = 0.0
                    for k in range(m):
                        acc += Fw[t, i, k] * J[r0 + k, j]
                    Bw[r0 + i, j] = acc
                acc = 0.0
                for k in range(m):
                    acc += Fw[t, i, k] * a[r0 + k]
                cw[r0 + i] = acc
        else:
            # W = (S + d I)^-1 = R^-T R^-1 with S + d I = R R^T, so F = R^-1
            tr = 0.0
            for i in range(m):
                tr += S[i, i]
            d = _PASSIVE_D * max(tr, 1e-290)  # as weight_matrix: 1/d stays finite
            for i in range(m):
                S[i, i] += d
            if not cholesky(S, m, Rf):
                return 3
            for j in range(nv):
                for i in range(m):
                    t3[i] = J[r0 + i, j]
                _lsolve(Rf, m, t3)
                for i in range(m):
                    Bw[r0 + i, j] = t3[i]
            for i in range(m):
                t3[i] = a[r0 + i]
            _lsolve(Rf, m, t3)
            for i in range(m):
                cw[r0 + i] = t3[i]
    for i in range(mt):
        if not np.isfinite(cw[i]):
            return 3
    return 0


@njit(cache=True)
def _bounds(fb, lay, ib, q, v) -> None:  # type: ignore[no-untyped-def]
    """The hard rows' bounds on ``qdd`` (``F_HARD_LB``, ``F_HARD_UB``): torque rows
    ``M qdd`` first, then the box rows ``qdd[iv]`` (velocity, position-viability and
    acceleration limits), each with the formula of its constraint class; missing sides are
    +-1e300.  ``out[3]`` flags
    states outside the limits (1: a position, 2: a velocity; summed)."""
    nv, nb = ib[I_NV], ib[I_N_BOX]
    eta = _f1(fb, lay, F_ETA, nv)
    text = _f1(fb, lay, F_TAU_EXT, nv)
    nt = nv if ib[I_HAS_TORQUE] else 0
    LB = _f1(fb, lay, F_HARD_LB, nt + nb)
    UB = _f1(fb, lay, F_HARD_UB, nt + nb)
    if nt:
        tmin = _f1(fb, lay, F_TAU_MIN, nv)
        tmax = _f1(fb, lay, F_TAU_MAX, nv)
        for i in range(nv):
            off = text[i] - eta[i]
            UB[i] = min(_NO_BOUND, max(-_NO_BOUND, tmax[i] + off))
            LB[i] = min(_NO_BOUND, max(-_NO_BOUND, tmin[i] + off))
    outside = 0
    if nb:
        bi = _i2(ib, I_BOX_ROWS, nb, 3)
        bf = _f2(fb, lay, F_BOX_PARAMS, nb, 4)
        for r in range(nb):
            kind, iv, iq = bi[r, 0], bi[r, 1], bi[r, 2]
            if kind == BOX_VELOCITY:
                vmax, A, dt = bf[r, 0], bf[r, 1], bf[r, 3]
                lb, ub = _velocity_bounds(v[iv], vmax, A, dt)
                if abs(v[iv]) > vmax:
                    outside |= 2
            elif kind == BOX_POSITION:
                qmin, qmax, A, dt = bf[r, 0], bf[r, 1], bf[r, 2], bf[r, 3]
                ub = _upper_acc(qmax - q[iq], v[iv], dt, A)
                lb = -_upper_acc(q[iq] - qmin, -v[iv], dt, A)
                if q[iq] > qmax or q[iq] < qmin:
                    outside |= 1
            else:
                lb = -bf[r, 0]
                ub = bf[r, 0]
            LB[nt + r] = min(_NO_BOUND, max(-_NO_BOUND, lb))
            UB[nt + r] = min(_NO_BOUND, max(-_NO_BOUND, ub))
    # out[3]: 1 if a joint is past a position limit, + 2 if one is faster than its v_max
    _f1(fb, lay, F_TICK_STATUS, 4)[3] = outside


@njit(cache=True)
def _row_values(fb, lay, ib, x, out) -> None:  # type: ignore[no-untyped-def]
    """``out = C x`` for every hard row (torque rows ``M x``, box rows ``x[iv]``)."""
    nv, nb = ib[I_NV], ib[I_N_BOX]
    M = _f2(fb, lay, F_MASS, nv, nv)
    nt = nv if ib[I_HAS_TORQUE] else 0
    for i in range(nt):
        acc = 0.0
        for j in range(nv):
            acc += M[i, j] * x[j]
        out[i] = acc
    if nb:
        bi = _i2(ib, I_BOX_ROWS, nb, 3)
        for r in range(nb):
            out[nt + r] = x[bi[r, 1]]


@njit(cache=True)
def hard_rows_into(fb, lay, ib, C) -> int:  # type: ignore[no-untyped-def]
    """``C[:nr]`` = the tick's hard rows over ``qdd`` (the torque rows, then the box rows: the
    rows ``F_HARD_LB <= C qdd <= F_HARD_UB`` bound), for the exact active set.  Returns ``nr``."""
    nv = ib[I_NV]
    nr = (nv if ib[I_HAS_TORQUE] else 0) + ib[I_N_BOX]
    for j in range(nr):
        _row_into(fb, lay, ib, j, C[j])
    return nr


@njit(cache=True)
def finish_tick(fb, lay, ib, q, v, x) -> None:  # type: ignore[no-untyped-def]
    """``F_QDD = x`` (an answer found outside the fused tick, e.g. by the exact active set),
    then its torque, the hard rows' values and smallest slack, and the levels' residuals."""
    qdd = _f1(fb, lay, F_QDD, ib[I_NV])
    for i in range(qdd.shape[0]):
        qdd[i] = x[i]
    _torque_and_slack(fb, lay, ib, q, v)
    _residuals(fb, lay, ib)


@njit(cache=True)
def _row_into(fb, lay, ib, j, out) -> None:  # type: ignore[no-untyped-def]
    """``out`` = hard row ``j`` (a row of ``M``, or a unit vector)."""
    nv = ib[I_NV]
    nt = nv if ib[I_HAS_TORQUE] else 0
    if j < nt:
        M = _f2(fb, lay, F_MASS, nv, nv)
        for i in range(nv):
            out[i] = M[j, i]
    else:
        bi = _i2(ib, I_BOX_ROWS, ib[I_N_BOX], 3)
        for i in range(nv):
            out[i] = 0.0
        out[bi[j - nt, 1]] = 1.0


@njit(cache=True)
def _torque_and_slack(fb, lay, ib, q, v) -> None:  # type: ignore[no-untyped-def]
    """``tau = M qdd + eta - tau_ext``, the hard rows' bounds and their smallest relative slack.

    Writes ``out[0]`` = the smallest slack (``+inf`` with no rows; the relative violation
    of ``CascadeQP`` with the sign flipped) and ``out[1]`` = that row's index (torque rows
    first, then the box rows in their order).
    """
    nv, nb = ib[I_NV], ib[I_N_BOX]
    M = _f2(fb, lay, F_MASS, nv, nv)
    eta = _f1(fb, lay, F_ETA, nv)
    text = _f1(fb, lay, F_TAU_EXT, nv)
    x = _f1(fb, lay, F_QDD, nv)
    tau = _f1(fb, lay, F_TAU, nv)
    out = _f1(fb, lay, F_TICK_STATUS, 4)
    for i in range(nv):
        acc = 0.0
        for j in range(nv):
            acc += M[i, j] * x[j]
        tau[i] = acc + eta[i] - text[i]
    nr = (nv if ib[I_HAS_TORQUE] else 0) + nb
    _bounds(fb, lay, ib, q, v)
    LB = _f1(fb, lay, F_HARD_LB, nr)
    UB = _f1(fb, lay, F_HARD_UB, nr)
    Cx = _f1(fb, lay, F_HARD_CX, nr)
    _row_values(fb, lay, ib, x, Cx)
    best = np.inf
    where = -1.0
    for i in range(nr):
        sl = min((UB[i] - Cx[i]) / (1.0 + abs(UB[i])), (Cx[i] - LB[i]) / (1.0 + abs(LB[i])))
        if sl < best:
            best = sl
            where = i
    out[0] = best
    out[1] = where


@njit(cache=True)
def _residuals(fb, lay, ib) -> None:  # type: ignore[no-untyped-def]
    """``F_LEVEL_RESIDUAL``: each level's ``||F_k (J_k x - a_k)||`` at ``x = F_QDD``, then
    ``||x||``."""
    nv, nlev, mt = ib[I_NV], ib[I_N_LEVELS], ib[I_N_TASK_ROWS]
    Bw = _f2(fb, lay, F_WEIGHTED_J, mt, nv)
    cw = _f1(fb, lay, F_WEIGHTED_A, mt)
    x = _f1(fb, lay, F_QDD, nv)
    breaks = _i1(ib, I_LEVEL_BREAKS, nlev + 1)
    res = _f1(fb, lay, F_LEVEL_RESIDUAL, nlev + 1)
    for k in range(nlev):
        acc = 0.0
        for i in range(breaks[k], breaks[k + 1]):
            r = -cw[i]
            for j in range(nv):
                r += Bw[i, j] * x[j]
            acc += r * r
        res[k] = np.sqrt(acc)
    acc = 0.0
    for j in range(nv):
        acc += x[j] * x[j]
    res[nlev] = np.sqrt(acc)


@njit(cache=True)
def tick_cascade(fb, lay, ib, q, v, Jj, dJj, Mu, nle, rtol, deps, dlam) -> int:  # type: ignore[no-untyped-def]
    """One cascade tick without inequalities: rows, the lexicographic solution ``qdd``, each
    level's residual, the torque, and the constraint check (``out``).  Returns the code of
    :func:`tick_rows`; ``out[2]`` is the dimension left free after the last level."""
    code = tick_rows(fb, lay, ib, q, v, Jj, dJj, Mu, nle)
    if code:
        return code
    nv, nlev, mt, ml = ib[I_NV], ib[I_N_LEVELS], ib[I_N_TASK_ROWS], ib[I_MAX_LEVEL_DIM]
    Bw = _f2(fb, lay, F_WEIGHTED_J, mt, nv)
    cw = _f1(fb, lay, F_WEIGHTED_A, mt)
    x = _f1(fb, lay, F_QDD, nv)
    breaks = _i1(ib, I_LEVEL_BREAKS, nlev + 1)
    free = lexicographic_ls(
        Bw,
        cw,
        breaks,
        rtol,
        x,
        _f2(fb, lay, F_LS_PROJECTOR, nv, nv),
        _f2(fb, lay, F_LEVEL_SVD_A, ml, nv),
        _f2(fb, lay, F_LEVEL_SVD_WT, nv, ml),
        _f2(fb, lay, F_LEVEL_SVD_V, ml, ml),
        _f1(fb, lay, F_LEVEL_SVD_S, ml),
        _i1(ib, I_LEVEL_RANK, nlev),
        _i1(ib, I_LEVEL_FREEDOM, nlev),
        _i1(ib, I_LEVEL_IDENTITY, nlev),
        _f3(fb, lay, F_NULL_PROJECTORS, nlev + 1, nv, nv),
        True,
        _f3(fb, lay, F_LEVEL_SVD_V_WARM, nlev, ml, ml),
        True,
        deps,
        dlam,
    )
    _residuals(fb, lay, ib)
    _torque_and_slack(fb, lay, ib, q, v)
    _f1(fb, lay, F_TICK_STATUS, 4)[2] = free
    return 0


@njit(cache=True)
def _pinv_into(A, m, n, ref, rtol, Wt, V, s, out) -> int:  # type: ignore[no-untyped-def]
    """``out[:n, :m] = pinv(A[:m, :n])`` with the rank rule of ``wbqp._linalg.pinv``
    (singular values above ``rtol * max(sigma_max, ref)`` count).  Returns the rank."""
    _row_svd(A, m, n, Wt, V, s)
    smax = 0.0
    for j in range(m):
        smax = max(smax, s[j])
    tol = rtol * max(smax, ref, 1e-300)
    for i in range(n):
        for k in range(m):
            out[i, k] = 0.0
    rank = 0
    for j in range(m):
        if s[j] <= tol:
            continue
        rank += 1
        inv2 = 1.0 / (s[j] * s[j])
        # A = V diag(s) U^T with U = Wt / s: pinv = U diag(1/s) V^T = Wt diag(1/s^2) V^T
        for i in range(n):
            w = Wt[i, j] * inv2
            for k in range(m):
                out[i, k] += w * V[k, j]
    return rank


@njit(cache=True)
def tick_platt(fb, lay, ib, q, v, Jj, dJj, Mu, nle, rtol, has_beta) -> int:  # type: ignore[no-untyped-def]
    """Eq. 15 and Eq. 18 on the fused rows: ``qdd = N2hat J1^+ a1 + J2hat a2 + N1 N2hat N1 beta``,
    ``tau = M qdd - tau_ext + eta``.

    With ``F_i^T F_i = W_i``, the weighted inverses are ``J1^+ = (F1 J1)^+ F1`` and
    ``J2hat = (F2 J2 N1)^+ F2`` (Eq. 12; the weighted inverse depends on ``W`` only, not on
    the choice of its square root), so ``J1^+ a1 = (F1 J1)^+ (F1 a1)``,
    ``N1 = I - (F1 J1)^+ (F1 J1)`` and ``N2hat = I - (F2 J2 N1)^+ (F2 J2)`` (Eq. 16).
    The rank of ``F2 J2 N1`` is judged against ``||F2 J2||`` (as in ``wbqp.laws``).
    """
    code = tick_rows(fb, lay, ib, q, v, Jj, dJj, Mu, nle)
    if code:
        return code
    nv, mt, ml = ib[I_NV], ib[I_N_TASK_ROWS], ib[I_MAX_LEVEL_DIM]
    breaks = _i1(ib, I_LEVEL_BREAKS, ib[I_N_LEVELS] + 1)
    m1 = breaks[1]
    m2 = breaks[2] - breaks[1]
    Bw = _f2(fb, lay, F_WEIGHTED_J, mt, nv)
    cw = _f1(fb, lay, F_WEIGHTED_A, mt)
    a = _f1(fb, lay, F_ROWS_A, mt)
    Wt = _f2(fb, lay, F_LEVEL_SVD_WT, nv, ml)
    V = _f2(fb, lay, F_LEVEL_SVD_V, ml, ml)
    s = _f1(fb, lay, F_LEVEL_SVD_S, ml)
    P1 = _f2(fb, lay, F_PLATT_J1_PINV, nv, ml)
    P2 = _f2(fb, lay, F_PLATT_J2HAT, nv, ml)
    N1 = _f2(fb, lay, F_PLATT_N1, nv, nv)
    N2 = _f2(fb, lay, F_PLATT_N2HAT, nv, nv)
    AN = _f2(fb, lay, F_PLATT_J2N1, ml, nv)
    x = _f1(fb, lay, F_QDD, nv)
    y = _f1(fb, lay, F_SCRATCH_NV_1, nv)
    z = _f1(fb, lay, F_SCRATCH_NV_2, nv)
    B1 = Bw[:m1]
    B2 = Bw[m1 : m1 + m2]
    _pinv_into(B1, m1, nv, 0.0, rtol, Wt, V, s, P1)
    for i in range(nv):  # N1 = I - J1^+ J1
        for j in range(nv):
            acc = 1.0 if i == j else 0.0
            for k in range(m1):
                acc -= P1[i, k] * B1[k, j]
            N1[i, j] = acc
    ref = 0.0
    for i in range(m2):  # F2 J2 N1, and ||F2 J2||
        for j in range(nv):
            ref += B2[i, j] * B2[i, j]
            acc = 0.0
            for k in range(nv):
                acc += B2[i, k] * N1[k, j]
            AN[i, j] = acc
    _pinv_into(AN, m2, nv, np.sqrt(ref), rtol, Wt, V, s, P2)
    for i in range(nv):  # N2hat = I - J2hat J2
        for j in range(nv):
            acc = 1.0 if i == j else 0.0
            for k in range(m2):
                acc -= P2[i, k] * B2[k, j]
            N2[i, j] = acc
    for i in range(nv):  # y = J1^+ a1
        acc = 0.0
        for k in range(m1):
            acc += P1[i, k] * cw[k]
        y[i] = acc
    for i in range(nv):  # qdd = N2hat y + J2hat a2
        acc = 0.0
        for k in range(nv):
            acc += N2[i, k] * y[k]
        for k in range(m2):
            acc += P2[i, k] * cw[m1 + k]
        x[i] = acc
    if has_beta:  # + N1 N2hat N1 beta (beta: the posture level's unweighted a)
        b0 = breaks[2]
        for i in range(nv):
            acc = 0.0
            for k in range(nv):
                acc += N1[i, k] * a[b0 + k]
            y[i] = acc
        for i in range(nv):
            acc = 0.0
            for k in range(nv):
                acc += N2[i, k] * y[k]
            z[i] = acc
        for i in range(nv):
            acc = 0.0
            for k in range(nv):
                acc += N1[i, k] * z[k]
            x[i] += acc
    M = _f2(fb, lay, F_MASS, nv, nv)
    eta = _f1(fb, lay, F_ETA, nv)
    text = _f1(fb, lay, F_TAU_EXT, nv)
    tau = _f1(fb, lay, F_TAU, nv)
    for i in range(nv):
        acc = 0.0
        for j in range(nv):
            acc += M[i, j] * x[j]
        tau[i] = acc - text[i] + eta[i]
    return 0


# -- the model quantities of a tree of revolute and prismatic joints ------------------------
# (packed by wbqp._tree_dynamics, whose docstring gives the math)

#: joint kinds of the packed tree
REVOLUTE, REVOLUTE_UNBOUNDED, PRISMATIC = 0, 1, 2

#: per joint, the int table's columns: parent joint, kind, first q index, v index
JOINT_INTS = 4
#: per joint, the constants: axis (3), placement rotation (9, row-major) and translation
#: (3), mass (1), centre of mass in the joint frame (3), inertia about it (9)
JOINT_CONSTANTS = 28
#: per kernel frame: its placement in its joint (rotation 9, translation 3)
FRAME_CONSTANTS = 12
#: per joint, the scratch: rotation (9), origin (3), velocity (6), acceleration (6),
#: force (6), composite mass (1), first moment (3), inertia about the origin (9), the
#: rotation before the joint's motion (9)
JOINT_SCRATCH = 52


@njit(cache=True)
def _cross(ax, ay, az, bx, by, bz):  # type: ignore[no-untyped-def]
    return ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx


@njit(cache=True)
def _inertia_times(m, h0, h1, h2, IO, l0, l1, l2, w0, w1, w2):  # type: ignore[no-untyped-def]
    """A world spatial inertia (mass ``m``, first moment ``h``, rotational inertia about the
    origin ``IO``, 9 row-major) times the motion ``(l, w)``: ``(m l + w x h, h x l + I_O w)``."""
    x0, x1, x2 = _cross(w0, w1, w2, h0, h1, h2)
    y0, y1, y2 = _cross(h0, h1, h2, l0, l1, l2)
    return (
        m * l0 + x0,
        m * l1 + x1,
        m * l2 + x2,
        y0 + IO[0] * w0 + IO[1] * w1 + IO[2] * w2,
        y1 + IO[3] * w0 + IO[4] * w1 + IO[5] * w2,
        y2 + IO[6] * w0 + IO[7] * w1 + IO[8] * w2,
    )


@njit(cache=True)
def tree_terms(ints, floats, q, v, J, dJ, M, nle, fH) -> None:  # type: ignore[no-untyped-def]
    """Write, at state ``(q, v)``: the world joint Jacobians ``J`` and their derivative
    ``dJ`` (6 x nv), the full mass matrix ``M``, the nonlinear effects ``nle``, and each
    packed frame's pose into ``fH[s]`` (4 x 4; its last row left as it is).  The math is
    in :mod:`wbqp._tree_dynamics`'s docstring; ``ints`` and ``floats`` are its
    ``PackedTree``'s."""
    nj, nv, nf = ints[0], ints[1], ints[2]
    table = ints[3 : 3 + nj * JOINT_INTS].reshape((nj, JOINT_INTS))
    frame_joint = ints[3 + nj * JOINT_INTS : 3 + nj * JOINT_INTS + nf]
    armature = floats[6 : 6 + nv]
    o = 6 + nv
    C = floats[o : o + nj * JOINT_CONSTANTS].reshape((nj, JOINT_CONSTANTS))
    o += nj * JOINT_CONSTANTS
    Fc = floats[o : o + nf * FRAME_CONSTANTS]
    o += nf * FRAME_CONSTANTS
    W = floats[o : o + nj * JOINT_SCRATCH].reshape((nj, JOINT_SCRATCH))
    for a in range(nv):
        for b in range(nv):
            M[a, b] = 0.0
    # the universe: identity placement, at rest, accelerating against gravity
    for k in range(JOINT_SCRATCH):
        W[0, k] = 0.0
    W[0, 0] = W[0, 4] = W[0, 8] = 1.0
    for k in range(6):  # a_0 = -gravity (linear, angular)
        W[0, 18 + k] = -floats[k]
    # forward pass: placements, Jacobian columns, velocities, accelerations, inertias
    for i in range(1, nj):
        par, kind, iq, iv = table[i, 0], table[i, 1], table[i, 2], table[i, 3]
        ax, ay, az = C[i, 0], C[i, 1], C[i, 2]
        # the joint's motion X_J(q): rotation Rj about the axis, or a translation along it
        r00 = r11 = r22 = 1.0
        r01 = r02 = r10 = r12 = r20 = r21 = 0.0
        tx = ty = tz = 0.0
        if kind == PRISMATIC:
            tx, ty, tz = ax * q[iq], ay * q[iq], az * q[iq]
        else:
            if kind == REVOLUTE:
                c, s = np.cos(q[iq]), np.sin(q[iq])
            else:
                c, s = q[iq], q[iq + 1]
            t = 1.0 - c
            r00, r01, r02 = c + t * ax * ax, t * ax * ay - s * az, t * ax * az + s * ay
            r10, r11, r12 = t * ax * ay + s * az, c + t * ay * ay, t * ay * az - s * ax
            r20, r21, r22 = t * ax * az - s * ay, t * ay * az + s * ax, c + t * az * az
        # P = parent rotation . placement rotation; R = P Rj; p = p_par + R_par (t_pl + P_pl t)
        Rp = W[par, 0:9]
        Pl = C[i, 3:12]
        P = W[i, 43:52]
        for a in range(3):
            for b in range(3):
                P[3 * a + b] = (
                    Rp[3 * a] * Pl[b] + Rp[3 * a + 1] * Pl[3 + b] + Rp[3 * a + 2] * Pl[6 + b]
                )
        R = W[i, 0:9]
        for a in range(3):
            pa0, pa1, pa2 = P[3 * a], P[3 * a + 1], P[3 * a + 2]
            R[3 * a] = pa0 * r00 + pa1 * r10 + pa2 * r20
            R[3 * a + 1] = pa0 * r01 + pa1 * r11 + pa2 * r21
            R[3 * a + 2] = pa0 * r02 + pa1 * r12 + pa2 * r22
        lx = C[i, 12] + Pl[0] * tx + Pl[1] * ty + Pl[2] * tz
        ly = C[i, 13] + Pl[3] * tx + Pl[4] * ty + Pl[5] * tz
        lz = C[i, 14] + Pl[6] * tx + Pl[7] * ty + Pl[8] * tz
        px = W[par, 9] + Rp[0] * lx + Rp[1] * ly + Rp[2] * lz
        py = W[par, 10] + Rp[3] * lx + Rp[4] * ly + Rp[5] * lz
        pz = W[par, 11] + Rp[6] * lx + Rp[7] * ly + Rp[8] * lz
        W[i, 9], W[i, 10], W[i, 11] = px, py, pz
        # the world axis (Rj leaves the axis unchanged: R a = P a)
        wx = P[0] * ax + P[1] * ay + P[2] * az
        wy = P[3] * ax + P[4] * ay + P[5] * az
        wz = P[6] * ax + P[7] * ay + P[8] * az
        if kind == PRISMATIC:
            j0, j1, j2, j3, j4, j5 = wx, wy, wz, 0.0, 0.0, 0.0
        else:
            c0, c1, c2 = _cross(px, py, pz, wx, wy, wz)
            j0, j1, j2, j3, j4, j5 = c0, c1, c2, wx, wy, wz
        J[0, iv], J[1, iv], J[2, iv], J[3, iv], J[4, iv], J[5, iv] = j0, j1, j2, j3, j4, j5
        qd = v[iv]
        vl0 = W[par, 12] + j0 * qd
        vl1 = W[par, 13] + j1 * qd
        vl2 = W[par, 14] + j2 * qd
        va0 = W[par, 15] + j3 * qd
        va1 = W[par, 16] + j4 * qd
        va2 = W[par, 17] + j5 * qd
        W[i, 12], W[i, 13], W[i, 14], W[i, 15], W[i, 16], W[i, 17] = vl0, vl1, vl2, va0, va1, va2
        # dJ_i = v_i x J_i = (w x J_lin + v x J_ang, w x J_ang)
        d0, d1, d2 = _cross(va0, va1, va2, j0, j1, j2)
        e0, e1, e2 = _cross(vl0, vl1, vl2, j3, j4, j5)
        f0, f1, f2 = _cross(va0, va1, va2, j3, j4, j5)
        dJ[0, iv], dJ[1, iv], dJ[2, iv] = d0 + e0, d1 + e1, d2 + e2
        dJ[3, iv], dJ[4, iv], dJ[5, iv] = f0, f1, f2
        W[i, 18] = W[par, 18] + (d0 + e0) * qd
        W[i, 19] = W[par, 19] + (d1 + e1) * qd
        W[i, 20] = W[par, 20] + (d2 + e2) * qd
        W[i, 21] = W[par, 21] + f0 * qd
        W[i, 22] = W[par, 22] + f1 * qd
        W[i, 23] = W[par, 23] + f2 * qd
        # the body's world inertia: m, h = m c, I_O = R I_c R^T + m (|c|^2 1 - c c^T)
        m = C[i, 15]
        cl0, cl1, cl2 = C[i, 16], C[i, 17], C[i, 18]
        cx = px + R[0] * cl0 + R[1] * cl1 + R[2] * cl2
        cy = py + R[3] * cl0 + R[4] * cl1 + R[5] * cl2
        cz = pz + R[6] * cl0 + R[7] * cl1 + R[8] * cl2
        W[i, 30] = m
        W[i, 31], W[i, 32], W[i, 33] = m * cx, m * cy, m * cz
        Ic = C[i, 19:28]
        cc = (cx, cy, cz)
        c2 = cx * cx + cy * cy + cz * cz
        for a in range(3):
            for b in range(3):
                acc = 0.0
                for k in range(3):
                    rik = R[3 * a + k]
                    for l in range(3):
                        acc += rik * Ic[3 * k + l] * R[3 * b + l]
                acc -= m * cc[a] * cc[b]
                if a == b:
                    acc += m * c2
                W[i, 34 + 3 * a + b] = acc
    # the frames' poses
    for s in range(nf):
        jf = frame_joint[s]
        R = W[jf, 0:9]
        Fr = Fc[s * FRAME_CONSTANTS : s * FRAME_CONSTANTS + 9]
        for a in range(3):
            for b in range(3):
                fH[s, a, b] = R[3 * a] * Fr[b] + R[3 * a + 1] * Fr[3 + b] + R[3 * a + 2] * Fr[6 + b]
        t0 = Fc[s * FRAME_CONSTANTS + 9]
        t1 = Fc[s * FRAME_CONSTANTS + 10]
        t2 = Fc[s * FRAME_CONSTANTS + 11]
        for a in range(3):
            fH[s, a, 3] = W[jf, 9 + a] + R[3 * a] * t0 + R[3 * a + 1] * t1 + R[3 * a + 2] * t2
    # each body's force f_i = Y_i a_i + v_i x* (Y_i v_i)
    for i in range(1, nj):
        m = W[i, 30]
        h0, h1, h2 = W[i, 31], W[i, 32], W[i, 33]
        IO = W[i, 34:43]
        vl0, vl1, vl2, va0, va1, va2 = W[i, 12], W[i, 13], W[i, 14], W[i, 15], W[i, 16], W[i, 17]
        al0, al1, al2, aa0, aa1, aa2 = W[i, 18], W[i, 19], W[i, 20], W[i, 21], W[i, 22], W[i, 23]
        ml0, ml1, ml2, mn0, mn1, mn2 = _inertia_times(
            m, h0, h1, h2, IO, vl0, vl1, vl2, va0, va1, va2
        )
        fl0, fl1, fl2, fn0, fn1, fn2 = _inertia_times(
            m, h0, h1, h2, IO, al0, al1, al2, aa0, aa1, aa2
        )
        # (l, w) x* (f, n) = (w x f, w x n + l x f)
        x0, x1, x2 = _cross(va0, va1, va2, ml0, ml1, ml2)
        y0, y1, y2 = _cross(va0, va1, va2, mn0, mn1, mn2)
        z0, z1, z2 = _cross(vl0, vl1, vl2, ml0, ml1, ml2)
        W[i, 24], W[i, 25], W[i, 26] = fl0 + x0, fl1 + x1, fl2 + x2
        W[i, 27], W[i, 28], W[i, 29] = fn0 + y0 + z0, fn1 + y1 + z1, fn2 + y2 + z2
    # backward pass: nle_i = J_i . f_i (subtree), M[j, i] = J_j . (Yc_i J_i)
    for i in range(nj - 1, 0, -1):
        par, iv = table[i, 0], table[i, 3]
        j0, j1, j2, j3, j4, j5 = J[0, iv], J[1, iv], J[2, iv], J[3, iv], J[4, iv], J[5, iv]
        nle[iv] = (
            j0 * W[i, 24] + j1 * W[i, 25] + j2 * W[i, 26]
            + j3 * W[i, 27] + j4 * W[i, 28] + j5 * W[i, 29]
        )  # fmt: skip
        m = W[i, 30]
        h0, h1, h2 = W[i, 31], W[i, 32], W[i, 33]
        IO = W[i, 34:43]
        F0, F1, F2, F3, F4, F5 = _inertia_times(m, h0, h1, h2, IO, j0, j1, j2, j3, j4, j5)
        k = i
        while k > 0:
            kv = table[k, 3]
            val = (
                J[0, kv] * F0 + J[1, kv] * F1 + J[2, kv] * F2
                + J[3, kv] * F3 + J[4, kv] * F4 + J[5, kv] * F5
            )  # fmt: skip
            M[kv, iv] = val
            M[iv, kv] = val
            k = table[k, 0]
        M[iv, iv] += armature[iv]
        if par > 0:  # the subtree's force and composite inertia go to the parent
            for k in range(24, 43):
                W[par, k] += W[i, k]


@njit(cache=True)
def tick_cascade_tree(fb, lay, ib, q, v, ti, tf, Jj, dJj, Mu, nle, rtol, deps, dlam) -> int:  # type: ignore[no-untyped-def]
    """:func:`tick_cascade` on a tree of revolute and prismatic joints, whose model
    quantities (``Jj``, ``dJj``, ``Mu``, ``nle`` and the frame poses) the tick forms first,
    compiled (:func:`tree_terms` on the packed tree ``ti``, ``tf``): no
    pinocchio call.  ``ib[I_DRIFT_FROM_DJ]`` is set (the drifts come from ``dJj``)."""
    tree_terms(ti, tf, q, v, Jj, dJj, Mu, nle, _f3(fb, lay, F_FRAME_POSE, ib[I_N_FRAMES], 4, 4))
    return tick_cascade(fb, lay, ib, q, v, Jj, dJj, Mu, nle, rtol, deps, dlam)


@njit(cache=True)
def tick_platt_tree(fb, lay, ib, q, v, ti, tf, Jj, dJj, Mu, nle, rtol, has_beta) -> int:  # type: ignore[no-untyped-def]
    """:func:`tick_platt` with the model quantities formed first, as :func:`tick_cascade_tree`."""
    tree_terms(ti, tf, q, v, Jj, dJj, Mu, nle, _f3(fb, lay, F_FRAME_POSE, ib[I_N_FRAMES], 4, 4))
    return tick_platt(fb, lay, ib, q, v, Jj, dJj, Mu, nle, rtol, has_beta)


@njit(cache=True)
def symmetrize_upper(U: np.ndarray, out: np.ndarray) -> None:
    """``out`` = the symmetric matrix with ``U``'s upper triangle (pinocchio fills only that)."""
    n = U.shape[0]
    for i in range(n):
        for j in range(i, n):
            out[i, j] = U[i, j]
            out[j, i] = U[i, j]


@njit(cache=True)
def clip_torque(
    tau: np.ndarray, dofs: np.ndarray, lo: np.ndarray, hi: np.ndarray, rtol: float
) -> float:
    """Put ``tau[dofs[i]]`` exactly on ``[lo[i], hi[i]]`` where it lies outside by no more
    than ``rtol (1 + max(|lo[i]|, |hi[i]|))`` (in place); a larger excess is left as it is.
    Returns the largest change made (0 when none)."""
    change = 0.0
    for i in range(dofs.size):
        j = dofs[i]
        t = tau[j]
        if t > hi[i]:
            over, bound = t - hi[i], hi[i]
        elif t < lo[i]:
            over, bound = lo[i] - t, lo[i]
        else:
            continue
        if over <= rtol * (1.0 + max(abs(hi[i]), abs(lo[i]))):
            tau[j] = bound
            change = max(change, over)
    return change


@njit(cache=True)
def copy_state(q: np.ndarray, v: np.ndarray, q_out: np.ndarray, v_out: np.ndarray) -> bool:
    """``q_out, v_out = q, v``; ``False`` (nothing copied) if an entry is not finite."""
    for i in range(q.shape[0]):
        if not np.isfinite(q[i]):
            return False
    for i in range(v.shape[0]):
        if not np.isfinite(v[i]):
            return False
    for i in range(q.shape[0]):
        q_out[i] = q[i]
    for i in range(v.shape[0]):
        v_out[i] = v[i]
    return True


@njit(cache=True)
def _level_multipliers(fb, lay, ib, k, x, ns, rtol) -> int:  # type: ignore[no-untyped-def]
    """Multipliers of the active rows in level ``k``'s optimality conditions at ``x``.

    Level ``k`` (``k = nlev``: the final ``min ||x||^2`` level) minimises ``f_k`` over
    ``{levels above keep their values} and {C x <= u}``; at an optimum,
    ``grad f_k = B_<k^T nu - C_S^T w`` for some ``nu`` (equalities) and active-row
    multipliers ``w``.  With ``Q`` the projector onto the null space of the levels above
    (saved by the unconstrained cascade), ``nu`` drops out: ``Q C_S^T w = -Q g``, solved in
    the least-squares sense (SVD).  Writes ``w`` to ``F_ACTIVE_MULTIPLIERS``.  Returns 1 when
    the system is consistent and ``w`` unique; otherwise (nothing can be certified) -1: no
    active row reaches the level's remaining gradient, -2: dependent active rows, -3:
    inconsistent.
    """
    nv, nlev, mt = ib[I_NV], ib[I_N_LEVELS], ib[I_N_TASK_ROWS]
    Bw = _f2(fb, lay, F_WEIGHTED_J, mt, nv)
    cw = _f1(fb, lay, F_WEIGHTED_A, mt)
    breaks = _i1(ib, I_LEVEL_BREAKS, nlev + 1)
    Q = _f3(fb, lay, F_NULL_PROJECTORS, nlev + 1, nv, nv)[k]
    g = _f1(fb, lay, F_MULT_GRADIENT, nv)
    Qg = _f1(fb, lay, F_MULT_PROJ_GRADIENT, nv)
    QC = _f2(fb, lay, F_MULT_PROJ_ROWS, nv, nv)
    Wt = _f2(fb, lay, F_MULT_SVD_WT, nv, nv)
    V = _f2(fb, lay, F_MULT_SVD_V, nv, nv)
    sv = _f1(fb, lay, F_MULT_SVD_S, nv)
    w = _f1(fb, lay, F_ACTIVE_MULTIPLIERS, nv)
    act = _i1(ib, I_ACTIVE_ROWS, nv)
    row = _f1(fb, lay, F_SCRATCH_NV_2, nv)
    # g, and the scale of its round-off
    if k < nlev:
        for j in range(nv):
            g[j] = 0.0
        bn = 0.0
        cn = 0.0
        xn = 0.0
        for j in range(nv):
            xn += x[j] * x[j]
        for i in range(breaks[k], breaks[k + 1]):
            r = -cw[i]
            for j in range(nv):
                r += Bw[i, j] * x[j]
                bn += Bw[i, j] * Bw[i, j]
            cn += cw[i] * cw[i]
            for j in range(nv):
                g[j] += Bw[i, j] * r
        # the round-off level of g: ||B_k|| (||B_k|| ||x|| + ||c_k||)
        gscale = np.sqrt(bn) * (np.sqrt(bn * xn) + np.sqrt(cn))
    else:
        gscale = 0.0
        for j in range(nv):
            g[j] = x[j]
            gscale += x[j] * x[j]
        gscale = np.sqrt(gscale)
    gn = 0.0
    for i in range(nv):
        acc = 0.0
        for j in range(nv):
            acc += Q[i, j] * g[j]
        Qg[i] = -acc
        gn += acc * acc
    gn = np.sqrt(gn)
    for a in range(ns):
        w[a] = 0.0
    if gn <= 1e-9 * gscale:
        return 1  # the level is optimal in the space the levels above leave: no multiplier
    # rows with no reach into this level's space get no multiplier here; the others are
    # compacted into QC (their indices in ``use``)
    nu = 0
    for a in range(ns):
        _row_into(fb, lay, ib, act[a], row)
        rn = 0.0
        pn = 0.0
        for i in range(nv):
            acc = 0.0
            for j in range(nv):
                acc += Q[i, j] * row[j]
            QC[nu, i] = acc
            pn += acc * acc
            rn += row[i] * row[i]
        if np.sqrt(pn) > 1e-9 * np.sqrt(rn):
            w[nu] = a  # remember the row's slot (as a float index)
            nu += 1
    if nu == 0:
        return -1  # Q g != 0 and no active row reaches it: not an optimum of this level
    slots = _f1(fb, lay, F_SCRATCH_NV_1, nv)
    for b in range(nu):
        slots[b] = w[b]
    for a in range(ns):
        w[a] = 0.0
    # QC^T u = Qg, min-norm: QC = V diag(s) U^T (U = Wt / s), so u = V diag(1/s^2) Wt^T Qg
    _row_svd(QC, nu, nv, Wt, V, sv)
    smax = 0.0
    for a in range(nu):
        smax = max(smax, sv[a])
    tol = rtol * max(smax, 1e-300)
    for a in range(nu):
        if sv[a] <= tol:
            return -2  # dependent active rows: the multipliers are not unique
    u = _f1(fb, lay, F_MULT_GRADIENT, nv)  # g is no longer needed
    for b in range(nu):
        u[b] = 0.0
    for a in range(nu):
        acc = 0.0
        for i in range(nv):
            acc += Wt[i, a] * Qg[i]
        acc /= sv[a] * sv[a]
        for b in range(nu):
            u[b] += V[b, a] * acc
    for b in range(nu):
        w[int(slots[b])] = u[b]
    res = 0.0
    for i in range(nv):
        acc = -Qg[i]
        for b in range(nu):
            acc += QC[b, i] * u[b]
        res += acc * acc
    if np.sqrt(res) > 1e-7 * gn:
        return -3
    return 1


@njit(cache=True)
def tick_active_set(fb, lay, ib, q, v, rtol, max_iter) -> int:  # type: ignore[no-untyped-def]
    """The constrained cascade by a primal-dual active-set guess, certified by the KKT
    conditions of every level (after :func:`tick_cascade` on the same tick).

    The rows guessed active (the last tick's active set, plus rows the unconstrained
    solution violates) are put at their bounds as a top level of the lexicographic least
    squares; a violated row joins the guess, a row whose multiplier has the wrong sign at
    some level (priority order) leaves it.  The answer is certified when every row holds
    (relative 1e-9) and each level's optimality conditions hold with unique, sign-correct
    multipliers: then it is the lexicographic optimum.  Returns 1 (``F_QDD``, ``F_TAU``,
    ``I_ACTIVE_ROWS``/``I_ACTIVE_SIDES``/``I_N_ACTIVE`` hold the answer) or a code <= 0 (not
    certified: use the QPs): -1 an active row not held, -2 too many rows, -3 no convergence,
    -10 (k + 1) + c level ``k``'s multipliers failed with :func:`_level_multipliers`' code
    ``c``.
    """
    nv, nlev, mt, nb = ib[I_NV], ib[I_N_LEVELS], ib[I_N_TASK_ROWS], ib[I_N_BOX]
    nr = (nv if ib[I_HAS_TORQUE] else 0) + nb
    ma = max(ib[I_MAX_LEVEL_DIM], nv)
    Bw = _f2(fb, lay, F_WEIGHTED_J, mt, nv)
    cw = _f1(fb, lay, F_WEIGHTED_A, mt)
    breaks = _i1(ib, I_LEVEL_BREAKS, nlev + 1)
    ident = _i1(ib, I_LEVEL_IDENTITY, nlev)
    LB = _f1(fb, lay, F_HARD_LB, nr)
    UB = _f1(fb, lay, F_HARD_UB, nr)
    Cx = _f1(fb, lay, F_HARD_CX, nr)
    x = _f1(fb, lay, F_QDD, nv)
    AB = _f2(fb, lay, F_ACTIVE_B, nv + mt, nv)
    AC = _f1(fb, lay, F_ACTIVE_C, nv + mt)
    act = _i1(ib, I_ACTIVE_ROWS, nv)
    side = _i1(ib, I_ACTIVE_SIDES, nv)
    abrk = _i1(ib, I_ACTIVE_BREAKS, nlev + 2)
    arank = _i1(ib, I_ACTIVE_RANK, nlev + 1)
    afree = _i1(ib, I_ACTIVE_FREEDOM, nlev + 1)
    aident = _i1(ib, I_ACTIVE_IDENTITY, nlev + 1)
    w = _f1(fb, lay, F_ACTIVE_MULTIPLIERS, nv)
    row = _f1(fb, lay, F_SCRATCH_NV_2, nv)
    free_unc = _f1(fb, lay, F_TICK_STATUS, 4)[2]
    # the guess: last tick's rows (still meaningful rows), then rows violated now
    ns = 0
    for a in range(ib[I_N_ACTIVE]):
        if act[a] < nr:
            act[ns] = act[a]
            side[ns] = side[a]
            ns += 1
    for j in range(nr):
        if ns >= nv:
            break
        over_u = Cx[j] > UB[j]
        over_l = Cx[j] < LB[j]
        if not (over_u or over_l):
            continue
        known = False
        for a in range(ns):
            if act[a] == j:
                known = True
        if not known:
            act[ns] = j
            side[ns] = 1 if over_u else -1
            ns += 1
    aident[0] = 0
    for k in range(nlev):
        aident[k + 1] = ident[k]
    for it in range(max_iter):
        ib[I_ACTIVE_SET_SOLVES] = it + 1
        # the active rows at their bounds, on top of the task levels
        for a in range(ns):
            _row_into(fb, lay, ib, act[a], row)
            for j in range(nv):
                AB[a, j] = row[j]
            AC[a] = UB[act[a]] if side[a] > 0 else LB[act[a]]
        for i in range(mt):
            for j in range(nv):
                AB[ns + i, j] = Bw[i, j]
            AC[ns + i] = cw[i]
        abrk[0] = 0
        for k in range(nlev + 1):
            abrk[k + 1] = ns + breaks[k]
        lexicographic_ls(
            AB[: ns + mt],
            AC[: ns + mt],
            abrk,
            rtol,
            x,
            _f2(fb, lay, F_LS_PROJECTOR, nv, nv),
            _f2(fb, lay, F_ACTIVE_SVD_A, ma, nv),
            _f2(fb, lay, F_ACTIVE_SVD_WT, nv, ma),
            _f2(fb, lay, F_ACTIVE_SVD_V, ma, ma),
            _f1(fb, lay, F_ACTIVE_SVD_S, ma),
            arank,
            afree,
            aident,
            _f3(fb, lay, F_NULL_PROJECTORS, nlev + 1, nv, nv),
            False,
            _f3(fb, lay, F_NULL_PROJECTORS, nlev + 1, nv, nv),
            False,
        )
        # primal feasibility: the most violated row joins the guess
        _row_values(fb, lay, ib, x, Cx)
        worst = 1e-9
        jw = -1
        for j in range(nr):
            vu = (Cx[j] - UB[j]) / (1.0 + abs(UB[j]))
            vl = (LB[j] - Cx[j]) / (1.0 + abs(LB[j]))
            if vu > worst or vl > worst:
                worst = max(vu, vl)
                jw = j
        if jw >= 0:
            for a in range(ns):
                if act[a] == jw:
                    ib[I_N_ACTIVE] = 0
                    return -1  # an active row that the solve could not hold
            if ns >= nv:
                ib[I_N_ACTIVE] = 0
                return -2
            act[ns] = jw
            side[ns] = 1 if Cx[jw] > UB[jw] else -1
            ns += 1
            continue
        # dual feasibility, level by level: a row with a wrong-sign multiplier leaves
        dropped = False
        nchk = nlev + 1 if free_unc > 0 else nlev
        for k in range(nchk):
            code = _level_multipliers(fb, lay, ib, k, x, ns, rtol)
            if code <= 0:
                ib[I_N_ACTIVE] = 0
                return -10 * (k + 1) + code
            wmax = 0.0
            for a in range(ns):
                wmax = max(wmax, abs(w[a]))
            bad = -1
            badv = 1e-9 * (1.0 + wmax)
            for a in range(ns):
                # upper rows need w >= 0, lower rows w <= 0 (grad f = -C^T w on the active set)
                wrong = -side[a] * w[a]
                if wrong > badv:
                    badv = wrong
                    bad = a
            if bad >= 0:
                for a in range(bad, ns - 1):
                    act[a] = act[a + 1]
                    side[a] = side[a + 1]
                ns -= 1
                dropped = True
                break
        if dropped:
            continue
        ib[I_N_ACTIVE] = ns
        M = _f2(fb, lay, F_MASS, nv, nv)
        eta = _f1(fb, lay, F_ETA, nv)
        text = _f1(fb, lay, F_TAU_EXT, nv)
        tau = _f1(fb, lay, F_TAU, nv)
        for i in range(nv):
            acc = 0.0
            for j in range(nv):
                acc += M[i, j] * x[j]
            tau[i] = acc + eta[i] - text[i]
        _residuals(fb, lay, ib)
        return 1
    ib[I_N_ACTIVE] = 0
    return -3


@njit(cache=True)
def _complete_qr(A, P, tau) -> int:  # type: ignore[no-untyped-def]
    """Householder QR of ``A^T`` for a wide ``A`` (m x n, m < n, C order), LAPACK's
    ``geqrf`` on ``P`` (n x n): afterwards ``R[i, j] = P[j, i]`` for ``i <= j < m``, and
    ``orgqr(n, n, m, P, n, tau)`` turns ``P`` into ``Q^T`` of the complete ``Q`` (its rows
    from ``m`` on span ``A``'s null space).  Returns LAPACK's info (0: done)."""
    m, n = A.shape
    for i in range(n):
        for j in range(n):
            P[i, j] = A[i, j] if i < m else 0.0
    # (P in C order is A^T in Fortran order: geqrf factors its first m columns)
    return int(_GEQRF(_KIND_D, n, m, P.ctypes, n, tau.ctypes))  # type: ignore[call-overload]


@njit(cache=True)
def _inverse_bound(R, m) -> float:  # type: ignore[no-untyped-def]
    """A lower bound on the smallest singular value of the upper-triangular ``R[:m, :m]``:
    ``1 / ||R^-1||_F`` (0 when ``R`` is singular or its inverse overflows)."""
    total = 0.0
    col = np.empty(m)
    for j in range(m):  # column j of R^-1: R col = e_j (back substitution)
        for i in range(m - 1, -1, -1):
            acc = 1.0 if i == j else 0.0
            for l in range(i + 1, m):
                acc -= R[i, l] * col[l]
            if R[i, i] == 0.0:
                return 0.0
            col[i] = acc / R[i, i]
            total += col[i] * col[i]
    if not np.isfinite(total) or total <= 0.0:
        return 0.0
    return 1.0 / np.sqrt(total)


@njit(cache=True)
def lexicographic_ls_basis(  # type: ignore[no-untyped-def]
    B, c, breaks, rtol, x, rank, freedom, deps, dlam, first_damped
) -> int:
    """:func:`lexicographic_ls` on a null-space basis instead of a projector: each level
    works on ``A = B_k Z``, steps ``x += Z A^+ (c_k - B_k x)`` and keeps ``Z <- Z N`` with
    ``N`` an orthonormal basis of ``A``'s null space.  Same rank rule and damping; cheaper
    when the variables are many and each level takes a few (the whole-body cascade:
    ``qdd`` and contact forces).

    A level first tries a Householder QR (``A^T = Q R`` for a wide ``A``, ``A = Q R`` for a
    tall one): when ``1 / ||R^-1||_F``, a lower bound on ``A``'s smallest singular value, is
    above twice the rank cut-off (and the damping threshold), every singular value counts
    and none is damped, so the SVD step is the QR step (``A^+ = Q_1 R^-T`` or ``R^-1
    Q_1^T``; ``N = Q_2``) and no SVD is needed.  Otherwise the level takes LAPACK's SVD.
    (The cut-off ``rtol * max(sigma_max, ||B_k||_F)`` is ``rtol * ||B_k||_F``: ``Z`` has
    orthonormal columns, so ``sigma_max <= ||B_k||_F``.)

    Levels before ``first_damped`` are never damped.  Returns the dimension left free after
    the last level.
    """
    n = B.shape[1]
    nlev = breaks.shape[0] - 1
    for i in range(n):
        x[i] = 0.0
    Z = np.eye(n)
    free = n
    for k in range(nlev):
        r0 = breaks[k]
        m = breaks[k + 1] - r0
        freedom[k] = free
        rank[k] = 0
        if free == 0 or m == 0:
            continue
        Bk = np.ascontiguousarray(B[r0 : r0 + m])
        A = Bk @ Z
        ref = np.sqrt(np.sum(Bk * Bk))
        res = c[r0 : r0 + m] - Bk @ x
        damped = deps > 0.0 and k >= first_damped
        need = 2.0 * max(rtol * max(ref, 1e-300), deps * ref if damped else 0.0)
        if m < free:  # wide: A^T = Q R, A^+ = Q_1 R^-T, the null space Q_2
            P = np.empty((free, free))
            tau = np.empty(m)
            info = _complete_qr(A, P, tau)
            R = np.zeros((m, m))
            for j in range(m):
                for i in range(j + 1):
                    R[i, j] = P[j, i]
            if info == 0 and _inverse_bound(R, m) > need:
                # P becomes Q^T (the complete Q of the m reflectors)
                _ORGQR(_KIND_D, free, free, m, P.ctypes, free, tau.ctypes)  # type: ignore[call-overload]
                w = np.empty(m)
                for i in range(m):  # R^T w = res (forward substitution)
                    acc = res[i]
                    for l in range(i):
                        acc -= R[l, i] * w[l]
                    w[i] = acc / R[i, i]
                y = np.ascontiguousarray(P[:m].T) @ w
                Q2 = np.ascontiguousarray(P[m:].T)
                if free == n:  # (Z is still the identity)
                    x += y
                    Z = Q2
                else:
                    x += Z @ y
                    Z = Z @ Q2
                rank[k] = m
                free -= m
                continue
        else:  # tall: A = Q R, the least-squares step R^-1 Q^T res, no null space left
            Q, R = np.linalg.qr(A)
            if _inverse_bound(R, free) > need:
                y = np.ascontiguousarray(Q.T) @ res
                for i in range(free - 1, -1, -1):  # R y = Q^T res (back substitution)
                    acc = y[i]
                    for l in range(i + 1, free):
                        acc -= R[i, l] * y[l]
                    y[i] = acc / R[i, i]
                x += Z @ y
                rank[k] = free
                free = 0
                continue
        U, s, Vt = np.linalg.svd(A)
        smax = s[0] if s.shape[0] else 0.0
        tol = rtol * max(smax, ref, 1e-300)
        dscale = max(smax, ref)
        rk = 0
        for j in range(s.shape[0]):
            if s[j] > tol:
                rk += 1
        rank[k] = rk
        if rk == 0:
            continue
        w = np.zeros(rk)
        for j in range(rk):
            acc = 0.0
            for i in range(m):
                acc += U[i, j] * res[i]
            sj = s[j]
            step = 1.0 / sj
            if damped and sj < deps * dscale:
                q = sj / (deps * dscale)
                step = sj / (sj * sj + (dlam * dscale) ** 2 * (1.0 - q * q))
            w[j] = acc * step
        y = np.ascontiguousarray(Vt[:rk].T) @ w
        x += Z @ y
        Z = Z @ np.ascontiguousarray(Vt[rk:].T)
        free -= rk
    return free


@njit(cache=True)
def tick_wholebody(  # type: ignore[no-untyped-def]
    fb,
    lay,
    ib,
    q,
    v,
    Jj,
    dJj,
    Mu,
    nle,
    rtol,
    deps,
    dlam,
    wb,
    ci,
    cf,
    cU,
    clo,
    chi,
    Jc,
    B,
    c,
    breaks,
    x,
    rank,
    freedom,
    res,
    cn,
    wout,
) -> int:
    """One whole-body tick without inequalities (floating base, contacts): the task rows
    (:func:`tick_rows`), the contact level, the cascade over ``x = (qdd, f)``
    (:func:`lexicographic_ls_basis`), the torque and the smallest relative slack of every
    hard row, each as ``CascadeQP``'s general path computes it.

    ``wb = (n_base, 1 / mass)``; per contact ``ci = (slot, dim, rotate, active, rows)``,
    ``cf = kd``, ``cU`` its force rows in its own frame (rotated into the world when
    ``rotate``: ``F = U blockdiag(R^T, R^T)``; the last row is the normal force),
    ``clo``/``chi`` their bounds.  Writes ``Jc`` (the contacts' world-aligned Jacobians,
    zero when released), the rows ``B``, ``c`` (the contact level first, then the weighted
    task rows on the ``qdd`` columns), ``x``, each level's ``rank``, ``freedom`` and
    residual (``res``, then ``||x||``), the torque (``F_TAU``), the normal forces ``cn``, and
    ``wout = (smallest slack, free dimension, the contact level's largest residual, its
    scale 1 + max|c|)``.  Returns the code of :func:`tick_rows`.
    """
    code = tick_rows(fb, lay, ib, q, v, Jj, dJj, Mu, nle)
    if code:
        return code
    nv, mt, nfr = ib[I_NV], ib[I_N_TASK_ROWS], ib[I_N_FRAMES]
    nb = int(wb[0])
    inv_m = wb[1]
    nc = ci.shape[0]
    M = _f2(fb, lay, F_MASS, nv, nv)
    eta = _f1(fb, lay, F_ETA, nv)
    text = _f1(fb, lay, F_TAU_EXT, nv)
    Jf = _f3(fb, lay, F_FRAME_JAC, nfr, 6, nv)
    fD = _f2(fb, lay, F_FRAME_DRIFT, nfr, 6)
    Bw = _f2(fb, lay, F_WEIGHTED_J, mt, nv)
    cw = _f1(fb, lay, F_WEIGHTED_A, mt)
    col = 0
    for i in range(nc):
        slot, d, act = ci[i, 0], ci[i, 1], ci[i, 3]
        for r in range(d):
            for j in range(nv):
                Jc[col + r, j] = Jf[slot, r, j] if act else 0.0
        col += d
    nfc = col
    for i in range(B.shape[0]):
        for j in range(B.shape[1]):
            B[i, j] = 0.0
    # the contact level: the unactuated rows of the equation of motion (over the mass), then
    # each contact's J_c qdd = -dJ_c v - kd J_c v (a released contact: its force is zero)
    for i in range(nb):
        for j in range(nv):
            B[i, j] = inv_m * M[i, j]
        for j in range(nfc):
            B[i, nv + j] = -inv_m * Jc[j, i]
        c[i] = inv_m * (text[i] - eta[i])
    r = nb
    col = 0
    for i in range(nc):
        slot, d, act = ci[i, 0], ci[i, 1], ci[i, 3]
        for k in range(d):
            if act:
                vel = 0.0
                for j in range(nv):
                    B[r + k, j] = Jc[col + k, j]
                    vel += Jc[col + k, j] * v[j]
                c[r + k] = -fD[slot, k] - cf[i] * vel
            else:
                B[r + k, nv + col + k] = 1.0
                c[r + k] = 0.0
        r += d
        col += d
    for i in range(mt):
        for j in range(nv):
            B[r + i, j] = Bw[i, j]
        c[r + i] = cw[i]
    free = lexicographic_ls_basis(B, c, breaks, rtol, x, rank, freedom, deps, dlam, 1)
    _wholebody_tail(fb, lay, ib, q, v, wb, ci, cU, clo, chi, Jc, B, c, breaks, x, res, cn, wout)
    wout[1] = free
    return 0


@njit(cache=True)
def _wholebody_tail(  # type: ignore[no-untyped-def]
    fb, lay, ib, q, v, wb, ci, cU, clo, chi, Jc, B, c, breaks, x, res, cn, wout
) -> None:
    """The end of a whole-body tick at the answer ``x``: each level's residual, the torque,
    the normal forces and the smallest relative slack of every hard row (``wout[0]``), the
    contact level's largest residual and its scale (``wout[2:4]``)."""
    nv, nfr = ib[I_NV], ib[I_N_FRAMES]
    nb = int(wb[0])
    nc = ci.shape[0]
    M = _f2(fb, lay, F_MASS, nv, nv)
    eta = _f1(fb, lay, F_ETA, nv)
    text = _f1(fb, lay, F_TAU_EXT, nv)
    tau = _f1(fb, lay, F_TAU, nv)
    fH = _f3(fb, lay, F_FRAME_POSE, nfr, 4, 4)
    nfc = 0
    for i in range(nc):
        nfc += ci[i, 1]
    nlev = breaks.shape[0] - 1
    worst = 0.0
    scale = 0.0
    for k in range(nlev):
        acc = 0.0
        for i in range(breaks[k], breaks[k + 1]):
            e = -c[i]
            for j in range(B.shape[1]):
                e += B[i, j] * x[j]
            acc += e * e
            if k == 0:
                worst = max(worst, abs(e))
                scale = max(scale, abs(c[i]))
        res[k] = np.sqrt(acc)
    acc = 0.0
    for j in range(x.shape[0]):
        acc += x[j] * x[j]
    res[nlev] = np.sqrt(acc)
    # the torque, and the slack of the torque rows (C x = M_i qdd - J_c,i^T f)
    _bounds(fb, lay, ib, q, v)
    nt = nv if ib[I_HAS_TORQUE] else 0
    nbox = ib[I_N_BOX]
    LB = _f1(fb, lay, F_HARD_LB, nt + nbox)
    UB = _f1(fb, lay, F_HARD_UB, nt + nbox)
    best = np.inf
    for i in range(nv):
        acc = 0.0
        for j in range(nv):
            acc += M[i, j] * x[j]
        for j in range(nfc):
            acc -= Jc[j, i] * x[nv + j]
        tau[i] = 0.0 if i < nb else acc + eta[i] - text[i]
        if nb <= i < nt:
            sl = min((UB[i] - acc) / (1.0 + abs(UB[i])), (acc - LB[i]) / (1.0 + abs(LB[i])))
            best = min(best, sl)
    if nbox:
        bi = _i2(ib, I_BOX_ROWS, nbox, 3)
        for k in range(nbox):
            val = x[bi[k, 1]]
            lo, hi = LB[nt + k], UB[nt + k]
            best = min(best, min((hi - val) / (1.0 + abs(hi)), (val - lo) / (1.0 + abs(lo))))
    # the contacts' force rows: U (R^T f) against their bounds
    g = np.empty(6)
    col = 0
    for i in range(nc):
        slot, d, rot, act, nr = ci[i, 0], ci[i, 1], ci[i, 2], ci[i, 3], ci[i, 4]
        cn[i] = 0.0
        if act:
            for k in range(d):
                g[k] = x[nv + col + k]
            if rot:
                for h in range(d // 3):
                    for a in range(3):
                        acc = 0.0
                        for b in range(3):
                            acc += fH[slot, b, a] * x[nv + col + 3 * h + b]
                        g[3 * h + a] = acc
            for k in range(nr):
                val = 0.0
                for j in range(d):
                    val += cU[i, k, j] * g[j]
                lo, hi = clo[i, k], chi[i, k]
                if k == nr - 1:
                    cn[i] = val
                if np.isinf(lo) and np.isinf(hi):
                    continue
                lo = min(_NO_BOUND, max(-_NO_BOUND, lo))
                hi = min(_NO_BOUND, max(-_NO_BOUND, hi))
                best = min(best, min((hi - val) / (1.0 + abs(hi)), (val - lo) / (1.0 + abs(lo))))
        col += d
    wout[0] = best
    wout[2] = worst
    wout[3] = 1.0 + scale


@njit(cache=True)
def wholebody_finish(  # type: ignore[no-untyped-def]
    fb, lay, ib, q, v, wb, ci, cU, clo, chi, Jc, B, c, breaks, x, res, cn, wout
) -> None:
    """Take ``x`` (an answer the exact active set found on :func:`tick_wholebody`'s rows) as
    the tick's: a released contact's force set to exactly zero, then its residuals, torque,
    normal forces and slacks as :func:`tick_wholebody` gives them (``wout[1]`` kept)."""
    nv = ib[I_NV]
    col = nv
    for i in range(ci.shape[0]):
        d = ci[i, 1]
        if not ci[i, 3]:
            for k in range(d):
                x[col + k] = 0.0
        col += d
    _wholebody_tail(fb, lay, ib, q, v, wb, ci, cU, clo, chi, Jc, B, c, breaks, x, res, cn, wout)


@njit(cache=True)
def wholebody_hard_rows(fb, lay, ib, wb, ci, cU, clo, chi, Jc, C, lb, ub, src) -> int:  # type: ignore[no-untyped-def]
    """After :func:`tick_wholebody`: its hard rows ``lb <= C x <= ub`` over ``x = (qdd, f)``
    for the exact active set, in ``CascadeQP``'s order of kinds: the actuated torque rows
    (``M_i qdd - J_c,i^T f``), the box rows on ``qdd``, then each active contact's force rows
    (``U blockdiag(R^T, R^T)`` on its force when ``rotate``, else ``U``); rows with no finite
    side are left out, a missing side is +-1e300.  ``src[r]``: the row's source (torque row
    ``i``, box row ``nt + k``, contact ``i``'s row ``k`` as ``nt + nbox + i * rows + k``).
    Returns the number of rows."""
    nv, nfr, nbox = ib[I_NV], ib[I_N_FRAMES], ib[I_N_BOX]
    nb = int(wb[0])
    nt = nv if ib[I_HAS_TORQUE] else 0
    nx = C.shape[1]
    M = _f2(fb, lay, F_MASS, nv, nv)
    fH = _f3(fb, lay, F_FRAME_POSE, nfr, 4, 4)
    LB = _f1(fb, lay, F_HARD_LB, nt + nbox)
    UB = _f1(fb, lay, F_HARD_UB, nt + nbox)
    nc = ci.shape[0]
    nfc = 0
    for i in range(nc):
        nfc += ci[i, 1]
    r = 0
    for i in range(nb, nt):
        if LB[i] <= -_NO_BOUND and UB[i] >= _NO_BOUND:
            continue
        for j in range(nv):
            C[r, j] = M[i, j]
        for j in range(nfc):
            C[r, nv + j] = -Jc[j, i]
        for j in range(nv + nfc, nx):
            C[r, j] = 0.0
        lb[r], ub[r], src[r] = LB[i], UB[i], i
        r += 1
    if nbox:
        bi = _i2(ib, I_BOX_ROWS, nbox, 3)
        for k in range(nbox):
            lo, hi = LB[nt + k], UB[nt + k]
            if lo <= -_NO_BOUND and hi >= _NO_BOUND:
                continue
            for j in range(nx):
                C[r, j] = 0.0
            C[r, bi[k, 1]] = 1.0
            lb[r], ub[r], src[r] = lo, hi, nt + k
            r += 1
    mr = cU.shape[1]
    col = nv
    for i in range(nc):
        slot, d, rot, act, nrr = ci[i, 0], ci[i, 1], ci[i, 2], ci[i, 3], ci[i, 4]
        if act:
            for k in range(nrr):
                lo, hi = clo[i, k], chi[i, k]
                if np.isinf(lo) and np.isinf(hi):
                    continue
                for j in range(nx):
                    C[r, j] = 0.0
                if rot:
                    for h in range(d // 3):
                        for b in range(3):
                            acc = 0.0
                            for a in range(3):
                                acc += cU[i, k, 3 * h + a] * fH[slot, b, a]
                            C[r, col + 3 * h + b] = acc
                else:
                    for j in range(d):
                        C[r, col + j] = cU[i, k, j]
                lb[r] = min(_NO_BOUND, max(-_NO_BOUND, lo))
                ub[r] = min(_NO_BOUND, max(-_NO_BOUND, hi))
                src[r] = nt + nbox + i * mr + k
                r += 1
        col += d
    return r


# --------------------------------------------------------------------------------------
# The exact hierarchical active set (wbqp.cascade.active_set): Lawson & Hanson's LDP for a
# feasible start, then per level a null-space primal active set in the level's reduced
# coordinates (an orthonormal basis Z of what the levels above leave).  Hand-written
# Householder QR and one-sided Jacobi SVD only (no np.linalg: it costs seconds to compile),
# on one preallocated float and one int workspace (hier_workspace_size gives their sizes).
# --------------------------------------------------------------------------------------

#: Codes of :func:`hier_active_set` (and :func:`ldp`).
HIER_OK, HIER_INFEASIBLE, HIER_NNLS_CAP, HIER_DEAD_ROW, HIER_WORKSPACE = 0, 1, 2, 3, 4
#: A unit row whose part in the free space is below this counts as dependent on the rows that
#: fix it (the equalities and the working set); as ``wbqp.cascade.active_set._DEPENDENT``.
_HIER_DEPENDENT = 1e-8
#: Columns of the per-level table of :func:`hier_active_set`.
LEV_FREEDOM, LEV_RANK, LEV_SOLVED, LEV_CHANGES = 0, 1, 2, 3


@njit(cache=True)
def hier_workspace_size(n: int, nr: int, ml: int) -> tuple[int, int]:
    """Float and int workspace sizes of :func:`hier_active_set` for ``n`` variables, ``nr``
    hard rows and ``ml`` rows in the largest level (the layout is :func:`_hier_layout`'s)."""
    mg = 2 * ml + n
    nc = 2 * nr
    floats = (
        3 * nr * n  # Cn, CZ, (spare)
        + 4 * nr  # lbn, ubn, Cd, Cx
        + 7 * n * n  # Z, Z2, U, CW, Qw, basis, LW
        + ml * n  # A
        + (ml + n) * n  # Lr
        + (ml + n)  # t
        + 2 * mg * n  # G, Gt
        + mg  # rhs
        + mg * n  # svd Wt
        + n * n  # svd V
        + 15 * n  # s, tau, diag, tau2, diag2, y, dr, d, xz, g, gz, lam, col, xs, ltau
        + mg  # scratch of the level's residual
        + (n + 1) * nc  # LDP: E
        + 2 * (n + 1) * (n + 1)  # NNLS: Q, R
        + 4 * (n + 1)  # e, resid, s, v
        + nc  # w
        + n * max(n, ml)
        - n * n  # LW: a level's rows transposed (more than n of them)
        + max(n, ml)  # column norms of the pivoted QR
        + n * (n + nr)
        + (n + nr)  # Z's update: Z^T and the rows' parts, scratch
        + 2 * n * n
        + 2 * n
        + 2 * n  # a regularised step: the stacked factor, rhs, tau, diag
        + 64
    )
    ints = 9 * nr + n + 8
    return floats, ints


@njit(cache=True)
def _hh_step(A, m, p, j, nrm, tau, diag, wv) -> None:  # type: ignore[no-untyped-def]
    """Householder step ``j`` of :func:`_hh_factor` on a column of norm ``nrm > 0`` (its rows
    ``j:m``): the reflector in ``A[j:m, j]``, ``tau[j]``, ``diag[j]``, then ``A[j:, j+1:] -=
    tau v (v^T A[j:, j+1:])`` along the rows (C order; ``wv``: ``p`` floats of scratch)."""
    alpha = -nrm if A[j, j] >= 0.0 else nrm
    A[j, j] -= alpha
    vn = 0.0
    for i in range(j, m):
        vn += A[i, j] * A[i, j]
    t = 2.0 / vn
    tau[j] = t
    diag[j] = alpha
    if j + 1 < p:
        for l in range(j + 1, p):
            wv[l] = 0.0
        for i in range(j, m):
            vi = A[i, j]
            for l in range(j + 1, p):
                wv[l] += vi * A[i, l]
        for i in range(j, m):
            vi = t * A[i, j]
            for l in range(j + 1, p):
                A[i, l] -= vi * wv[l]


@njit(cache=True)
def _hh_factor(A, m, p, tau, diag, wv) -> None:  # type: ignore[no-untyped-def]
    """Householder QR of ``A[:m, :p]`` (``m >= p``) in place: reflector ``j`` in
    ``A[j:m, j]`` (``H_j = I - tau_j v v^T``), ``R``'s strict upper part in ``A``, its diagonal
    in ``diag`` (``wv``: ``p`` floats of scratch)."""
    for j in range(p):
        nrm = 0.0
        for i in range(j, m):
            nrm += A[i, j] * A[i, j]
        nrm = np.sqrt(nrm)
        if nrm == 0.0:
            tau[j] = 0.0
            diag[j] = 0.0
            continue
        _hh_step(A, m, p, j, nrm, tau, diag, wv)


@njit(cache=True)
def _hh_qt(A, m, p, tau, b) -> None:  # type: ignore[no-untyped-def]
    """``b <- Q^T b`` for the reflectors of :func:`_hh_factor`."""
    for j in range(p):
        if tau[j] == 0.0:
            continue
        acc = 0.0
        for i in range(j, m):
            acc += A[i, j] * b[i]
        acc *= tau[j]
        for i in range(j, m):
            b[i] -= acc * A[i, j]


@njit(cache=True)
def _hh_q(A, m, p, tau, b) -> None:  # type: ignore[no-untyped-def]
    """``b <- Q b`` for the reflectors of :func:`_hh_factor`."""
    for j in range(p - 1, -1, -1):
        if tau[j] == 0.0:
            continue
        acc = 0.0
        for i in range(j, m):
            acc += A[i, j] * b[i]
        acc *= tau[j]
        for i in range(j, m):
            b[i] -= acc * A[i, j]


@njit(cache=True)
def _hh_form_q_tail(A, m, p, tau, Q, wv) -> None:  # type: ignore[no-untyped-def]
    """``Q[:m, p:m]`` = the last ``m - p`` columns of the complete orthogonal factor of
    :func:`_hh_factor`'s reflectors (the null space of the factored columns; ``Q[:, :p]`` is
    not touched; ``wv``: ``m`` floats of scratch)."""
    for i in range(m):
        for j in range(p, m):
            Q[i, j] = 1.0 if i == j else 0.0
    for j in range(p - 1, -1, -1):
        t = tau[j]
        if t == 0.0:
            continue
        for l in range(p, m):
            wv[l] = 0.0
        for i in range(j, m):
            vi = A[i, j]
            for l in range(p, m):
                wv[l] += vi * Q[i, l]
        for i in range(j, m):
            vi = t * A[i, j]
            for l in range(p, m):
                Q[i, l] -= vi * wv[l]


@njit(cache=True)
def _hh_qt_rows(A, m, p, tau, X, ncol, w) -> None:  # type: ignore[no-untyped-def]
    """``X[:m, :ncol] <- Q^T X[:m, :ncol]`` for the first ``p`` reflectors of
    :func:`_hh_factor` (in ``A``): :func:`_hh_qt` on ``ncol`` columns at once, along ``X``'s
    rows (``w``: ``ncol`` floats of scratch)."""
    for j in range(p):
        t = tau[j]
        if t == 0.0:
            continue
        for l in range(ncol):
            w[l] = 0.0
        for i in range(j, m):
            vi = A[i, j]
            if vi == 0.0:
                continue
            for l in range(ncol):
                w[l] += vi * X[i, l]
        for i in range(j, m):
            vi = t * A[i, j]
            if vi == 0.0:
                continue
            for l in range(ncol):
                X[i, l] -= vi * w[l]


@njit(cache=True)
def _hh_factor_pivoted(A, m, p, tau, diag, cn, wv, stop) -> int:  # type: ignore[no-untyped-def]
    """Householder QR of ``A[:m, :p]`` with column pivoting (Businger & Golub), in place as
    :func:`_hh_factor` (columns swapped in ``A`` as they are chosen): at step ``j`` the
    remaining column of largest norm leads.  Stops before a step whose largest remaining
    column norm is at most ``stop``; returns the steps taken ``r``, with ``cn[0]`` = the
    Frobenius norm of what is left (``A[r:m, r:p]``: at least the ``(r+1)``-th singular
    value).  ``A[:, :r]``'s span is then ``Q[:, :r]``'s (``cn``, ``wv``: ``p`` floats)."""
    r = 0
    tail = 0.0
    for j in range(min(m, p)):
        for l in range(j, p):
            cn[l] = 0.0
        for i in range(j, m):
            for l in range(j, p):
                cn[l] += A[i, l] * A[i, l]
        best = j
        tail = 0.0
        for l in range(j, p):
            tail += cn[l]
            if cn[l] > cn[best]:
                best = l
        if not cn[best] > stop * stop:
            break
        if best != j:
            for i in range(m):
                a = A[i, j]
                A[i, j] = A[i, best]
                A[i, best] = a
        _hh_step(A, m, p, j, np.sqrt(cn[best]), tau, diag, wv)
        r += 1
        tail = 0.0
    cn[0] = np.sqrt(tail)
    return r


@njit(cache=True)
def _tri_inverse_bound(A, p, diag, col) -> float:  # type: ignore[no-untyped-def]
    """``1 / ||R^-1||_F`` for the triangular factor of :func:`_hh_factor` (strict upper part
    in ``A``, diagonal ``diag``): a lower bound on its smallest singular value (0: singular)."""
    total = 0.0
    for j in range(p):
        for i in range(p - 1, -1, -1):
            if i > j:
                col[i] = 0.0
                continue
            acc = 1.0 if i == j else 0.0
            for l in range(i + 1, j + 1):
                acc -= A[i, l] * col[l]
            if diag[i] == 0.0:
                return 0.0
            col[i] = acc / diag[i]
            total += col[i] * col[i]
    if not np.isfinite(total) or total <= 0.0:
        return 0.0
    return 1.0 / np.sqrt(total)


@njit(cache=True)
def _min_norm_lstsq(G, mg, p, rhs, rtol, ref, y, gbuf, wbuf, vbuf, s, tau, diag, col) -> int:  # type: ignore[no-untyped-def]
    """``y`` = the minimum-norm least-squares solution of ``G[:mg, :p] y = rhs`` with the rank
    rule of ``wbqp._linalg.cutoff`` (singular values above ``rtol * max(sigma_max, ref)``
    count).  Returns the rank.  ``G`` and ``rhs`` are overwritten.

    A Householder QR first: when ``1 / ||R^-1||_F`` (a lower bound on the smallest singular
    value) is above twice ``rtol * max(||G||_F, ref)`` (at least the cut-off), every singular
    value counts and the QR solution is the SVD's.  Otherwise one-sided Jacobi.  ``gbuf``,
    ``wbuf`` (``mg p`` floats each) and ``vbuf`` (``min(mg, p)^2``) are scratch.
    """
    for j in range(p):
        y[j] = 0.0
    if p == 0 or mg == 0:
        return 0
    fg = 0.0
    for i in range(mg):
        for j in range(p):
            fg += G[i, j] * G[i, j]
    fg = np.sqrt(fg)
    need = 2.0 * rtol * max(fg, ref, 1e-300)
    if mg >= p:  # tall: G = Q R, y = R^-1 (Q^T rhs)[:p]
        Gt = gbuf[: mg * p].reshape((mg, p))
        for i in range(mg):  # (the SVD fallback reads G: factor a copy)
            for j in range(p):
                Gt[i, j] = G[i, j]
        _hh_factor(Gt, mg, p, tau, diag, col)
        if _tri_inverse_bound(Gt, p, diag, col) > need:
            _hh_qt(Gt, mg, p, tau, rhs)
            for i in range(p - 1, -1, -1):
                acc = rhs[i]
                for l in range(i + 1, p):
                    acc -= Gt[i, l] * y[l]
                y[i] = acc / diag[i]
            return p
        # one-sided Jacobi on R^T (p x p: G = Q R has R's singular values and right singular
        # vectors; the least squares reads R y = (Q^T rhs)[:p])
        _hh_qt(Gt, mg, p, tau, rhs)
        Rt = gbuf[: p * p].reshape((p, p))  # (R in Gt's first p rows: transposed in place)
        for i in range(p):
            for j in range(i + 1, p):
                Rt[j, i] = Rt[i, j]
                Rt[i, j] = 0.0
            Rt[i, i] = diag[i]
        Wt = wbuf[: p * p].reshape((p, p))
        V = vbuf[: p * p].reshape((p, p))
        _row_svd(Rt, p, p, Wt, V, s)  # R V = Wt (p x p), R = Wt V^T
        smax = 0.0
        for j in range(p):
            smax = max(smax, s[j])
        tol = rtol * max(smax, ref, 1e-300)
        rank = 0
        for j in range(p):
            if s[j] <= tol:
                continue
            rank += 1
            acc = 0.0
            for i in range(p):
                acc += Wt[i, j] * rhs[i]
            acc /= s[j] * s[j]
            for i in range(p):
                y[i] += V[i, j] * acc
        return rank
    # wide: G^T = Q R (p x mg), G = R^T Q_1^T, y = Q_1 R^-T rhs
    Gt = gbuf[: p * mg].reshape((p, mg))
    for i in range(p):
        for j in range(mg):
            Gt[i, j] = G[j, i]
    _hh_factor(Gt, p, mg, tau, diag, col)
    if _tri_inverse_bound(Gt, mg, diag, col) > need:
        for i in range(mg):  # R^T w = rhs (forward substitution)
            acc = rhs[i]
            for l in range(i):
                acc -= Gt[l, i] * y[l]
            y[i] = acc / diag[i]
        for i in range(mg, p):
            y[i] = 0.0
        _hh_q(Gt, p, mg, tau, y)
        return mg
    Wt = wbuf[: p * mg].reshape((p, mg))
    V = vbuf[: mg * mg].reshape((mg, mg))
    _row_svd(G, mg, p, Wt, V, s)  # G^T V = Wt (p x mg)
    smax = 0.0
    for j in range(mg):
        smax = max(smax, s[j])
    tol = rtol * max(smax, ref, 1e-300)
    rank = 0
    for j in range(mg):
        if s[j] <= tol:
            continue
        rank += 1
        acc = 0.0
        for i in range(mg):
            acc += V[i, j] * rhs[i]
        acc /= s[j] * s[j]
        for i in range(p):
            y[i] += Wt[i, j] * acc
    return rank


@njit(cache=True)
def _ridge_lstsq(G, q, p, rhs, wr, y, Gt, S, r2, z, tau, diag, tau_s, diag_s, col) -> None:  # type: ignore[no-untyped-def]
    """``y <- y + z``, ``z = argmin ||G z - (rhs - G y)||^2 + wr^2 ||z||^2`` for ``G`` =
    ``G[:q, :p]`` with ``q < p`` and ``wr > 0``, in ``q`` dimensions and by orthogonal steps
    only: with ``G^T = Q_1 R`` (Householder, in ``Gt``: ``p x q``) the answer is ``z = Q_1
    u``, ``u`` the least squares of ``[R^T; wr I] u = [rhs - G y; 0]`` (a QR of that
    ``2q x q`` stack in ``S``; ``r2``: ``2q`` floats, ``z``: ``p``, ``col``: ``q``)."""
    for i in range(q):
        acc = rhs[i]
        for a in range(p):
            acc -= G[i, a] * y[a]
        r2[i] = acc
        r2[q + i] = 0.0
    for a in range(p):
        for i in range(q):
            Gt[a, i] = G[i, a]
    _hh_factor(Gt, p, q, tau, diag, col)
    for i in range(q):  # S = [R^T; wr I]: R's strict upper part in Gt, its diagonal in diag
        for j in range(q):
            S[i, j] = Gt[j, i] if j < i else (diag[i] if j == i else 0.0)
            S[q + i, j] = wr if i == j else 0.0
    _hh_factor(S, 2 * q, q, tau_s, diag_s, col)
    _hh_qt(S, 2 * q, q, tau_s, r2)
    for i in range(q - 1, -1, -1):  # (diag_s: nonzero, the stack has full column rank)
        acc = r2[i]
        for l in range(i + 1, q):
            acc -= S[i, l] * z[l]
        z[i] = acc / diag_s[i]
    for a in range(q, p):
        z[a] = 0.0
    _hh_q(Gt, p, q, tau, z)
    for a in range(p):
        y[a] += z[a]


@njit(cache=True)
def _mgs_add(Q, R, p, nrow, v, col) -> bool:  # type: ignore[no-untyped-def]
    """Append ``v`` (column ``col`` of the factored matrix) to the thin QR ``Q[:, :p] R``
    (Gram-Schmidt, twice); ``False`` (nothing added) when it is dependent on them."""
    vn0 = 0.0
    for i in range(nrow):
        vn0 += v[i] * v[i]
    vn0 = np.sqrt(vn0)
    for l in range(p):
        R[l, p] = 0.0
    for _ in range(2):
        for l in range(p):
            h = 0.0
            for i in range(nrow):
                h += Q[i, l] * v[i]
            R[l, p] += h
            for i in range(nrow):
                v[i] -= h * Q[i, l]
    vn = 0.0
    for i in range(nrow):
        vn += v[i] * v[i]
    vn = np.sqrt(vn)
    if not vn > 1e-12 * vn0:
        return False
    for i in range(nrow):
        Q[i, p] = v[i] / vn
    R[p, p] = vn
    return True


@njit(cache=True)
def nnls(E, nrow, ncol, e, w, Q, R, P, flag, s, resid, v, maxiter) -> int:  # type: ignore[no-untyped-def]
    """Lawson & Hanson's NNLS: ``w[:ncol] >= 0`` minimising ``||E[:nrow, :ncol] w - e||``.

    The passive set's columns are kept as a thin QR (Gram-Schmidt, grown by one column at a
    time; rebuilt when columns leave).  A column that would enter dependent on the passive
    ones, or with a non-positive coefficient, is passed over until the next entry (as in
    the original's ``ztest``).  ``resid`` ends as ``e - E w``.  Returns 0, or 1 when the
    iteration cap ``maxiter`` was reached.
    """
    for j in range(ncol):
        w[j] = 0.0
        flag[j] = 0
    for i in range(nrow):
        resid[i] = e[i]
    tol = 10.0 * max(nrow, ncol) * 2.220446049250313e-16
    p = 0
    it = 0
    while p < min(nrow, ncol):
        best = tol
        j = -1
        for k in range(ncol):
            if flag[k] != 0:
                continue
            acc = 0.0
            for i in range(nrow):
                acc += E[i, k] * resid[i]
            if acc > best:
                best = acc
                j = k
        if j < 0:
            break
        for i in range(nrow):
            v[i] = E[i, j]
        if not _mgs_add(Q, R, p, nrow, v, j):
            flag[j] = 2
            continue
        P[p] = j
        p += 1
        _nnls_ls(Q, R, p, nrow, e, s)
        if not s[p - 1] > 0.0:
            p -= 1
            flag[j] = 2
            continue
        flag[j] = 1
        while True:
            it += 1
            if it > maxiter:
                return 1
            alpha = 2.0
            ab = -1
            for a in range(p):
                if s[a] <= 0.0:
                    wa = w[P[a]]
                    den = wa - s[a]
                    al = wa / den if den > 0.0 else 0.0
                    if al < alpha:
                        alpha = al
                        ab = a
            if ab < 0:
                for a in range(p):
                    w[P[a]] = s[a]
                break
            keep = 0
            for a in range(p):  # move towards s; the blocking column (and any at 0) leaves
                k = P[a]
                w[k] += alpha * (s[a] - w[k])
                if a == ab or w[k] <= 0.0:
                    w[k] = 0.0
                    flag[k] = 0
                else:
                    P[keep] = k
                    keep += 1
            p = 0
            for a in range(keep):  # rebuild the thin QR of the columns left
                k = P[a]
                for i in range(nrow):
                    v[i] = E[i, k]
                if _mgs_add(Q, R, p, nrow, v, k):
                    P[p] = k
                    p += 1
                else:
                    w[k] = 0.0
                    flag[k] = 0
            _nnls_ls(Q, R, p, nrow, e, s)
        for k in range(ncol):
            if flag[k] == 2:
                flag[k] = 0
        for i in range(nrow):
            acc = e[i]
            for a in range(p):
                acc -= E[i, P[a]] * w[P[a]]
            resid[i] = acc
    return 0


@njit(cache=True)
def _nnls_ls(Q, R, p, nrow, e, s) -> None:  # type: ignore[no-untyped-def]
    """``s[:p] = R^-1 Q^T e``: the least squares of the passive columns."""
    for a in range(p):
        acc = 0.0
        for i in range(nrow):
            acc += Q[i, a] * e[i]
        s[a] = acc
    for a in range(p - 1, -1, -1):
        acc = s[a]
        for l in range(a + 1, p):
            acc -= R[a, l] * s[l]
        s[a] = acc / R[a, a]


@njit(cache=True)
def ldp(Cn, lbn, ubn, live, nr, n, x0, x, held, nheld, fw, iw) -> int:  # type: ignore[no-untyped-def]
    """The point ``x`` of ``lbn <= Cn x <= ubn`` (unit rows, a missing side infinite; rows with
    ``live[i] == 0`` ignored) nearest ``x0``: Lawson & Hanson's least-distance programming
    (*Solving Least Squares Problems*, ch. 23).  With ``u = x - x0`` the rows read
    ``G u >= h``; the NNLS problem ``min ||E w - e||``, ``E = [G^T; h^T]``, ``e = e_{n+1}``,
    gives ``u = -r[:n] / r[n]`` from its residual ``r = E w - e``, or proves the rows
    infeasible when ``r = 0``.  The rows with ``w > 0`` hold at their bounds: their indices
    ``held[:nheld[0]]`` with sides (``held[nr + a]``: +1 upper, -1 lower).

    Workspace: ``fw`` of at least ``(n + 1) (2 nr + 2 n + 6) + 2 nr`` floats, ``iw`` of
    ``4 nr + n + 2`` ints.  Returns ``HIER_OK``, ``HIER_INFEASIBLE`` or ``HIER_NNLS_CAP``.
    """
    nc = 0
    cols = iw[: 2 * nr]
    for i in range(nr):
        if not live[i]:
            continue
        if np.isfinite(ubn[i]):
            cols[nc] = i + 1  # (upper side: +(i + 1), lower: -(i + 1))
            nc += 1
        if np.isfinite(lbn[i]):
            cols[nc] = -(i + 1)
            nc += 1
    for j in range(n):
        x[j] = x0[j]
    nheld[0] = 0
    n1 = n + 1
    o = 0
    E = fw[o : o + n1 * max(nc, 1)].reshape((n1, max(nc, 1)))
    o += n1 * max(nc, 1)
    e = fw[o : o + n1]
    o += n1
    resid = fw[o : o + n1]
    o += n1
    s = fw[o : o + n1]
    o += n1
    v = fw[o : o + n1]
    o += n1
    w = fw[o : o + max(nc, 1)]
    o += max(nc, 1)
    Q = fw[o : o + n1 * n1].reshape((n1, n1))
    o += n1 * n1
    R = fw[o : o + n1 * n1].reshape((n1, n1))
    o += n1 * n1
    hpos = 0.0
    for a in range(nc):
        i = abs(cols[a]) - 1
        cx = 0.0
        for j in range(n):
            cx += Cn[i, j] * x0[j]
        if cols[a] > 0:  # -C u >= Cx0 - ub
            h = cx - ubn[i]
            for j in range(n):
                E[j, a] = -Cn[i, j]
        else:  # C u >= lb - Cx0
            h = lbn[i] - cx
            for j in range(n):
                E[j, a] = Cn[i, j]
        hpos = max(hpos, h)
        E[n, a] = h
    if nc == 0 or hpos <= 0.0:
        return HIER_OK
    # (h in units of the largest violation: a row violated by 1e-9 next to rows 1e3 inside
    # their bounds must still reach NNLS's tolerance)
    scale = hpos
    for a in range(nc):
        E[n, a] /= scale
    for i in range(n1):
        e[i] = 0.0
    e[n] = 1.0
    P = iw[2 * nr : 2 * nr + n1]
    flag = iw[2 * nr + n1 : 4 * nr + n1 + 1]
    code = nnls(E, n1, nc, e, w, Q, R, P, flag, s, resid, v, 50 * nc)
    if code:
        return HIER_NNLS_CAP
    # r = E w - e = -resid
    rn = -resid[n]
    if abs(rn) <= 1e-12:
        return HIER_INFEASIBLE
    for j in range(n):
        x[j] = x0[j] - scale * (-resid[j]) / rn
    k = 0
    for a in range(nc):
        if w[a] > 0.0:
            held[k] = abs(cols[a]) - 1
            held[nr + k] = 1 if cols[a] > 0 else -1
            k += 1
    nheld[0] = k
    return HIER_OK


@njit(cache=True)
def _hier_cz(Cn, Z, n, f, i, CZ, czok, stamp) -> None:  # type: ignore[no-untyped-def]
    """``CZ[i, :f] = Cn[i] Z[:, :f]`` unless already formed for this level (``stamp``)."""
    if czok[i] == stamp:
        return
    for j in range(f):
        CZ[i, j] = 0.0
    for l in range(n):
        cl = Cn[i, l]
        if cl == 0.0:
            continue
        for j in range(f):
            CZ[i, j] += cl * Z[l, j]
    czok[i] = stamp


@njit(cache=True)
def hier_active_set(  # type: ignore[no-untyped-def]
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
    mu,
    cap,
    x,
    lev,
    order,
    side,
    fw,
    iw,
) -> int:
    """The lexicographic optimum of the levels ``B[breaks[k]:breaks[k+1]]`` (then a final
    ``min ||x||^2`` level) under the hard rows ``lb <= C x <= ub`` (a missing side as
    ``+-1e300``), as documented in :mod:`wbqp.cascade.active_set`.

    ``deps > 0``: the levels from ``first_damped`` on are damped (``(deps, dlam)``); ``mu >= 0``:
    they are regularised towards ``x_ref``.  ``cap``: working-set changes allowed per level.
    Outputs: ``x``; ``lev[k]`` = (freedom, rank, solved, changes) per level (``nlev + 1``
    rows); the final working set as ``order[:n_active]`` (hard-row indices, in the order they
    joined) with ``side[row]`` = +1 (upper), -1 (lower), 0 (not held).  Returns ``n_active``
    (>= 0), or ``-HIER_INFEASIBLE`` / ``-HIER_NNLS_CAP`` (no feasible start: no certificate
    either way) / ``-HIER_DEAD_ROW`` (a row without coefficients excludes zero) /
    ``-HIER_WORKSPACE`` (too small: see :func:`hier_workspace_size`).  ``iw[-1]`` is 1 when the
    levels' answer ended outside a row by more than round-off and the nearest point of the
    rows replaced it (feasible, but the levels' optimum is then not certified).
    """
    n = B.shape[1]
    nr = C.shape[0]
    nlev = breaks.shape[0] - 1
    ml = 0
    for k in range(nlev):
        ml = max(ml, breaks[k + 1] - breaks[k])
    need_f, need_i = hier_workspace_size(n, nr, ml)
    if fw.shape[0] < need_f or iw.shape[0] < need_i:
        return -HIER_WORKSPACE
    mg = 2 * ml + n
    o = 0
    Cn = fw[o : o + nr * n].reshape((nr, n))
    o += nr * n
    CZ = fw[o : o + nr * n].reshape((nr, n))
    o += 2 * nr * n
    lbn = fw[o : o + nr]
    o += nr
    ubn = fw[o : o + nr]
    o += nr
    Cd = fw[o : o + nr]
    o += nr
    o += nr  # (spare)
    Z = fw[o : o + n * n].reshape((n, n))
    o += n * n
    o += n * n  # (spare)
    U = fw[o : o + n * n].reshape((n, n))
    o += n * n
    CW = fw[o : o + n * n].reshape((n, n))
    o += n * n
    Qw = fw[o : o + n * n].reshape((n, n))
    o += n * n
    basis = fw[o : o + n * n].reshape((n, n))
    o += n * n
    A = fw[o : o + ml * n].reshape((max(ml, 0), n))
    o += ml * n
    Lr = fw[o : o + (ml + n) * n].reshape((ml + n, n))
    o += (ml + n) * n
    t = fw[o : o + ml + n]
    o += ml + n
    G = fw[o : o + mg * n].reshape((mg, n))
    o += mg * n
    gbuf = fw[o : o + mg * n]
    o += mg * n
    rhs = fw[o : o + mg]
    o += mg
    sWt = fw[o : o + mg * n]
    o += mg * n
    sV = fw[o : o + n * n]
    o += n * n
    sv = fw[o : o + n]
    o += n
    tau = fw[o : o + n]
    o += n
    diag = fw[o : o + n]
    o += n
    tau2 = fw[o : o + n]
    o += n
    diag2 = fw[o : o + n]
    o += n
    y = fw[o : o + n]
    o += n
    dr = fw[o : o + n]
    o += n
    d = fw[o : o + n]
    o += n
    xz = fw[o : o + n]
    o += n
    g = fw[o : o + n]
    o += n
    gz = fw[o : o + n]
    o += n
    lam = fw[o : o + n]
    o += n
    col = fw[o : o + max(n, mg)]
    o += n + mg
    xs = fw[o : o + n]
    o += n
    LW = fw[o : o + n * max(n, ml)]  # (the level's reflectors: Z's update below it)
    o += n * max(n, ml)
    ltau = fw[o : o + n]
    o += n
    cnb = fw[o : o + max(n, ml)]
    o += max(n, ml)
    Xz = fw[o : o + n * (n + nr)]
    o += n * (n + nr)
    wz = fw[o : o + n + nr]
    o += n + nr
    Sr = fw[o : o + 2 * n * n]
    o += 2 * n * n
    r2 = fw[o : o + 2 * n]
    o += 2 * n
    tau3 = fw[o : o + n]
    o += n
    diag3 = fw[o : o + n]
    o += n
    rest = fw[o:]
    live = iw[:nr]
    held = iw[nr : 3 * nr]
    nheld = iw[3 * nr : 3 * nr + 1]
    czok = iw[3 * nr + 1 : 4 * nr + 1]  # (k + 1 where CZ's row is Z^T Cn's at level k)
    czr = iw[4 * nr + 1 : 5 * nr + 1]  # (the rows whose parts follow Z's update)
    iwl = iw[5 * nr + 1 :]
    # unit rows; a row with no coefficients is a constant: 0 must lie in its range
    for i in range(nr):
        nrm = 0.0
        for j in range(n):
            nrm += C[i, j] * C[i, j]
        nrm = np.sqrt(nrm)
        side[i] = 0
        if nrm > 0.0:
            live[i] = 1
            for j in range(n):
                Cn[i, j] = C[i, j] / nrm
            lbn[i] = lb[i] / nrm if lb[i] > -_NO_BOUND else -np.inf
            ubn[i] = ub[i] / nrm if ub[i] < _NO_BOUND else np.inf
        else:
            live[i] = 0
            if lb[i] > 0.0 or ub[i] < 0.0:
                return -HIER_DEAD_ROW
            for j in range(n):
                Cn[i, j] = 0.0
            lbn[i] = -np.inf
            ubn[i] = np.inf
    for i in range(nr):
        czok[i] = 0
    iw[iw.shape[0] - 1] = 0  # (1: the final nearest point replaced the levels' answer)
    code = ldp(Cn, lbn, ubn, live, nr, n, x_start, x, held, nheld, rest, iwl)
    if code:
        return -code
    nw = 0
    for a in range(nheld[0]):
        r = held[a]
        if side[r] == 0:
            order[nw] = r
            nw += 1
        side[r] = held[nr + a]
    for i in range(n):
        for j in range(n):
            Z[i, j] = 1.0 if i == j else 0.0
    f = n
    failed = -1
    for k in range(nlev + 1):
        ident = k == nlev
        lev[k, LEV_FREEDOM] = f
        lev[k, LEV_RANK] = 0
        lev[k, LEV_SOLVED] = 0
        lev[k, LEV_CHANGES] = 0
        if failed >= 0 and not ident:
            continue
        r0 = 0 if ident else breaks[k]
        m = n if ident else breaks[k + 1] - r0
        if ident:
            ref = np.sqrt(n)
        else:
            ref = 0.0
            for i in range(m):
                for j in range(n):
                    ref += B[r0 + i, j] * B[r0 + i, j]
            ref = np.sqrt(ref)
        if f == 0:
            lev[k, LEV_SOLVED] = 1
            continue
        damped = first_damped <= k < nlev
        nL = 0
        nreg = 0  # (the regularisation's rows: Lr's last, wr times the identity)
        wr = 0.0
        lwc = 0
        rank_e = f
        if not ident:
            for i in range(m):  # A = B_k Z
                for j in range(f):
                    A[i, j] = 0.0
                for l in range(n):
                    bl = B[r0 + i, l]
                    if bl == 0.0:
                        continue
                    for j in range(f):
                        A[i, j] += bl * Z[l, j]
            # the level's rank in the reduced coordinates: a Householder QR of ``A^T`` with
            # column pivoting first, stopped where what is left is below a thousandth of the
            # cut-off ``rtol ||B_k||``.  With ``r`` steps, the rank is certified ``r`` (no SVD
            # needed) when ``1 / ||R_11^-1||_F`` (at most the r-th singular value) is above
            # twice the cut-off (and the damping threshold) and what is left (at least the
            # (r+1)-th) is below half of it and 1e-10 of the former: every kept direction
            # counts undamped, the rest would be cut, and the reflectors' span is the SVD's
            # row space to 1e-10.  (``sigma_max <= ||B_k Z|| <= ||B_k||_F``: the cut-off and
            # scale are ``ref``'s.)
            scale = ref
            cut = rtol * max(ref, 1e-300)
            need = 2.0 * max(cut, deps * ref if damped else 0.0)
            certified = False
            lwc = m  # (the level's reflectors: the columns of LW's layout)
            Wq = LW[: f * m].reshape((f, m))
            for i in range(f):
                for j in range(m):
                    Wq[i, j] = A[j, i]
            rk = _hh_factor_pivoted(Wq, f, m, ltau, diag, cnb, col, 1e-3 * cut)
            left = cnb[0]
            if left <= 0.5 * cut:
                if rk == 0:
                    rank_e = 0
                    certified = True
                else:
                    lo = _tri_inverse_bound(Wq, rk, diag, col)
                    if lo > need and left <= 1e-10 * lo:
                        rank_e = rk
                        certified = True
            if not certified:
                # the level's singular values and row space in the reduced coordinates (U)
                if m <= f:  # A^T V = Wt: the row space in Wt's columns (norms: the values)
                    Wk = sWt[: f * m].reshape((f, m))
                    _row_svd(A, m, f, Wk, sV[: m * m].reshape((m, m)), sv)
                else:  # A = Q R, R V = Wt: the right singular vectors in V's columns
                    Wq = gbuf[: m * f].reshape((m, f))
                    for i in range(m):
                        for j in range(f):
                            Wq[i, j] = A[i, j]
                    _hh_factor(Wq, m, f, tau, diag, col)
                    Rt = gbuf[: f * f].reshape((f, f))  # (R in Wq's first f rows: R^T)
                    for i in range(f):
                        for j in range(i + 1, f):
                            Rt[j, i] = Rt[i, j]
                            Rt[i, j] = 0.0
                        Rt[i, i] = diag[i]
                    Wk = sV[: f * f].reshape((f, f))
                    _row_svd(Rt, f, f, sWt[: f * f].reshape((f, f)), Wk, sv)
                nsv = min(m, f)
                smax = 0.0
                for j in range(nsv):
                    smax = max(smax, sv[j])
                tol = rtol * max(smax, ref, 1e-300)
                scale = max(smax, ref)
                rank_e = 0
                for j in range(nsv):
                    if sv[j] <= tol:
                        continue
                    inv = 1.0 / sv[j] if m <= f else 1.0
                    for i in range(f):
                        U[i, rank_e] = Wk[i, j] * inv
                    if damped and deps > 0.0 and sv[j] < deps * scale:
                        q = sv[j] / (deps * scale)
                        lw = np.sqrt((dlam * scale) ** 2 * (1.0 - q * q))
                        for i in range(f):
                            Lr[nL, i] = lw * U[i, rank_e]
                        t[nL] = 0.0
                        nL += 1
                    rank_e += 1
                # a complete basis whose first rank_e columns span the kept directions (the
                # reflectors of their QR, kept implicit in LW)
                lwc = rank_e
                if rank_e:
                    Wl = LW[: f * rank_e].reshape((f, rank_e))
                    for i in range(f):
                        for j in range(rank_e):
                            Wl[i, j] = U[i, j]
                    _hh_factor(Wl, f, rank_e, ltau, diag, col)
            if damped and mu >= 0.0 and rank_e:
                # every move away from the unconstrained answer costs (mu s_max)^2 |d|^2
                wr = mu * scale
                nreg = f
                for a in range(f):
                    for i in range(f):
                        Lr[nL + a, i] = wr if a == i else 0.0
                    acc = 0.0
                    for l in range(n):
                        acc += Z[l, a] * x_ref[l]
                    t[nL + a] = wr * acc
                nL += f
        lev[k, LEV_RANK] = rank_e
        fl = 0.0
        for a in range(nL):
            for i in range(f):
                fl += Lr[a, i] * Lr[a, i]
        fl = np.sqrt(fl)
        # the rows' parts in the free space (formed when needed: the working set's, and a
        # blocking candidate's); the working set's implied rows leave it
        for a in range(nw):
            _hier_cz(Cn, Z, n, f, order[a], CZ, czok, k + 1)
        keep = 0
        for a in range(nw):
            r = order[a]
            for j in range(f):
                col[j] = CZ[r, j]
            for _ in range(2):
                for b in range(keep):
                    h = 0.0
                    for j in range(f):
                        h += basis[b, j] * col[j]
                    for j in range(f):
                        col[j] -= h * basis[b, j]
            nv = 0.0
            for j in range(f):
                nv += col[j] * col[j]
            nv = np.sqrt(nv)
            if nv > _HIER_DEPENDENT and keep < f:
                for j in range(f):
                    basis[keep, j] = col[j] / nv
                order[keep] = r
                keep += 1
            else:
                side[r] = 0
        nw = keep
        solved = False
        for _it in range(cap + 1):
            qn = nw
            if qn > f:
                break
            # the moves that keep the working set: the last columns of a complete QR of CW
            for a in range(qn):
                r = order[a]
                sg = float(side[r])
                for j in range(f):
                    CW[j, a] = sg * CZ[r, j]
            # (kept implicit, as reflectors; its last columns formed only for the rows of Lr)
            _hh_factor(CW, f, qn, tau, diag, col)
            p = f - qn
            for j in range(f):
                xz[j] = 0.0
            for l in range(n):
                xl = x[l]
                for j in range(f):
                    xz[j] += Z[l, j] * xl
            if ident:  # d = N N^T (0 - x)
                for j in range(f):
                    dr[j] = xz[j]
                _hh_qt(CW, f, qn, tau, dr)
                for a in range(p):
                    y[a] = -dr[qn + a]
            elif p > 0:
                for i in range(m):
                    for j in range(f):
                        dr[j] = A[i, j]
                    _hh_qt(CW, f, qn, tau, dr)
                    for a in range(p):
                        G[i, a] = dr[qn + a]
                    acc = c[r0 + i]
                    for l in range(n):
                        acc -= B[r0 + i, l] * x[l]
                    rhs[i] = acc
                # a regularised level with fewer other rows than moves: the regularisation's
                # rows ``wr N y ~ wr N^T (Z^T x_ref - xz)`` (N's columns orthonormal) make the
                # step a ridge regression of the other q rows about ``y0 = N^T (...)``, solved
                # in q dimensions (:func:`_ridge_lstsq`) where every singular value of the
                # stacked rows (at least wr) counts under the rank rule (as the QR below finds)
                nd = nL - nreg
                q = m + nd
                ridge = False
                if nreg and q < p:
                    fld = 0.0
                    for b in range(nd):
                        for j in range(f):
                            fld += Lr[b, j] * Lr[b, j]
                    bound = np.sqrt(ref * ref + fld + wr * wr * p)
                    ridge = wr > 2.0 * rtol * max(bound, ref)
                if ridge:
                    for b in range(nd):
                        acc = t[b]
                        for j in range(f):
                            dr[j] = Lr[b, j]
                            acc -= Lr[b, j] * xz[j]
                        rhs[m + b] = acc
                        _hh_qt(CW, f, qn, tau, dr)
                        for a in range(p):
                            G[m + b, a] = dr[qn + a]
                    for j in range(f):
                        dr[j] = t[nd + j] / wr - xz[j]
                    _hh_qt(CW, f, qn, tau, dr)
                    for a in range(p):
                        y[a] = dr[qn + a]
                    Gt = gbuf[: p * q].reshape((p, q))
                    S = Sr[: 2 * q * q].reshape((2 * q, q))
                    _ridge_lstsq(G, q, p, rhs, wr, y, Gt, S, r2, g, tau2, diag2, tau3, diag3, col)
                else:
                    if nL:
                        _hh_form_q_tail(CW, f, qn, tau, Qw, col)
                    for b in range(nL):
                        for a in range(p):
                            G[m + b, a] = 0.0
                        for j in range(f):
                            lbj = Lr[b, j]
                            if lbj == 0.0:
                                continue
                            for a in range(p):
                                G[m + b, a] += lbj * Qw[j, qn + a]
                        acc = t[b]
                        for j in range(f):
                            acc -= Lr[b, j] * xz[j]
                        rhs[m + b] = acc
                    _min_norm_lstsq(
                        G, m + nL, p, rhs, rtol, ref, y, gbuf, sWt, sV, sv, tau2, diag2, col
                    )
            dn = 0.0
            xn = 0.0
            for j in range(qn):
                dr[j] = 0.0
            for a in range(p):
                dr[qn + a] = y[a]
            _hh_q(CW, f, qn, tau, dr)
            for l in range(n):
                acc = 0.0
                for j in range(f):
                    acc += Z[l, j] * dr[j]
                d[l] = acc
                dn += acc * acc
                xn += x[l] * x[l]
            dn = np.sqrt(dn)
            if p > 0 and dn > 1e-14 * (1.0 + np.sqrt(xn)):
                # ratio test: the first row the step would cross (rows with no reach into
                # the moves the working set allows are constant along them: no block)
                alpha = 1.0
                block = -1
                for i in range(nr):
                    if side[i] != 0 or not live[i]:
                        continue
                    cd = 0.0
                    cx = 0.0
                    for l in range(n):
                        cd += Cn[i, l] * d[l]
                        cx += Cn[i, l] * x[l]
                    if not abs(cd) > 1e-12 * dn:
                        continue
                    room = ubn[i] - cx if cd > 0.0 else cx - lbn[i]
                    ai = max(room, 0.0) / abs(cd)
                    if not ai < alpha:
                        continue
                    _hier_cz(Cn, Z, n, f, i, CZ, czok, k + 1)
                    for j in range(f):
                        g[j] = CZ[i, j]  # (g: scratch here)
                    _hh_qt(CW, f, qn, tau, g)
                    reach = 0.0
                    for a in range(p):
                        reach += g[qn + a] * g[qn + a]
                    if np.sqrt(reach) > _HIER_DEPENDENT:
                        alpha = ai
                        block = i
                        Cd[0] = cd
                for l in range(n):
                    x[l] += alpha * d[l]
                if block >= 0:
                    side[block] = 1 if Cd[0] > 0.0 else -1
                    order[nw] = block
                    nw += 1
                    lev[k, LEV_CHANGES] += 1
                    continue
            # stationary on this working set: the multipliers of its rows
            if nw == 0:
                solved = True
                break
            rn = 0.0
            bxn = 0.0
            cn = 0.0
            for l in range(n):
                g[l] = 0.0
            for i in range(m):
                bx = 0.0
                if ident:
                    bx = x[i]
                    ci = 0.0
                else:
                    for l in range(n):
                        bx += B[r0 + i, l] * x[l]
                    ci = c[r0 + i]
                ri = bx - ci
                rn += ri * ri
                bxn += bx * bx
                cn += ci * ci
                if ident:
                    g[i] += ri
                else:
                    for l in range(n):
                        g[l] += B[r0 + i, l] * ri
            scale_r = ref * np.sqrt(rn)
            scale_g = ref * (np.sqrt(bxn) + np.sqrt(cn))
            for j in range(f):
                gz[j] = 0.0
            for l in range(n):
                gl = g[l]
                for j in range(f):
                    gz[j] += Z[l, j] * gl
            if nL:
                for j in range(f):
                    xz[j] = 0.0
                for l in range(n):
                    xl = x[l]
                    for j in range(f):
                        xz[j] += Z[l, j] * xl
                lxn = 0.0
                for b in range(nL):
                    acc = -t[b]
                    for j in range(f):
                        acc += Lr[b, j] * xz[j]
                    lxn += acc * acc
                    for j in range(f):
                        gz[j] += Lr[b, j] * acc
                scale_r += fl * np.sqrt(lxn)
                scale_g += fl * np.sqrt(lxn)
            dual_tol = 1e-10 * scale_r + 1e-14 * scale_g + 1e-300
            # R lam = -(Q_1^T gz)
            for j in range(f):
                dr[j] = gz[j]
            _hh_qt(CW, f, qn, tau, dr)
            for a in range(qn):
                lam[a] = -dr[a]
            for a in range(qn - 1, -1, -1):
                acc = lam[a]
                for l in range(a + 1, qn):
                    acc -= CW[a, l] * lam[l]
                lam[a] = acc / diag[a]
            worst = 0
            for a in range(1, qn):
                if lam[a] < lam[worst]:
                    worst = a
            if lam[worst] < -dual_tol:
                side[order[worst]] = 0
                for a in range(worst, nw - 1):
                    order[a] = order[a + 1]
                nw -= 1
                lev[k, LEV_CHANGES] += 1
                continue
            solved = True
            break
        if not solved:
            failed = k
            continue
        lev[k, LEV_SOLVED] = 1
        # below this level its rows' directions are equalities: Z <- Z (U's complement)
        if ident or rank_e == 0:
            if ident:
                f = 0
            else:  # (Z is unchanged: so are the rows' parts formed at this level)
                for i in range(nr):
                    if czok[i] == k + 1:
                        czok[i] = k + 2
            continue
        fn = f - rank_e
        if fn:  # (Z Q)[:, rank_e:] for the level's reflectors, with the rows' parts formed
            # at this level ((CZ Q)[:, rank_e:]): Q^T on [Z^T, CZ^T], along its rows
            Wl = LW[: f * lwc].reshape((f, lwc))
            ncz = 0
            for i in range(nr):
                if czok[i] == k + 1:
                    czr[ncz] = i
                    ncz += 1
            nx = n + ncz
            X = Xz[: f * nx].reshape((f, nx))
            for l in range(n):
                for j in range(f):
                    X[j, l] = Z[l, j]
            for b in range(ncz):
                i = czr[b]
                for j in range(f):
                    X[j, n + b] = CZ[i, j]
            _hh_qt_rows(Wl, f, rank_e, ltau, X, nx, wz)
            for l in range(n):
                for a in range(fn):
                    Z[l, a] = X[rank_e + a, l]
            for b in range(ncz):
                i = czr[b]
                for a in range(fn):
                    CZ[i, a] = X[rank_e + a, n + b]
                czok[i] = k + 2
        f = fn
    # (a row nearly implied by the equalities and the working set moves by round-off along
    # the faces: where that left the answer outside a row by more than round-off, the exact
    # nearest point of the rows takes its place.  Round-off here is also that of the row's
    # own value, ``n eps sum_l |C_il x_l|``: a row held at its bound reads up to that far
    # outside it, and the nearest point would move ``x`` off the levels' optimum for nothing)
    over = -np.inf
    for i in range(nr):
        if not live[i]:
            continue
        cx = 0.0
        ax = 0.0
        for l in range(n):
            term = Cn[i, l] * x[l]
            cx += term
            ax += abs(term)
        out_i = max(cx - ubn[i], lbn[i] - cx) - n * 2.3e-16 * ax
        o_i = out_i / (1.0 + min(abs(lbn[i]), abs(ubn[i])))
        over = max(over, o_i)
    if over > 1e-12:
        iw[iw.shape[0] - 1] = 1
        for l in range(n):
            xs[l] = x[l]
        code = ldp(Cn, lbn, ubn, live, nr, n, xs, x, held, nheld, rest, iwl)
        if code:
            return -code
    return nw
