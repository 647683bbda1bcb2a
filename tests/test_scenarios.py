"""The paper's claims (Section V and VI) on simulated trajectories of the regrasp scenario."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import wbqp
from wbqp.model_state import ModelState
from wbqp.scenarios import TARGET2, regrasp, tight_torque_limits

#: (the scenario's 10 s runs, one per law: CI runs them, the edit loop leaves them out)
pytestmark = pytest.mark.slow

DURATION = 10.0  # s: the arm comes to rest at the paper's gains


@pytest.fixture(scope="module")
def logs():
    """10 s runs, computed once for the module."""
    runs = {
        ("platt", "passive"): regrasp("platt", W2="passive"),
        ("cascade", "passive"): regrasp("cascade", W2="passive"),
        ("platt_zero_force", "passive"): regrasp("platt_zero_force", W2="passive"),
        ("sentis_khatib", None): regrasp("sentis_khatib", W2=None),
        ("single_priority", None): regrasp("single_priority", W2=None),
        ("platt", None): regrasp("platt", W2=None),
    }
    return {key: sc.run(DURATION) for key, sc in runs.items()}


def nearest_allowed_point_gauss_newton(robot):
    """Independent of wbqp.scenarios: prioritised Gauss-Newton on the kinematics.

    POR 1's pose is driven back to its q0 pose (first priority) while POR 2 descends the
    Euclidean distance to the target inside POR 1's null space; at the fixed point
    N1 J2^T (target - p2) = 0 with POR 1 at its pose: the Euclidean-nearest allowed point.
    """
    model, data = robot.model, robot.model.createData()
    f1, f2 = model.getFrameId("por1"), model.getFrameId("por2")
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    q = robot.q0.copy()
    pin.framesForwardKinematics(model, data, q)
    ref = data.oMf[f1].copy()
    target = np.array(TARGET2)
    for _ in range(300):
        pin.computeJointJacobians(model, data, q)
        pin.framesForwardKinematics(model, data, q)
        M1 = data.oMf[f1]
        e1 = np.r_[M1.translation - ref.translation, pin.log3(M1.rotation @ ref.rotation.T)]
        J1 = pin.getFrameJacobian(model, data, f1, lwa)
        J2 = pin.getFrameJacobian(model, data, f2, lwa)[:3]
        J1p = np.linalg.pinv(J1)
        dq1 = -J1p @ e1
        N1 = np.eye(robot.nv) - J1p @ J1
        r2 = target - data.oMf[f2].translation - J2 @ dq1
        dq = dq1 + np.linalg.pinv(J2 @ N1, rcond=1e-6) @ r2
        q = pin.integrate(model, q, 0.5 * dq)
        if np.linalg.norm(dq) < 1e-12:
            break
    pin.framesForwardKinematics(model, data, q)
    return data.oMf[f2].translation.copy()


@pytest.fixture(scope="module")
def nearest(arm):
    return nearest_allowed_point_gauss_newton(arm)


def por1_errors(log):
    e = log.errors["por1:pose"]
    return np.linalg.norm(e[:, :3], axis=1).max(), np.linalg.norm(e[:, 3:], axis=1).max()


def test_runs_come_to_rest(logs):
    for key, log in logs.items():
        assert np.abs(log.v[-1]).max() < 1e-3, key


def test_nearest_point_is_the_in_plane_projection(arm, nearest):
    """The independent optimum lies in POR 1's plane: the target minus its normal component."""
    s = ModelState(arm)
    s.update(arm.q0, np.zeros(arm.nv))
    n = s.frame("palm").pose.rotation[:, 1]
    p1 = s.frame("por1").pose.translation
    target = np.array(TARGET2)
    projected = target - ((target - p1) @ n) * n
    assert np.linalg.norm(nearest - projected) < 1e-4
    assert np.linalg.norm(target - nearest) > 0.03  # the reference is not reachable
    lib, _ = wbqp.scenarios.nearest_allowed_point(arm)
    assert np.linalg.norm(lib - nearest) < 1e-4  # the library's SLSQP agrees


# The README's table ("The paper's scenario"), pinned: each law's largest POR 1 position and
# orientation errors (m, rad) over the 10 s, as measured (the README prints them in mm and
# rad, 0.000 mm and 0.0000 rad for the dual-priority laws); the bounds are under twice these.
POR1_MEASURED = {
    ("platt", "passive"): (7.39e-8, 3.11e-8),
    ("cascade", "passive"): (7.39e-8, 3.11e-8),
    ("platt_zero_force", "passive"): (7.39e-8, 3.11e-8),
    ("sentis_khatib", None): (6.05e-8, 1.92e-8),
    ("platt", None): (5.86e-8, 2.49e-8),
}


@pytest.mark.parametrize("key", list(POR1_MEASURED))
def test_dual_priority_laws_hold_por1(logs, key):
    pos, rot = por1_errors(logs[key])
    pos_0, rot_0 = POR1_MEASURED[key]
    assert pos < 1.9 * pos_0 and rot < 1.9 * rot_0, (pos, rot)


def test_single_priority_lets_por1_move(logs):
    """The README's row: 12.107 mm and 0.0062 rad (pinned within 1 %, and the printed digits)."""
    pos, rot = por1_errors(logs[("single_priority", None)])
    assert pos == pytest.approx(12.107e-3, rel=0.01), pos
    assert rot == pytest.approx(0.0062, abs=0.00005), rot


