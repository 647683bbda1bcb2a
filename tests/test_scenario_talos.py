"""The Talos standing scenario (``wbqp.scenarios.talos``) judged on every tick: the shipped
run and variants it was not tuned on (other pushes, another reach, other backends).

Every tick (``judging.TickJudge`` and :func:`judge`): no degraded or uncertified level and
the returned torque inside its limits; over the run:

- no joint past a position limit by more than ``POSITION_SLACK`` (the limits are viability
  bounds on the commanded acceleration; the push is unmeasured);
- no joint faster than ``SPEED_BOUND``;
- the centre of mass over the feet: its horizontal position inside the hull of the eight
  sole corners, at least ``COM_MARGIN`` in (the shipped run keeps 9.4 cm);
- the soles within ``SOLE_SLIP`` of where they stood (the compliant ground lets a loaded sole
  creep: about 8 mm over 3 s, most of it while settling).

The variants stay inside the envelope ``wbqp.scenarios.talos`` documents: pushes the right
arm can hold with its own torques (40 N backwards is 0.94 of the elbow's; its torque rows
bind), reaches to the shoulders' stops.  60 N backwards is outside it and not safe (see the
scenario's docstring).
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
import pinocchio as pin
import pytest
from judging import TickJudge

import wbqp
from wbqp import scenarios

SPEED_BOUND = 5.0  # rad/s
POSITION_SLACK = 3e-3  # rad
COM_MARGIN = 0.05  # m
SOLE_SLIP = 0.01  # m
#: the shipped reach's binding row: the left shoulder's adduction stop
SHOULDER = "JointPositionLimits[arm_left_2_joint] lower"


def _hull_margin(points: np.ndarray, p: np.ndarray) -> float:
    """Signed distance of ``p`` inside the convex hull of ``points`` (2-D; > 0 inside)."""
    from scipy.spatial import ConvexHull

    hull = ConvexHull(points)
    return float(-(hull.equations[:, :2] @ p + hull.equations[:, 2]).max())


def judge(sc: scenarios.WholeBodyScenario, duration: float) -> dict[str, Any]:
    """Run the scenario and check every tick; returns the run's figures and its log."""
    observe = TickJudge(sc.controller)  # type: ignore[arg-type]
    corners = [
        f"{s}_sole_link_{c}" for s in ("left", "right") for c in scenarios.TALOS_SOLE_CORNERS
    ]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", wbqp.WBQPWarning)
        sim = sc.simulator()
        sim.log_frames = list(dict.fromkeys([*sim.log_frames, *corners]))
        log = sim.run(duration, q0=sc.q0, events=sc.events, progress=False, observer=observe)
    observe.check()
    model = sc.robot.model
    data = model.createData()
    lo, hi = model.lowerPositionLimit[7:], model.upperPositionLimit[7:]
    names = list(model.names)[2:]
    over = np.maximum(log.q[:, 7:] - hi, lo - log.q[:, 7:]).max(axis=0)
    speed = np.abs(log.v[:, 6:]).max(axis=0)
    com_margin = np.inf
    for i in range(len(log.t)):
        com = pin.centerOfMass(model, data, log.q[i])[:2]
        feet = np.array([log.positions[f][i, :2] for f in corners])
        com_margin = min(com_margin, _hull_margin(feet, com))
    slip = max(
        float(np.linalg.norm(log.positions[f][:, :2] - log.positions[f][0, :2], axis=1).max())
        for f in ("left_sole_link", "right_sole_link")
    )
    out = {
        "ticks": observe.ticks,
        "bound": observe.bound,
        "rows": dict(observe.rows.most_common(4)),
        "torque_margin": round(observe.margin, 3),
        "position_over": (names[int(over.argmax())], float(over.max())),
        "speed": (names[int(speed.argmax())], round(float(speed.max()), 3)),
        "com_margin": round(com_margin, 4),
        "slip": round(slip, 4),
    }
    assert out["position_over"][1] <= POSITION_SLACK, out
    assert out["speed"][1] <= SPEED_BOUND, out
    assert out["com_margin"] >= COM_MARGIN, out
    assert out["slip"] <= SOLE_SLIP, out
    return {**out, "log": log}


