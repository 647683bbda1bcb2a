"""Fuzzing: random robots, stacks, gains, weights, limits, states and loads.

``compute`` either returns a finite torque that meets every hard constraint (checked here,
after the solve, from the constraints' own rows) or raises a ``wbqp.WBQPError``; never NaN,
never another exception.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import random_robot, random_spd
from hypothesis import given, settings
from hypothesis import strategies as st

import wbqp

# random states are often outside the joint limits: the warning is expected there
pytestmark = pytest.mark.filterwarnings("ignore::wbqp.errors.WBQPWarning")


def random_setup(seed: int, n: int, branches: int):
    rng = np.random.default_rng(seed)
    robot = random_robot(seed, n_joints=n, n_branches=branches, frames=3)
    frames = [f for f in ("tip0", "tip1", "tip2") if f in robot.frames]

    def cart(frame):
        axes = ["pose", "position", "orientation"][rng.integers(3)]
        m = 6 if axes == "pose" else 3
        gain = [rng.uniform(0, 300), rng.uniform(0, 300, m), random_spd(rng, m, 100.0)]
        return wbqp.CartesianImpedance(
            frame,
            K=gain[rng.integers(3)],
            B=rng.uniform(0, 50, m),
            axes=axes,
            inertia="passive" if rng.uniform() < 0.6 else random_spd(rng, m, 20.0),
            W=[None, "passive", random_spd(rng, m, 1e3)][rng.integers(3)],
            target=None if rng.uniform() < 0.5 else pin.SE3.Random(),
        )

    levels: list = []
    for _ in range(rng.integers(1, 4)):
        k = rng.integers(1, 3)
        levels.append([cart(frames[rng.integers(len(frames))]) for _ in range(k)])
    if rng.uniform() < 0.7:
        levels.append(
            wbqp.JointImpedance(
                K=rng.uniform(0, 20),
                B=rng.uniform(0, 10),
                inertia=[None, "passive"][rng.integers(2)],
                target=rng.uniform(-2, 2, robot.nq),
            )
        )
    # a task may appear once: rebuild duplicates-free levels
    stack = wbqp.Stack(*levels)
    constraints: list = []
    if rng.uniform() < 0.7:
        constraints.append(wbqp.TorqueLimits(robot, tau_max=rng.uniform(1, 300, robot.nv)))
    if rng.uniform() < 0.5:
        constraints.append(
            wbqp.JointPositionLimits(robot, dt=1e-3, max_deceleration=rng.uniform(1, 100))
        )
    if rng.uniform() < 0.5:
        constraints.append(wbqp.JointVelocityLimits(robot, dt=1e-3, v_max=rng.uniform(0.5, 5)))
    if rng.uniform() < 0.3:
        constraints.append(wbqp.JointAccelerationLimits(robot, a_max=rng.uniform(1, 500)))
    q = rng.uniform(-3, 3, robot.nq)  # may be outside the joint limits
    v = rng.uniform(-4, 4, robot.nv)
    wrenches = {frames[0]: rng.normal(0, 20, 6)} if rng.uniform() < 0.4 else None
    return robot, stack, constraints, q, v, wrenches


def check_answer(c: wbqp.CascadeQP, tau: np.ndarray) -> None:
    assert np.all(np.isfinite(tau))
    last = c.last
    assert last is not None and np.all(np.isfinite(last.qdd))
    st_ = c.state
    np.testing.assert_allclose(
        tau, st_.M @ last.qdd + st_.eta - c.tau_ext, rtol=1e-9, atol=1e-9 * (1 + np.abs(tau).max())
    )
    C, lb, ub, _ = c._inequalities(c.tau_ext)
    if C.shape[0]:
        Cq = C @ last.qdd
        viol = np.maximum((Cq - ub) / (1 + np.abs(ub)), (lb - Cq) / (1 + np.abs(lb)))
        assert viol.max() <= 1e-6


@settings(max_examples=150)
@given(
    seed=st.integers(0, 2**31),
    n=st.integers(3, 30),
    branches=st.integers(1, 3),
    compiled=st.booleans(),
)
def test_compute_returns_a_valid_torque_or_a_wbqp_error(seed, n, branches, compiled):
    robot, stack, constraints, q, v, wrenches = random_setup(seed, n, branches)
    c = wbqp.CascadeQP(robot, stack, constraints, solver="daqp", compiled=compiled)
    for _ in range(2):  # the second tick runs warm (targets latched, active set reused)
        try:
            tau = c.compute(q, v, wrenches)
        except wbqp.WBQPError:
            continue
        check_answer(c, tau)


@settings(max_examples=60)
@given(seed=st.integers(0, 2**31), n=st.integers(3, 20))
def test_closed_forms_return_finite_torques_or_a_wbqp_error(seed, n):
    rng = np.random.default_rng(seed)
    robot = random_robot(seed, n_joints=n, n_branches=2, frames=2)
    frames = [f for f in ("tip0", "tip1") if f in robot.frames]
    if len(frames) < 2:
        return
    t1 = wbqp.CartesianImpedance(frames[0], K=rng.uniform(0, 100), B=rng.uniform(0, 30))
    t2 = wbqp.CartesianImpedance(
        frames[1], K=rng.uniform(0, 100), B=rng.uniform(0, 30), axes="position", W="passive"
    )
    q, v = rng.uniform(-3, 3, robot.nq), rng.uniform(-3, 3, robot.nv)
    for law in wbqp.LAWS:
        cf = wbqp.ClosedForm(
            robot,
            wbqp.Stack(
                wbqp.CartesianImpedance(frames[0], K=t1.K, B=t1.B),
                wbqp.CartesianImpedance(frames[1], K=t2.K, B=t2.B, axes="position", W="passive"),
                wbqp.JointImpedance(K=1.0, B=1.0),
            ),
            law,
        )
        try:
            tau = cf.compute(q, v, {frames[0]: rng.normal(0, 5, 6)})
        except wbqp.WBQPError:
            continue
        assert np.all(np.isfinite(tau))
