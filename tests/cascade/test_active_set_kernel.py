"""The compiled exact active set's pieces against independent references written here:
Lawson & Hanson's NNLS against ``scipy.optimize.nnls``, the least-distance start and its
infeasibility certificate, and whole random hierarchies against quadprog's level optima
(``tests/oracle.py``) and each level's KKT conditions."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from oracle import level_optima
from scipy.optimize import lsq_linear, nnls

from wbqp import _kernels as kernels
from wbqp.cascade import active_set
from wbqp.problem import NO_BOUND


def _nnls(E: np.ndarray, e: np.ndarray) -> tuple[np.ndarray, int]:
    m, n = E.shape
    w = np.zeros(n)
    Q, R = np.zeros((m, m)), np.zeros((m, m))
    P = np.zeros(m, dtype=np.int64)
    flag = np.zeros(n, dtype=np.int64)
    s, resid, v = np.zeros(m), np.zeros(m), np.zeros(m)
    code = kernels.nnls(E, m, n, e, w, Q, R, P, flag, s, resid, v, 50 * n)
    return w, int(code)


def _problems():
    rng = np.random.default_rng(5)
    for i in range(120):
        m, n = int(rng.integers(2, 12)), int(rng.integers(1, 16))
        E = rng.standard_normal((m, n))
        e = rng.standard_normal(m)
        kind = i % 4
        if kind == 1:  # duplicated and zero columns
            E[:, -1] = E[:, 0]
            if n > 2:
                E[:, 1] = 0.0
        elif kind == 2:  # rank-deficient: columns from a lower-dimensional space
            r = max(1, m // 2)
            E = rng.standard_normal((m, r)) @ rng.standard_normal((r, n))
        elif kind == 3:  # e in the cone of the columns (zero residual: a degenerate optimum)
            e = E @ np.abs(rng.standard_normal(n)) * (rng.uniform(size=n) < 0.5).any()
        yield E, e


def test_nnls_matches_scipy_on_random_and_degenerate_problems():
    """Same optimal value as scipy's NNLS (the value is unique; ``w`` need not be on
    degenerate problems), ``w >= 0``, and the KKT conditions: the gradient
    ``E^T (e - E w)`` is <= 0 off the support and 0 on it."""
    checked = 0
    for E, e in _problems():
        w, code = _nnls(E, e)
        assert code == 0
        w_ref = nnls(E, e, maxiter=50 * E.shape[1])[0]
        r, r_ref = np.linalg.norm(E @ w - e), np.linalg.norm(E @ w_ref - e)
        scale = 1.0 + np.linalg.norm(e)
        assert abs(r - r_ref) <= 1e-10 * scale, (r, r_ref)
        assert np.all(w >= 0.0)
        g = E.T @ (e - E @ w)
        gtol = 1e-9 * scale * (1.0 + np.abs(E).max())
        assert np.all(g <= gtol)
        assert np.all(np.abs(g[w > 0]) <= gtol)
        checked += 1
    assert checked >= 100


def test_nearest_feasible_is_the_projection_and_certifies_infeasibility():
    """The least-distance start is the Euclidean projection onto the rows (checked against
    a bounded least squares on the box's and a random polytope's points), and rows with no
    common point raise with the certificate."""
    rng = np.random.default_rng(8)
    checked = 0
    for _ in range(60):
        n = int(rng.integers(2, 7))
        m = int(rng.integers(1, 3 * n))
        C = rng.standard_normal((m, n))
        C /= np.linalg.norm(C, axis=1)[:, None]
        centre = rng.standard_normal(n)
        lb = C @ centre - rng.uniform(0.0, 1.0, m)
        ub = C @ centre + rng.uniform(0.0, 1.0, m)
        ub[rng.uniform(size=m) < 0.2] = NO_BOUND
        x0 = centre + 3.0 * rng.standard_normal(n)
        x, held = active_set.nearest_feasible(C, lb, ub, x0)
        Cx = C @ x
        assert np.all(Cx <= ub + 1e-10) and np.all(Cx >= lb - 1e-10)
        # KKT of the projection: x0 - x = sum of held rows' normals with the right signs
        rows = sorted(held)
        if rows:
            A = np.array([held[i] * C[i] for i in rows]).T
            lam = lsq_linear(A, x0 - x, bounds=(0.0, np.inf)).x
            assert np.linalg.norm(A @ lam - (x0 - x)) <= 1e-8 * (1.0 + np.linalg.norm(x0 - x))
        else:
            np.testing.assert_allclose(x, x0, atol=1e-12)
        checked += 1
    assert checked == 60
    # 0 <= x_0 <= 1 and x_0 + x_1 >= 3 and x_1 <= 1: no common point
    C = np.array([[1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    C /= np.linalg.norm(C, axis=1)[:, None]
    lb = np.array([0.0, 3.0 / np.sqrt(2.0), -NO_BOUND])
    ub = np.array([1.0, NO_BOUND, 1.0])
    with pytest.raises(active_set.Infeasible, match="no common point"):
        active_set.nearest_feasible(C, lb, ub, np.zeros(2))
    B = np.eye(2)
    with pytest.raises(active_set.Infeasible):
        active_set.solve(B, np.zeros(2), np.array([0, 2]), C, lb, ub, np.zeros(2), 1e-9)
    with pytest.raises(active_set.Infeasible, match="without coefficients"):
        active_set.solve(
            B, np.zeros(2), np.array([0, 2]), np.zeros((1, 2)), np.ones(1), 2 * np.ones(1),
            np.zeros(2), 1e-9,
        )  # fmt: skip


def _kkt_residual(Bk, ck, above, C, lb, ub, x, tol):
    """Level k's stationarity residual with free multipliers on the levels above's rows and
    signed ones on the rows held at a bound (bounded least squares), relative to the
    gradient's scale."""
    g = Bk.T @ (Bk @ x - ck)
    Cx = C @ x
    up = Cx >= ub - tol * (1.0 + np.abs(ub))
    lo = Cx <= lb + tol * (1.0 + np.abs(lb))
    cols, lo_b, hi_b = [], [], []
    for row in above:
        cols.append(row)
        lo_b.append(-np.inf)
        hi_b.append(np.inf)
    for i in np.flatnonzero(up | lo):
        cols.append(C[i])
        lo_b.append(-np.inf if lo[i] and up[i] else (0.0 if lo[i] else -np.inf))
        hi_b.append(np.inf if lo[i] and up[i] else (np.inf if lo[i] else 0.0))
    scale = np.linalg.norm(Bk) * (np.linalg.norm(Bk @ x) + np.linalg.norm(ck)) + 1e-300
    if not cols:
        return float(np.linalg.norm(g)) / scale
    A = np.array(cols).T
    # g = A lam with lam >= 0 on lower-held rows (C x >= lb pushes up), <= 0 on upper-held
    res = lsq_linear(A, g, bounds=(np.array(lo_b), np.array(hi_b)), method="bvls", tol=1e-14)
    return float(np.linalg.norm(A @ res.x - g)) / scale


