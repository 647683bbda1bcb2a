"""Hardening: states outside the limits, infeasibility policies, gains against the period."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from conftest import paper_stack

import wbqp
from wbqp.sim import Simulator


@pytest.mark.parametrize("compiled", [True, False], ids=["fused", "numpy"])
def test_a_start_past_a_position_limit_is_brought_back_with_one_warning(arm, compiled):
    q0 = arm.q0.copy()
    j = 3  # the elbow: limits [-0.1, 2.8]
    q0[j] = arm.upper_position_limit[j] + 0.05
    A = 20.0
    limits = [wbqp.JointPositionLimits(arm, dt=1e-3, max_deceleration=A), wbqp.TorqueLimits(arm)]
    c = wbqp.CascadeQP(arm, paper_stack(), limits, compiled=compiled)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        log = Simulator(arm, c, log_frames=[]).run(1.5, q0=q0)
    ours = [w for w in caught if issubclass(w.category, wbqp.WBQPWarning)]
    assert len(ours) == 1 and "elbow" in str(ours[0].message)
    q = log.q[:, j]
    qmax = arm.upper_position_limit[j]
    back = np.flatnonzero(q <= qmax + 1e-9)
    # back inside within the time a return at A takes (about 2 sqrt(D / A) = 0.1 s), to stay
    assert back.size and back[0] * 1e-3 <= 0.2 and np.all(q[back[0] :] <= qmax + 1e-9)
    # the limit never asks for more than A: its bound on qdd is at least -A on every tick
    assert_bounds_ask_at_most(limits[0], arm, log, A)


def assert_bounds_ask_at_most(constraint, arm, log, A):
    state = wbqp.model_state.ModelState(arm)
    for q, v in zip(log.q, log.v, strict=True):
        state.update(q, v)
        rows = constraint.inequalities(state, np.zeros(arm.nv))
        assert rows.ub.min() >= -A * (1 + 1e-9) and rows.lb.max() <= A * (1 + 1e-9)


@pytest.mark.parametrize("compiled", [True, False], ids=["fused", "numpy"])
def test_a_start_faster_than_v_max_is_slowed_at_the_allowed_rate(arm, compiled):
    v0 = np.zeros(arm.nv)
    j = 4
    v_max = 1.0
    v0[j] = 2.0
    A = 40.0
    limits = [wbqp.JointVelocityLimits(arm, dt=1e-3, v_max=v_max, max_deceleration=A)]
    c = wbqp.CascadeQP(arm, paper_stack(), limits, compiled=compiled)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        log = Simulator(arm, c, log_frames=[]).run(0.1, v0=v0)
    ours = [w for w in caught if issubclass(w.category, wbqp.WBQPWarning)]
    assert len(ours) == 1 and "wrist_pitch" in str(ours[0].message)
    v = log.v[:, j]
    assert_bounds_ask_at_most(limits[0], arm, log, A)  # never asks more than A
    first = int(np.argmax(np.abs(v) <= v_max + 1e-9))
    assert 0 < first <= int(np.ceil((2.0 - v_max) / A / 1e-3)) + 2  # as fast as allowed
    assert np.all(np.abs(v[first:]) <= v_max + 1e-9)
