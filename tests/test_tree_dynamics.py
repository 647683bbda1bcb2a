"""The compiled model quantities of a tree of revolute and prismatic joints
(``wbqp._tree_dynamics``) against pinocchio's own algorithms and finite differences, and the
fused tick that uses them against the one that calls pinocchio."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import random_robot
from hypothesis import given
from hypothesis import strategies as st

import wbqp
from wbqp import _fused_tick
from wbqp._kernels import tree_terms
from wbqp._tree_dynamics import pack_tree, unsupported_joints


def _with_unbounded_joints_armature_gravity(seed: int, n: int) -> pin.Model:
    """A random tree (conftest.random_robot) with an unbounded revolute joint (q = cos, sin)
    appended to its first joint, rotor armature and a tilted gravity."""
    rng = np.random.default_rng(seed)
    model = random_robot(seed, n_joints=n, n_branches=2, frames=2).model.copy()
    tilt = pin.utils.rotate("y", rng.uniform(-1.0, 1.0)) @ pin.utils.rotate("x", 0.4)
    jid = model.addJoint(
        1, pin.JointModelRUBY(), pin.SE3(tilt, np.array([0.05, -0.02, 0.2])), "unbounded"
    )
    model.appendBodyToJoint(
        jid, pin.Inertia(0.7, np.array([0.02, 0.0, 0.1]), np.diag([0.01, 0.02, 0.005])),
        pin.SE3.Identity(),
    )  # fmt: skip
    model.addFrame(
        pin.Frame("unbounded_tip", jid, pin.SE3(np.eye(3), np.array([0.0, 0.1, 0.2])), pin.OP_FRAME)
    )
    model.armature = rng.uniform(0.0, 0.2, model.nv)
    # (an angular part too: pinocchio's gravity is a spatial motion, a_0 = -gravity)
    model.gravity = pin.Motion(np.array([0.3, -0.5, -9.7]), np.array([0.2, 0.0, -0.1]))
    return model


def _pinocchio_terms(model: pin.Model, q: np.ndarray, v: np.ndarray, frames: list[int]):
    data = model.createData()
    pin.crba(model, data, q)
    M = np.triu(data.M) + np.triu(data.M, 1).T
    nle = pin.nonLinearEffects(model, data, q, v).copy()
    pin.computeJointJacobiansTimeVariation(model, data, q, v)
    pin.updateFramePlacements(model, data)
    poses = [data.oMf[f].homogeneous.copy() for f in frames]
    return M, nle, data.J.copy(), data.dJ.copy(), poses


def _tree_terms(model: pin.Model, q: np.ndarray, v: np.ndarray, frames: list[int]):
    tree = pack_tree(model, frames)
    assert tree is not None
    fH = np.zeros((len(frames), 4, 4))
    fH[:, 3, 3] = 1.0
    tree_terms(tree.ints, tree.floats, q, v, tree.J, tree.dJ, tree.M, tree.nle, fH)
    return tree.M, tree.nle, tree.J, tree.dJ, list(fH)


def _assert_same_terms(model: pin.Model, q: np.ndarray, v: np.ndarray, frames: list[int]) -> None:
    ours = _tree_terms(model, q, v, frames)
    ref = _pinocchio_terms(model, q, v, frames)
    for name, a, b in zip(("M", "nle", "J", "dJ"), ours[:4], ref[:4], strict=True):
        scale = 1.0 + np.abs(b).max()
        assert np.abs(a - b).max() <= 1e-11 * scale, name
    for a, b in zip(ours[4], ref[4], strict=True):
        assert np.abs(a - b).max() <= 1e-12 * (1.0 + np.abs(b).max())


@given(st.integers(0, 10_000), st.integers(3, 12))
def test_random_trees_match_pinocchio(seed: int, n: int) -> None:
    """Unaligned revolute and prismatic axes, an unbounded joint, armature and a tilted
    gravity: M (crba, armature included), nle, data.J, data.dJ and every frame's pose."""
    model = _with_unbounded_joints_armature_gravity(seed, n)
    rng = np.random.default_rng(seed)
    frames = [f for f in range(model.nframes) if model.frames[f].type == pin.OP_FRAME]
    assert len(frames) >= 2
    q = pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
    v = rng.normal(0.0, 2.0, model.nv)
    _assert_same_terms(model, q, v, frames)


