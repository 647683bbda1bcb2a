"""The compiled unconstrained cascade against the SVD reference, on rank-deficient levels."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from wbqp._kernels import lexicographic_ls


def svd_reference(B, c, breaks, rtol=1e-9):
    n = B.shape[1]
    x, Z, ranks = np.zeros(n), np.eye(n), []
    for k in range(len(breaks) - 1):
        Bk, ck = B[breaks[k] : breaks[k + 1]], c[breaks[k] : breaks[k + 1]]
        if Z.shape[1] == 0:
            ranks.append(0)
            continue
        A = Bk @ Z
        U, s, Vt = np.linalg.svd(A, full_matrices=True)
        r = int(np.sum(s > rtol * max(s[0] if s.size else 0.0, np.linalg.norm(Bk), 1e-300)))
        x = x + Z @ (Vt[:r].T @ ((U[:, :r].T @ (ck - Bk @ x)) / s[:r]))
        Z = Z @ Vt[r:].T
        ranks.append(r)
    return x, ranks, Z.shape[1]


@given(seed=st.integers(0, 2**31), n=st.integers(2, 14), levels=st.integers(1, 5))
def test_kernel_matches_the_svd_cascade(seed, n, levels):
    rng = np.random.default_rng(seed)
    sizes = rng.integers(1, 7, levels)
    blocks = []
    for m in sizes:
        Bk = rng.standard_normal((m, n)) * rng.uniform(0.1, 10.0)
        if m > 1 and rng.uniform() < 0.5:  # a dependent row: the level loses rank
            Bk[-1] = rng.standard_normal(m - 1) @ Bk[:-1]
        if blocks and rng.uniform() < 0.3:  # a row repeating a higher level's
            Bk[0] = blocks[0][0]
        blocks.append(Bk)
    B = np.vstack(blocks)
    c = rng.standard_normal(B.shape[0])
    breaks = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
    m_max = int(max(sizes))
    x, P = np.zeros(n), np.zeros((n, n))
    ws = [np.zeros((m_max, n)), np.zeros((n, m_max)), np.zeros((m_max, m_max)), np.zeros(m_max)]
    rank, freedom = np.zeros(levels, dtype=np.int64), np.zeros(levels, dtype=np.int64)
    identity = np.zeros(levels, dtype=np.int64)
    Ps = np.zeros((levels + 1, n, n))
    free = lexicographic_ls(
        B, c, breaks, 1e-9, x, P, *ws, rank, freedom, identity, Ps, True, Ps, False
    )
    x_ref, ranks_ref, free_ref = svd_reference(B, c, breaks)
    # the saved projectors: onto the null space of the levels above each level
    for k in range(levels + 1):
        assert abs(np.trace(Ps[k]) - (freedom[k] if k < levels else free)) < 1e-9
        np.testing.assert_allclose(Ps[k] @ Ps[k], Ps[k], atol=1e-9)
        if k:
            above = B[: breaks[k]]
            assert np.abs(above @ Ps[k]).max() <= 1e-8 * max(1.0, np.abs(above).max())
    assert list(rank) == ranks_ref
    assert free == free_ref
    scale = max(1.0, np.linalg.norm(x_ref))
    assert np.linalg.norm(x - x_ref) <= 1e-8 * scale
    # P is the projector onto what is left free
    np.testing.assert_allclose(P @ P, P, atol=1e-9)
    assert abs(np.trace(P) - free) < 1e-9


@given(seed=st.integers(0, 2**31), n=st.integers(2, 12))
def test_identity_level_shortcut(seed, n):
    """A last level of identity rows (a posture with W = I): the shortcut equals the SVD path."""
    rng = np.random.default_rng(seed)
    B = np.vstack([rng.standard_normal((min(3, n - 1) or 1, n)), np.eye(n)])
    c = rng.standard_normal(B.shape[0])
    breaks = np.array([0, B.shape[0] - n, B.shape[0]], dtype=np.int64)
    x, P = np.zeros(n), np.zeros((n, n))
    ws = [np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n)), np.zeros(n)]
    rank, freedom = np.zeros(2, dtype=np.int64), np.zeros(2, dtype=np.int64)
    free = lexicographic_ls(
        B,
        c,
        breaks,
        1e-9,
        x,
        P,
        *ws,
        rank,
        freedom,
        np.array([0, 1], dtype=np.int64),
        np.zeros((1, 1, 1)),
        False,
        np.zeros((1, 1, 1)),
        False,
    )
    x_ref, ranks_ref, free_ref = svd_reference(B, c, breaks)
    assert free == free_ref == 0 and list(rank) == ranks_ref
    assert np.linalg.norm(x - x_ref) <= 1e-9 * max(1.0, np.linalg.norm(x_ref))


# ------------------------------------------------ the small kernels both paths call


@given(seed=st.integers(0, 2**31), n=st.integers(1, 12))
def test_clip_torque_puts_a_near_torque_on_its_limits_and_leaves_a_far_one(seed, n):
    """``clip_torque`` against numpy: entries outside ``[lo, hi]`` by at most ``rtol (1 +
    max(|lo|, |hi|))`` land exactly on the bound, others are unchanged; the change reported
    is the largest one made."""
    from wbqp._kernels import clip_torque

    rng = np.random.default_rng(seed)
    nv = n + 2
    dofs = np.sort(rng.choice(nv, n, replace=False)).astype(np.int64)
    hi = rng.uniform(0.5, 50.0, n)
    lo = -rng.uniform(0.5, 50.0, n)
    rtol = 1e-6
    tau = rng.uniform(-60.0, 60.0, nv)
    near = rng.uniform(size=n) < 0.5  # some entries just past a bound
    side = rng.uniform(size=n) < 0.5
    slop = rng.uniform(0.0, 0.9, n) * rtol * (1.0 + np.maximum(np.abs(lo), np.abs(hi)))
    tau[dofs[near & side]] = (hi + slop)[near & side]
    tau[dofs[near & ~side]] = (lo - slop)[near & ~side]
    expected = tau.copy()
    t = tau[dofs]
    tol = rtol * (1.0 + np.maximum(np.abs(lo), np.abs(hi)))
    fix_hi, fix_lo = (t > hi) & (t - hi <= tol), (t < lo) & (lo - t <= tol)
    expected[dofs[fix_hi]] = hi[fix_hi]
    expected[dofs[fix_lo]] = lo[fix_lo]
    changes = np.concatenate([(t - hi)[fix_hi], (lo - t)[fix_lo]])
    change = clip_torque(tau, dofs, lo, hi, rtol)
    assert np.array_equal(tau, expected)
    assert change == (changes.max() if changes.size else 0.0)


@given(seed=st.integers(0, 2**31), n=st.integers(1, 9))
def test_symmetrize_upper_mirrors_the_upper_triangle(seed, n):
    from wbqp._kernels import symmetrize_upper

    rng = np.random.default_rng(seed)
    U = rng.standard_normal((n, n))
    out = np.full((n, n), np.nan)
    symmetrize_upper(U, out)
    upper = np.triu(U)
    assert np.array_equal(out, upper + np.triu(U, 1).T)


@given(seed=st.integers(0, 2**31))
def test_position_limit_bounds_are_the_largest_viable_accelerations(seed):
    """``position_limit_bounds`` against its definition, by stepping: at the bound, one
    semi-implicit Euler step ends at or inside the limit and the joint can still brake at
    ``A`` before it (``v1^2 <= 2 A (q_max - q1)``); a little more acceleration breaks one of
    the two, unless the bound is ``-A`` (the most braking asked, also for a joint too fast to
    stop); the lower side mirrors it.  A joint past its limit heads back at least at
    ``min(sqrt(2 A |D|), |D| / dt)``."""
    from wbqp._kernels import position_limit_bounds

    rng = np.random.default_rng(seed)
    n = 40
    q_min, q_max = -rng.uniform(0.5, 2.0, n), rng.uniform(0.5, 2.0, n)
    q = rng.uniform(q_min - 0.05, q_max + 0.05)
    v = rng.uniform(-3.0, 3.0, n)
    A = rng.uniform(5.0, 60.0, n)
    dt = 1e-3
    lb, ub = np.empty(n), np.empty(n)
    position_limit_bounds(q, v, q_min, q_max, A, dt, lb, ub)
    tight = 0
    for i in range(n):
        for bound, limit, sign in ((ub[i], q_max[i], 1.0), (lb[i], q_min[i], -1.0)):
            room = sign * (limit - q[i])  # distance to this side's limit
            braking = bool(np.isclose(sign * bound, -A[i], rtol=1e-12))  # the most asked
            if room < 0.0:  # past it: the next speed heads back at least this fast
                back = min(np.sqrt(2.0 * A[i] * -room), -room / dt)
                assert sign * (v[i] + dt * bound) <= -back + 1e-9 or braking
                continue

            def viable(a, i=i, limit=limit, sign=sign):
                v1 = v[i] + dt * a
                q1 = q[i] + dt * v1
                gap = sign * (limit - q1)
                return gap >= -1e-12 and (sign * v1 <= 0.0 or v1**2 <= 2 * A[i] * gap + 1e-12)

            assert viable(bound) or braking  # (a joint too fast to stop brakes at A)
            if not braking:
                assert not viable(bound + sign * 1e-6 * (1.0 + abs(bound)))
                tight += 1
    assert tight >= 40  # (most joints checked for maximality, not only viability)


@given(seed=st.integers(0, 2**31))
def test_velocity_limit_bounds_keep_the_next_speed_in_bounds_or_brake_at_A(seed):
    """``velocity_limit_bounds`` against its definition: at either bound the speed after one
    period is within ``v_max`` (exactly at it: the bound is the largest such), or the joint,
    beyond ``v_max``, brakes at ``A`` (never asked more)."""
    from wbqp._kernels import velocity_limit_bounds

    rng = np.random.default_rng(seed)
    n, dt = 40, 1e-3
    v_max, A = rng.uniform(0.5, 3.0, n), rng.uniform(5.0, 60.0, n)
    v = rng.uniform(-1.2, 1.2, n) * v_max
    lb, ub = np.empty(n), np.empty(n)
    velocity_limit_bounds(v, v_max, A, dt, lb, ub)
    for i in range(n):
        for bound, sign in ((ub[i], 1.0), (lb[i], -1.0)):
            v1 = v[i] + dt * bound
            if sign * bound == -A[i] and sign * v[i] > v_max[i]:  # beyond: braking at A
                assert sign * v1 > v_max[i] - dt * A[i] - 1e-12
            else:
                assert np.isclose(sign * v1, v_max[i], rtol=1e-12, atol=1e-12)
    assert np.all(lb <= A) and np.all(ub >= -A)


@given(seed=st.integers(0, 2**31), n=st.integers(3, 12), levels=st.integers(1, 3))
def test_a_warm_started_cascade_equals_the_cold_one_tick_after_tick(seed, n, levels):
    """The fused tick starts each level's Jacobi SVD from the last tick's left vectors
    (``warm``): along 6 ticks of slowly moving rows, and after a jump to unrelated rows,
    the answer, ranks and freedoms equal the identity-started solve's, and the kept
    vectors stay orthonormal."""
    rng = np.random.default_rng(seed)
    sizes = [int(rng.integers(1, n + 1)) for _ in range(levels)]
    ml = max(sizes)
    base = rng.standard_normal((sum(sizes), n))
    if levels > 1:  # (a rank-deficient level: its second row repeats its first)
        base[sizes[0]] = base[0] * (1 if sizes[0] > 1 else 0) + base[sizes[0]] * (sizes[0] == 1)
    breaks = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
    Vw = np.zeros((levels, ml, ml))
    Vw[:] = np.eye(ml)
    identity = np.zeros(levels, dtype=np.int64)

    def solve(B, c, warm):
        x, P = np.zeros(n), np.zeros((n, n))
        ws = [np.zeros((ml, n)), np.zeros((n, ml)), np.zeros((ml, ml)), np.zeros(ml)]
        rank, free = np.zeros(levels, dtype=np.int64), np.zeros(levels, dtype=np.int64)
        left = lexicographic_ls(
            B, c, breaks, 1e-9, x, P, *ws, rank, free, identity, np.zeros((1, 1, 1)), False,
            Vw, warm,
        )  # fmt: skip
        return x, list(rank), list(free), left

    checked = 0
    for tick in range(8):
        drift = 0.01 * tick if tick < 7 else 0.0
        B = base + drift * np.sin(np.arange(base.size).reshape(base.shape) + tick)
        if tick == 7:  # a jump: rows unrelated to the last tick's
            B = rng.standard_normal(base.shape)
        c = rng.standard_normal(B.shape[0])
        warm = solve(B, c, True)
        cold = solve(B, c, False)
        assert warm[1:] == cold[1:]
        scale = 1.0 + np.abs(cold[0]).max()
        assert np.abs(warm[0] - cold[0]).max() <= 1e-9 * scale
        for k, m in enumerate(sizes):
            Q = Vw[k, :m, :m]
            assert np.abs(Q.T @ Q - np.eye(m)).max() < 1e-12
        checked += 1
    assert checked == 8
