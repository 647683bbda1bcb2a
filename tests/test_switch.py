"""Ramped task switching (``wbqp.Switch``): adding, removing a task and changing a weight.

In each case the switch happens at t = 0.3 s of a closed-loop run of the arm.  Switched in
one tick the torque jumps; ramped over 200 ticks its largest change per tick stays below a
tenth of the jump's, the ramp ends on the new controller alone, and hard rows shared by both
controllers hold on every tick of the blend.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import paper_stack

import wbqp
from wbqp.sim import Simulator

GOAL2 = np.array([0.93, 1.016, 0.025])  # 4 cm from where POR 2 starts: a real task error
T_SWITCH = 0.3
DT = 1e-3


def stacks():
    """The two stacks of a switch: they share POR 1 and the posture task objects."""
    full = paper_stack(posture=True, target2=GOAL2)
    por1, por2, posture = full.tasks
    return wbqp.Stack(por1, posture), full, por2


def run(arm, first, second, ramp, constraints=(), duration=0.7):
    ctrl = wbqp.Switch(first)
    log = Simulator(arm, ctrl, log_frames=[]).run(
        duration, events=[(T_SWITCH, lambda: ctrl.switch_to(second, ramp))]
    )
    return ctrl, log


def max_step(log):
    i0 = int((T_SWITCH - 0.01) / DT)
    return np.abs(np.diff(log.tau[i0:], axis=0)).max()


def make(kind, arm, stack, constraints=()):
    if kind == "platt":
        return wbqp.ClosedForm(arm, stack, "platt")
    return wbqp.CascadeQP(arm, stack, constraints, compiled=kind == "cascade-fused")


@pytest.mark.parametrize("kind", ["cascade-fused", "cascade-numpy"])
@pytest.mark.parametrize("change", ["add", "remove"])
def test_adding_or_removing_a_task_ramped_keeps_the_torque_from_jumping(arm, kind, change):
    steps = []
    for ramp in (0, 200):
        small, full, _ = stacks()
        a, b = make(kind, arm, small), make(kind, arm, full)
        if change == "remove":
            a, b = b, a
        ctrl, log = run(arm, a, b, ramp)
        steps.append(max_step(log))
        assert ctrl.controller is b and not ctrl.switching and ctrl.blend == 1.0
    d_jump, d_smooth = steps
    assert d_smooth < 0.1 * d_jump, (d_smooth, d_jump)


@pytest.mark.parametrize("kind", ["cascade-fused", "platt"])
def test_a_ramped_weight_change_keeps_the_torque_from_jumping(arm, kind):
    """Level 2's weight W2 = I -> diag(100, 1, 0.01) (W2 changes the torque when POR 2
    is only partly reachable in the null space of POR 1)."""
    steps = []
    for ramp in (0, 200):
        _, full, por2 = stacks()
        heavy = por2.replace(W=np.diag([100.0, 1.0, 0.01]))
        passive = wbqp.Stack(full[0].tasks[0], heavy, full[2].tasks[0])
        _, log = run(arm, make(kind, arm, full), make(kind, arm, passive), ramp)
        steps.append(max_step(log))
    d_jump, d_smooth = steps
    assert d_jump > 1e-3  # the weight change does move the torque
    assert d_smooth < 0.1 * d_jump, (d_smooth, d_jump)


def test_the_blend_is_the_linear_ramp_and_a_shared_target_ramp_advances_once(arm):
    small, full, _ = stacks()
    a, b = wbqp.CascadeQP(arm, small), wbqp.CascadeQP(arm, full)
    seen: dict[str, np.ndarray] = {}
    for name, c in (("a", a), ("b", b)):
        compute = c.compute

        def record(*args, _compute=compute, _name=name):
            seen[_name] = out = _compute(*args)
            return out

        c.compute = record  # type: ignore[method-assign]
    ctrl = wbqp.Switch(a)
    q, v = arm.q0, np.zeros(arm.nv)
    ctrl.compute(q, v)
    posture = small.tasks[1]
    posture.set_target(arm.q0 + 0.1, ramp_ticks=10)
    ctrl.switch_to(b, ramp_ticks=4)
    for i in range(1, 5):
        tau = ctrl.compute(q, v)
        assert ctrl.blend == pytest.approx(i / 4)
        assert np.abs(seen["a"] - seen["b"]).max() > 0.1  # two different torques
        np.testing.assert_allclose(tau, (1 - i / 4) * seen["a"] + i / 4 * seen["b"], rtol=1e-12)
        # the shared posture ramp moved one tick per tick, not two
        np.testing.assert_allclose(posture.target, arm.q0 + 0.01 * i, atol=1e-12)
    assert not ctrl.switching and ctrl.controller is b
    seen.clear()
    ctrl.compute(q, v)
    assert set(seen) == {"b"}  # after the ramp only the new controller runs
    np.testing.assert_allclose(posture.target, arm.q0 + 0.05, atol=1e-12)


def test_torque_limits_hold_on_every_tick_of_a_blend(arm):
    """Both controllers meet the same torque limits, so their blend does (qdd is affine in
    tau): checked on every tick while the limits bind."""
    tau_max = np.array([40, 40, 40, 25, 8, 8, 2, 2, 2, 2], dtype=float)
    limits = [wbqp.TorqueLimits(arm, tau_max=tau_max)]
    small, full, _ = stacks()
    a, b = make("cascade-fused", arm, small, limits), make("cascade-fused", arm, full, limits)
    _, log = run(arm, a, b, 200, limits)
    i0, i1 = int(T_SWITCH / DT), int(T_SWITCH / DT) + 200
    blend = log.tau[i0 : i1 + 1]
    assert np.all(np.abs(blend) <= tau_max * (1 + 1e-6))
    assert np.any(np.abs(blend) >= tau_max * (1 - 1e-6))  # the limits do bind in the blend


def test_bad_switches_raise_and_change_nothing(arm):
    small, full, _ = stacks()
    a = wbqp.CascadeQP(arm, small)
    ctrl = wbqp.Switch(a)
    with pytest.raises(wbqp.InvalidStackError, match="controller"):
        wbqp.Switch("cascade")  # type: ignore[arg-type]
    with pytest.raises(wbqp.InvalidStackError, match="controller"):
        ctrl.switch_to(object(), 10)  # type: ignore[arg-type]
    for bad in (-1, 2.5, "10", True):
        with pytest.raises(wbqp.InvalidTaskError, match="ramp_ticks"):
            ctrl.switch_to(wbqp.CascadeQP(arm, full), bad)  # type: ignore[arg-type]
    other = wbqp.Robot(__import__("pinocchio").buildSampleModelManipulator())
    posture = wbqp.JointImpedance(K=1.0, B=1.0)
    with pytest.raises(wbqp.ModelError, match="another robot"):
        ctrl.switch_to(wbqp.CascadeQP(other, wbqp.Stack(posture)), 10)
    assert ctrl.controller is a and not ctrl.switching


def test_replace_copies_a_task_with_new_parameters_and_its_target(arm):
    t = wbqp.CartesianImpedance("por2", K=20, B=25, axes="position", target=GOAL2)
    u = t.replace(W="passive", K=30)
    assert u is not t and u.W == "passive" and np.allclose(u.K, 30 * np.eye(3))
    assert isinstance(t.W, np.ndarray) and np.allclose(t.K, 20 * np.eye(3))
    np.testing.assert_array_equal(u.target.translation, t.target.translation)
    with pytest.raises(wbqp.InvalidTaskError, match="frame"):
        t.replace(frame="por1")
    with pytest.raises(wbqp.InvalidTaskError, match="W"):
        t.replace(W="heavy")
    assert isinstance(t.W, np.ndarray)  # the original is never touched
