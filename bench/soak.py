"""The soak run's time per tick: does a tick get slower over 100,000 ticks?

    python bench/soak.py            # 100,000 ticks (about 15 s)
    python bench/soak.py --ticks 20000

The regrasp scenario under its tight torque limits (0.6 N m above gravity, binding on most
ticks), closed loop, as ``tests/test_soak.py`` runs it (which checks that the run stays finite,
on task and without memory growth; timing is this script's).  Prints the median, p99 and
worst tick of ticks 10,000-20,000 (after warm-up) and of the last 10,000, and their ratio:
the two windows come from one run, so their ratio is what to read on a shared machine.
"""

from __future__ import annotations

import argparse
import gc
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import wbqp
from wbqp.sim import Simulator


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=100_000)
    args = parser.parse_args(argv)
    n = max(args.ticks, 30_000)
    arm = wbqp.robots.load("bifurcated")
    sc = wbqp.scenarios.regrasp("cascade", tau_max=wbqp.scenarios.tight_torque_limits(arm))
    robot, ctrl = sc.robot, sc.controller
    sim = Simulator(robot, ctrl, dt=sc.dt, log_frames=[])
    q, v = robot.q0.copy(), np.zeros(robot.nv)
    times = np.empty(n)
    binding = 0
    gc.disable()
    try:
        for i in range(n):
            t0 = time.perf_counter()
            tau = ctrl.compute(q, v)
            times[i] = time.perf_counter() - t0
            binding += bool(ctrl.last.active)
            q, v = sim.step(q, v, tau)
            if i % 10_000 == 0:
                gc.collect()  # (outside the timed call)
    finally:
        gc.enable()
    times *= 1e6
    early, late = times[10_000:20_000], times[-10_000:]
    print(f"regrasp, tight torque limits: {n:,} ticks, a limit binds on {binding:,}")
    for name, ts in (("ticks 10,000-20,000", early), (f"ticks {n - 10_000:,}-{n:,}", late)):
        print(
            f"  {name:<22} median {np.median(ts):7.1f} us  p99 {np.percentile(ts, 99):7.1f} us"
            f"  worst {ts.max():8.1f} us"
        )
    print(f"  late / early median: {np.median(late) / np.median(early):.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
