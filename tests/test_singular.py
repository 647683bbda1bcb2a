"""Near-singular configurations: the passive weight stays positive definite and continuous."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import wbqp


def planar_4r():
    """Four RY joints in a chain (a planar arm in x-z); tip1 after joint 2, tip2 at the end."""
    model = pin.Model()
    parent = 0
    for k in range(4):
        jid = model.addJoint(
            parent,
            pin.JointModelRY(),
            pin.SE3(np.eye(3), np.array([0, 0, 0.3 if k else 0])),
            f"j{k}",
            np.array([50.0]),
            np.array([3.0]),
            np.array([-2.5]),
            np.array([2.5]),
        )
        inertia = pin.Inertia(1.0, np.array([0, 0, 0.15]), np.diag([0.01, 0.01, 0.001]))
        model.appendBodyToJoint(jid, inertia, pin.SE3.Identity())
        parent = jid
        if k == 1:
            model.addFrame(
                pin.Frame("tip1", jid, pin.SE3(np.eye(3), np.array([0, 0, 0.3])), pin.OP_FRAME)
            )
    model.addFrame(pin.Frame("tip2", jid, pin.SE3(np.eye(3), np.array([0, 0, 0.3])), pin.OP_FRAME))
    return wbqp.Robot(model)


def test_passive_weight_keeps_level1_through_a_near_singularity():
    """Sweeping towards tip1's stretched configuration, W = Lambda1 (passive) must not drop a
    direction: level 1 stays realised and the torque is the one W = I gives (tip1's x-z rows
    have full rank, so level 1's weight cannot matter).  Before the fix, the weight's
    pseudo-inverse jumped from 1e9 to 0 between eps = 1e-4 and 3e-5, and the torque from
    860 to 12 N m."""
    robot = planar_4r()
    v = np.array([0.5, -0.3, 0.2, 0.1])
    for eps in [1e-3, 3e-4, 1e-4, 5e-5, 3e-5, 2e-5, 1e-5]:
        q = np.array([0.0, eps, 0.3, 0.2])
        taus = []
        for W1 in ("passive", None):
            t1 = wbqp.CartesianImpedance(
                "tip1", K=45, B=25, axes="position", W=W1, target=[0.05, 0, 0.6]
            )
            t2 = wbqp.CartesianImpedance(
                "tip2", K=20, B=25, axes="position", target=[0.3, 0.1, 0.5]
            )
            stack = wbqp.Stack(t1, t2, wbqp.JointImpedance(K=1.0, B=2.0))
            ref = wbqp.ClosedForm(robot, stack, "platt")
            tau = ref.compute(q, v)
            r1 = ref.level_rows({})[0]
            assert np.linalg.eigvalsh(r1.W).min() > 0
            xz = [0, 2]  # the rows tip1 can move in
            assert np.linalg.norm((r1.J @ ref.qdd - r1.a)[xz]) < 1e-6 * np.linalg.norm(r1.a)
            cascade = wbqp.CascadeQP(robot, stack)
            assert np.abs(cascade.compute(q, v) - tau).max() < 1e-6 * np.abs(tau).max()
            taus.append(tau)
        assert np.abs(taus[0] - taus[1]).max() < 1e-6 * np.abs(taus[1]).max(), eps


def _reach_out_of_range(arm):
    """POR 1 pulled toward a point 1.3 m from the shoulder (the arm reaches about 1.1 m): the
    arm stretches into its singular configuration."""
    st = wbqp.model_state.ModelState(arm)
    st.update(arm.q0, np.zeros(arm.nv))
    shoulder = np.array([1.2, 0.6, 0.6])
    d = st.frame("por1").pose.translation - shoulder
    target = shoulder + 1.3 * d / np.linalg.norm(d)
    por1 = wbqp.CartesianImpedance("por1", K=45, B=25, axes="position", target=target)
    return wbqp.Stack(por1, wbqp.JointImpedance(K=1.0, B=2.0))


def _min_sigma_ratio(arm, log):
    st = wbqp.model_state.ModelState(arm)
    out = 1.0
    for q, v in zip(log.q[::10], log.v[::10], strict=True):
        st.update(q, v)
        s = np.linalg.svd(st.frame("por1").J_world[:3], compute_uv=False)
        out = min(out, s[-1] / s[0])
    return out


@pytest.mark.parametrize(
    "limits, compiled",
    [(False, True), (False, False), (True, True)],
    ids=["fused", "numpy", "limits"],
)
def test_damped_cascade_keeps_torques_bounded_through_a_singularity_in_simulation(
    arm, limits, compiled
):
    """Undamped, the cascade's torque grows like 1/sigma as the arm stretches and the run
    ends with no torque (non-finite rows) or a huge one; with ``damping=(0.05, 0.05)`` it stays
    bounded while the arm spends the run near its singularity (also where torque limits bind
    and the levels are solved as QPs aiming at the damped solution)."""
    from wbqp.sim import Simulator

    cons = [wbqp.TorqueLimits(arm)] if limits else []
    if not limits:  # (with torque limits the plain torque is bounded by them anyway)
        plain = wbqp.CascadeQP(arm, _reach_out_of_range(arm), cons, compiled=compiled)
        try:
            log = Simulator(arm, plain, log_frames=[]).run(4.0)
            assert np.abs(log.tau).max() > 1e4
        except wbqp.WBQPError:
            pass
    damped = wbqp.CascadeQP(
        arm, _reach_out_of_range(arm), cons, compiled=compiled, damping=(0.05, 0.05)
    )
    log = Simulator(arm, damped, log_frames=[]).run(4.0)
    assert np.all(np.isfinite(log.tau))
    assert np.abs(log.tau).max() < 400.0  # the arm's own gravity torques are ~100 N m
    assert np.abs(np.diff(log.tau, axis=0)).max() < 20.0  # per 1 ms tick
    assert _min_sigma_ratio(arm, log) < 0.03  # it did go near the singularity


def test_cascade_damping_changes_nothing_away_from_singularities(arm):
    q, v = arm.q0, np.zeros(arm.nv)
    stack = wbqp.Stack(
        wbqp.CartesianImpedance("por1", K=45, B=25, axes="position", target=[0.9, 0.9, 0.0]),
        wbqp.JointImpedance(K=1.0, B=2.0),
    )
    plain = wbqp.CascadeQP(arm, stack).compute(q, v)
    for compiled in (True, False):
        damped = wbqp.CascadeQP(arm, stack, compiled=compiled, damping=(1e-3, 1e-2))
        np.testing.assert_allclose(damped.compute(q, v), plain, rtol=1e-12, atol=1e-9)
    for bad in ((0.0, 0.1), (0.1, 2.0), "strong", (0.1,)):
        with pytest.raises(wbqp.InvalidOptionError, match="damping"):
            wbqp.CascadeQP(arm, stack, damping=bad)
