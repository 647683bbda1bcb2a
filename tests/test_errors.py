"""Bad input gets a clear WBQPError that says what was wrong and what is allowed."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import paper_stack

import wbqp
from wbqp.model_state import ModelState


def test_error_family():
    for cls in (
        wbqp.ModelError,
        wbqp.UnknownFrameError,
        wbqp.InvalidTaskError,
        wbqp.InvalidStackError,
        wbqp.InvalidStateError,
        wbqp.InfeasibleError,
        wbqp.SolverError,
        wbqp.UnknownSolverError,
    ):
        assert issubclass(cls, wbqp.WBQPError)


def test_unknown_frame_lists_the_frames(arm):
    task = wbqp.CartesianImpedance("por3", K=1.0, B=1.0)
    with pytest.raises(wbqp.UnknownFrameError) as info:
        wbqp.CascadeQP(arm, wbqp.Stack(task))
    msg = str(info.value)
    assert "'por3'" in msg and "por1" in msg and "por2" in msg
    assert info.value.frames == arm.frames


@pytest.mark.parametrize(
    "kwargs, fragment",
    [
        (dict(K=-1.0, B=1.0), "negative"),
        (dict(K=[1.0, -2.0, 3.0], B=1.0, axes="position"), "negative"),
        (dict(K=[1.0] * 5, B=1.0), "length 5, expected 6"),
        (
            dict(K=np.ones((3, 3)) + np.diag([0, 0, 0]), B=1.0, axes="position", W=np.eye(4)),
            "shape",
        ),
        (dict(K=1.0, B=1.0, W=-np.eye(6)), "positive definite"),
        (dict(K=1.0, B=1.0, W=np.zeros((6, 6))), "positive definite"),
        (dict(K=1.0, B=1.0, inertia=np.diag([1, 1, 1, 1, 1, 0.0])), "positive definite"),
        (dict(K=1.0, B=1.0, inertia="active"), "inertia must be"),
        (dict(K=1.0, B=1.0, W="lambda"), "W must be"),
        (dict(K=np.array([[1.0, 2.0], [0.0, 1.0]]), B=1.0), "shape"),
        (dict(K=np.triu(np.ones((6, 6))), B=1.0), "not symmetric"),
        (dict(K=float("nan"), B=1.0), "non-finite"),
        (dict(K=1.0, B=1.0, axes="twist"), "axes must be"),
        (dict(K=1.0, B=1.0, target=[1.0, 2.0]), "target"),
        (dict(K=1.0, B=1.0, axes="position", target=[0.0, np.inf, 0.0]), "non-finite"),
        (dict(K=1.0, B=1.0, target=np.diag([1.0, 1.0, 2.0, 1.0])), "not a rotation"),
        (dict(K="stiff", B=1.0), "K must be"),
    ],
)
def test_invalid_cartesian_parameters(kwargs, fragment):
    with pytest.raises(wbqp.InvalidTaskError) as info:
        wbqp.CartesianImpedance("por1", **kwargs)
    assert fragment in str(info.value)


def test_invalid_joint_impedance(arm):
    with pytest.raises(wbqp.InvalidTaskError, match="negative"):
        wbqp.JointImpedance(K=-1.0)
    with pytest.raises(wbqp.InvalidTaskError, match="length 3, expected 10"):
        wbqp.CascadeQP(arm, wbqp.Stack(wbqp.JointImpedance(K=[1.0, 2.0, 3.0])))
    with pytest.raises(wbqp.InvalidTaskError, match="target"):
        wbqp.CascadeQP(arm, wbqp.Stack(wbqp.JointImpedance(K=1.0, target=[0.0] * 3)))


def test_failed_set_target_keeps_the_old_one():
    t = wbqp.CartesianImpedance("por2", K=1.0, B=1.0, axes="position", target=[1.0, 2.0, 3.0])
    with pytest.raises(wbqp.InvalidTaskError):
        t.set_target([np.nan, 0.0, 0.0])
    np.testing.assert_array_equal(t.target.translation, [1.0, 2.0, 3.0])
    t.set_target(pin.SE3(np.eye(3), np.array([0.5, 0.5, 0.5])))
    np.testing.assert_array_equal(t.target.translation, [0.5, 0.5, 0.5])


@pytest.mark.parametrize(
    "q, v, fragment",
    [
        (np.zeros(9), np.zeros(10), "q has shape (9,)"),
        (np.zeros(10), np.zeros((10, 1)), "v has shape (10, 1)"),
        (np.full(10, np.nan), np.zeros(10), "non-finite"),
        (np.zeros(10), np.r_[np.zeros(9), np.inf], "non-finite entries at indices [9]"),
        ("abc", np.zeros(10), "q must be"),
    ],
)
def test_bad_state(arm, q, v, fragment):
    for c in (wbqp.CascadeQP(arm, paper_stack()), wbqp.ClosedForm(arm, paper_stack())):
        with pytest.raises(wbqp.InvalidStateError) as info:
            c.compute(q, v)
        assert fragment in str(info.value)


@pytest.mark.parametrize(
    "wrenches, error, fragment",
    [
        ({"por1": np.zeros(4)}, wbqp.InvalidStateError, "expected (6,)"),
        ({"por1": np.zeros(3)}, wbqp.InvalidStateError, "give a 6-vector"),  # pose task: ambiguous
        ({"elbow": np.zeros(3)}, wbqp.InvalidStateError, "no task"),
        ({"por2": [np.nan, 0, 0]}, wbqp.InvalidStateError, "non-finite"),
        ({"nowhere": np.zeros(6)}, wbqp.UnknownFrameError, "unknown frame 'nowhere'"),
        ([1, 2, 3], wbqp.InvalidStateError, "mapping"),
    ],
)
def test_bad_wrenches(arm, wrenches, error, fragment):
    c = wbqp.CascadeQP(arm, paper_stack())
    with pytest.raises(error) as info:
        c.compute(arm.q0, np.zeros(arm.nv), wrenches)
    assert fragment in str(info.value)


def test_three_vector_wrench_is_read_per_task(arm):
    """A 3-vector at a position task is a force: same torque as the 6-vector [f; 0]."""
    c = wbqp.CascadeQP(arm, paper_stack())
    f = np.array([1.0, -2.0, 0.5])
    t3 = c.compute(arm.q0, np.zeros(arm.nv), {"por2": f})
    t6 = c.compute(arm.q0, np.zeros(arm.nv), {"por2": np.r_[f, 0, 0, 0]})
    np.testing.assert_allclose(t3, t6, rtol=1e-9, atol=1e-9)
    t0 = c.compute(arm.q0, np.zeros(arm.nv))
    assert np.linalg.norm(t3 - t0) > 1e-3  # and the load does change the command


def test_bad_stacks(arm):
    with pytest.raises(wbqp.InvalidStackError):
        wbqp.Stack()
    with pytest.raises(wbqp.InvalidStackError, match="empty"):
        wbqp.Stack([])
    with pytest.raises(wbqp.InvalidStackError, match="Task"):
        wbqp.Stack("por1")
    t = wbqp.CartesianImpedance("por1", K=1.0, B=1.0)
    with pytest.raises(wbqp.InvalidStackError, match="twice"):
        wbqp.Stack(t, t)
    with pytest.raises(wbqp.InvalidStackError, match="Stack"):
        wbqp.CascadeQP(arm, [t])


def test_closed_form_stack_shape(arm):
    t1 = wbqp.CartesianImpedance("por1", K=1.0, B=1.0)
    t2 = wbqp.CartesianImpedance("por2", K=1.0, B=1.0, axes="position")
    post = wbqp.JointImpedance(K=1.0, B=1.0)
    with pytest.raises(wbqp.InvalidStackError, match="1 levels"):
        wbqp.ClosedForm(arm, wbqp.Stack(t1))
    with pytest.raises(wbqp.InvalidStackError, match="CartesianImpedance"):
        wbqp.ClosedForm(arm, wbqp.Stack(post, t2))
    with pytest.raises(wbqp.InvalidStackError, match="single JointImpedance"):
        wbqp.ClosedForm(arm, wbqp.Stack(t1, t2, wbqp.CartesianImpedance("palm", K=1, B=1)))
    with pytest.raises(wbqp.InvalidOptionError, match="unknown law"):
        wbqp.ClosedForm(arm, wbqp.Stack(t1, t2), law="platt2")
    heavy = wbqp.CartesianImpedance("por2", K=1.0, B=1.0, axes="position", inertia=np.eye(3))
    for law in ("platt_zero_force", "single_priority"):
        with pytest.raises(wbqp.InvalidStackError, match="passive"):
            wbqp.ClosedForm(arm, wbqp.Stack(t1, heavy), law=law)


def test_constraint_parameters(arm):
    with pytest.raises(wbqp.InvalidTaskError, match="dt"):
        wbqp.JointVelocityLimits(arm, dt=0.0)
    with pytest.raises(wbqp.InvalidTaskError, match="> 0"):
        wbqp.JointAccelerationLimits(arm, a_max=-1.0)
    with pytest.raises(wbqp.InvalidTaskError, match="below tau_max"):
        wbqp.TorqueLimits(arm, tau_max=1.0, tau_min=2.0)
    with pytest.raises(wbqp.InvalidTaskError, match="constraint objects"):
        wbqp.CascadeQP(arm, paper_stack(), constraints=["torque"])


def test_torque_limits_need_effort_limits():
    model = pin.Model()
    jid = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "j0")
    # (a fixed inertia: pin.Inertia.Random() draws from pinocchio's global, unseeded RNG)
    inertia = pin.Inertia(1.5, np.array([0.01, -0.02, 0.1]), np.diag([0.02, 0.03, 0.01]))
    model.appendBodyToJoint(jid, inertia, pin.SE3.Identity())
    robot = wbqp.Robot(model)
    with pytest.raises(wbqp.ModelError, match="effort limit"):
        wbqp.TorqueLimits(robot)
    with pytest.raises(wbqp.ModelError, match="velocity limit"):
        wbqp.JointVelocityLimits(robot)
    wbqp.TorqueLimits(robot, tau_max=5.0)  # explicit limits are fine
    state = ModelState(robot)
    state.update(np.zeros(1), np.zeros(1))
    rows = wbqp.JointPositionLimits(robot).inequalities(state, np.zeros(1))
    assert rows.C.shape == (0, 1)  # no finite position limits: no rows, not a wall at 1e308


def test_bad_models(tmp_path):
    with pytest.raises(wbqp.ModelError, match="not found"):
        wbqp.Robot.from_urdf(tmp_path / "none.urdf")
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'/><joint name='j' type='revolute'></robot>")
    with pytest.raises(wbqp.ModelError):
        wbqp.Robot.from_urdf(bad)
    with pytest.raises(wbqp.ModelError, match=r"pinocchio\.Model"):
        wbqp.Robot("model")
    with pytest.raises(wbqp.ModelError, match="unknown robot 'r2d2'"):
        wbqp.robots.load("r2d2")


def test_gains_near_the_float_range_are_a_clear_error(arm):
    """A stiffness near the float range is checked without overflow (its eigenvalues were
    numpy's LinAlgError), and a tick with it gives a finite torque or a WBQPError; a damping
    ratio that makes the damping overflow is an InvalidTaskError, not a NaN matrix."""
    for task in (
        wbqp.CartesianImpedance("por1", K=1e308, B=1.0),
        wbqp.JointImpedance(K=1e308, B=1.0),
    ):
        c = wbqp.CascadeQP(arm, wbqp.Stack(task))
        try:
            tau = c.compute(arm.q0 + 0.1, np.zeros(arm.nv))
        except wbqp.WBQPError:
            continue
        assert np.all(np.isfinite(tau))
    with pytest.raises(wbqp.InvalidTaskError, match="float range"):
        wbqp.CartesianImpedance("por1", K=np.full((6, 6), 1.7e308), B=1.0)
    task = wbqp.CartesianImpedance("por1", K=10.0, B=1.0)
    with pytest.raises(wbqp.InvalidTaskError, match="not finite"):
        wbqp.critical_damping(arm, task, zeta=1e308)
    assert np.all(np.isfinite(wbqp.critical_damping(arm, task, zeta=1.0)))