ARMS = ("bifurcated", "panda", "ur5", "kinova", "xarm7", "z1", "talos_arm")


@pytest.mark.parametrize("name", ARMS)
def test_the_robots_arms_match_pinocchio(name: str) -> None:
    """Every frame of each arm, at q0 and 10 random states (kinova has unbounded joints,
    the Panda prismatic fingers)."""
    robot = wbqp.robots.load(name)
    model = robot.model
    rng = np.random.default_rng(7)
    frames = list(range(model.nframes))
    for k in range(11):
        q = robot.q0 if k == 0 else pin.randomConfiguration(model)
        v = rng.normal(0.0, 1.0, model.nv)
        _assert_same_terms(model, q, v, frames)


def test_the_jacobians_derivative_and_the_effects_match_finite_differences() -> None:
    """Without pinocchio: ``dJ`` against the central difference of ``J`` along
    ``q(t) = q + t v``, and ``nle`` at ``v = 0`` against the gradient of the potential
    energy (the centre of mass's height times the mass), both by finite differences of
    the tree's own ``J`` and frame-free quantities."""
    model = random_robot(3, n_joints=8).model  # (no unbounded joint: q + t v stays a q)
    rng = np.random.default_rng(0)
    q = rng.uniform(-1.0, 1.0, model.nq)
    v = rng.normal(0.0, 1.0, model.nv)
    h = 1e-6
    Jp = _tree_terms(model, q + h * v, v, [])[2].copy()
    Jm = _tree_terms(model, q - h * v, v, [])[2].copy()
    dJ = _tree_terms(model, q, v, [])[3]
    assert np.abs(dJ - (Jp - Jm) / (2 * h)).max() < 1e-6 * (1.0 + np.abs(dJ).max())

    def potential(qq: np.ndarray) -> float:
        # sum over bodies of m g . c, each centre of mass from the tree's joint frames
        data = model.createData()
        pin.forwardKinematics(model, data, qq)
        g = model.gravity.linear
        return -sum(
            model.inertias[i].mass * g @ data.oMi[i].act(model.inertias[i].lever)
            for i in range(1, model.njoints)
        )

    grad = np.array(
        [(potential(q + h * e) - potential(q - h * e)) / (2 * h) for e in np.eye(model.nv)]
    )
    gravity = _tree_terms(model, q, np.zeros(model.nv), [])[1]
    assert np.abs(gravity - grad).max() < 1e-6 * (1.0 + np.abs(grad).max())


def test_other_joints_keep_the_pinocchio_calls() -> None:
    humanoid = wbqp.robots.load("humanoid")
    assert unsupported_joints(humanoid.model) == ["root_joint"]
    assert pack_tree(humanoid.model, []) is None
    assert unsupported_joints(wbqp.robots.load("panda").model) == []
    # a hand-built axis that is not a unit vector: pinocchio takes it as given (a scaled
    # joint speed), which the tree does not model
    model = pin.Model()
    axis = np.array([1.0, 1.0, 0.0])  # (the vector constructor keeps its length)
    jid = model.addJoint(0, pin.JointModelRevoluteUnaligned(axis), pin.SE3.Identity(), "j")
    model.appendBodyToJoint(jid, pin.Inertia.Random(), pin.SE3.Identity())
    assert unsupported_joints(model) == [] and pack_tree(model, []) is None


def test_mimic_joints_are_refused_with_a_clear_error() -> None:
    model = random_robot(2, n_joints=3, n_branches=1).model
    mimic = pin.transformJointIntoMimic(model, 2, 3, 1.5, 0.0)
    with pytest.raises(wbqp.ModelError, match="mimic joints"):
        wbqp.Robot(mimic)


def _run(robot: wbqp.Robot, stack_fn, limits_fn, states) -> tuple[list[np.ndarray], list[str]]:
    c = wbqp.CascadeQP(robot, stack_fn(), limits_fn(), "daqp")
    taus, paths = [], []
    for q, v in states:
        taus.append(c.compute(q, v))
        paths.append(c.last.path)
    return taus, paths, c


