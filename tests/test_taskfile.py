"""Task-stack files: the shipped ones, the round trip, and the errors bad files get."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import tomllib
from conftest import random_spd
from hypothesis import given
from hypothesis import strategies as st

import wbqp
from wbqp import taskfile

ROOT = Path(__file__).resolve().parents[1]


def test_regrasp_file_gives_the_scenarios_trajectory():
    sf = wbqp.load_stack(ROOT / "tasks" / "regrasp.toml")
    a = sf.run("cascade", duration=1.5, progress=False)
    b = wbqp.scenarios.regrasp("cascade", duration=1.5).run(progress=False)
    assert a.q.shape == b.q.shape
    assert np.abs(a.q - b.q).max() < 1e-9
    assert np.abs(a.tau - b.tau).max() < 1e-6
    # and the closed form from the same file is the scenario's closed form
    c = sf.run("platt", duration=0.5, progress=False)
    d = wbqp.scenarios.regrasp("platt", duration=0.5).run(progress=False)
    assert np.abs(c.q - d.q).max() < 1e-9


@pytest.mark.parametrize("name", taskfile.available())
def test_every_shipped_file_loads_and_runs(name):
    sf = wbqp.load_stack(name)
    assert sf.path is not None and sf.path.name == f"{name}.toml"
    log = sf.run("cascade", duration=0.4, progress=False)
    assert np.all(np.isfinite(log.tau))
    for c in sf.constraints:
        if isinstance(c, wbqp.TorqueLimits):  # the cascade holds the file's torque limits
            assert np.all(np.abs(log.tau) <= c.tau_max * (1 + 1e-6) + 1e-9)


def test_tight_limits_file_is_the_scenarios_tight_limits():
    sf = wbqp.load_stack("tight_torque_limits")
    torque = next(c for c in sf.constraints if isinstance(c, wbqp.TorqueLimits))
    ref = wbqp.scenarios.tight_torque_limits(sf.robot)
    assert np.abs(torque.tau_max - ref).max() < 1e-3  # written with 3 decimals


def test_target_sequence_events_move_the_target_at_their_times():
    sf = wbqp.load_stack("target_sequence")
    assert [e.t for e in sf.events] == [1.5, 3.0, 4.5]
    task = sf.task("por2:position")
    first = task.target.translation.copy()  # loading applies no event
    assert np.allclose(first, [0.93, 1.00, 0.02])
    log = sf.run(duration=3.2, progress=False)
    p2 = log.positions["por2"]
    # after the first event POR 2 heads for the second point: closer to it at 2.9 s than at 1.4 s
    i14, i29 = int(1.4 / sf.dt), int(2.9 / sf.dt)
    goal = np.array([0.95, 1.03, 0.0])
    assert np.linalg.norm(p2[i29] - goal) < np.linalg.norm(p2[i14] - goal) - 0.005


def random_python_stack(rng: np.random.Generator, arm: wbqp.Robot):
    def opt(choices):
        return choices[rng.integers(len(choices))]

    axes = opt(["pose", "position", "orientation"])
    m = 6 if axes == "pose" else 3
    t1 = wbqp.CartesianImpedance(
        "por1",
        K=opt([rng.uniform(1, 50), rng.uniform(1, 50, m), random_spd(rng, m, 10.0)]),
        B=rng.uniform(1, 20, m),
        axes=axes,
        inertia=opt(["passive", random_spd(rng, m, 5.0)]),
        W=opt([None, "passive", random_spd(rng, m, 10.0)]),
        name="first",
    )
    R = pin.exp3(rng.standard_normal(3))
    t1.set_target(pin.SE3(R, rng.uniform(0.5, 1.0, 3)))
    t2 = wbqp.CartesianImpedance(
        "por2", K=20.0, B=25.0, axes="position", W=opt([None, "passive"]), target=[0.9, 1.0, 0]
    )
    posture = wbqp.JointImpedance(
        K=rng.uniform(0, 3, arm.nv),
        B=2.0,
        inertia=opt([None, "passive", random_spd(rng, arm.nv, 3.0)]),
        W=opt([None, random_spd(rng, arm.nv, 5.0)]),
        target=arm.q0 + 0.1,
    )
    constraints = [
        wbqp.TorqueLimits(arm, tau_max=rng.uniform(20, 200, arm.nv)),
        wbqp.JointPositionLimits(arm, dt=2e-3, max_deceleration=rng.uniform(5, 50), margin=0.01),
        wbqp.JointVelocityLimits(arm, dt=2e-3, v_max=rng.uniform(1, 4, arm.nv)),
        wbqp.JointAccelerationLimits(arm, a_max=rng.uniform(50, 100)),
    ]
    return wbqp.Stack(t1, t2, posture), constraints


@given(seed=st.integers(0, 2**31))
def test_a_python_stack_round_trips_through_a_file(arm, tmp_path_factory, seed):
    rng = np.random.default_rng(seed)
    stack, constraints = random_python_stack(rng, arm)
    path = tmp_path_factory.mktemp("rt") / "stack.toml"
    settings = {"dt": 2e-3, "duration": 3.0, "solver": "daqp"}
    text = wbqp.dump_stack(arm, stack, constraints, path=path, settings=settings)
    sf = wbqp.load_stack(path)
    assert (sf.dt, sf.duration, sf.solver) == (2e-3, 3.0, "daqp")
    # written again, the same document: nothing lost on the way (rotations are
    # re-orthonormalised when read, which may move their last digit)
    again = wbqp.dump_stack(sf.robot, sf.stack, sf.constraints, path=path, settings=settings)
    assert_same_document(tomllib.loads(again), tomllib.loads(text))
    # the same controller: equal torques at random states
    a = wbqp.CascadeQP(arm, stack, constraints, solver="daqp")
    b = sf.controller("cascade")
    for _ in range(3):
        q = arm.q0 + 0.2 * rng.standard_normal(arm.nv)
        v = 0.3 * rng.standard_normal(arm.nv)
        try:
            ta = a.compute(q, v)
        except wbqp.WBQPError as exc:  # the same error from the file's copy
            with pytest.raises(type(exc)):
                b.compute(q, v)
            continue
        # (the constrained path turns round-off in the re-read rotation into ~1e-8)
        assert np.abs(ta - b.compute(q, v)).max() <= 1e-6 * (1 + np.abs(ta).max())


def assert_same_document(a, b, where="") -> None:
    assert type(a) is type(b) or (isinstance(a, float) and isinstance(b, float)), where
    if isinstance(a, dict):
        assert a.keys() == b.keys(), where
        for k in a:
            assert_same_document(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, list):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            assert_same_document(x, y, f"{where}[{i}]")
    elif isinstance(a, float):
        assert abs(a - b) <= 1e-12 * (1 + abs(b)), where
    else:
        assert a == b, where


def write(tmp_path, text, name="bad.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


GOOD = """
[robot]
name = "bifurcated"

