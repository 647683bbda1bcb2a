"""Compose the paper's stack, run the cascade and the closed-form laws, and compare them.

    python demos/quickstart.py [--steps N]

Prints the torques of the cascade QP and of the paper's dual-priority law (Eq. 18) at a
few states of the bifurcated arm, their relative difference, and what the cascade did.
"""

from __future__ import annotations

import argparse

import numpy as np

import wbqp


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3, help="random states to try (default 3)")
    parser.add_argument("--solver", default="proxqp", choices=wbqp.available_solvers())
    args = parser.parse_args(argv)

    robot = wbqp.robots.load("bifurcated")
    por1 = wbqp.CartesianImpedance("por1", K=[45] * 3 + [10] * 3, B=[25] * 3 + [5] * 3)
    por2 = wbqp.CartesianImpedance("por2", K=20, B=25, axes="position", target=[0.96, 1.016, 0.0])
    stack = wbqp.Stack(por1, por2, wbqp.JointImpedance(K=1.0, B=2.0))
    cascade = wbqp.CascadeQP(robot, stack, [wbqp.TorqueLimits(robot)], solver=args.solver)
    platt = wbqp.ClosedForm(robot, stack, law="platt")

    rng = np.random.default_rng(0)
    np.set_printoptions(precision=3, suppress=True, linewidth=120)
    for i in range(args.steps):
        q = robot.q0 + 0.05 * rng.standard_normal(robot.nv)
        v = 0.2 * rng.standard_normal(robot.nv)
        tau = cascade.compute(q, v)
        tau_ref = platt.compute(q, v)
        rel = np.linalg.norm(tau - tau_ref) / np.linalg.norm(tau_ref)
        print(f"state {i}: cascade tau = {tau} N m")
        print(f"         Eq. 18 tau  = {tau_ref} N m   (relative difference {rel:.1e})")
        for lv in cascade.last.levels:
            print(
                f"         level {lv.level} {lv.name:<14} rows {lv.rows:2d}"
                f"  freedom {lv.freedom:2d}  rank {lv.rank}"
                f"  residual {lv.residual:9.3g}  {lv.status}"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