def test_single_priority_gets_closer_out_of_plane_and_alike_in_plane(logs):
    """Fig. 3(c): x (the direction POR 1's constraint forbids) moves toward 0.96 only under the
    single-priority law; y (allowed) evolves alike under both laws."""
    single = logs[("single_priority", None)].positions["por2"]
    dual = logs[("platt", None)].positions["por2"]
    assert single[-1, 0] - dual[-1, 0] > 0.005
    assert abs(single[-1, 0] - TARGET2[0]) < abs(dual[-1, 0] - TARGET2[0])
    assert np.abs(single[:, 1] - dual[:, 1]).max() < 2e-3
    assert abs(dual[-1, 1] - TARGET2[1]) < 1e-3


def test_euclidean_weight_rests_at_the_nearest_allowed_point(logs, nearest):
    """Fig. 4(c): with W = Lambda2 the paper's law and the cascade rest at the nearest allowed
    point (the README prints 0.013 mm: 1.31e-5 m measured, bound under twice that);
    Sentis-Khatib rests measurably farther from it (the README's 1.524 mm, and the single-
    priority law's 12.817 mm, pinned within 1 %)."""
    d = {k: np.linalg.norm(log.positions["por2"][-1] - nearest) for k, log in logs.items()}
    assert d[("platt", "passive")] < 2.6e-5
    assert d[("cascade", "passive")] < 2.6e-5
    assert d[("platt_zero_force", "passive")] < 2.6e-5
    assert d[("sentis_khatib", None)] > 5 * d[("platt", "passive")]
    assert d[("sentis_khatib", None)] == pytest.approx(1.524e-3, rel=0.01)
    assert d[("single_priority", None)] == pytest.approx(12.817e-3, rel=0.01)


def rest_residual(arm, log, W):
    """|| N1 J2^T W Omega2^-1 K2 x2_err || relative to the unprojected term, at the final state."""
    s = ModelState(arm)
    s.update(log.q[-1], np.zeros(arm.nv))
    J1 = s.frame("por1").J_world
    J2 = s.frame("por2").J_world[:3]
    N1 = np.eye(arm.nv) - np.linalg.pinv(J1) @ J1
    om_inv = J2 @ np.linalg.inv(s.M) @ J2.T  # passive inertia
    Wm = np.linalg.inv(om_inv) if W == "passive" else np.eye(3)
    x_err = s.frame("por2").pose.translation - np.array(TARGET2)
    g = J2.T @ Wm @ om_inv @ (20.0 * x_err)
    return np.linalg.norm(N1 @ g) / np.linalg.norm(g)


def test_rest_points_satisfy_the_rest_condition(arm, logs):
    """At rest Eq. 21 gives N1 J2^T W Omega2^-1 K2 x2_err = 0 for the weight the law used,
    and not for another weight (the measure separates them by more than an order)."""
    assert rest_residual(arm, logs[("platt", "passive")], "passive") < 1e-3
    assert rest_residual(arm, logs[("cascade", "passive")], "passive") < 1e-3
    assert rest_residual(arm, logs[("platt", None)], None) < 1e-3
    assert rest_residual(arm, logs[("platt", "passive")], None) > 2e-3
    assert rest_residual(arm, logs[("platt", None)], "passive") > 2e-3
    # Sentis-Khatib does not rest where the Euclidean criterion does.  (On this arm it rests
    # within a micrometre of the W = I rest point, so no claim is made about that one.)
    assert rest_residual(arm, logs[("sentis_khatib", None)], "passive") > 2e-3


def test_passive_inertia_with_identity_weight_rests_elsewhere(logs, nearest):
    d_identity = np.linalg.norm(logs[("platt", None)].positions["por2"][-1] - nearest)
    d_passive = np.linalg.norm(logs[("platt", "passive")].positions["por2"][-1] - nearest)
    assert d_identity > 5e-4 and d_identity > 5 * d_passive


def test_cascade_and_platt_give_the_same_trajectory(logs):
    a, b = logs[("cascade", "passive")], logs[("platt", "passive")]
    assert np.abs(a.q - b.q).max() < 1e-6
    assert np.abs(a.tau - b.tau).max() < 1e-6 * np.abs(b.tau).max()


def test_tight_torque_limits_cascade_keeps_them_and_holds_por1(arm, logs):
    tau_max = tight_torque_limits(arm)
    platt = logs[("platt", "passive")]
    assert np.any(np.abs(platt.tau).max(axis=0) > tau_max * 1.05)  # the closed form exceeds them
    log = regrasp("cascade", tau_max=tau_max, solver="daqp").run(DURATION)
    assert np.all(np.abs(log.tau) <= tau_max * (1 + 1e-6))
    pos, rot = por1_errors(log)
    assert pos < 1e-3 and rot < 0.01
    # it still moves POR 2 toward its reference, more slowly at first
    d0 = np.linalg.norm(log.positions["por2"][0] - np.array(TARGET2))
    assert np.linalg.norm(log.positions["por2"][-1] - np.array(TARGET2)) < d0 - 0.01


@pytest.mark.parametrize("law", ["platt", "cascade"])
def test_por1_presses_on_the_object_with_its_impedance_force(law):
    """The contact variant: POR 1's reference is 5 mm inside the object; at rest the contact
    force balances POR 1's spring, K1 (depth - penetration) = k_contact * penetration."""
    sc = regrasp(law, contact=True)
    log = sc.run(6.0)
    c = sc.contacts[0]
    k1, depth = 45.0, 0.005
    penetration = k1 * depth / (k1 + c.stiffness)
    f = log.wrenches["por1"][-1, :3]
    assert abs(np.linalg.norm(f) - c.stiffness * penetration) < 0.02 * c.stiffness * penetration
    assert np.linalg.norm(f) > 0.15  # a light inward force (0.22 N)
    # POR 1 stays on the surface: it moved by the penetration only
    p1 = log.positions["por1"]
    assert np.linalg.norm(p1[-1] - p1[0]) < penetration + 1e-4