[[levels]]
[[levels.tasks]]
type = "cartesian"
frame = "por1"
K = 45.0
B = 25.0

[[levels]]
[[levels.tasks]]
type = "joint"
K = 1.0
B = 2.0
"""


def load_error(tmp_path, text) -> wbqp.TaskFileError:
    p = write(tmp_path, text)
    with pytest.raises(wbqp.TaskFileError) as info:
        wbqp.load_stack(p)
    assert str(p) in str(info.value)  # every message names the file
    return info.value


def test_the_good_file_loads(tmp_path):
    sf = wbqp.load_stack(write(tmp_path, GOOD))
    assert len(sf.stack) == 2 and sf.solver == "proxqp" and sf.dt == 1e-3


def test_unknown_task_type(tmp_path):
    err = load_error(tmp_path, GOOD.replace('type = "joint"', 'type = "posture"'))
    assert err.key == "levels[2].tasks[1].type" and err.line == 14
    assert "'posture'" in str(err) and "cartesian, joint" in str(err)


def test_unknown_frame_lists_the_frames(tmp_path):
    err = load_error(tmp_path, GOOD.replace('frame = "por1"', 'frame = "thumb"'))
    assert err.key == "levels[1].tasks[1].frame" and err.line == 8
    assert "thumb" in str(err) and "por2" in str(err)


def test_wrong_gain_size(tmp_path):
    err = load_error(tmp_path, GOOD.replace("K = 45.0", "K = [1.0, 2.0]"))
    assert err.key == "levels[1].tasks[1]" and "length 2, expected 6" in str(err)


def test_non_spd_weight(tmp_path):
    bad = GOOD.replace(
        "B = 25.0\n", 'B = 25.0\nW = [[1, 2, 0], [2, 1, 0], [0, 0, 1]]\naxes = "position"\n', 1
    )
    err = load_error(tmp_path, bad)
    assert "positive definite" in str(err)


def test_a_level_with_no_task(tmp_path):
    bad = GOOD + '\n[[levels]]\nname = "empty"\n'
    err = load_error(tmp_path, bad)
    assert err.key == "levels[3]" and "no task" in str(err) and err.line == 18


def test_a_missing_robot_file(tmp_path):
    err = load_error(tmp_path, GOOD.replace('name = "bifurcated"', 'urdf = "nowhere/arm.urdf"'))
    assert err.key == "robot.urdf" and "no such file" in str(err) and err.line == 3


def test_an_unknown_shipped_robot(tmp_path):
    err = load_error(tmp_path, GOOD.replace('name = "bifurcated"', 'name = "../../etc"'))
    assert "shipped robots: bifurcated" in str(err)


def test_invalid_toml_gives_the_parsers_line(tmp_path):
    err = load_error(tmp_path, GOOD.replace("K = 1.0", "K = = 1.0"))
    assert err.line == 15 and "not valid TOML" in str(err)


def test_unknown_keys_and_constraints(tmp_path):
    err = load_error(tmp_path, GOOD.replace("K = 45.0", "K = 45.0\nstiffness = 3"))
    assert err.key == "levels[1].tasks[1].stiffness" and "allowed here" in str(err)
    err = load_error(tmp_path, GOOD + '\n[[constraints]]\ntype = "torques"\n')
    assert err.key == "constraints[1].type" and "joint_position" in str(err)
    err = load_error(tmp_path, GOOD + '\n[settings]\nsolver = "gurobi"\n')
    assert err.key == "settings.solver" and "proxqp" in str(err)


def test_an_event_on_an_unknown_task(tmp_path):
    err = load_error(tmp_path, GOOD + '\n[[events]]\nt = 1.0\ntask = "elbow"\ntarget = [1, 2, 3]\n')
    assert err.key == "events[1].task" and "por1:pose" in str(err)


def test_no_code_runs_from_a_file(tmp_path):
    """Strings are data: an expression where a name or number belongs is an error, not code."""
    marker = tmp_path / "ran"
    code = f"__import__('pathlib').Path({str(marker)!r}).touch()"
    for bad in (
        GOOD.replace('type = "joint"', f'type = "{code}"'),
        GOOD.replace("K = 1.0", f'K = "{code}"'),
        GOOD.replace('name = "bifurcated"', f'name = "{code}"'),
    ):
        load_error(tmp_path, bad.replace("\\", "\\\\"))
    assert not marker.exists()


def test_a_stack_without_a_urdf_cannot_be_written(arm):
    robot = wbqp.Robot(arm.model, name="in-memory")
    with pytest.raises(wbqp.TaskFileError, match="URDF"):
        wbqp.dump_stack(robot, wbqp.Stack(wbqp.JointImpedance(K=1.0)))
