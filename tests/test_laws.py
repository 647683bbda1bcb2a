"""The facts of the conventions page, on random matrices (the laws as pure functions)."""

from __future__ import annotations

import numpy as np
from conftest import random_spd
from hypothesis import given
from hypothesis import strategies as st

from wbqp import laws

SEEDS = st.integers(0, 2**32 - 1)


def problem(seed: int, n: int, m1: int, m2: int):
    """Random M (SPD), J1 (full row rank), J2, desired inertias, loads, gains and drifts."""
    rng = np.random.default_rng(seed)
    M = random_spd(rng, n, cond=100.0)
    J1 = rng.standard_normal((m1, n))
    J2 = rng.standard_normal((m2, n))
    return dict(
        rng=rng,
        M=M,
        J1=J1,
        J2=J2,
        Om1=random_spd(rng, m1, 10.0),
        Om2=random_spd(rng, m2, 10.0),
        W=random_spd(rng, m2, 20.0),
        f1=rng.standard_normal(m1),
        f2=rng.standard_normal(m2),
        f1s=rng.standard_normal(m1),
        f2s=rng.standard_normal(m2),
        dJ1v=rng.standard_normal(m1),
        dJ2v=rng.standard_normal(m2),
        beta=rng.standard_normal(n),
    )


def dims():
    return st.tuples(st.integers(4, 12), st.integers(1, 6), st.integers(1, 6)).filter(
        lambda d: d[1] < d[0]
    )


def a_of(P, i):
    Om, f, fs, dJv = P[f"Om{i}"], P[f"f{i}"], P[f"f{i}s"], P[f"dJ{i}v"]
    return np.linalg.solve(Om, f - fs) - dJv


def close(a, b, tol=1e-8):
    scale = max(1.0, np.linalg.norm(a), np.linalg.norm(b))
    return np.linalg.norm(np.asarray(a) - np.asarray(b)) <= tol * scale


@given(SEEDS, dims())
def test_fact1_eq18_realises_level1(seed, d):
    """Eq. 18 in the equation of motion gives J1 qdd + dJ1 v = Omega1^-1 (f1 - f1*)."""
    n, m1, m2 = d
    P = problem(seed, n, m1, m2)
    a1, a2 = a_of(P, 1), a_of(P, 2)
    u = laws.platt_dual_priority(
        P["M"], P["J1"], P["J2"], a1, a2, P["f1"], P["f2"], P["W"], P["beta"]
    )
    tau = P["J1"].T @ P["f1"] + P["J2"].T @ P["f2"]
    qdd = np.linalg.solve(P["M"], u + tau)
    xdd1 = P["J1"] @ qdd + P["dJ1v"]
    assert close(xdd1, np.linalg.solve(P["Om1"], P["f1"] - P["f1s"]))


@given(SEEDS, dims())
def test_fact2_eq15_optimal_for_level2_and_min_norm(seed, d):
    """N1 J2^T W (J2 qdd - a2) = 0 (Eq. 23); with beta = 0 the minimum-norm optimum."""
    n, m1, m2 = d
    P = problem(seed, n, m1, m2)
    a1, a2 = a_of(P, 1), a_of(P, 2)
    J1, J2, W = P["J1"], P["J2"], P["W"]
    N1 = np.eye(n) - np.linalg.pinv(J1) @ J1
    G = N1 @ J2.T @ W
    for beta in (P["beta"], None):
        qdd = laws.dual_priority_acceleration(J1, J2, a1, a2, W, beta)
        assert close(J1 @ qdd, a1)
        # the gradient vanishes, relative to the size of its two terms
        grad = G @ (J2 @ qdd - a2)
        assert np.linalg.norm(grad) <= 1e-9 * (
            np.linalg.norm(G @ J2 @ qdd) + np.linalg.norm(G @ a2)
        )
    # Independent minimum-norm optimum: the optimal set is {J1 x = a1, N1 J2^T W (J2 x - a2) = 0}.
    A = np.vstack([J1, N1 @ J2.T @ W @ J2])
    b = np.concatenate([a1, N1 @ J2.T @ W @ a2])
    x_min = np.linalg.lstsq(A, b, rcond=1e-12)[0]
    assert close(laws.dual_priority_acceleration(J1, J2, a1, a2, W), x_min, 1e-7)


