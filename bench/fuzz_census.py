"""The fuzz census: random robots, stacks, limits, states and loads through ``compute``, per
QP backend, and what came out.

Each case is ``tests/test_fuzz.py``'s generator (``random_setup``) at the seeded draw
``census_case(k)``, ``k = 0 .. cases-1``: the same cases for every backend.  Each case runs
``--ticks`` ticks at its state (the first cold, the next warm: targets latched, active set
reused) and each tick's outcome is checked as the test checks it (a finite torque that meets
every hard row, from the constraints' own rows; an ``InfeasibleError`` confirmed by an LP).
Counted per backend, over the ticks:

- torques (and how many of them had a binding row, and of those how many the QP backends
  answered: with the default ``active_set=True`` only ticks the active sets could not
  finish), ``InfeasibleError``, ``SolverError``,
  any other ``WBQPError``, and checks that failed (a bug: reported, should be 0);
- ``restored``: ticks whose levels ended just outside a row and whose answer was moved onto
  it (``last.restored > 0``), with the largest move;
- ``clipped``: ticks whose torque was put exactly inside its limits (``last.clipped > 0``),
  with the largest change.

    python bench/fuzz_census.py                 # 500 cases per backend, 1 tick each
    python bench/fuzz_census.py --cases 100 --ticks 2

Deterministic: every draw is seeded (the printed counts are reproducible on one machine;
a different BLAS or backend version may move a marginal tick).
"""

from __future__ import annotations

import argparse
import sys
import time
import traceback
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT))

from test_fuzz import (  # noqa: E402
    ACTIVE_SETS,
    assert_infeasible,
    census_case,
    check_answer,
    random_setup,
)

import wbqp  # noqa: E402

FIELDS = (
    "ticks",
    "torques",
    "binding",
    "by the QPs",
    "InfeasibleError",
    "SolverError",
    "other WBQPError",
    "check failed",
    "restored",
    "clipped",
)


def census(
    solver: str, cases: int, ticks: int, active_set: bool
) -> tuple[dict[str, int], float, float]:
    counts = dict.fromkeys(FIELDS, 0)
    worst_restored = worst_clipped = 0.0
    for k in range(cases):
        seed, n, branches, compiled = census_case(k)
        robot, stack, constraints, q, v, wrenches = random_setup(seed, n, branches)
        c = wbqp.CascadeQP(
            robot, stack, constraints, solver=solver, compiled=compiled, active_set=active_set
        )
        for _ in range(ticks):
            counts["ticks"] += 1
            try:
                tau = c.compute(q, v, wrenches)
            except wbqp.InfeasibleError as exc:
                counts["InfeasibleError"] += 1
                try:
                    assert_infeasible(c, exc)
                except AssertionError:
                    counts["check failed"] += 1
                    print(f"  case {k} ({solver}): an InfeasibleError the LP does not confirm")
                continue
            except wbqp.SolverError as exc:
                counts["SolverError"] += 1
                print(f"  case {k} ({solver}): SolverError: {exc}")
                continue
            except wbqp.WBQPError as exc:
                counts["other WBQPError"] += 1
                print(f"  case {k} ({solver}): {type(exc).__name__}: {exc}")
                continue
            counts["torques"] += 1
            try:
                check_answer(c, tau)
            except AssertionError:
                counts["check failed"] += 1
                print(f"  case {k} ({solver}): the torque fails the check")
                traceback.print_exc(limit=1)
            last = c.last
            counts["binding"] += bool(last.active)
            status = last.levels[0].backend_status if last.levels else ""
            if last.active and not status.startswith(ACTIVE_SETS):
                counts["by the QPs"] += 1
            if last.restored > 0.0:
                counts["restored"] += 1
                worst_restored = max(worst_restored, last.restored)
            if last.clipped > 0.0:
                counts["clipped"] += 1
                worst_clipped = max(worst_clipped, last.clipped)
    return counts, worst_restored, worst_clipped


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cases", type=int, default=500, help="cases per backend (500)")
    parser.add_argument("--ticks", type=int, default=1, help="ticks per case (1)")
    parser.add_argument(
        "--mode",
        choices=("default", "qps", "both"),
        default="both",
        help="default: CascadeQP as shipped (binding ticks by the exact active set first); "
        "qps: active_set=False (the backends solve every binding tick); both (default)",
    )
    parser.add_argument(
        "--solvers",
        default=",".join(wbqp.solvers.native_solvers()),
        help="comma-separated backends (default: the native ones)",
    )
    args = parser.parse_args(argv)
    warnings.simplefilter("ignore", wbqp.WBQPWarning)  # (states outside the joint limits)
    solvers = [s for s in args.solvers.split(",") if s]
    print(
        f"fuzz census: {args.cases} cases per backend x {args.ticks} tick(s), "
        f"backends {', '.join(solvers)} (tests/test_fuzz.py's generator, seeded)"
    )
    modes = {"default": [True], "qps": [False], "both": [True, False]}[args.mode]
    failed = 0
    for active_set in modes:
        name = "CascadeQP as shipped" if active_set else "active_set=False (the QPs alone)"
        print(f"\n{name}:")
        total = dict.fromkeys(FIELDS, 0)
        rows = []
        for solver in solvers:
            t0 = time.perf_counter()
            counts, worst_r, worst_c = census(solver, args.cases, args.ticks, active_set)
            rows.append((solver, counts, worst_r, worst_c, time.perf_counter() - t0))
            for key in FIELDS:
                total[key] += counts[key]
        header = ["backend", *FIELDS, "largest restore", "largest clip", "time"]
        print("| " + " | ".join(header) + " |")
        print("|" + "---|" * len(header))
        for solver, counts, worst_r, worst_c, dt in rows:
            cells = [solver, *(f"{counts[k]:,}" for k in FIELDS)]
            cells += [f"{worst_r:.2g}", f"{worst_c:.2g}", f"{dt:.0f} s"]
            print("| " + " | ".join(cells) + " |")
        print("| all | " + " | ".join(f"{total[k]:,}" for k in FIELDS) + " | | | |")
        print(
            f"{name}: {total['ticks']:,} ticks: {total['torques']:,} torques "
            f"({total['binding']:,} with a binding row), {total['InfeasibleError']:,} "
            f"InfeasibleError, {total['SolverError']:,} SolverError, "
            f"{total['other WBQPError']:,} other errors; restored on {total['restored']:,}, "
            f"clipped on {total['clipped']:,}; {total['check failed']:,} failed checks"
        )
        failed += total["check failed"]
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
