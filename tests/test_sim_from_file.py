"""A task file's controller, simulator and closed-loop run (``wbqp.sim_from_file``): built
from the file's data, the file itself left unchanged."""

from __future__ import annotations

import numpy as np
import pytest

import wbqp
from wbqp.sim_from_file import (
    CONTROLLERS,
    PushDisturbance,
    build_controller,
    build_simulator,
    run,
    target_events,
)
from wbqp.taskfile import Push


def test_the_controllers_are_the_cascade_and_every_law():
    assert CONTROLLERS == ("cascade", *wbqp.LAWS)
    sf = wbqp.load_stack("regrasp")
    cascade = build_controller(sf)
    assert isinstance(cascade, wbqp.CascadeQP)
    assert cascade.stack is sf.stack and cascade.solver_name == sf.solver
    daqp = build_controller(sf, solver="daqp")
    assert daqp.solver_name == "daqp"
    platt = build_controller(sf, "platt")
    assert isinstance(platt, wbqp.ClosedForm) and platt.law == "platt"
    with pytest.raises(wbqp.TaskFileError, match="unknown law 'pd'"):
        build_controller(sf, "pd")


def test_the_simulator_is_the_files_world():
    sf = wbqp.load_stack("humanoid")
    ctrl = build_controller(sf)
    sim = build_simulator(sf, ctrl)
    assert sim.dt == sf.dt and sim.substeps == sf.substeps == 10
    assert sim.integrator == sf.integrator and sim.contacts == sf.ground
    assert isinstance(sim.disturbance, PushDisturbance)
    assert sim.log_frames == sf.frames()
    assert build_simulator(sf, ctrl, log_frames=["pelvis"]).log_frames == ["pelvis"]
    regrasp = wbqp.load_stack("regrasp")  # no pushes: no disturbance
    assert build_simulator(regrasp, build_controller(regrasp)).disturbance is None


def test_target_events_set_the_files_own_tasks():
    sf = wbqp.load_stack("target_sequence")
    events = target_events(sf)
    assert [t for t, _ in events] == [e.t for e in sf.events]
    task = sf.task(sf.events[0].task)
    events[0][1]()
    assert np.allclose(task.target.translation, sf.events[0].target)


def test_a_run_leaves_the_file_unchanged_and_runs_are_independent():
    sf = wbqp.load_stack("regrasp")
    first = sf.task("por1:pose")
    assert first.target is None  # latched at the first tick of a run, on a fresh copy
    a = run(sf, duration=0.05, progress=False)
    assert sf.task("por1:pose") is first and first.target is None
    b = run(sf, duration=0.05, progress=False)
    assert np.array_equal(a.q, b.q) and np.array_equal(a.tau, b.tau)
    assert a.meta["stack"] == "regrasp" and a.meta["law"] == "cascade"
    assert a.t[0] == 0.0 and abs(a.t[-1] - 0.05) < 1e-12


def test_pushes_act_in_their_interval_and_add_up():
    pushes = PushDisturbance([Push("a", [1.0, 0, 0], 0.0, 1.0), Push("a", [0, 2.0, 0], 0.5)])
    assert np.array_equal(pushes(0.2, None, None)["a"], [1, 0, 0, 0, 0, 0])
    assert np.array_equal(pushes(0.5, None, None)["a"], [1, 2, 0, 0, 0, 0])
    assert np.array_equal(pushes(1.0, None, None)["a"], [0, 2, 0, 0, 0, 0])  # t_end excluded
    assert pushes(0.1, None, None)["a"] is not pushes(0.1, None, None)["a"]
    assert pushes(-0.1, None, None) == {}


@pytest.mark.parametrize("call", [build_controller, target_events, run])
def test_the_builders_take_a_stack_file_only(call):
    with pytest.raises(wbqp.TaskFileError, match=r"expected a wbqp\.StackFile"):
        call("regrasp")
