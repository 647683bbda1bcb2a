"""The check of a binding tick against the independent oracle, shared by the tests.

``tests/oracle.py`` holds the oracle itself (no wbqp code); this module reads a controller's
tick (``c.problem()``, ``c.last``) and compares it with the oracle, keeping a tally.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from oracle import kkt_residuals, level_optima, lexicographic_optimum

import wbqp

VALUE_RTOL = 1e-6
KKT_RTOL = 1e-6
FEASIBLE_TOL = 1e-9
#: rows this close to a bound (relative) count as held at it in the KKT check
ACTIVE_TOL = 1e-7


@dataclass
class Tally:
    name: str
    compared: int = 0
    conclusive: int = 0  # levels the oracle pins down (upper - lower within the tolerance)
    inconclusive: int = 0
    raised: int = 0
    free: int = 0
    worst_value: float = 0.0
    worst_kkt: float = 0.0
    worst_feasible: float = -np.inf
    paths: dict[str, int] = field(default_factory=dict)

    def line(self) -> str:
        return (
            f"{self.name}: {self.compared} binding cases compared ({self.free} free, "
            f"{self.raised} raised); {self.conclusive} level values compared, "
            f"{self.inconclusive} bracketed only; worst value difference "
            f"{self.worst_value:.2g} (relative), "
            f"worst KKT residual {self.worst_kkt:.2g}, worst row {self.worst_feasible:.2g}; "
            f"paths {self.paths}"
        )


def binds(c: wbqp.CascadeQP) -> bool:
    return not all("unconstrained" in r.backend_status for r in c.last.levels)


def check(
    c: wbqp.CascadeQP,
    tally: Tally,
    tau: np.ndarray,
    active_tol: float = ACTIVE_TOL,
    value_rtol: float = VALUE_RTOL,
    feasible_tol: float = FEASIBLE_TOL,
    kkt_rtol: float = KKT_RTOL,
) -> None:
    """Compare the last tick of ``c`` (a binding one) with the oracle (``tests/oracle.py``:
    the tick's raw rows, ``c.problem()``, solved by quadprog and checked by bounded least
    squares; no wbqp code):

    - every hard row holds at the answer to ``feasible_tol`` relative to ``1 + |bound|``, and
      the returned torque meets its torque limits exactly;
    - each level's value lies in the oracle's bracket of its optimum given the levels above
      (a relaxed optimum below, an attained, exactly feasible value above), to ``value_rtol``
      of the level's size: equal to the optimum where the bracket is tighter than that
      (counted as conclusive), never below the relaxed optimum nor above an attained value;
    - the first level's value equals the sequential oracle's optimum, and that oracle solved
      the problem;
    - every level's KKT conditions hold with multipliers of the right signs to ``kkt_rtol``
      of the level's size (rows within ``active_tol`` of a bound count as held)."""
    last = c.last
    h = c.problem()
    x = last.x if last.x is not None else last.qdd
    worst_row = float(h.violation(x).max(initial=-np.inf))
    assert worst_row <= feasible_tol, (worst_row, h.labels[int(np.argmax(h.violation(x)))])
    tally.worst_feasible = max(tally.worst_feasible, worst_row)
    for con in c.constraints:
        if isinstance(con, wbqp.TorqueLimits):
            t = tau[con.dofs]
            assert np.all(t <= con.tau_max) and np.all(t >= con.tau_min), "torque outside limits"
    nlev = len(h.level_names)
    got = [float(np.linalg.norm(Bk @ x - ck)) for Bk, ck in (h.level(k) for k in range(nlev))]
    got.append(float(np.linalg.norm(x)))
    bracket = level_optima(h.B, h.c, h.breaks, h.C, h.lb, h.ub, x)
    for k in range(nlev + 1):
        if k < nlev:
            Bk, ck = h.level(k)
            scale = 1.0 + float(np.linalg.norm(ck)) + float(np.linalg.norm(Bk @ x))
        else:
            scale = 1.0 + float(np.linalg.norm(x))
        lower, upper = bracket[k]
        name = h.level_names[k] if k < nlev else "minimum norm"
        # the optimum lies in [lower, upper]; so must the cascade's value
        assert lower - value_rtol * scale <= got[k] <= upper + value_rtol * scale, (
            name,
            got[k],
            lower,
            upper,
        )
        if upper - lower <= value_rtol * scale:  # the oracle pins the optimum down: compare
            tally.conclusive += 1
            tally.worst_value = max(tally.worst_value, abs(got[k] - 0.5 * (lower + upper)) / scale)
        else:
            tally.inconclusive += 1
    # the first level has nothing above it: the sequential oracle must agree there too
    seq = lexicographic_optimum(h.B, h.c, h.breaks, h.C, h.lb, h.ub)
    assert seq.ok, seq.message
    c1 = h.level(0)[1]
    assert abs(got[0] - seq.values[0]) <= VALUE_RTOL * (1.0 + float(np.linalg.norm(c1))), (
        got,
        seq.values,
    )
    kkt = kkt_residuals(h.B, h.c, h.breaks, h.C, h.lb, h.ub, x, active_tol=active_tol)
    tally.worst_kkt = max(tally.worst_kkt, max(kkt))
    assert max(kkt) <= kkt_rtol, kkt
    path = last.levels[0].backend_status.split(" (")[0]
    tally.paths[path] = tally.paths.get(path, 0) + 1
    tally.compared += 1