@given(SEEDS, dims())
def test_fact3_projector_identities(seed, d):
    """J1 J2hat = 0, J2 N1 N2hat N1 = 0, and J2 J2hat is a projector (Eq. 19-21)."""
    n, m1, m2 = d
    P = problem(seed, n, m1, m2)
    pr = laws.dual_priority_projectors(P["J1"], P["J2"], P["W"])
    assert close(P["J1"] @ pr.J2_hat, 0 * P["J1"] @ pr.J2_hat)
    assert close(P["J2"] @ pr.N1 @ pr.N2_hat @ pr.N1, np.zeros((m2, n)))
    Pj = P["J2"] @ pr.J2_hat
    assert close(Pj @ Pj, Pj)
    # N1 J2hat = J2hat (Eq. 14) and N1 N2hat N1 = N2hat N1 (Section IV).
    assert close(pr.N1 @ pr.J2_hat, pr.J2_hat)
    assert close(pr.N1 @ pr.N2_hat @ pr.N1, pr.N2_hat @ pr.N1)


@given(SEEDS, dims())
def test_fact3_holds_when_J2_N1_loses_rank(seed, d):
    """The identities survive a rank-deficient J2 N1 (as in the paper's scenario)."""
    n, m1, m2 = d
    P = problem(seed, n, m1, max(m2, 2))
    rng = P["rng"]
    J1 = P["J1"]
    # Make one row of J2 a combination of J1's rows: J2 N1 loses a rank.
    J2 = rng.standard_normal((max(m2, 2), n))
    J2[0] = rng.standard_normal(m1) @ J1
    pr = laws.dual_priority_projectors(J1, J2, random_spd(rng, J2.shape[0]))
    # round-off scales with the factors' sizes: J2hat is large when J2 N1 keeps a small
    # singular value (one just above the rank threshold)
    big = np.linalg.norm(pr.J2_hat) * (np.linalg.norm(J1) + np.linalg.norm(J2))
    assert np.linalg.norm(J1 @ pr.J2_hat) <= 1e-11 * big + 1e-10
    assert (
        np.linalg.norm(J2 @ pr.N1 @ pr.N2_hat @ pr.N1) <= 1e-11 * big * np.linalg.norm(J2) + 1e-10
    )
    Pj = J2 @ pr.J2_hat
    assert close(Pj @ Pj, Pj)


@given(SEEDS, dims())
def test_fact4_eq25_equals_eq26_and_closed_loop_eq27(seed, d):
    """Eq. 25 (beta = M^-1 tau + gamma) is Eq. 26; then Lambda1 xdd1 + f1* = Lambda1 J1 M^-1 tau."""
    n, m1, m2 = d
    P = problem(seed, n, m1, m2)
    M, J1, J2, W = P["M"], P["J1"], P["J2"], P["W"]
    Mi = np.linalg.inv(M)
    L1i, L2i = J1 @ Mi @ J1.T, J2 @ Mi @ J2.T
    tau = P["rng"].standard_normal(n)  # any external joint torque
    gamma = P["beta"]
    pr = laws.dual_priority_projectors(J1, J2, W)
    # Eq. 25 written out term by term, beta = M^-1 tau + gamma.
    beta = Mi @ tau + gamma
    u25 = (
        -M @ pr.N2_hat @ pr.J1_pinv @ (L1i @ P["f1s"] + P["dJ1v"])
        - M @ pr.J2_hat @ (L2i @ P["f2s"] + P["dJ2v"])
        + M @ pr.N2_hat @ pr.J1_pinv @ J1 @ Mi @ tau
        + M @ pr.J2_hat @ J2 @ Mi @ tau
        + M @ pr.N1 @ pr.N2_hat @ pr.N1 @ beta
        - tau
    )
    u26 = laws.platt_zero_force(M, J1, J2, P["f1s"], P["f2s"], P["dJ1v"], P["dJ2v"], W, gamma)
    assert close(u25, u26)
    qdd = Mi @ (u26 + tau)
    xdd1 = J1 @ qdd + P["dJ1v"]
    L1 = np.linalg.inv(L1i)
    assert close(L1 @ xdd1 + P["f1s"], L1 @ J1 @ Mi @ tau)


