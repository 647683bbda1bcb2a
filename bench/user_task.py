"""What a task type of your own costs per tick, against a shipped task of the same size.

    python bench/user_task.py [--ticks 3000]

The user's task is ``demos/relative_position.py``'s ``RelativePosition`` (3 rows: the
fingertips' relative position), at level 1 of a three-level stack on the bifurcated arm with
torque limits. Its own ``rows()`` give its rows inside the fused tick (``last.python_rows``),
and once more with ``compiled=False`` (the numpy path). The shipped stack swaps it for a
``CartesianImpedance`` of the same size (``por2``'s position, 3 rows). It runs compiled, and
once more with ``compiled=False``. All four are timed on the same recorded states (the demo's
closed loop), in turn within one run. Prints the median, p99 and worst tick, and the ratios of
the medians.
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import wbqp  # noqa: E402
from wbqp._timing import time_calls  # noqa: E402
from wbqp.sim import Simulator  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=3000)
    parser.add_argument("--warmup", type=int, default=300)
    args = parser.parse_args(argv)
    spec = importlib.util.spec_from_file_location("demo", ROOT / "demos" / "relative_position.py")
    assert spec is not None and spec.loader is not None
    demo = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(demo)
    robot = wbqp.robots.load("bifurcated")
    limits = [wbqp.TorqueLimits(robot)]
    stack, _ = demo.make_stack(robot)
    log = Simulator(robot, wbqp.CascadeQP(robot, stack, limits), log_frames=[]).run(
        (args.ticks + args.warmup) * 1e-3
    )
    Q, V = log.q, log.v

    def shipped() -> wbqp.Stack:
        user, _ = demo.make_stack(robot)
        same = wbqp.CartesianImpedance("por2", K=60.0, B=15.0, axes="position")
        return wbqp.Stack(same, *[lvl.tasks for lvl in user.levels[1:]])

    rows = {
        "user task (RelativePosition), its rows in the fused tick": wbqp.CascadeQP(
            robot, demo.make_stack(robot)[0], limits
        ),
        "user task (RelativePosition), compiled=False": wbqp.CascadeQP(
            robot, demo.make_stack(robot)[0], limits, compiled=False
        ),
        "shipped task (CartesianImpedance), compiled": wbqp.CascadeQP(robot, shipped(), limits),
        "shipped task (CartesianImpedance), compiled=False": wbqp.CascadeQP(
            robot, shipped(), limits, compiled=False
        ),
    }
    for c in rows.values():
        c.compute(Q[0], V[0])  # (targets latch at the run's start)
    n = len(Q)
    times = {}
    for name, c in rows.items():
        times[name] = time_calls(
            lambda i, c=c: c.compute(Q[i % n], V[i % n]), args.ticks, args.warmup
        )
        last = c.last
        path = "?" if last is None else last.path
        ts = times[name]
        print(
            f"{name:<55} median {np.median(ts):7.1f} us  p99 {np.percentile(ts, 99):7.1f} us  "
            f"worst {ts.max():8.1f} us  (path {path!r})"
        )
    user, user_numpy, fast, slow = (np.median(t) for t in times.values())
    print(
        f"medians: user task / shipped task, compiled: {user / fast:.2f}; "
        f"both with compiled=False: {user_numpy / slow:.2f}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