@given(st.integers(0, 2**31 - 1))
def test_random_hierarchies_meet_every_row_and_each_level_is_optimal(seed):
    """Random hierarchies (2-9 variables, 1-3 levels, box and general rows around a feasible
    point, often binding): the answer meets every row, reaches each level's optimum over what
    the levels above leave (quadprog, ``tests/oracle.py``), and satisfies each level's KKT
    conditions."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 10))
    nlev = int(rng.integers(1, 4))
    sizes = [int(rng.integers(1, n + 2)) for _ in range(nlev)]
    breaks = np.r_[0, np.cumsum(sizes)]
    B = rng.standard_normal((breaks[-1], n))
    if rng.uniform() < 0.3 and sizes[0] > 1:  # a rank-deficient level
        B[1] = B[0]
    c = 3.0 * rng.standard_normal(breaks[-1])
    m = int(rng.integers(1, 2 * n + 1))
    C = np.vstack([np.eye(n), rng.standard_normal((m, n))])
    centre = 0.3 * rng.standard_normal(n)
    width = rng.uniform(0.05, 1.0, C.shape[0])
    lb, ub = C @ centre - width, C @ centre + width
    lb[rng.uniform(size=lb.size) < 0.2] = -NO_BOUND
    r = active_set.solve(B, c, breaks, C, lb, ub, np.zeros(n), 1e-9)
    x = r.x
    assert r.failed_level is None
    viol = np.maximum((C @ x - ub) / (1.0 + np.abs(ub)), (lb - C @ x) / (1.0 + np.abs(lb)))
    assert viol.max() <= 1e-9
    optima = level_optima(B, c, breaks, C, lb, ub, x)
    above: list[np.ndarray] = []
    for k in range(nlev):
        Bk, ck = B[breaks[k] : breaks[k + 1]], c[breaks[k] : breaks[k + 1]]
        got = float(np.linalg.norm(Bk @ x - ck))
        size = 1.0 + float(np.linalg.norm(ck)) + float(np.linalg.norm(Bk @ x))
        lo_v, hi_v = optima[k]
        assert lo_v - 1e-6 * size <= got <= min(hi_v, np.inf) + 1e-6 * size, (k, got, optima[k])
        assert _kkt_residual(Bk, ck, above, C, lb, ub, x, 1e-9) <= 1e-6, k
        above.extend(Bk)


def test_a_warm_start_that_left_a_row_is_flagged_and_the_cold_start_keeps_the_levels():
    """A humanoid binding tick near four joint limits (kept in ``tests/data``, found by a
    review): from the last tick's answer the levels ended outside a row by 1e-6 and the
    nearest point of the rows replaced their answer, off the contact level by 1.9e-4; the
    solve says so (``Workspace.projected``), and from the unconstrained answer (the retry
    ``WarmActiveSet`` makes) the contact level holds to round-off."""
    from pathlib import Path

    d = np.load(Path(__file__).parents[1] / "data" / "humanoid_warm_start_outside_a_row.npz")
    B, c, breaks = d["B"], d["c"], d["breaks"]
    rows = (B, c, breaks, d["C"], d["lb"], d["ub"])
    mu = float(d["regularization"])

    def contact_residual(start: np.ndarray) -> tuple[float, bool]:
        ws = active_set.Workspace()
        ws.run(*rows, start, 1e-9, None, 1, mu, d["x_u"], None)
        assert ws.failed_level() is None
        r = B[breaks[0] : breaks[1]] @ ws.x - c[breaks[0] : breaks[1]]
        viol = np.maximum(d["C"] @ ws.x - d["ub"], d["lb"] - d["C"] @ ws.x)
        assert viol.max() <= 1e-9 * (1.0 + np.abs(ws.x).max())  # (inside every row, always)
        return float(np.abs(r).max()), ws.projected

    warm, warm_projected = contact_residual(d["x_start"])
    cold, cold_projected = contact_residual(d["x_u"])
    assert warm_projected and warm > 1e-6  # (the case this file keeps)
    assert not cold_projected and cold <= 1e-9 * (1.0 + np.abs(c).max())
