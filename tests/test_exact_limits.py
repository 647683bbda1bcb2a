"""Hard limits hold on what leaves the controller, and the simulator is underactuated.

- Torques: every returned torque satisfies ``tau_min <= tau <= tau_max`` exactly; an answer
  that met the torque rows only to the solvers' tolerance is put inside them
  (``last.clipped`` says by how much).
- Joint position limits: for a plant that follows the commanded acceleration (the arm, no
  load the controller does not know), a joint driven at its limit never passes it by more
  than the discretisation bound: 0 (round-off) with the semi-implicit step the bound
  predicts, and ``A dt^2`` with the torque held over 10 substeps or with RK4.
- Every joint that crosses a limit is named in a warning, once.
- A floating base's six coordinates take no torque in the simulator.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from conftest import paper_stack

import wbqp
from wbqp.sim import Simulator
from wbqp.solvers.base import QPResult


class _Sloppy(wbqp.solvers.QPSolver):
    """DAQP's answer moved 1e-9 (relative, in the scaled level problem) across every row it
    holds: a backend that meets its rows only to its tolerance."""

    name = "sloppy"

    def __init__(self):
        super().__init__()
        self.exact = wbqp.solvers.make_solver("daqp")

    def solve(self, H, g, C, lb, ub):
        r = self.exact.solve(H, g, C, lb, ub)
        if r.ok and C.shape[0]:
            Cx = C @ r.x
            push = np.where(
                np.abs(ub - Cx) < 1e-9, 1.0, np.where(np.abs(Cx - lb) < 1e-9, -1.0, 0.0)
            )
            r = QPResult(r.x + 1e-7 * (C.T @ push), r.status, "sloppy", 1, 0.0, r.dual)
        return r


def test_a_torque_a_backend_leaves_just_outside_its_limit_is_put_inside(arm):
    rng = np.random.default_rng(3)
    clipped = 0
    for _ in range(30):
        q = arm.q0 + 0.3 * rng.standard_normal(arm.nv)
        v = 0.5 * rng.standard_normal(arm.nv)
        free = np.abs(wbqp.CascadeQP(arm, paper_stack()).compute(q, v))
        limits = [wbqp.TorqueLimits(arm, tau_max=np.maximum(0.7 * free, 0.5))]
        c = wbqp.CascadeQP(arm, paper_stack(), limits, active_set=False)
        c._qp.solvers = [_Sloppy() for _ in c._qp.solvers]
        try:
            tau = c.compute(q, v)
        except wbqp.WBQPError:
            continue
        lim = limits[0]
        assert np.all(tau <= lim.tau_max) and np.all(tau >= lim.tau_min)
        assert np.array_equal(c.last.tau, tau)
        if c.last.clipped > 0.0:
            clipped += 1
            assert c.last.clipped <= 1e-6 * (1 + np.abs(lim.tau_max).max())
            assert np.any(np.abs(tau) == lim.tau_max)  # exactly at the limit it passed
    print(f"\n{clipped} of 30 torques put inside their limits")
    assert clipped >= 5


@pytest.mark.parametrize("A", [5.0, 20.0, 80.0])
@pytest.mark.parametrize(
    ("integrator", "substeps", "bound"),
    [("semi-implicit", 1, 1e-12), ("semi-implicit", 10, 1.0)],
    ids=["semi-implicit", "10-substeps"],
)
def test_a_joint_driven_at_its_limit_stays_within_the_discretisation_bound(
    arm, integrator, substeps, bound, A
):
    """A posture (100 N m/rad) pulls the elbow 1 rad beyond its upper limit; ``bound`` is in
    units of ``A dt^2`` (``A`` the braking deceleration).  The bound predicts a semi-implicit
    step: there it is exact.  With the torque held over substeps the joint passes the limit by
    0.37-0.42 ``A dt^2`` here (a held acceleration would give ``A dt^2 / 2``); faster motions
    of strongly coupled joints pass it by more (the page ``docs/reference/
    joint_position_limits.md`` gives figures), so ``margin`` is the remedy there."""
    dt = 1e-3
    j = arm.dof_names.index("elbow")
    target = arm.q0.copy()
    target[j] = arm.upper_position_limit[j] + 1.0
    stack = wbqp.Stack(wbqp.JointImpedance(K=100.0, B=20.0, target=target))
    limits = [wbqp.JointPositionLimits(arm, dt=dt, max_deceleration=A)]
    c = wbqp.CascadeQP(arm, stack, limits)
    sim = Simulator(arm, c, dt=dt, integrator=integrator, substeps=substeps, log_frames=[])
    log = sim.run(1.5)
    over = float((log.q[:, j] - arm.upper_position_limit[j]).max())
    reached = float(log.q[:, j].max())
    ratio = over / (A * dt**2)
    print(f"\n{integrator} x{substeps}: passes the limit by {over:.3g} rad ({ratio:.3g} A dt^2)")
    assert reached >= arm.upper_position_limit[j] - 1e-3  # it really went to the limit
    assert over <= bound * A * dt**2


def test_every_joint_that_crosses_a_limit_is_named_once(arm):
    q = arm.q0.copy()
    names = ["elbow", "shoulder_pitch"]
    for n in names:
        i = arm.dof_names.index(n)
        q[i] = arm.upper_position_limit[i] + 0.05
    c = wbqp.CascadeQP(
        arm, paper_stack(), [wbqp.JointPositionLimits(arm, dt=1e-3, max_deceleration=50.0)]
    )
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for _ in range(3):
            c.compute(q, np.zeros(arm.nv))
    ours = [str(w.message) for w in caught if issubclass(w.category, wbqp.WBQPWarning)]
    assert len(ours) == 1 and all(n in ours[0] for n in names), ours
    q2 = q.copy()
    i = arm.dof_names.index("wrist_pitch")
    q2[i] = arm.lower_position_limit[i] - 0.05
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        c.compute(q2, np.zeros(arm.nv))
    ours = [str(w.message) for w in caught if issubclass(w.category, wbqp.WBQPWarning)]
    assert len(ours) == 1 and "wrist_pitch" in ours[0] and "elbow" not in ours[0], ours


class _BaseTorques:
    """A controller that commands the floating base too."""

    def __init__(self, robot, base):
        self.robot = robot
        self.base = base

    def compute(self, q, v, wrenches=None):
        tau = np.zeros(self.robot.nv)
        tau[:6] = self.base
        return tau


def test_a_floating_base_takes_no_torque_in_the_simulator():
    robot = wbqp.robots.load("humanoid")
    sim = Simulator(robot, _BaseTorques(robot, [0.0, 0.0, 50.0, 0.0, 0.0, 0.0]))
    with pytest.raises(wbqp.InvalidStateError, match="unactuated"):
        sim.run(0.01)
    sim = Simulator(
        robot, _BaseTorques(robot, [0.0, 0.0, 50.0, 0.0, 0.0, 0.0]), base_torques="project"
    )
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        log = sim.run(0.005)
    assert np.all(log.tau[:, :6] == 0.0)
    assert sum(issubclass(w.category, wbqp.WBQPWarning) for w in caught) == 1
    # round-off on the base is zeroed, not refused
    sim = Simulator(robot, _BaseTorques(robot, [1e-13] * 6))
    assert np.all(sim.run(0.002).tau[:, :6] == 0.0)
    # the shipped controllers command none
    sc = wbqp.scenarios.humanoid(duration=0.02)
    assert np.all(sc.run(progress=False).tau[:, :6] == 0.0)
    with pytest.raises(wbqp.InvalidTaskError, match="base_torques"):
        Simulator(robot, _BaseTorques(robot, [0.0] * 6), base_torques="ignore")