@given(SEEDS, dims())
def test_fact5_sentis_khatib_realises_level1(seed, d):
    n, m1, m2 = d
    P = problem(seed, n, m1, m2)
    a1, a2 = a_of(P, 1), a_of(P, 2)
    for beta in (None, P["beta"]):
        u = laws.sentis_khatib(P["M"], P["J1"], P["J2"], a1, a2, beta=beta)
        qdd = np.linalg.solve(P["M"], u)
        # round-off scales with qdd, which a nearly singular J21 M^-1 J21^T makes large
        err = np.linalg.norm(P["J1"] @ qdd - a1)
        assert err <= 1e-8 * (1 + np.linalg.norm(a1)) + 1e-10 * np.linalg.norm(P["J1"]) * (
            np.linalg.norm(qdd)
        )


def test_fact5_sentis_khatib_not_optimal_for_level2():
    """Eq. 24: generically SK leaves N1 J2^T W (J2 qdd - a2) != 0; the paper's law does not."""
    rng = np.random.default_rng(7)
    for trial in range(20):
        P = problem(int(rng.integers(2**31)), 8, 3, 3)
        a1, a2 = a_of(P, 1), a_of(P, 2)
        J1, J2, W, M = P["J1"], P["J2"], P["W"], P["M"]
        N1 = np.eye(8) - np.linalg.pinv(J1) @ J1
        qdd_sk = np.linalg.solve(M, laws.sentis_khatib(M, J1, J2, a1, a2))
        qdd_pl = laws.dual_priority_acceleration(J1, J2, a1, a2, W)
        g_sk = np.linalg.norm(N1 @ J2.T @ W @ (J2 @ qdd_sk - a2))
        g_pl = np.linalg.norm(N1 @ J2.T @ W @ (J2 @ qdd_pl - a2))
        scale = np.linalg.norm(J2.T @ W @ a2) + np.linalg.norm(J2.T @ W @ J2 @ qdd_sk)
        assert g_pl <= 1e-9 * scale, trial
        assert g_sk >= 1e-3 * scale, trial
        # and the level-2 criterion (Eq. 6) is strictly worse under SK
        e_sk = (J2 @ qdd_sk - a2) @ W @ (J2 @ qdd_sk - a2)
        e_pl = (J2 @ qdd_pl - a2) @ W @ (J2 @ qdd_pl - a2)
        assert e_sk > e_pl


@given(SEEDS, st.integers(6, 12), st.integers(1, 5))
def test_single_priority_corrected_realises_impedance(seed, n, m):
    """Eq. 29 (corrected): Lambda_s xdd_s + f_s* = f_s; the joint damping acts in the null space."""
    rng = np.random.default_rng(seed)
    M = random_spd(rng, n, 100.0)
    J = rng.standard_normal((m, n))
    f_star, dJv, f_s = rng.standard_normal(m), rng.standard_normal(m), rng.standard_normal(m)
    v = rng.standard_normal(n)
    Bj = np.diag(rng.uniform(0.5, 3.0, n))
    u = laws.single_priority(M, J, f_star, dJv, Bj=Bj, v=v)
    qdd = np.linalg.solve(M, u + J.T @ f_s)
    Ls = np.linalg.inv(J @ np.linalg.solve(M, J.T))
    assert close(Ls @ (J @ qdd + dJv) + f_star, f_s)
    # the joint damping acts in the null space only: it changes qdd but not the task acceleration
    u0 = laws.single_priority(M, J, f_star, dJv)
    assert not close(u, u0, 1e-6)
    assert close(J @ np.linalg.solve(M, u - u0), np.zeros(m))


def test_printed_eq29_signs_fail_the_impedance():
    """The printed signs of Eq. 29 do not realise Lambda_s xdd + f* = f: the correction matters."""
    rng = np.random.default_rng(3)
    n, m = 8, 4
    M = random_spd(rng, n)
    J = rng.standard_normal((m, n))
    f_star, dJv = rng.standard_normal(m), rng.standard_normal(m)
    u_printed = J.T @ f_star + M @ np.linalg.pinv(J) @ dJv
    qdd = np.linalg.solve(M, u_printed)
    Ls = np.linalg.inv(J @ np.linalg.solve(M, J.T))
    assert not close(Ls @ (J @ qdd + dJv) + f_star, np.zeros(m), 1e-3)
