"""Finite-difference checks of every task's Jacobian and drift, stepping with pin.integrate."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import random_robot, random_state
from hypothesis import given
from hypothesis import strategies as st

import wbqp
from wbqp.model_state import ModelState


def pose(robot, q, frame):
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    return data.oMf[robot.frame_id(frame)].copy()


def task_value(robot, q, frame):
    """Position and rotation of a frame (independent of wbqp's ModelState)."""
    M = pose(robot, q, frame)
    return M.translation.copy(), M.rotation.copy()


def fd_jacobian(robot, q, frame, h=1e-6):
    """6 x nv: [dp/dq ; omega/dq] by central differences with pin.integrate."""
    J = np.zeros((6, robot.nv))
    for i in range(robot.nv):
        dq = np.zeros(robot.nv)
        dq[i] = h
        p_plus, R_plus = task_value(robot, pin.integrate(robot.model, q, dq), frame)
        p_minus, R_minus = task_value(robot, pin.integrate(robot.model, q, -dq), frame)
        J[:3, i] = (p_plus - p_minus) / (2 * h)
        J[3:, i] = pin.log3(R_plus @ R_minus.T) / (2 * h)
    return J


def fd_drift(robot, q, v, frame, h=1e-6):
    """Classical acceleration at qdd = 0: d/dt (J(q(t)) v) with q(t) = q (+) t v and v fixed."""
    st_ = ModelState(robot)

    def twist(qq):
        st_.update(qq, v)
        return st_.frame(frame).J_world @ v

    return (
        twist(pin.integrate(robot.model, q, h * v)) - twist(pin.integrate(robot.model, q, -h * v))
    ) / (2 * h)


def check_frame(robot, q, v, frame):
    st_ = ModelState(robot)
    st_.update(q, v)
    fq = st_.frame(frame)
    J_fd = fd_jacobian(robot, q, frame)
    np.testing.assert_allclose(fq.J_world, J_fd, atol=1e-6 * max(1.0, np.abs(J_fd).max()))
    drift_fd = fd_drift(robot, q, v, frame)
    np.testing.assert_allclose(
        fq.drift_world, drift_fd, atol=2e-5 * max(1.0, np.abs(drift_fd).max())
    )
    # The pose stored per tick is the frame's pose at q.
    M = pose(robot, q, frame)
    np.testing.assert_allclose(fq.pose.homogeneous, M.homogeneous, atol=1e-12)
    return fq


@pytest.mark.parametrize("frame", ["por1", "por2"])
@given(seed=st.integers(0, 2**31))
def test_arm_jacobian_and_drift_match_finite_differences(arm, frame, seed):
    rng = np.random.default_rng(seed)
    q = arm.q0 + rng.uniform(-0.5, 0.5, arm.nv)
    v = rng.uniform(-2.0, 2.0, arm.nv)
    check_frame(arm, q, v, frame)


@given(seed=st.integers(0, 2**31), n=st.integers(2, 12))
def test_random_robot_jacobian_and_drift(seed, n):
    robot = random_robot(seed, n_joints=n, n_branches=2 if n >= 4 else 1)
    q, v = random_state(robot, np.random.default_rng(seed + 1))
    for frame in [f for f in robot.frames if f.startswith("tip")]:
        check_frame(robot, q, v, frame)


def test_spatial_acceleration_is_not_the_drift(arm):
    """The classic bug: dJ v from getFrameJacobianTimeVariation (spatial) is not the drift."""
    rng = np.random.default_rng(1)
    q = arm.q0 + rng.uniform(-0.3, 0.3, arm.nv)
    v = rng.uniform(-2.0, 2.0, arm.nv)
    fq = check_frame(arm, q, v, "por2")
    data = arm.model.createData()
    pin.computeJointJacobiansTimeVariation(arm.model, data, q, v)
    pin.updateFramePlacements(arm.model, data)
    dJ_local = pin.getFrameJacobianTimeVariation(
        arm.model, data, arm.frame_id("por2"), pin.ReferenceFrame.LOCAL
    )
    R = fq.pose.rotation
    spatial_world = np.concatenate([R @ (dJ_local @ v)[:3], R @ (dJ_local @ v)[3:]])
    # Angular parts agree; linear parts differ by the omega x v term of the spatial acceleration.
    np.testing.assert_allclose(spatial_world[3:], fq.drift_world[3:], atol=1e-9)
    w_local = fq.pose.rotation.T @ fq.twist_world[3:]
    v_local = fq.pose.rotation.T @ fq.twist_world[:3]
    np.testing.assert_allclose(
        spatial_world[:3] + R @ np.cross(w_local, v_local), fq.drift_world[:3], atol=1e-9
    )
    assert np.linalg.norm(spatial_world[:3] - fq.drift_world[:3]) > 1e-3


@given(seed=st.integers(0, 2**31))
def test_task_rows_follow_the_conventions(arm, seed):
    """a = Omega^-1 (f - f*) - dJ v, f* = B xd + K x_err, x_err = [p - p_ref; log3(R R_ref^T)]."""
    rng = np.random.default_rng(seed)
    q = arm.q0 + rng.uniform(-0.3, 0.3, arm.nv)
    v = rng.uniform(-1.0, 1.0, arm.nv)
    ref = pin.SE3(pin.exp3(rng.uniform(-0.5, 0.5, 3)), rng.uniform(0.5, 1.0, 3))
    K = np.diag(rng.uniform(1, 50, 6))
    B = np.diag(rng.uniform(1, 20, 6))
    Om = np.diag(rng.uniform(0.5, 3.0, 6))
    task = wbqp.CartesianImpedance("por1", K=K, B=B, axes="pose", inertia=Om, target=ref)
    task.bind(arm)
    st_ = ModelState(arm)
    st_.update(q, v)
    f = rng.standard_normal(6)
    rows = task.rows(st_, {"por1": f})
    p, R = task_value(arm, q, "por1")
    x_err = np.concatenate([p - ref.translation, pin.log3(R @ ref.rotation.T)])
    xd = fd_jacobian(arm, q, "por1") @ v
    f_star = B @ xd + K @ x_err
    np.testing.assert_allclose(rows.f_star, f_star, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(
        rows.a, np.linalg.solve(Om, f - f_star) - fd_drift(arm, q, v, "por1"), rtol=1e-4, atol=1e-4
    )
    # Passive inertia: Omega^-1 = J M^-1 J^T, no inversion.
    pos = wbqp.CartesianImpedance("por2", K=5.0, B=1.0, axes="position")
    pos.bind(arm)
    r2 = pos.rows(st_, {})
    J = st_.frame("por2").J_world[:3]
    np.testing.assert_allclose(r2.omega_inv, J @ np.linalg.inv(st_.M) @ J.T, rtol=1e-9, atol=1e-12)
    # Orientation-only uses the angular rows.
    ori = wbqp.CartesianImpedance("por2", K=5.0, B=1.0, axes="orientation")
    ori.bind(arm)
    np.testing.assert_allclose(ori.rows(st_, {}).J, st_.frame("por2").J_world[3:])


def test_stiffness_pulls_toward_the_target(arm):
    """Sign check: with v = 0 the commanded task acceleration points from the pose to the target."""
    st_ = ModelState(arm)
    q = arm.q0.copy()
    st_.update(q, np.zeros(arm.nv))
    p = st_.frame("por2").pose.translation
    target = p + np.array([0.05, -0.02, 0.01])
    task = wbqp.CartesianImpedance("por2", K=20.0, B=5.0, axes="position", target=target)
    task.bind(arm)
    r = task.rows(st_, {})
    xdd = r.a + r.drift  # desired acceleration of the point
    assert np.dot(xdd, target - p) > 0


def test_joint_impedance_rows(arm):
    rng = np.random.default_rng(2)
    q_ref = arm.q0 + 0.1
    post = wbqp.JointImpedance(K=3.0, B=[0.5] * arm.nv, target=q_ref)
    post.bind(arm)
    st_ = ModelState(arm)
    q, v = arm.q0 + rng.uniform(-0.1, 0.1, arm.nv), rng.uniform(-1, 1, arm.nv)
    st_.update(q, v)
    r = post.rows(st_, {})
    np.testing.assert_allclose(r.a, 3.0 * (q_ref - q) - 0.5 * v, atol=1e-12)
    np.testing.assert_array_equal(r.J, np.eye(arm.nv))


@pytest.mark.parametrize(
    "frame, axes",
    [("por1", "pose"), ("por2", "position"), ("palm", "orientation"), ("elbow", "pose")],
)
def test_a_passive_weight_is_the_task_s_operational_space_inertia(arm, frame, axes):
    """``W="passive"`` is ``Lambda = (J M^-1 J^T)^-1``, damped as documented
    (``(J M^-1 J^T + 1e-9 tr(.) I)^-1``, docs/reference/cartesian_impedance.md), recomputed at
    each state: against pinocchio's ``crba`` and ``getFrameJacobian`` (LOCAL_WORLD_ALIGNED) at
    seeded configurations.  ``elbow``'s pose (rank 3 of 6: only the shoulder moves it) checks
    the damping, where the exact inverse does not exist."""
    model, data = arm.model, arm.model.createData()
    rows = {"pose": slice(0, 6), "position": slice(0, 3), "orientation": slice(3, 6)}[axes]
    task = wbqp.CartesianImpedance(frame, K=10.0, B=2.0, axes=axes, W="passive")
    task.bind(arm)
    state = ModelState(arm)
    rng = np.random.default_rng(29)
    for _ in range(6):
        q = arm.q0 + rng.uniform(-0.8, 0.8, arm.nv)
        v = rng.uniform(-1.0, 1.0, arm.nv)
        state.update(q, v)
        W = task.rows(state, {}).W
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        fid = model.getFrameId(frame)
        J = pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[rows]
        S = J @ np.linalg.solve(M, J.T)
        m = S.shape[0]
        ref = np.linalg.inv(S + 1e-9 * np.trace(S) * np.eye(m))
        assert W.shape == (m, m)
        # (the inverse's condition, up to tr(S) / 1e-9 tr(S), bounds the round-off)
        s = np.linalg.svd(S, compute_uv=False)
        cond = min(s[0] / max(s[-1], 1e-300), 1e9)
        assert np.abs(W - ref).max() <= 1e-12 * cond * np.abs(ref).max()
        assert (s[-1] <= 1e-6 * s[0]) == (frame == "elbow")  # the singular case is elbow's
        if s[-1] > 1e-6 * s[0]:  # full rank: the damping changes Lambda by ~1e-9 cond
            Lam = np.linalg.inv(S)
            assert np.abs(W - Lam).max() <= 2e-9 * m * cond * np.abs(Lam).max()
        else:  # the damped directions: W's largest eigenvalue is 1 / (1e-9 tr(S))
            lam = np.linalg.eigvalsh(W)[-1]
            assert lam == pytest.approx(1.0 / (1e-9 * np.trace(S)), rel=1e-3)


def test_critical_damping_damps_every_mode_by_zeta():
    """``wbqp.critical_damping``: in the modes of ``K v = lambda Omega v`` (SciPy's generalized
    eigenproblem, ``V^T Omega V = I``), ``V^T B V = diag(2 zeta sqrt(lambda))``: each mode's
    damping ratio is zeta. ``Omega`` here from pinocchio directly: ``(J M^-1 J^T)^-1`` for a
    passive Cartesian task, the desired inertia, unit inertia for a default posture, and
    ``(M^-1)_aa^-1`` for a passive posture (the actuated block, on the humanoid's floating
    base too)."""
    from scipy.linalg import eigh

    arm, body = wbqp.robots.load("bifurcated"), wbqp.robots.load("humanoid")
    rng = np.random.default_rng(11)

    def minv(robot, q):
        data = robot.model.createData()
        M = pin.crba(robot.model, data, q)
        return np.linalg.inv(np.triu(M) + np.triu(M, 1).T)

    def jacobian(robot, q, frame, rows):
        data = robot.model.createData()
        pin.computeJointJacobians(robot.model, data, q)
        pin.updateFramePlacements(robot.model, data)
        fid = robot.model.getFrameId(frame)
        return pin.getFrameJacobian(robot.model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[
            rows
        ]

    Kpose = np.diag(rng.uniform(10.0, 400.0, 6))
    inertia = np.diag([2.0, 0.5, 1.0])
    q = arm.q0 + rng.uniform(-0.3, 0.3, arm.nv)
    Mi = minv(arm, q)
    J6 = jacobian(arm, q, "por1", slice(0, 6))
    cases = [
        (arm, q, wbqp.CartesianImpedance("por1", K=Kpose, B=1.0), np.linalg.inv(J6 @ Mi @ J6.T)),
        (
            arm,
            q,
            wbqp.CartesianImpedance("por2", K=50.0, B=1.0, axes="position", inertia=inertia),
            inertia,
        ),
        (arm, q, wbqp.JointImpedance(K=np.diag(rng.uniform(1, 50, arm.nv)), B=1.0), np.eye(arm.nv)),
        (arm, q, wbqp.JointImpedance(K=20.0, B=1.0, inertia="passive"), np.linalg.inv(Mi)),
    ]
    act = body.actuated
    Mb = minv(body, body.q0)
    cases.append(
        (
            body,
            None,
            wbqp.JointImpedance(K=30.0, B=1.0, inertia="passive"),
            np.linalg.inv(Mb[np.ix_(act, act)]),
        )
    )
    for robot, qq, task, Omega in cases:
        for zeta in (0.7, 1.0):
            B = wbqp.critical_damping(robot, task, zeta=zeta, q=qq)
            K = task.K
            lam, V = eigh(K, Omega)  # K V = Omega V diag(lam), V^T Omega V = I
            D = V.T @ B @ V
            want = 2.0 * zeta * np.sqrt(lam)
            assert np.abs(D - np.diag(want)).max() <= 1e-8 * want.max(), (task.name, zeta)
            assert np.allclose(B, B.T, atol=1e-12 * np.abs(B).max())
