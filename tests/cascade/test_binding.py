"""Binding ticks against an independent oracle (``tests/oracle.py``: the lexicographic problem
solved from its raw rows by quadprog, sharing no code with wbqp).

For every case where a hard row binds, the cascade's answer ``x`` (``last.x``, or ``last.qdd``
without contacts) must

- meet every hard row to 1e-9 (relative to ``1 + |bound|``), and the returned torque its
  torque limits exactly;
- reach each level's optimal value, in both directions (equal, not merely no worse):
  ``| ||B_k x - c_k|| - v_k | <= VALUE_RTOL (1 + ||c_k|| + ||B_k x||)``, where ``v_k`` is the
  oracle's optimum of level ``k`` over the set where the levels above keep the values ``x``
  gives them (``oracle.level_optima``), and, for the first level, the sequential oracle's
  (``oracle.lexicographic_optimum``).  The oracle brackets each optimum between a relaxed
  optimum and an attained, exactly feasible value; where the bracket is tighter than the
  tolerance the value is compared (at least 80 % of the levels of every family), elsewhere
  it must lie in the bracket.  The oracle is exact on its active set to about 1e-10
  relative; 1e-6 leaves room for the humanoid's worst-conditioned levels.  (Comparing the
  lower levels with the *sequential* optimum is ill-posed: where the levels above leave a
  sliver, a 1e-10 change of their values moves a lower level's optimum by up to 10 %.)
- satisfy each level's KKT conditions with multipliers of the right signs (``lambda >= 0`` on
  every row at a bound), to KKT_RTOL of the level's size, found independently by bounded
  least squares.

Each family asserts a floor on the number of binding cases it really compared and prints the
counts and the worst differences (``pytest -s`` shows them).
"""

from __future__ import annotations

import warnings

import numpy as np
import pinocchio as pin
import pytest
from conftest import paper_stack, random_robot
from oracle import level_optima
from oracle_check import ACTIVE_TOL, FEASIBLE_TOL, VALUE_RTOL, Tally, binds, check

import wbqp

pytestmark = pytest.mark.filterwarnings("ignore::wbqp.errors.WBQPWarning")


def run_case(
    c: wbqp.CascadeQP,
    tally: Tally,
    q,
    v,
    wrenches=None,
    active_tol: float = ACTIVE_TOL,
    value_rtol: float = VALUE_RTOL,
    feasible_tol: float = FEASIBLE_TOL,
) -> None:
    try:
        tau = c.compute(q, v, wrenches)
    except wbqp.WBQPError:
        tally.raised += 1
        return
    if not binds(c):
        tally.free += 1
        return
    check(c, tally, tau, active_tol, value_rtol, feasible_tol)


def report(tally: Tally, floor: int, bracketed: float = 0.2) -> None:
    print("\n" + tally.line())
    assert tally.compared >= floor, tally.line()
    # the oracle must pin down most levels (where quadprog stops on a degenerate vertex of the
    # humanoid's contact cones, its bracket stays open: the value is then held in the bracket
    # and the KKT check carries the proof)
    assert tally.inconclusive <= bracketed * (tally.conclusive + tally.inconclusive), tally.line()


# ------------------------------------------------------------------------------ the arm
def arm_limits(arm: wbqp.Robot, margin: float) -> list[wbqp.Constraint]:
    g = np.abs(pin.computeGeneralizedGravity(arm.model, arm.model.createData(), arm.q0))
    return [
        wbqp.TorqueLimits(arm, tau_max=g + margin),
        wbqp.JointPositionLimits(arm, dt=1e-3, max_deceleration=50.0),
        wbqp.JointVelocityLimits(arm, dt=1e-3),
    ]


@pytest.mark.parametrize("active_set", [True, False], ids=["default", "qps"])
def test_arm_binding_ticks_match_the_oracle(arm, active_set):
    """The paper's arm under tight torque limits (gravity plus 2-40 N m) and joint limits, from
    random states (40 seeds x 3 margins): what the default cascade (compiled and exact active
    sets) returns, and what the QPs alone (daqp) return.  The QPs' answers lie within their
    backends' tolerances of the optimum: they meet the rows to 1e-6 relative (farther outside,
    they are moved onto them: ``last.restored``; the torque itself is put exactly inside its
    limits), so their KKT check counts rows within 1e-5 as held and their values are compared
    to 1e-4."""
    tally = Tally(f"arm [{'default' if active_set else 'QPs, daqp'}]")
    rng = np.random.default_rng(13)
    for margin in (2.0, 8.0, 40.0):
        c = wbqp.CascadeQP(
            arm, paper_stack(), arm_limits(arm, margin), solver="daqp", active_set=active_set
        )
        for _ in range(40):
            q = arm.q0 + 0.3 * rng.standard_normal(arm.nv)
            v = 0.8 * rng.standard_normal(arm.nv)
            if active_set:
                run_case(c, tally, q, v)
            else:
                run_case(c, tally, q, v, active_tol=1e-5, value_rtol=1e-4, feasible_tol=1e-6)
    # (the QPs' answers sit up to 1e-6 off the rows they hold: the oracle's attained point,
    # made exact on its active set from there, brackets fewer of their levels)
    report(tally, 60, bracketed=0.2 if active_set else 0.3)


