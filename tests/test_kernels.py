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
    free = lexicographic_ls(B, c, breaks, 1e-9, x, P, *ws, rank, freedom, identity, Ps, True)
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
    )
    x_ref, ranks_ref, free_ref = svd_reference(B, c, breaks)
    assert free == free_ref == 0 and list(rank) == ranks_ref
    assert np.linalg.norm(x - x_ref) <= 1e-9 * max(1.0, np.linalg.norm(x_ref))
