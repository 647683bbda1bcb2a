"""The simulator: integrators, contacts, events, the log."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import wbqp
from wbqp.sim import PlaneContact, SimLog, Simulator, SphereContact


class ZeroTorque:
    """A controller that commands nothing (the arm falls under gravity)."""

    def compute(self, q, v, wrenches=None):
        return np.zeros(len(v))


class Gravity:
    """Gravity compensation only."""

    uses_force_feedback = True

    def __init__(self, robot):
        self.robot = robot
        self.data = robot.model.createData()
        self.seen = []

    def compute(self, q, v, wrenches=None):
        self.seen.append(wrenches)
        return pin.computeGeneralizedGravity(self.robot.model, self.data, q)


def final_state(arm, integrator, dt, duration=0.2):
    sim = Simulator(arm, ZeroTorque(), dt=dt, integrator=integrator, log_frames=[])
    log = sim.run(duration, v0=np.full(arm.nv, 0.5))
    return log.q[-1], log.v[-1]


def test_integrator_orders(arm):
    """Halving dt divides the error by ~2 (semi-implicit Euler) and by ~16 (RK4)."""
    q_ref, _ = final_state(arm, "rk4", 1.25e-4)
    errs = {}
    for integ in ("semi-implicit", "rk4"):
        e = [np.linalg.norm(final_state(arm, integ, dt)[0] - q_ref) for dt in (4e-3, 2e-3)]
        errs[integ] = e[0] / e[1]
    assert 1.6 < errs["semi-implicit"] < 2.6
    assert errs["rk4"] > 10.0


def test_free_fall_conserves_energy_with_rk4(arm):
    model, data = arm.model, arm.model.createData()
    log = Simulator(arm, ZeroTorque(), dt=1e-3, integrator="rk4", log_frames=[]).run(
        0.5, v0=np.full(arm.nv, 0.3)
    )

    def energy(q, v):
        return pin.computeKineticEnergy(model, data, q, v) + pin.computePotentialEnergy(
            model, data, q
        )

    e0, e1 = energy(log.q[0], log.v[0]), energy(log.q[-1], log.v[-1])
    assert abs(e1 - e0) < 1e-4 * max(1.0, abs(e0))


def test_plane_contact_is_unilateral_and_springy():
    c = PlaneContact("por1", point=[0, 0, 0], normal=[0, 0, 1], stiffness=1000.0, damping=10.0)
    np.testing.assert_allclose(c.wrench(np.array([0, 0, -0.002]), np.zeros(3))[:3], [0, 0, 2.0])
    assert np.all(c.wrench(np.array([0, 0, 0.001]), np.zeros(3)) == 0)  # not touching
    # leaving fast: the damper would pull, but a contact never pulls
    assert np.all(c.wrench(np.array([0, 0, -0.001]), np.array([0, 0, 5.0])) == 0)
    f = SphereContact("por1", [0, 0, 0], 0.1, stiffness=100.0, friction=0.5)
    w = f.wrench(np.array([0.099, 0, 0]), np.array([0, 1.0, 0]))
    np.testing.assert_allclose(w[:3], [0.1, -0.05, 0.0], atol=1e-12)  # normal + friction


def test_contact_forces_act_and_are_measured(arm):
    """Gravity compensation with a fingertip resting on a plane just below it: the plane pushes
    the finger up, and a force-feedback controller receives that wrench."""
    data = arm.model.createData()
    pin.framesForwardKinematics(arm.model, data, arm.q0)
    p = data.oMf[arm.frame_id("por2")].translation
    plane = PlaneContact(
        "por2", point=p + np.array([0, 0, 1e-3]), normal=[0, 0, 1], stiffness=500.0
    )
    ctrl = Gravity(arm)
    log = Simulator(arm, ctrl, contacts=[plane]).run(0.3)
    assert log.wrenches["por2"][0, 2] == pytest.approx(0.5, rel=1e-6)
    assert ctrl.seen[0]["por2"][2] == pytest.approx(0.5, rel=1e-6)
    assert log.positions["por2"][-1, 2] > p[2] + 1e-4  # pushed up
    free = Simulator(arm, Gravity(arm), log_frames=["por2"]).run(0.3)
    assert abs(free.positions["por2"][-1, 2] - p[2]) < 1e-9


def test_events_change_targets(arm):
    t2 = wbqp.CartesianImpedance("por2", K=50.0, B=10.0, axes="position")
    stack = wbqp.Stack(t2, wbqp.JointImpedance(K=1.0, B=2.0))
    c = wbqp.CascadeQP(arm, stack)
    sim = Simulator(arm, c)
    goal = None

    def move():
        nonlocal goal
        goal = t2.target.translation + np.array([0.0, 0.02, 0.0])
        t2.set_target(goal)

    log = sim.run(1.5, events=[(0.3, move)])
    i = int(np.searchsorted(log.t, 0.3))
    assert np.linalg.norm(log.positions["por2"][i - 1] - log.positions["por2"][0]) < 1e-6
    assert np.linalg.norm(log.positions["por2"][-1] - goal) < 2e-3


def test_log_roundtrip(tmp_path, arm):
    log = Simulator(arm, Gravity(arm)).run(0.05)
    log.meta["law"] = "gravity"
    path = log.save(tmp_path / "run.npz")
    back = SimLog.load(path)
    np.testing.assert_array_equal(back.q, log.q)
    np.testing.assert_array_equal(back.tau, log.tau)
    assert set(back.positions) == set(log.positions)
    assert back.meta["law"] == "gravity"


def test_progress_bar(capsys, arm):
    Simulator(arm, Gravity(arm)).run(0.05, progress=True)
    err = capsys.readouterr().err
    assert "100.0%" in err and "t =" in err


def test_divergence_is_reported(arm):
    class Wild:
        def compute(self, q, v, wrenches=None):
            return np.full(len(v), 1e200)

    with pytest.raises(wbqp.InvalidStateError, match="diverged"):
        Simulator(arm, Wild()).run(0.01)


def test_bad_parameters(arm):
    with pytest.raises(wbqp.InvalidTaskError):
        Simulator(arm, Gravity(arm), dt=0.0)
    with pytest.raises(wbqp.InvalidTaskError):
        Simulator(arm, Gravity(arm), integrator="euler")
    with pytest.raises(wbqp.UnknownFrameError):
        Simulator(arm, Gravity(arm), contacts=[PlaneContact("nope", [0, 0, 0], [0, 0, 1])])
    with pytest.raises(wbqp.InvalidTaskError):
        PlaneContact("por1", [0, 0, 0], [0, 0, 1], stiffness=-1.0)