@pytest.mark.parametrize("name", ["bifurcated", "panda"])
def test_the_fused_tick_on_the_compiled_tree_equals_the_one_calling_pinocchio(
    name: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The same torques (to 1e-9 relative) on free and binding ticks, with the tree's
    kernel on one side and pinocchio's calls on the other; and the state's frames after a
    tree tick (which made no pinocchio call) equal pinocchio's at that state."""
    robot = wbqp.robots.load(name)
    rng = np.random.default_rng(11)
    tip = "por1" if name == "bifurcated" else "panda_hand"
    elbow = "por2" if name == "bifurcated" else "panda_link4"
    # (the Panda's elbow point moves with three joints whose Jacobian is near singular,
    # cond(J M^-1 J^T) ~ 1e16: its passive weight would amplify round-off to 1e-9)
    W2 = "passive" if name == "bifurcated" else None

    def stack() -> wbqp.Stack:
        return wbqp.Stack(
            wbqp.CartesianImpedance(tip, K=45.0, B=25.0),
            wbqp.CartesianImpedance(elbow, K=20.0, B=25.0, axes="position", W=W2),
            wbqp.JointImpedance(K=1.0, B=2.0, target=robot.q0),
        )

    states = [
        (
            np.clip(
                robot.q0 + rng.normal(0.0, 0.3, robot.nq),
                robot.lower_position_limit,
                robot.upper_position_limit,
            ),
            rng.normal(0.0, 1.0, robot.nv),
        )
        for _ in range(60)
    ]
    # each joint's limit at the 90th percentile of its unconstrained torques: some ticks
    # bind, some do not
    free = wbqp.CascadeQP(robot, stack())
    tau_max = np.percentile(np.abs([free.compute(q, v) for q, v in states]), 90, axis=0)

    def limits() -> list:
        return [wbqp.TorqueLimits(robot, tau_max=tau_max)]

    taus, paths, c = _run(robot, stack, limits, states)
    assert c._fused is not None and c._fused.tree is not None
    monkeypatch.setattr(_fused_tick, "COMPILED_TREE", False)
    ref, ref_paths, c_ref = _run(robot, stack, limits, states)
    assert c_ref._fused is not None and c_ref._fused.tree is None
    binding = sum(p != "compiled kernel" for p in paths)
    assert binding >= 10 and sum(p == "compiled kernel" for p in paths) >= 5
    assert paths == ref_paths
    for a, b in zip(taus, ref, strict=True):
        assert np.abs(a - b).max() <= 1e-9 * (1.0 + np.abs(b).max())
    # the last tick's frames, read from the state after a tree tick
    q, v = states[-1]
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q, v, np.zeros(robot.nv))
    pin.computeJointJacobians(robot.model, data)
    pin.updateFramePlacements(robot.model, data)
    fid = robot.frame_id(tip)
    fq = c.state.frame(tip)
    assert np.abs(fq.pose.homogeneous - data.oMf[fid].homogeneous).max() < 1e-12
    J = pin.getFrameJacobian(robot.model, data, fid, pin.LOCAL_WORLD_ALIGNED)
    assert np.abs(fq.J_world - J).max() < 1e-12
    drift = pin.getFrameClassicalAcceleration(robot.model, data, fid, pin.LOCAL_WORLD_ALIGNED)
    assert np.abs(fq.drift_world - drift.vector).max() < 1e-10
    # and pinocchio's data read from the state: computed on its first access
    c.compute(*states[0])
    pin.crba(robot.model, data, states[0][0])
    pin.nonLinearEffects(robot.model, data, *states[0])
    pin.forwardKinematics(robot.model, data, *states[0])
    pin.updateFramePlacements(robot.model, data)
    d = c.state.data
    assert np.abs(np.triu(d.M) - np.triu(data.M)).max() < 1e-12
    assert np.abs(d.nle - data.nle).max() < 1e-12
    assert np.abs(d.oMf[fid].homogeneous - data.oMf[fid].homogeneous).max() < 1e-12
