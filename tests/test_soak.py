"""A soak run: the regrasp scenario for 100,000 control ticks (100 s at 1 kHz)."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

import wbqp
from wbqp.sim import Simulator

pytestmark = pytest.mark.slow  # (100,000 ticks: CI runs it, the edit loop leaves it out)


def test_regrasp_for_100k_ticks_stays_finite_bounded_and_on_task():
    # the scenario's tight torque limits (0.6 N m above gravity): they bind on most ticks
    arm = wbqp.robots.load("bifurcated")
    sc = wbqp.scenarios.regrasp("cascade", tau_max=wbqp.scenarios.tight_torque_limits(arm))
    robot, ctrl = sc.robot, sc.controller
    sim = Simulator(robot, ctrl, dt=sc.dt, log_frames=[])
    q, v = robot.q0.copy(), np.zeros(robot.nv)
    n = 100_000
    por1_err = []
    binding = 0
    mem = {}
    tracemalloc.start()
    try:
        for i in range(n):
            if i == 10_000:
                mem["early"] = tracemalloc.get_traced_memory()[0]
            tau = ctrl.compute(q, v)
            assert np.all(np.isfinite(tau))
            if i % 500 == 0:
                e = sc.por1.error(ctrl.state.frame("por1").pose)
                por1_err.append(np.linalg.norm(e[:3]))
            # a limit bound this tick: the active-set answer or the QPs ran (cheap flags)
            binding += not (ctrl._lazy and ctrl._path == "compiled kernel")
            q, v = sim.step(q, v, tau)
        mem["late"] = tracemalloc.get_traced_memory()[0]
    finally:
        tracemalloc.stop()
    assert np.all(np.isfinite(q)) and np.all(np.isfinite(v))
    growth = mem["late"] - mem["early"]
    print(
        f"\nbinding on {binding} of {n} ticks; memory {growth / 1e3:+.1f} kB from tick 10,000 "
        f"to {n:,}; POR 1 within {max(por1_err):.3g} m"
    )
    assert binding > 0.5 * n  # the constrained path ran on most ticks
    # memory: no growth from tick 10,000 to tick 100,000 (the README prints +5.7 kB; the
    # bound is twice that)
    assert growth < 11_400, mem  # (+5.8 kB when measured)
    # POR 1 held throughout (the first priority; the README prints 7e-8 m)
    assert max(por1_err) < 1.3e-7  # m (6.5e-8 when measured)
    # (the time per tick is the benchmark's to measure, not a test's: bench/)
