"""The Panda scenario (``wbqp.scenarios.panda``) judged on every tick: the shipped run and
variants it was not tuned on (other targets, a push on the hand, other backends, RK4).

Every tick of every run must show (``judging.TickJudge`` and :func:`judge`):

- no degraded and no uncertified level (``last.degraded``, ``last.uncertified``);
- the returned torque inside its limits, exactly;
- no joint past a position limit, no joint faster than its velocity limit by more than
  ``SPEED_SLACK`` (the limits are bounds on the commanded acceleration, exact for a plant
  that follows it; under an unmeasured push or with RK4, ``PUSHED_SLACK``: 30 N along +x on
  the hand overshoots by 0.16 %; stronger pushes leave the envelope, see the push test);
- the shoulder away from its singularity (``panda_joint2`` below ``SHOULDER_BOUND``): there
  joints 1 and 3 align, the hand level's one free direction (the elbow's swivel) stops
  moving the elbow, and the strict elbow level asks for unbounded joint speeds along it
  (the naive loop's 9 rad/s counter-rotation of joints 1 and 3 before the velocity limits
  were added);
- at the end of a run with time to settle: the hand on its last target (``HAND_ERROR``),
  the arm at rest.
"""

from __future__ import annotations

import warnings

import numpy as np
import pinocchio as pin
import pytest
from judging import TickJudge

import wbqp
from wbqp import scenarios
from wbqp.model_state import ModelState

SPEED_SLACK = 1e-6  # relative (an unmeasured push, or RK4's intermediate steps: PUSHED_SLACK)
PUSHED_SLACK = 0.02
SHOULDER_BOUND = -0.1  # rad: panda_joint2 stays below (q2 = 0 is the shoulder singularity)
HAND_ERROR = (5e-3, 5e-3)  # m, rad: the hand's pose error after settling
REST_SPEED = 0.15  # rad/s


def judge(
    sc: scenarios.Scenario, duration: float | None = None, speed_slack: float = SPEED_SLACK
) -> dict:
    """Run the scenario and check every tick; returns the run's figures."""
    observe = TickJudge(sc.controller)  # type: ignore[arg-type]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", wbqp.WBQPWarning)
        log = sc.run(duration, observer=observe, progress=False)
    observe.check()
    model = sc.robot.model
    over = float(
        np.maximum(log.q - model.upperPositionLimit, model.lowerPositionLimit - log.q).max()
    )
    speed = np.abs(log.v).max(axis=0)
    state = ModelState(sc.robot)
    state.update(log.q[-1], log.v[-1])
    pose, ref = state.frame("panda_hand").pose, sc.por1.target
    out = {
        "ticks": observe.ticks,
        "bound": observe.bound,
        "torque_bound": observe.torque_bound,
        "torque_margin": observe.margin,
        "position_over": over,
        "max_speed": float(speed.max()),
        "speed_over_limit": float((speed / model.velocityLimit).max()),
        "shoulder_max": float(log.q[:, 1].max()),
        "hand_error": float(np.linalg.norm(pose.translation - ref.translation)),
        "hand_rotation_error": float(np.linalg.norm(pin.log3(pose.rotation @ ref.rotation.T))),
        "final_speed": float(np.abs(log.v[-1]).max()),
    }
    assert over <= 0.0, out
    assert out["speed_over_limit"] <= 1.0 + speed_slack, out
    assert out["shoulder_max"] <= SHOULDER_BOUND, out
    assert out["hand_error"] <= HAND_ERROR[0], out
    assert out["hand_rotation_error"] <= HAND_ERROR[1], out
    assert out["final_speed"] <= REST_SPEED, out
    return out


def test_the_shipped_run_holds_on_every_tick_and_limits_bind():
    out = judge(scenarios.panda())
    print(f"\npanda: {out}")
    # the torque limits bind on part of the run (the brief: 10-50 % of the ticks)
    assert 0.1 * out["ticks"] <= out["bound"] <= 0.5 * out["ticks"], out
    assert out["torque_bound"] >= 0.1 * out["ticks"], out


def _variants(seed: int, n: int) -> list[list]:
    """Random target sequences inside the envelope the scenario documents: offsets up to
    20 cm sideways, 10 cm forward and down, 5 cm back and up; rotations up to 0.6 rad; jumps or
    ramps; the last target back at the start."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        plan = []
        for k in range(3):
            offset = (rng.uniform(-0.05, 0.1), rng.uniform(-0.2, 0.2), rng.uniform(-0.1, 0.05))
            rotvec = rng.standard_normal(3)
            rotvec *= rng.uniform(0.0, 0.6) / np.linalg.norm(rotvec)
            plan.append((0.2 + k, offset, tuple(rotvec), int(rng.choice([0, 0, 50, 200]))))
        plan.append((3.2, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0))
        out.append(plan)
    return out


@pytest.mark.slow
@pytest.mark.parametrize("solver", wbqp.solvers.native_solvers())
def test_untuned_targets_hold_on_every_tick(solver):
    """Three random target sequences per backend (seeded; not the ones the gains were chosen on),
    5 s each: the last target comes at 3.2 s, and after a return of up to 34 cm the arm is
    still moving at 0.18-0.19 rad/s at 4.5 s (0.03 at 5 s)."""
    bound = 0
    for plan in _variants(sum(map(ord, solver)), 3):
        out = judge(scenarios.panda(targets=plan, solver=solver, duration=5.0))
        print(f"\n{solver} {np.round([p[1] for p in plan], 2).tolist()}: {out}")
        bound += out["bound"]
    assert bound > 0  # the variants did make the limits bind


@pytest.mark.slow
def test_a_push_on_the_hand_within_the_envelope_holds_on_every_tick():
    """An unmeasured 30 N push along +x on the hand while it moves, judged on every tick.

    Outside the envelope (``wbqp.scenarios.panda``'s docstring): 30 N along -y drives
    panda_joint5 to 1.61x its velocity limit (20 N: 1.42x; past ``v_max`` the row brakes at
    ``PANDA_DECELERATION``, 5 rad/s^2, less than the push accelerates the wrist with half
    its torque), and 20-30 N down takes panda_joint2 through the shoulder singularity."""
    out = judge(scenarios.panda(push=(1.4, 1.9, (30.0, 0.0, 0.0))), speed_slack=PUSHED_SLACK)
    print(f"\npush +x: {out}")


@pytest.mark.slow
def test_rk4_holds_on_every_tick():
    """The shipped run integrated with RK4."""
    sc = scenarios.panda()
    sc.integrator = "rk4"
    print(f"\nrk4: {judge(sc, speed_slack=PUSHED_SLACK)}")


def test_the_fingers_are_locked_and_arguments_are_checked():
    arm = scenarios.panda_arm(wbqp.robots.load("panda"))
    assert arm.nv == 7 and scenarios.panda_arm(arm) is arm
    with pytest.raises(wbqp.ModelError, match="Panda"):
        scenarios.panda_arm(wbqp.robots.load("bifurcated"))
    with pytest.raises(wbqp.InvalidTaskError, match="targets"):
        scenarios.panda(targets=[(0.1, (0, 0), (0, 0, 0), 0)])
    with pytest.raises(wbqp.InvalidTaskError, match="targets"):
        scenarios.panda(targets=[(0.1, (0, 0, 0), (0, 0, 0), -1)])
    with pytest.raises(wbqp.InvalidTaskError, match="torque_fraction"):
        scenarios.panda(torque_fraction=1.5)
    with pytest.raises(wbqp.InvalidTaskError, match="push"):
        scenarios.panda(push="hard")