def test_arm_with_measured_loads_matches_the_oracle(arm):
    """Measured loads move the torque rows' bounds (``tau_ext``): the limits still hold on the
    returned torque itself, and the answer is the oracle's."""
    tally = Tally("arm with loads")
    rng = np.random.default_rng(17)
    c = wbqp.CascadeQP(arm, paper_stack(), arm_limits(arm, 6.0), solver="proxqp")
    for _ in range(60):
        q = arm.q0 + 0.3 * rng.standard_normal(arm.nv)
        v = 0.5 * rng.standard_normal(arm.nv)
        loads = {"por1": rng.normal(0.0, 15.0, 6), "por2": np.r_[rng.normal(0.0, 15.0, 3)]}
        run_case(c, tally, q, v, loads)
    report(tally, 25)


# ----------------------------------------------------------------------- random trees
def test_random_trees_binding_ticks_match_the_oracle():
    """Random trees of 4-14 joints, 2-3 levels of random tasks, torque limits at 20-60 % of
    the free torques, joint position and velocity limits."""
    tally = Tally("random trees")
    for seed in range(40):
        rng = np.random.default_rng(1000 + seed)
        robot = random_robot(seed, n_joints=int(rng.integers(4, 15)), n_branches=2, frames=2)
        frames = [f for f in ("tip0", "tip1") if f in robot.frames]
        levels: list = [
            wbqp.CartesianImpedance(frames[0], K=rng.uniform(20, 200), B=rng.uniform(5, 40)),
        ]
        if len(frames) > 1:
            levels.append(
                wbqp.CartesianImpedance(
                    frames[1],
                    K=rng.uniform(20, 200),
                    B=rng.uniform(5, 40),
                    axes="position",
                    W=[None, "passive"][int(rng.integers(2))],
                )
            )
        levels.append(wbqp.JointImpedance(K=rng.uniform(1, 20), B=rng.uniform(1, 10)))
        stack = wbqp.Stack(*levels)
        q = rng.uniform(-1.5, 1.5, robot.nq)
        v = rng.uniform(-1.0, 1.0, robot.nv)
        free = np.abs(wbqp.CascadeQP(robot, stack).compute(q, v))
        limits = [
            wbqp.TorqueLimits(robot, tau_max=np.maximum(free * rng.uniform(0.2, 0.6), 0.5)),
            wbqp.JointPositionLimits(robot, dt=1e-3, max_deceleration=rng.uniform(20, 200)),
            wbqp.JointVelocityLimits(robot, dt=1e-3, v_max=3.0),
        ]
        c = wbqp.CascadeQP(robot, stack, limits)
        run_case(c, tally, q, v)
        for _ in range(2):
            run_case(c, tally, q + 0.05 * rng.standard_normal(robot.nq), v)
    report(tally, 40)


# --------------------------------------------------------------------------- humanoid
def humanoid_cases(robot, scale: float, seed: int, n: int, solver: str = "daqp"):
    from wbqp import scenarios

    sc = scenarios.humanoid(solver=solver)
    standing = np.abs(sc.controller.compute(sc.q0, np.zeros(robot.nv)))[robot.n_base :]
    rng = np.random.default_rng(seed)
    limits = [
        wbqp.TorqueLimits(robot, tau_max=np.maximum(scale * standing, 2.0)),
        wbqp.JointPositionLimits(robot, dt=1e-3, max_deceleration=30.0),
    ]
    c = wbqp.CascadeQP(robot, sc.stack, limits, solver=solver, contacts=sc.contacts)
    for _ in range(n):
        q = sc.q0.copy()
        q[7:] += 0.04 * rng.standard_normal(robot.nq - 7)
        v = np.r_[np.zeros(6), 0.3 * rng.standard_normal(robot.nv - 6)]
        yield c, q, v


def test_humanoid_binding_ticks_match_the_oracle():
    """The humanoid on both feet (contact wrench cones, torque limits at 60-150 % of the
    standing torques, joint limits), from perturbed states."""
    robot = wbqp.robots.load("humanoid")
    tally = Tally("humanoid")
    for i, scale in enumerate((0.6, 0.9, 1.5)):
        for c, q, v in humanoid_cases(robot, scale, 40 + i, 25):
            run_case(c, tally, q, v)
    report(tally, 40)


