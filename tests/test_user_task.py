"""A task type written outside the package, against the public contract only
(``demos/relative_position.py``: the position of one frame relative to another): it runs in
``CascadeQP`` and in every ``ClosedForm`` law, and gives the paper's Eq. 18, recomputed here
from pinocchio and numpy pseudo-inverses."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import wbqp
from wbqp.sim import Simulator

DEMO = Path(__file__).resolve().parents[1] / "demos" / "relative_position.py"


def load_demo():  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location("relative_position", DEMO)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def frame_rows(model, data, q, v, name):  # type: ignore[no-untyped-def]
    """Position, linear Jacobian and drift (classical acceleration at qdd = 0) of a frame,
    world-aligned, from pinocchio directly."""
    fid = model.getFrameId(name)
    pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    J = pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3]
    acc = pin.getFrameClassicalAcceleration(
        model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    )
    return data.oMf[fid].translation.copy(), J, acc.linear.copy()


def eq18_reference(robot, q, v, width_target, palm_target, q_ref):  # type: ignore[no-untyped-def]
    """Eq. 15/18 with W = I on both levels and the posture as the free term."""
    model, data = robot.model, robot.model.createData()
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    eta = pin.nonLinearEffects(model, data, q, v)
    Minv = np.linalg.inv(M)
    pa, Ja, da = frame_rows(model, data, q, v, "por1")
    pb, Jb, db = frame_rows(model, data, q, v, "por2")
    pp, Jp, dp = frame_rows(model, data, q, v, "palm")
    J1, d1 = Jb - Ja, db - da
    f1 = 15.0 * (J1 @ v) + 60.0 * ((pb - pa) - width_target)
    a1 = -(J1 @ Minv @ J1.T) @ f1 - d1
    f2 = 25.0 * (Jp @ v) + 45.0 * (pp - palm_target)
    a2 = -(Jp @ Minv @ Jp.T) @ f2 - dp
    beta = 1.0 * (q_ref - q) - 2.0 * v
    J1p = np.linalg.pinv(J1)
    N1 = np.eye(robot.nv) - J1p @ J1
    J2N1p = np.linalg.pinv(Jp @ N1)
    N12 = N1 - J2N1p @ (Jp @ N1)
    qdd = J1p @ a1 + J2N1p @ (a2 - Jp @ J1p @ a1) + N12 @ beta
    return M @ qdd + eta


@pytest.fixture(scope="module")
def demo():  # type: ignore[no-untyped-def]
    return load_demo()


def test_a_user_task_gives_eq18_in_the_cascade_and_the_closed_form(demo):
    robot = wbqp.robots.load("bifurcated")
    rng = np.random.default_rng(5)
    controllers = {}
    for name in ("cascade", *wbqp.LAWS):
        stack, grip = demo.make_stack(robot)
        if name == "cascade":
            controllers[name] = wbqp.CascadeQP(robot, stack)
        else:
            controllers[name] = wbqp.ClosedForm(robot, stack, law=name)
        controllers[name].compute(robot.q0, np.zeros(robot.nv))  # the targets latch at q0
    state = wbqp.ModelState(robot)
    state.update(robot.q0, np.zeros(robot.nv))
    palm_target = state.frame("palm").pose.translation.copy()
    checked = 0
    for _ in range(5):
        q = robot.q0 + rng.uniform(-0.3, 0.3, robot.nv)
        v = rng.uniform(-0.5, 0.5, robot.nv)
        ref = eq18_reference(robot, q, v, grip.target, palm_target, robot.q0)
        scale = 1.0 + np.abs(ref).max()
        for name, c in controllers.items():
            tau = c.compute(q, v)
            assert np.all(np.isfinite(tau)), name
            if name in ("cascade", "platt"):
                assert np.abs(tau - ref).max() <= 1e-8 * scale, (name, np.abs(tau - ref).max())
                checked += 1
        # (no kernel knows this task: its own rows() give its rows in the fused tick)
        assert controllers["cascade"].last.path == "compiled kernel"
        assert controllers["cascade"].last.python_rows == (grip.name,)
    assert checked == 10


def test_a_user_task_holds_in_closed_loop(demo):
    """The demo's run: the fingertips close by 2 cm (first priority) while the palm holds."""
    robot = wbqp.robots.load("bifurcated")
    stack, grip = demo.make_stack(robot)
    cascade = wbqp.CascadeQP(robot, stack, [wbqp.TorqueLimits(robot)])
    log = Simulator(robot, cascade, log_frames=["por1", "por2", "palm"]).run(2.0)
    gap = log.positions["por2"] - log.positions["por1"]
    assert np.linalg.norm(gap[-1] - grip.target) < 2e-4  # m
    assert np.linalg.norm(gap[0]) - np.linalg.norm(gap[-1]) == pytest.approx(0.02, abs=2e-4)
    palm = np.linalg.norm(log.positions["palm"] - log.positions["palm"][0], axis=1)
    assert palm.max() < 1e-3  # m: the second level held on every tick


def test_a_joint_task_is_refused_at_an_operational_level():
    robot = wbqp.robots.load("bifurcated")
    stack = wbqp.Stack(wbqp.JointImpedance(K=1.0, B=1.0), wbqp.CartesianImpedance("por1", K=1, B=1))
    with pytest.raises(wbqp.InvalidStackError, match="operational-space"):
        wbqp.ClosedForm(robot, stack)


def test_a_user_task_names_an_unknown_frame(demo):
    robot = wbqp.robots.load("bifurcated")
    task = demo.RelativePosition("por1", "thumb", K=1.0, B=1.0)
    with pytest.raises(wbqp.UnknownFrameError, match="thumb"):
        wbqp.CascadeQP(robot, wbqp.Stack(task))


def test_a_passive_law_refuses_a_user_task_whose_rows_have_a_desired_inertia(demo):
    """A task type without a ``passive`` attribute says it only in its rows: the passive laws
    check them on every tick."""

    class Desired(demo.RelativePosition):
        def rows(self, state, wrenches):  # type: ignore[no-untyped-def]
            r = super().rows(state, wrenches)
            r.passive = False
            return r

    robot = wbqp.robots.load("bifurcated")
    stack, _ = demo.make_stack(robot)
    grip = Desired("por1", "por2", K=60.0, B=15.0)
    stack = wbqp.Stack(grip, *[lvl.tasks for lvl in stack.levels[1:]])
    for law in ("platt_zero_force", "single_priority"):
        c = wbqp.ClosedForm(robot, stack, law=law)
        with pytest.raises(wbqp.InvalidStackError, match="desired inertia"):
            c.compute(robot.q0, np.zeros(robot.nv))
    assert np.all(np.isfinite(wbqp.ClosedForm(robot, stack).compute(robot.q0, np.zeros(robot.nv))))
