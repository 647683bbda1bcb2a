"""The Talos standing scenario (``wbqp.scenarios.talos``) judged on every tick.

Every tick: no degraded or uncertified level and the torque inside its limits
(``judging.TickJudge``); over the run: no joint past a position limit by more than
``POSITION_SLACK``, none faster than ``SPEED_BOUND``, the centre of mass's horizontal drift
under ``COM_DRIFT`` and the soles within ``SOLE_SLIP`` of where they stood (the compliant
ground lets a loaded sole creep: 8.4 mm over the shipped 3 s, most of it while settling).
"""

from __future__ import annotations

import warnings

import numpy as np
import pinocchio as pin
import pytest
from judging import TickJudge

import wbqp
from wbqp import scenarios

SPEED_BOUND = 5.0  # rad/s
POSITION_SLACK = 3e-3  # rad
COM_DRIFT = 0.03  # m
SOLE_SLIP = 0.01  # m


def judge(sc: scenarios.WholeBodyScenario, duration: float) -> dict:
    observe = TickJudge(sc.controller)  # type: ignore[arg-type]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", wbqp.WBQPWarning)
        log = sc.run(duration, progress=False, observer=observe)
    observe.check()
    model = sc.robot.model
    data = model.createData()
    lo, hi = model.lowerPositionLimit[7:], model.upperPositionLimit[7:]
    com = np.array([pin.centerOfMass(model, data, q)[:2] for q in log.q[::10]])
    out = {
        "ticks": observe.ticks,
        "bound": observe.bound,
        "torque_margin": observe.margin,
        "position_over": float(np.maximum(log.q[:, 7:] - hi, lo - log.q[:, 7:]).max()),
        "speed": float(np.abs(log.v[:, 6:]).max()),
        "com_drift": float(np.linalg.norm(com - com[0], axis=1).max()),
        "slip": max(
            float(np.linalg.norm(log.positions[f][:, :2] - log.positions[f][0, :2], axis=1).max())
            for f in ("left_sole_link", "right_sole_link")
        ),
    }
    assert out["position_over"] <= POSITION_SLACK, out
    assert out["speed"] <= SPEED_BOUND, out
    assert out["com_drift"] <= COM_DRIFT, out
    assert out["slip"] <= SOLE_SLIP, out
    return out


@pytest.mark.slow
def test_the_shipped_push_and_reach_hold_on_every_tick():
    out = judge(scenarios.talos(), 3.0)
    print(f"\ntalos: {out}")


def test_the_grippers_are_locked_and_arguments_are_checked():
    robot = scenarios.talos_standing_robot(wbqp.robots.load("talos"))
    assert robot.nv == 36 and robot.model.existFrame("left_sole_link_back_right")
    with pytest.raises(wbqp.ModelError, match="Talos"):
        scenarios.talos_standing_robot(wbqp.robots.load("humanoid"))
    with pytest.raises(wbqp.InvalidTaskError, match="push"):
        scenarios.talos(push="hard")
    with pytest.raises(wbqp.InvalidTaskError, match="reach"):
        scenarios.talos(reach=(0.1, 0.2))