# ------------------------------------------------------------ robots of example-robot-data
def _panda() -> wbqp.Robot:
    from example_robot_data.utils import getModelPath

    folder = getModelPath("panda_description/urdf/panda.urdf")
    urdf = f"{folder}/panda_description/urdf/panda.urdf"
    return wbqp.Robot.from_urdf(
        urdf, name="panda", q0=[0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785, 0.01, 0.01]
    )


def test_panda_binding_ticks_match_the_oracle():
    """Franka Panda (example-robot-data): hand pose, then the elbow's position, then a posture,
    under its URDF torque limits scaled down to bind (10-40 %), from states near its ready
    posture."""
    robot = _panda()
    tally = Tally("panda")
    rng = np.random.default_rng(7)
    stack = wbqp.Stack(
        wbqp.CartesianImpedance("panda_hand", K=[400] * 3 + [40] * 3, B=[40] * 3 + [6] * 3),
        wbqp.CartesianImpedance("panda_link4", K=100, B=20, axes="position"),
        wbqp.JointImpedance(K=10, B=6),
    )
    for scale in (0.1, 0.25, 0.4):
        limits = [
            wbqp.TorqueLimits(robot, tau_max=scale * robot.effort_limit),
            wbqp.JointPositionLimits(robot, dt=1e-3, max_deceleration=20.0),
        ]
        c = wbqp.CascadeQP(robot, stack, limits)
        for _ in range(25):
            q = robot.q0 + 0.2 * rng.standard_normal(robot.nq)
            q[7:] = 0.02
            v = 0.5 * rng.standard_normal(robot.nv)
            v[7:] = 0.0
            run_case(c, tally, q, v)
    report(tally, 30)


def test_talos_binding_ticks_match_the_oracle():
    """PAL's Talos (example-robot-data): both soles in contact, the centre of mass and pelvis,
    the two hands, a posture, torque limits at 40-100 % and joint limits, near half-sitting."""
    from wbqp.tasks.wholebody import BaseOrientation, CenterOfMass

    robot = wbqp.robots.load("talos")
    tally = Tally("talos")
    rng = np.random.default_rng(11)
    contacts = [
        wbqp.SurfaceContact(f"{side}_sole_link", 0.1, 0.05, mu=0.7, kd=15.0)
        for side in ("left", "right")
    ]
    stack = wbqp.Stack(
        [CenterOfMass(K=1000.0, B=400.0), BaseOrientation(K=300.0, B=60.0)],
        [
            wbqp.CartesianImpedance("gripper_left_joint", K=200, B=40, axes="position"),
            wbqp.CartesianImpedance("gripper_right_joint", K=200, B=40, axes="position"),
        ],
        wbqp.JointImpedance(K=50, B=14),
    )
    for scale in (0.4, 0.7, 1.0):
        limits = [
            wbqp.TorqueLimits(robot, tau_max=scale * robot.effort_limit[6:]),
            wbqp.JointPositionLimits(robot, dt=1e-3, max_deceleration=20.0),
        ]
        c = wbqp.CascadeQP(robot, stack, limits, solver="daqp", contacts=contacts)
        for _ in range(10):
            q = robot.q0.copy()
            q[7:] += 0.05 * rng.standard_normal(robot.nq - 7)
            v = np.r_[np.zeros(6), 0.3 * rng.standard_normal(robot.nv - 6)]
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                run_case(c, tally, q, v)
    report(tally, 8)


# -------------------------------------------------------------- regularised binding ticks
def _unconstrained(B: np.ndarray, c: np.ndarray, breaks: np.ndarray) -> np.ndarray:
    """The lexicographic minimum-norm solution without hard rows (numpy, in the test)."""
    n = B.shape[1]
    x, N = np.zeros(n), np.eye(n)
    for k in range(len(breaks) - 1):
        Bk, ck = B[breaks[k] : breaks[k + 1]], c[breaks[k] : breaks[k + 1]]
        if N.shape[1] == 0:
            break
        A = Bk @ N
        U, s, Vt = np.linalg.svd(A, full_matrices=True)
        r = int(np.sum(s > 1e-9 * max(s[0] if s.size else 0.0, np.linalg.norm(Bk), 1e-300)))
        x = x + N @ (Vt[:r].T @ ((U[:, :r].T @ (ck - Bk @ x)) / s[:r]))
        N = N @ Vt[r:].T
    return x


