"""Compare the laws on the regrasp scenario (the paper's Fig. 3 and Fig. 4) and write a PNG.

python demos/compare_laws.py --headless --steps 10000 --plot out/compare.png
"""

from __future__ import annotations

import argparse

import numpy as np

from wbqp.plots import compare
from wbqp.scenarios import CONTROLLERS, TARGET2, nearest_allowed_point, regrasp


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="Compare the laws on the regrasp scenario.")
    p.add_argument("--laws", default=",".join(CONTROLLERS), help="comma-separated controllers")
    p.add_argument("--steps", type=int, default=10000, help="control ticks of 1 ms (default 10000)")
    p.add_argument("--W2", choices=["passive", "identity"], default="passive")
    p.add_argument("--plot", default="out/compare.png")
    p.add_argument("--headless", action="store_true", help="accepted for symmetry: always headless")
    args = p.parse_args(argv)
    W2 = "passive" if args.W2 == "passive" else None
    logs = {}
    for law in args.laws.split(","):
        logs[law] = regrasp(law, W2=W2, duration=args.steps * 1e-3).run()
    robot = regrasp("platt", duration=0.0).robot
    nearest = nearest_allowed_point(robot)[0]
    print("wrote", compare(logs, args.plot, target2=TARGET2, nearest2=nearest))
    for law, log in logs.items():
        p2 = log.positions["por2"][-1]
        e1 = log.errors["por1:pose"]
        print(
            f"{law:<17} max |POR 1 error| {1e3 * np.abs(e1[:, :3]).max():7.3f} mm   "
            f"POR 2 to nearest allowed point {1e3 * np.linalg.norm(p2 - nearest):7.3f} mm"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
