"""The ``wbqp`` command line: ``wbqp demo regrasp``, ``wbqp compare``."""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .errors import WBQPError
from .scenarios import CONTROLLERS, TARGET2, nearest_allowed_point, regrasp

_W2 = {"passive": "passive", "identity": None}


def _laws(text: str) -> list[str]:
    laws = [s.strip() for s in text.split(",") if s.strip()]
    bad = [s for s in laws if s not in CONTROLLERS]
    if bad or not laws:
        raise argparse.ArgumentTypeError(
            f"unknown law(s) {', '.join(bad) or '(none)'}; choose from {', '.join(CONTROLLERS)}"
        )
    return laws


def _positive(text: str) -> float:
    value = float(text)
    if not (np.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a positive number; got {text}")
    return value


def _add_scenario_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--duration",
        type=_positive,
        default=10.0,
        help="simulated time in seconds (default 10: the arm comes to rest)",
    )
    p.add_argument(
        "--W2",
        choices=sorted(_W2),
        default="passive",
        help="level-2 weight: 'passive' (Lambda2, Euclidean rest point; default) or 'identity'",
    )
    p.add_argument("--contact", action="store_true", help="POR 1 presses lightly on an object")
    p.add_argument("--solver", default="proxqp", help="the cascade's QP backend (default proxqp)")


def _run_laws(args: argparse.Namespace, laws: Sequence[str], progress: bool) -> dict:
    logs = {}
    for law in laws:
        sc = regrasp(
            law, W2=_W2[args.W2], duration=args.duration, contact=args.contact, solver=args.solver
        )
        t0 = time.perf_counter()
        logs[law] = sc.run(progress=progress)
        print(
            f"  {law:<17} simulated {args.duration:g} s in {time.perf_counter() - t0:.1f} s",
            file=sys.stderr,
        )
    return logs


def _table(logs: dict, nearest: np.ndarray) -> str:
    lines = [
        f"{'law':<17} {'max |p1 err| mm':>16} {'max |R1 err| rad':>17} "
        f"{'final p2 (m)':>28} {'|p2 - nearest| mm':>18} {'final |v| rad/s':>16}"
    ]
    for law, log in logs.items():
        e1 = log.errors["por1:pose"]
        p2 = log.positions["por2"][-1]
        lines.append(
            f"{law:<17} {1e3 * np.abs(np.linalg.norm(e1[:, :3], axis=1)).max():16.3f} "
            f"{np.linalg.norm(e1[:, 3:], axis=1).max():17.4f} "
            f"{np.array2string(p2, precision=4):>28} "
            f"{1e3 * np.linalg.norm(p2 - nearest):18.3f} {np.abs(log.v[-1]).max():16.2e}"
        )
    return "\n".join(lines)


def cmd_demo(args: argparse.Namespace) -> int:
    from .viewer import LivePlayer, Viewer

    sc = regrasp(
        args.law, W2=_W2[args.W2], duration=args.duration, contact=args.contact, solver=args.solver
    )
    if args.headless:
        log = sc.run(progress=True)
        with Viewer(sc.robot) as viewer:
            viewer.draw_targets(sc.stack.tasks)
            viewer.draw_trails(log, ["por1", "por2"])
            html = viewer.export_html(log, args.html)
        print(f"wrote {html}")
        if args.plot is not None:
            from .plots import compare

            others = [
                law for law in ("single_priority", "sentis_khatib", "platt") if law != args.law
            ]
            logs = {args.law: log, **_run_laws(args, others, progress=False)}
            nearest = nearest_allowed_point(sc.robot)[0]
            compare(
                logs, args.plot, target2=TARGET2, nearest2=nearest, title=f"regrasp, W2 = {args.W2}"
            )
            print(_table(logs, nearest))
            print(f"wrote {args.plot}")
        return 0
    viewer = Viewer(sc.robot)
    print(f"meshcat viewer: {viewer.url}  (Ctrl-C to stop)", flush=True)
    viewer.draw_targets(sc.stack.tasks)
    player = LivePlayer(viewer)
    try:
        log = sc.run(progress=True, observer=player.push, realtime=True)
        player.close()  # the meshcat socket is not thread-safe: stop the player before using it
        viewer.show(log.q[-1])
        viewer.draw_trails(log, ["por1", "por2"])
        print("done; still serving the viewer (Ctrl-C to stop)", flush=True)
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        print("\nstopped", file=sys.stderr)
    finally:
        player.close()
        viewer.close()
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    from .plots import compare

    logs = _run_laws(args, args.laws, progress=False)
    nearest = nearest_allowed_point(regrasp("platt", duration=0.0).robot)[0]
    compare(logs, args.plot, target2=TARGET2, nearest2=nearest, title=f"regrasp, W2 = {args.W2}")
    print(_table(logs, nearest))
    print(f"wrote {args.plot}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="wbqp", description="Prioritized whole-body impedance control: demos and comparisons."
    )
    sub = parser.add_subparsers(dest="command", required=True)

    demo = sub.add_parser(
        "demo",
        help="run a scenario in meshcat",
        description="Run the paper's regrasp scenario live in meshcat (prints the URL, plays in "
        "real time, keeps serving until Ctrl-C), or headless: write an HTML replay and a plot.",
    )
    demo.add_argument("scenario", choices=["regrasp"], help="the scenario to run")
    demo.add_argument(
        "--law", choices=CONTROLLERS, default="cascade", help="the controller (default: cascade)"
    )
    demo.add_argument(
        "--headless",
        action="store_true",
        help="no live viewer: write the HTML replay and the comparison plot, then exit",
    )
    demo.add_argument(
        "--html",
        type=Path,
        default=Path("out/regrasp.html"),
        help="HTML replay path with --headless (default out/regrasp.html)",
    )
    demo.add_argument(
        "--plot",
        type=Path,
        default=Path("out/regrasp.png"),
        help="comparison plot path with --headless (default out/regrasp.png)",
    )
    _add_scenario_options(demo)
    demo.set_defaults(func=cmd_demo)

    cmp_ = sub.add_parser(
        "compare",
        help="plot the laws against each other on the regrasp scenario",
        description="Simulate the regrasp scenario under several laws and write a PNG in the "
        "spirit of the paper's Fig. 3 and 4 (POR 1 position and orientation, POR 2 position).",
    )
    cmp_.add_argument(
        "--laws",
        type=_laws,
        default=list(CONTROLLERS),
        help=f"comma-separated, from {','.join(CONTROLLERS)} (default: all)",
    )
    cmp_.add_argument(
        "--plot",
        type=Path,
        default=Path("out/compare.png"),
        help="output PNG (default out/compare.png)",
    )
    _add_scenario_options(cmp_)
    cmp_.set_defaults(func=cmd_compare)
    return parser


def _prepare_kernels() -> None:
    """Compile the tick kernels before anything runs in real time (once per install)."""
    from ._tick import kernels_cached, warm_up

    if not kernels_cached():
        print(
            "wbqp: compiling the control kernels (first run after installing: about 30 s; "
            "cached afterwards)",
            file=sys.stderr,
            flush=True,
        )
    warm_up()


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        _prepare_kernels()
        return int(args.func(args))
    except WBQPError as exc:
        print(f"wbqp: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
