"""Tight torque limits: the closed-form law exceeds them, the cascade keeps them and holds POR 1.

python demos/torque_limits.py --headless --steps 3000
"""

from __future__ import annotations

import argparse

import numpy as np

from wbqp.scenarios import regrasp, tight_torque_limits


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=10000, help="control ticks of 1 ms (default 10000)")
    p.add_argument("--margin", type=float, default=0.6, help="N m above gravity (default 0.6)")
    p.add_argument("--solver", default="daqp")
    p.add_argument("--headless", action="store_true", help="accepted for symmetry: always headless")
    args = p.parse_args(argv)
    sc = regrasp("platt", duration=args.steps * 1e-3)
    tau_max = tight_torque_limits(sc.robot, args.margin)
    logs = {
        "platt (Eq. 18, no limits)": sc.run(),
        "cascade (torque limits)": regrasp(
            "cascade", tau_max=tau_max, duration=args.steps * 1e-3, solver=args.solver
        ).run(),
    }
    names = sc.robot.dof_names
    for label, log in logs.items():
        ratio = np.abs(log.tau).max(axis=0) / tau_max
        worst = int(np.argmax(ratio))
        e1 = log.errors["por1:pose"]
        print(
            f"{label:<27} peak |tau| / limit = {ratio[worst]:.3f} ({names[worst]}); "
            f"POR 1 moved at most {1e3 * np.abs(e1[:, :3]).max():.4f} mm, "
            f"{np.abs(e1[:, 3:]).max():.2e} rad"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
