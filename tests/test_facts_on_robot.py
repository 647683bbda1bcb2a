"""The conventions page's facts on robots, in closed loop (torques through the dynamics)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import paper_stack, random_robot, random_state
from hypothesis import given
from hypothesis import strategies as st

import wbqp


def closed_loop_qdd(controller, tau, wrenches=None):
    """The acceleration the torque produces: M qdd = tau - eta + tau_ext (the true loads)."""
    s = controller.state
    tau_ext = np.zeros(len(tau))
    for frame, f in (wrenches or {}).items():
        f6 = np.r_[f, 0, 0, 0] if len(f) == 3 else np.asarray(f)
        tau_ext += s.frame(frame).J_world.T @ f6
    return np.linalg.solve(s.M, tau - s.eta + tau_ext)


def arm_case(arm, seed):
    rng = np.random.default_rng(seed)
    q = arm.q0 + rng.uniform(-0.3, 0.3, arm.nv)
    v = rng.uniform(-1, 1, arm.nv)
    w = {"por1": rng.uniform(-3, 3, 6), "por2": rng.uniform(-3, 3, 3)}
    return q, v, w, rng


@given(seed=st.integers(0, 2**31), desired=st.booleans())
def test_fact1_platt_realises_level1_with_loads(arm, seed, desired):
    """J1 qdd + dJ1 v = Omega1^-1 (f1 - f1*) with the measured loads acting on the robot."""
    q, v, w, rng = arm_case(arm, seed)
    inertia = np.diag(rng.uniform(0.5, 3, 6)) if desired else "passive"
    stack = paper_stack(inertia1=inertia, W2="passive")
    c = wbqp.ClosedForm(arm, stack, law="platt")
    tau = c.compute(q, v, w)
    qdd = closed_loop_qdd(c, tau, w)
    w6 = {k: (np.r_[f, 0, 0, 0] if len(f) == 3 else f) for k, f in w.items()}
    r1 = c.level_rows(w6)[0]
    xdd1 = r1.J @ qdd + r1.tasks[0].drift
    np.testing.assert_allclose(
        xdd1, r1.tasks[0].omega_inv @ (r1.tasks[0].force - r1.tasks[0].f_star), rtol=1e-8, atol=1e-8
    )


@given(seed=st.integers(0, 2**31))
def test_fact2_platt_optimal_for_level2(arm, seed):
    q, v, _, _ = arm_case(arm, seed)
    stack = paper_stack(W2="passive")
    c = wbqp.ClosedForm(arm, stack, law="platt")
    tau = c.compute(q, v)
    qdd = closed_loop_qdd(c, tau)
    r1, r2 = c.level_rows({})[:2]
    N1 = np.eye(arm.nv) - np.linalg.pinv(r1.J) @ r1.J
    G = N1 @ r2.J.T @ r2.W
    grad = G @ (r2.J @ qdd - r2.a)
    assert np.linalg.norm(grad) < 1e-8 * (np.linalg.norm(G @ r2.J @ qdd) + np.linalg.norm(G @ r2.a))


@given(seed=st.integers(0, 2**31))
def test_fact4_zero_force_closed_loop_eq27(arm, seed):
    """Under Eq. 26 with unmeasured loads: Lambda1 xdd1 + f1* = Lambda1 J1 M^-1 tau_ext."""
    q, v, w, _ = arm_case(arm, seed)
    c = wbqp.ClosedForm(arm, paper_stack(), law="platt_zero_force")
    tau = c.compute(q, v, w)  # the loads are not measured: the law ignores them
    np.testing.assert_allclose(tau, c.compute(q, v), rtol=1e-12, atol=1e-12)
    qdd = closed_loop_qdd(c, tau, w)
    s = c.state
    r1 = c.level_rows({})[0]
    t1 = r1.tasks[0]
    L1 = np.linalg.inv(r1.J @ np.linalg.inv(s.M) @ r1.J.T)
    tau_ext = s.frame("por1").J_world.T @ w["por1"] + s.frame("por2").J_world[:3].T @ w["por2"]
    lhs = L1 @ (r1.J @ qdd + t1.drift) + t1.f_star
    rhs = L1 @ r1.J @ np.linalg.solve(s.M, tau_ext)
    np.testing.assert_allclose(lhs, rhs, rtol=1e-7, atol=1e-7)


@given(seed=st.integers(0, 2**31))
def test_fact5_sentis_khatib_on_the_arm(arm, seed):
    """SK realises level 1 exactly (with loads) but is not optimal for level 2."""
    q, v, w, _ = arm_case(arm, seed)
    c = wbqp.ClosedForm(arm, paper_stack(W2="passive"), law="sentis_khatib")
    tau = c.compute(q, v, w)
    qdd = closed_loop_qdd(c, tau, w)
    w6 = {k: (np.r_[f, 0, 0, 0] if len(f) == 3 else f) for k, f in w.items()}
    r1, r2 = c.level_rows(w6)[:2]
    np.testing.assert_allclose(r1.J @ qdd, r1.a, rtol=1e-8, atol=1e-8)
    N1 = np.eye(arm.nv) - np.linalg.pinv(r1.J) @ r1.J
    G = N1 @ r2.J.T @ r2.W
    grad = G @ (r2.J @ qdd - r2.a)
    assert np.linalg.norm(grad) > 1e-4 * (np.linalg.norm(G @ r2.J @ qdd) + np.linalg.norm(G @ r2.a))


@pytest.mark.parametrize("seed", range(5))
def test_facts_on_random_robots(seed):
    """Fact 1 and fact 3 on random trees, through the controllers."""
    robot = random_robot(seed, n_joints=9, n_branches=2)
    rng = np.random.default_rng(seed)
    q, v = random_state(robot, rng)
    t1 = wbqp.CartesianImpedance("tip0", K=10.0, B=3.0, axes="pose", target=None)
    t2 = wbqp.CartesianImpedance(
        "tip1", K=5.0, B=2.0, axes="position", W="passive", target=rng.uniform(-1, 1, 3)
    )
    c = wbqp.ClosedForm(robot, wbqp.Stack(t1, t2, wbqp.JointImpedance(K=1.0, B=1.0)))
    tau = c.compute(q, v)
    qdd = closed_loop_qdd(c, tau)
    r1, r2 = c.level_rows({})[:2]
    np.testing.assert_allclose(r1.J @ qdd, r1.a, rtol=1e-8, atol=1e-8)
    P = wbqp.laws.dual_priority_projectors(r1.J, r2.J, r2.W)
    np.testing.assert_allclose(r1.J @ P.J2_hat, 0, atol=1e-9)
    Pj = r2.J @ P.J2_hat
    np.testing.assert_allclose(Pj @ Pj, Pj, atol=1e-9)
