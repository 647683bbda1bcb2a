"""The first run after installing: wall time of the first ``compute`` with an empty numba cache.

    python bench/cold_start.py               # 3 runs per robot, prints a Markdown table
    python bench/cold_start.py --runs 1 --tree /path/to/another/checkout   # another version

Each run is a fresh process with its own empty ``NUMBA_CACHE_DIR`` (as after ``pip install``
in a new environment): it imports wbqp, builds the controller, times its first ``compute``
and then ticks (at about 1 kHz, sleeping between ticks) until ``last.path`` shows the
compiled kernel, or for ``--wait`` seconds.  Rows: the shipped arm (3 levels, torque limits)
and the humanoid standing (contacts, 4 levels, torque and position limits).  The machine is
shared: the table gives every run, the median and the spread.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent

RUN = """
import json, sys, time
t0 = time.perf_counter()
import numpy as np
import wbqp
t_import = time.perf_counter() - t0
which, wait = sys.argv[1], float(sys.argv[2])
if which == "arm":
    robot = wbqp.robots.load("bifurcated")
    stack = wbqp.Stack(
        wbqp.CartesianImpedance("por1", K=45, B=25),
        wbqp.CartesianImpedance("por2", K=20, B=25, axes="position", target=[0.96, 1.016, 0]),
        wbqp.JointImpedance(K=1.0, B=2.0),
    )
    c = wbqp.CascadeQP(robot, stack, [wbqp.TorqueLimits(robot)])
    q0 = robot.q0
else:
    sc = wbqp.scenarios.humanoid()
    c, robot, q0 = sc.controller, sc.robot, sc.q0
v0 = np.zeros(robot.nv)
t1 = time.perf_counter()
c.compute(q0, v0)
first = time.perf_counter() - t1
first_path = c.last.path
ticks, slow, compiled_at = 0, 0.0, None
while time.perf_counter() - t1 < wait:
    a = time.perf_counter()
    c.compute(q0, v0)
    slow = max(slow, time.perf_counter() - a)
    ticks += 1
    if c.last.path != first_path:
        compiled_at = time.perf_counter() - t1
        break
    time.sleep(0.001)
try:  # (a background build still running when the wait ended: stopped, not left behind)
    from wbqp import _kernel_build
    proc = _kernel_build._BUILD.proc
    if proc is not None and proc.poll() is None:
        proc.terminate()
        proc.wait()
except ImportError:  # (a version without one)
    pass
print(json.dumps({"import_s": t_import, "first_compute_s": first, "first_path": first_path,
                  "compiled_after_s": compiled_at, "ticks_before": ticks, "worst_tick_s": slow,
                  "path": c.last.path}))
"""


def one(tree: Path, which: str, wait: float) -> dict[str, object]:
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache, OPENBLAS_NUM_THREADS="1")
        env["PYTHONPATH"] = os.pathsep.join(p for p in (str(tree), env.get("PYTHONPATH")) if p)
        out = subprocess.run(
            [sys.executable, "-W", "ignore", "-c", RUN, which, str(wait)],
            env=env,
            capture_output=True,
            text=True,
            check=True,
            cwd=cache,  # (not a checkout: ``-c`` puts the working directory first on sys.path)
        )
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--tree", type=Path, default=HERE.parent, help="the checkout to time")
    parser.add_argument("--wait", type=float, default=240.0, help="s to wait for the switch")
    parser.add_argument("--robots", default="arm,humanoid")
    args = parser.parse_args(argv)
    print("| robot | first `compute` (s) | import (s) | first path | compiled after (s) |")
    print("|---|---:|---:|---|---:|")
    for which in args.robots.split(","):
        runs = [one(args.tree, which, args.wait) for _ in range(args.runs)]
        first = np.array([r["first_compute_s"] for r in runs], dtype=float)
        imp = np.array([r["import_s"] for r in runs], dtype=float)
        after = [r["compiled_after_s"] for r in runs]
        after_s = ", ".join("-" if a is None else f"{a:.0f}" for a in after)
        print(
            f"| {which} | {np.median(first):.1f} ({', '.join(f'{x:.1f}' for x in first)}) "
            f"| {np.median(imp):.1f} | {runs[0]['first_path']} | {after_s} |",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