@pytest.mark.slow
def test_the_shipped_push_and_reach_hold_on_every_tick_and_a_limit_binds():
    """The shipped 3 s: the reach across the body stops on the left shoulder's adduction limit
    (a position limit binding for about a third of the run) while the right hand is pushed;
    the hand holds still where the stop leaves it, and the limit lets go once its reference
    has returned."""
    out = judge(scenarios.talos(), 3.0)
    log = out.pop("log")
    print(f"\ntalos: {out}")
    assert 0.05 * out["ticks"] <= out["bound"] <= 0.4 * out["ticks"], out
    assert max(out["rows"], key=out["rows"].get) == SHOULDER, out
    # from 1.7 s (the push, 1.0-1.5 s, lifts the shoulder off its stop for a moment) until the
    # reference returns (2.0 s): on the stop, the hand still, 4 cm short of its reference
    held = (log.t >= 1.7) & (log.t < 2.0)
    shoulder = log.q[held, _q_index("arm_left_2_joint")]
    hand = log.positions["gripper_left_base_link"]
    goal = hand[0] + np.array(scenarios.TALOS_REACH)
    figures = {
        "off the stop (rad)": float(np.abs(shoulder).max()),  # (its stop is at 0 rad)
        "hand drift (m)": float(np.linalg.norm(hand[held] - hand[held][0], axis=1).max()),
        "short of the reference (m)": float(np.linalg.norm(hand[held] - goal, axis=1).min()),
    }
    print(f"held: {figures}")
    assert figures["off the stop (rad)"] <= 1e-3, figures
    assert figures["hand drift (m)"] <= 0.01, figures
    assert figures["short of the reference (m)"] >= 0.02, figures  # (out of reach)
    assert log.q[-1, _q_index("arm_left_2_joint")] >= 0.1  # back near half_sitting's 0.17 rad


def _q_index(joint: str) -> int:
    """The configuration index of one of Talos's joints (in the standing robot)."""
    robot = scenarios.talos_standing_robot(wbqp.robots.load("talos"))
    return int(robot.model.joints[robot.model.getJointId(joint)].idx_q)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("push", "reach", "solver"),
    [
        ((1.0, 1.5, (45.0, 0.0, 0.0)), True, "daqp"),  # forward, 1.5 times the shipped push
        ((1.2, 1.6, (-40.0, 0.0, 0.0)), True, "proxqp"),  # backwards, another backend
        (True, (0.0, 0.0, 0.3), "osqp"),  # up: the shoulders' yaw limits bind
    ],
    ids=["45N-forward", "40N-backward-proxqp", "reach-up-osqp"],
)
def test_untuned_variants_hold_on_every_tick(push, reach, solver):
    """Pushes and a reach the scenario was not tuned on, 2.5 s each."""
    out = judge(scenarios.talos(push=push, reach=reach, solver=solver), 2.5)
    out.pop("log")
    print(f"\n{solver} push {push} reach {reach}: {out}")
    assert out["bound"] > 0, out


def test_the_grippers_are_locked_and_arguments_are_checked():
    robot = scenarios.talos_standing_robot(wbqp.robots.load("talos"))
    assert robot.nv == 36 and robot.model.existFrame("left_sole_link_back_right")
    with pytest.raises(wbqp.ModelError, match="Talos"):
        scenarios.talos_standing_robot(wbqp.robots.load("humanoid"))
    with pytest.raises(wbqp.InvalidTaskError, match="push"):
        scenarios.talos(push="hard")
    with pytest.raises(wbqp.InvalidTaskError, match="reach"):
        scenarios.talos(reach=(0.1, 0.2))
    with pytest.raises(wbqp.InvalidTaskError, match="reach_back"):
        scenarios.talos(reach_back=0.2)
    assert len(scenarios.talos().events) == 2
    assert len(scenarios.talos(reach_back=None).events) == 1
    assert scenarios.talos(reach=None).events == []
