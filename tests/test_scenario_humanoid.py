"""The humanoid scenario judged on every tick: its full 10 s, and variants it was not tuned on.

Every tick of every run must show:

- no degraded and no uncertified level (``last.degraded``, ``last.uncertified``);
- the returned torque inside its limits, exactly;
- no joint past a position limit by more than ``POSITION_SLACK`` (3 mrad).  The limits are
  viability bounds on the commanded acceleration, exact for a plant that follows it
  (``tests/test_hardening.py``); here the push is unmeasured, and a joint held at its limit
  by the levels above yields under it until the bound's correction (``v1 <= -min(sqrt(2 A
  |D|), |D| / dt)`` for an overshoot ``D``) balances the load: 2.4 mrad at the waist under
  the envelope's 30 N sideways push, 0.01 mrad under the others;
- no joint faster than ``SPEED_BOUND`` (5 rad/s): half the model's velocity limits (10 rad/s);
  the runs below peak at about 3 rad/s, the old 4.2 s whip reached 9.7;
- the centre of mass over the feet: its horizontal position inside the soles' support
  rectangle (the hull of the eight sole corners), at least ``COM_MARGIN`` (3 cm) in;
- the soles held: each sole frame within ``SOLE_SLIP`` (5 mm) of where it started (the
  simulated friction is regularised, so a loaded sole creeps a little).

The variants sample the envelope the scenario documents (``wbqp.scenarios.humanoid``): pushes
up to 30 N for up to 0.5 s in any horizontal direction, starting at 0.8-2 s, and reach offsets
up to 12 cm that go at most 3 cm below the hand's start; each backend.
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
COM_MARGIN = 0.03  # m
SOLE_SLIP = 5e-3  # m
CORNERS = ("front_left", "front_right", "back_right", "back_left")

pytestmark = pytest.mark.slow


def _hull_margin(points: np.ndarray, p: np.ndarray) -> float:
    """Signed distance of ``p`` inside the convex hull of ``points`` (2-D; > 0 inside)."""
    from scipy.spatial import ConvexHull

    hull = ConvexHull(points)
    # each facet: n . x + d <= 0 inside, with unit outward n
    return float(-(hull.equations[:, :2] @ p + hull.equations[:, 2]).max())


def judge(sc: scenarios.WholeBodyScenario, duration: float) -> dict[str, float]:
    """Run the scenario and check every tick; returns the run's worst figures."""
    robot = sc.robot
    observe = TickJudge(sc.controller)  # type: ignore[arg-type]
    frames = [f"{s}_sole_{c}" for s in ("left", "right") for c in CORNERS]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", wbqp.WBQPWarning)
        sim = sc.simulator()
        sim.log_frames = list(dict.fromkeys([*sim.log_frames, *frames]))
        log = sim.run(duration, q0=sc.q0, events=sc.events, progress=False, observer=observe)
    observe.check()
    model = robot.model
    data = model.createData()
    lo, hi = model.lowerPositionLimit[7:], model.upperPositionLimit[7:]
    over = float(np.maximum(log.q[:, 7:] - hi, lo - log.q[:, 7:]).max())
    speed = float(np.abs(log.v[:, 6:]).max())
    margin = np.inf
    for i in range(0, len(log.t)):
        com = pin.centerOfMass(model, data, log.q[i])
        corners = np.array([log.positions[f][i, :2] for f in frames])
        margin = min(margin, _hull_margin(corners, com[:2]))
    slip = max(
        float(np.linalg.norm(log.positions[f][:, :2] - log.positions[f][0, :2], axis=1).max())
        for f in ("left_sole", "right_sole")
    )
    out = {"speed": speed, "position_over": over, "com_margin": margin, "slip": slip}
    assert speed <= SPEED_BOUND, out
    assert over <= POSITION_SLACK, out
    assert margin >= COM_MARGIN, out
    assert slip <= SOLE_SLIP, out
    return out


def test_the_full_ten_seconds_hold_on_every_tick():
    """``wbqp demo humanoid``'s run: push, reach, and rest, 10 s."""
    out = judge(scenarios.humanoid(duration=10.0), 10.0)
    print(f"\nhumanoid 10 s: {out}")


def _variants(seed: int, n: int) -> list[tuple[tuple, np.ndarray]]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        angle = rng.uniform(0.0, 2.0 * np.pi)
        size = rng.uniform(5.0, 30.0)
        t0 = rng.uniform(0.8, 2.0)
        push = (t0, t0 + rng.uniform(0.1, 0.5), (size * np.cos(angle), size * np.sin(angle), 0.0))
        reach = rng.standard_normal(3)
        reach *= rng.uniform(0.02, 0.12) / np.linalg.norm(reach)
        reach[2] = max(reach[2], -0.03)
        out.append((push, reach))
    return out


@pytest.mark.parametrize("solver", wbqp.solvers.native_solvers())
def test_variants_hold_on_every_tick(solver):
    """Three random pushes and reaches per backend (seeded; not the ones the gains were chosen
    on), 4 s each."""
    for push, reach in _variants(sum(map(ord, solver)), 3):
        out = judge(scenarios.humanoid(push=push, reach=reach, solver=solver), 4.0)
        print(f"\n{solver} push {push} reach {np.round(reach, 3)}: {out}")


def test_harder_pushes_and_the_envelope_edges_hold():
    """Pushes at the envelope's edge (30 N for 0.5 s, eight directions) with the default reach,
    and reaches to its edge (12 cm, at most 3 cm down) with the default push."""
    for angle in np.arange(0.0, 360.0, 45.0):
        a = np.radians(angle)
        push = (1.0, 1.5, (30.0 * np.cos(a), 30.0 * np.sin(a), 0.0))
        judge(scenarios.humanoid(push=push), 3.0)
    for offset in ((0.12, 0.0, 0.0), (0.0, 0.12, 0.0), (-0.1, -0.06, -0.03), (0.0, -0.12, 0.0)):
        judge(scenarios.humanoid(reach=offset), 3.0)


def test_scenario_arguments_are_checked():
    with pytest.raises(wbqp.InvalidTaskError, match="push"):
        scenarios.humanoid(push=(1.0, 0.5, (1, 2, 3)))
    with pytest.raises(wbqp.InvalidTaskError, match="push"):
        scenarios.humanoid(push="hard")
    with pytest.raises(wbqp.InvalidTaskError, match="reach"):
        scenarios.humanoid(reach=(0.1, 0.2))
    sc = scenarios.humanoid(push=None, reach=None)
    assert sc.push is None and sc.events == []