def test_regularised_binding_ticks_solve_their_objective():
    """``regularization=mu``: where nothing binds the answer is the plain cascade's; where a
    row binds it meets every row, and each task level's residual is the one its regularised
    problem gives (``||B_k y - c_k||^2 + (mu s)^2 ||P (y - x_u)||^2`` over the set where the
    levels above keep their values, solved here by quadprog with ``x_u`` recomputed here).
    (How far it moves a level from its exact optimum is printed, not bounded: it is the price of
    damping the directions the binding rows leave nearly unseen, the more the farther the
    constrained optimum lies from ``x_u``.)"""
    robot = wbqp.robots.load("humanoid")
    mu = 0.02
    checked = free = 0
    worst = worst_gap = 0.0
    for i, scale in enumerate((0.6, 1.5)):
        for c, q, v in humanoid_cases(robot, scale, 70 + i, 15):
            reg = wbqp.CascadeQP(
                robot,
                c.stack,
                c.constraints,
                solver="daqp",
                contacts=c.contacts,
                regularization=mu,
            )
            try:
                tau = reg.compute(q, v)
                c.compute(q, v)
            except wbqp.WBQPError:
                continue
            h = reg.problem()
            x = reg.last.x
            if not binds(reg):
                free += 1
                np.testing.assert_allclose(tau, c.last.tau, rtol=1e-12, atol=1e-9)
                continue
            assert h.violation(x).max() <= FEASIBLE_TOL
            x_u = _unconstrained(h.B, h.c, h.breaks)
            own = level_optima(
                h.B,
                h.c,
                h.breaks,
                h.C,
                h.lb,
                h.ub,
                x,
                regularization=(mu, x_u),
                first_regularised=1,
            )
            plain = level_optima(h.B, h.c, h.breaks, h.C, h.lb, h.ub, x)
            for k in range(1, len(h.level_names)):
                Bk, ck = h.level(k)
                got = float(np.linalg.norm(Bk @ x - ck))
                size = 1.0 + float(np.linalg.norm(ck)) + float(np.linalg.norm(Bk @ x))
                worst = max(worst, abs(got - own[k][0]) / size)
                worst_gap = max(worst_gap, (got - plain[k][0]) / size)
            checked += 1
    print(
        f"\nregularised humanoid: {checked} binding ticks checked, {free} free; worst "
        f"difference from the regularised optimum {worst:.2g}, from the exact one "
        f"{worst_gap:.2g} (relative)"
    )
    assert checked >= 15
    assert worst <= VALUE_RTOL


def test_a_level_asking_far_more_than_it_gets_reaches_its_optimum():
    """The humanoid under torque limits 1.5x its standing torques, a measured 20 N-scale
    wrench at the right hand (whose light wrist makes that level ask for 2e4 in its units):
    the exact active set once stopped with the level at 0.39 where its optimum is 0.27 (its
    multipliers were measured against the level's size, not its residual's; found by an
    adversarial review). Every level now matches the oracle."""
    robot = wbqp.robots.load("humanoid")
    sc = wbqp.scenarios.humanoid(solver="daqp")
    standing = np.abs(sc.controller.compute(sc.q0, np.zeros(robot.nv)))[robot.n_base :]
    rng = np.random.default_rng(181)
    # (the review's draws: scale 1.5, osqp, compiled, the active set)
    assert float(rng.choice([0.3, 0.6, 0.9, 1.0, 1.5, 1e-3, 1e4])) == 1.5
    assert str(rng.choice(["daqp", "proxqp", "osqp"])) == "osqp"
    rng.integers(2)
    if rng.uniform() < 0.7:
        rng.uniform()
    for _ in range(4):
        rng.uniform()
    limits = [wbqp.TorqueLimits(robot, tau_max=np.maximum(1.5 * standing, 2.0))]
    c = wbqp.CascadeQP(robot, sc.stack, limits, contacts=sc.contacts, solver="osqp")
    q = sc.q0.copy()
    q[7:] += 0.05 * rng.standard_normal(robot.nq - 7)
    v = np.r_[np.zeros(6), 0.3 * rng.standard_normal(robot.nv - 6)]
    assert rng.uniform() < 0.3
    wrenches = {"right_hand": rng.normal(0, 20, 6)}
    tally = Tally("humanoid, a level far from its target")
    run_case(c, tally, q, v, wrenches)
    assert tally.compared == 1 and c.last.path == "exact active set", tally.line()
    h = c.problem()
    k = h.level_names.index("right_hand:pose")
    Bk, ck = h.level(k)
    assert np.linalg.norm(ck) > 1e4  # (the level asks that much)
    assert np.linalg.norm(Bk @ c.last.x - ck) < 0.27  # (its optimum: 0.2652; was 0.3935)
