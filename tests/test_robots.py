"""The shipped robot models and the Robot wrapper."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import random_robot
from hypothesis import given
from hypothesis import strategies as st

import wbqp
from wbqp.model_state import ModelState

# Table I of the paper: link -> (length m, mass kg, Ixx = Iyy, Izz about the link axis)
TABLE_I = {
    "upper_arm": (0.38, 6.8, 0.082, 0.0082),
    "forearm": (0.35, 5.5, 0.056, 0.0056),
    "palm": (0.1, 2.0, 0.01, 0.001),
    "finger1_link1": (0.1, 1.0, 0.005, 0.0005),
    "finger1_link2": (0.1, 1.0, 0.005, 0.0005),
    "finger2_link1": (0.1, 1.0, 0.005, 0.0005),
    "finger2_link2": (0.1, 1.0, 0.005, 0.0005),
}


def test_shipped_robots():
    assert "bifurcated" in wbqp.robots.available()
    arm = wbqp.robots.load("bifurcated")
    assert (arm.nq, arm.nv) == (10, 10)
    assert {"por1", "por2"} <= set(arm.frames)
    assert arm.q0.shape == (10,)
    assert np.all(arm.q0 > arm.lower_position_limit + 0.3)
    assert np.all(arm.q0 < arm.upper_position_limit - 0.3)
    assert np.all(arm.effort_limit > 0) and np.all(arm.effort_limit < 1e3)


def test_bifurcated_matches_table_one(arm):
    model = arm.model
    for link, (length, mass, ixx, izz) in TABLE_I.items():
        frame = model.frames[arm.frame_id(link)]
        inertia = model.inertias[frame.parentJoint]
        assert abs(inertia.mass - mass) < 1e-9, link
        I_com = inertia.inertia  # about the COM, in the joint frame (= link frame here)
        np.testing.assert_allclose(
            np.sort(np.linalg.eigvalsh(I_com)), sorted([izz, ixx, ixx]), rtol=1e-9, err_msg=link
        )
        np.testing.assert_allclose(inertia.lever, [0.0, 0.0, length / 2], atol=1e-12, err_msg=link)


@given(seed=st.integers(0, 2**31))
def test_por2_moves_only_in_a_plane_when_por1_pose_is_held(arm, seed):
    """rank(J2 N1) = 2 everywhere near q0, and the range's normal is the finger axis."""
    rng = np.random.default_rng(seed)
    q = arm.q0 + rng.uniform(-0.4, 0.4, arm.nv)
    s = ModelState(arm)
    s.update(q, np.zeros(arm.nv))
    J1 = s.frame("por1").J_world
    J2 = s.frame("por2").J_world[:3]
    N1 = np.eye(arm.nv) - np.linalg.pinv(J1) @ J1
    sv = np.linalg.svd(J2 @ N1, compute_uv=False)
    assert sv[1] > 1e-3 and sv[2] < 1e-10 * sv[0]
    U = np.linalg.svd(J2 @ N1)[0]
    normal = U[:, 2]
    # the finger joints' axis (palm y) in the world
    palm_R = s.frame("palm").pose.rotation
    assert abs(abs(normal @ palm_R[:, 1]) - 1.0) < 1e-8
    assert np.linalg.matrix_rank(np.vstack([J1, J2]), tol=1e-9) == 8


def test_scenario_placement(arm):
    """At q0 the target (0.96, 1.016, 0) is a few cm from POR 2, partly out of the plane."""
    s = ModelState(arm)
    s.update(arm.q0, np.zeros(arm.nv))
    p2 = s.frame("por2").pose.translation
    offset = np.array([0.96, 1.016, 0.0]) - p2
    normal = s.frame("palm").pose.rotation[:, 1]
    out = abs(offset @ normal)
    inside = np.linalg.norm(offset - (offset @ normal) * normal)
    assert 0.03 < np.linalg.norm(offset) < 0.1
    assert out > 0.025 and inside > 0.025


def test_robot_wrapper_on_a_pinocchio_model():
    robot = random_robot(3, n_joints=5)
    assert robot.nv == 5 and len(robot.dof_names) == 5
    assert robot.frame_id("tip0") == robot.model.getFrameId("tip0")
    q, v = robot.check_state(np.zeros(5), [0.0] * 5)
    assert q.dtype == float and v.shape == (5,)
    # continuous joints: nq != nv, the posture uses pin.difference
    model = pin.Model()
    j = model.addJoint(0, pin.JointModelRUBZ(), pin.SE3.Identity(), "wheel")
    model.appendBodyToJoint(j, pin.Inertia.FromCylinder(1.0, 0.1, 0.05), pin.SE3.Identity())
    wheel = wbqp.Robot(model)
    assert (wheel.nq, wheel.nv) == (2, 1)
    post = wbqp.JointImpedance(K=2.0, B=0.0, target=[np.cos(0.3), np.sin(0.3)])
    c = wbqp.CascadeQP(wheel, wbqp.Stack(post))
    c.compute([1.0, 0.0], [0.0])
    np.testing.assert_allclose(c.last.qdd, [2.0 * 0.3], rtol=1e-9)


def test_talos_loads_from_example_robot_data_or_says_how_to_get_it():
    """With the optional example-robot-data package, ``load("talos")`` builds PAL's Talos on a
    floating base in its half-sitting configuration, and the whole-body cascade holds it on
    both feet (the normal forces carry its weight); without it, a ModelError names the extra.
    (CI runs without the extra: there the second branch is what is checked.)"""
    import importlib.util

    if importlib.util.find_spec("example_robot_data") is None:
        with pytest.raises(wbqp.ModelError, match="example-robot-data"):
            wbqp.robots.load("talos")
        assert "talos" not in wbqp.robots.available()
        return
    talos = wbqp.robots.load("talos")
    assert talos.floating_base and talos.nq == talos.nv + 1
    assert "talos" in wbqp.robots.available()
    feet = [wbqp.SurfaceContact(f"{s}_sole_link", 0.1, 0.05) for s in ("left", "right")]
    stack = wbqp.Stack(wbqp.CenterOfMass(K=100, B=20), wbqp.JointImpedance(K=10, B=2))
    c = wbqp.CascadeQP(talos, stack, contacts=feet)
    c.compute(talos.q0, np.zeros(talos.nv))
    mass = sum(i.mass for i in talos.model.inertias)
    fz = sum(f[2] for f in c.last.forces.values())
    assert fz == pytest.approx(mass * 9.81, rel=1e-6)


def test_without_example_robot_data_talos_is_a_clear_error(monkeypatch):
    monkeypatch.setattr(wbqp.robots, "_example_robots_dir", lambda: None)
    with pytest.raises(wbqp.ModelError, match=r"wbqp\[examples\]"):
        wbqp.robots.load("talos")
    with pytest.raises(wbqp.ModelError, match="example-robot-data"):
        wbqp.robots.load("no_such_robot")
    assert wbqp.robots.available() == sorted(wbqp.robots._dirs())
