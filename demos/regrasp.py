"""The paper's regrasp scenario in meshcat.

    python demos/regrasp.py                       # live: prints the URL, plays in real time
    python demos/regrasp.py --headless --steps 2000 --html out/regrasp.html

POR 1 holds its pose on the object (first priority) while POR 2 moves toward a new grip
point (second priority) that POR 1's constraint does not fully allow.
"""

from __future__ import annotations

import argparse
import time

import wbqp
from wbqp.scenarios import CONTROLLERS, regrasp
from wbqp.viewer import LivePlayer, Viewer


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="The regrasp scenario in meshcat.")
    p.add_argument("--law", choices=CONTROLLERS, default="cascade")
    p.add_argument("--steps", type=int, default=10000, help="control ticks of 1 ms (default 10000)")
    p.add_argument(
        "--headless", action="store_true", help="write an HTML replay instead of serving"
    )
    p.add_argument("--html", default="out/regrasp.html", help="HTML replay path (headless)")
    p.add_argument("--contact", action="store_true", help="POR 1 presses on an object")
    args = p.parse_args(argv)

    sc = regrasp(args.law, contact=args.contact, duration=args.steps * 1e-3)
    with Viewer(sc.robot) as viewer:
        viewer.draw_targets(sc.stack.tasks)
        if args.headless:
            log = sc.run()
            viewer.draw_trails(log, ["por1", "por2"])
            print("wrote", viewer.export_html(log, args.html))
        else:
            print("open", viewer.url)
            player = LivePlayer(viewer)
            log = sc.run(observer=player.push, realtime=True)
            player.close()
            viewer.draw_trails(log, ["por1", "por2"])
            try:
                while True:
                    time.sleep(1.0)
            except KeyboardInterrupt:
                pass
    e1 = log.errors["por1:pose"]
    print(
        f"{args.law}: POR 1 moved at most {1e3 * abs(e1[:, :3]).max():.3f} mm; "
        f"POR 2 ended at {log.positions['por2'][-1].round(4)} (reference {wbqp.scenarios.TARGET2})"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
