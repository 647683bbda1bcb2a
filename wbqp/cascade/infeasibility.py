"""How far a set of hard rows is from having a common point: the least violation, which
rows must give way, and by how much (the ``on_infeasible`` policies and the
``InfeasibleError`` messages of :class:`wbqp.CascadeQP` build on it)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..errors import InfeasibleError
from ..problem import NO_BOUND as _NO_BOUND
from ..solvers import available_solvers, make_solver
from ..solvers.base import QPSolver
from ..solvers.proxqp import ProxQPSolver
from .tolerances import VIOLATION_TOL


def least_violation(
    C: np.ndarray, lb: np.ndarray, ub: np.ndarray, hard: np.ndarray | None = None
) -> tuple[float, np.ndarray]:
    """Least violation of ``lb <= C x <= ub``: ``min ||s||^2`` s.t. ``lb - s <= C x <= ub + s``.

    Rows marked in ``hard`` may not give way (``s = 0`` there).  Returns the violation
    ``sum(s)`` and the slack per row (the rows that must give way); ``inf`` when even that
    fails (the hard rows alone conflict).  The rows are normalised first (the slack is
    measured per unit row and scaled back), and DAQP, an exact active-set method, is tried
    before ProxQP.
    """
    m, n = C.shape
    if m == 0:
        return 0.0, np.zeros(0)
    norms = np.linalg.norm(C, axis=1)
    norms = np.where(norms > 0.0, norms, 1.0)
    Cn = C / norms[:, None]
    # a missing side (stored as a huge bound) is no bound
    lb = np.where(lb <= -_NO_BOUND, -np.inf, lb)
    ub = np.where(ub >= _NO_BOUND, np.inf, ub)
    lbn, ubn = lb / norms, ub / norms
    finite = np.concatenate([lbn[np.isfinite(lbn)], ubn[np.isfinite(ubn)]])
    unit = max(1.0, float(np.abs(finite).max(initial=0.0)))
    lbn, ubn = lbn / unit, ubn / unit
    big = 1e20
    lbf = np.where(np.isfinite(lbn), lbn, -big)
    ubf = np.where(np.isfinite(ubn), ubn, big)
    I = np.eye(m)
    G = np.block([[Cn, -I], [Cn, I], [np.zeros((m, n)), I]])
    s_max = np.full(m, big) if hard is None else np.where(hard, 0.0, big)
    lo = np.concatenate([np.full(m, -big), lbf, np.zeros(m)])
    hi = np.concatenate([ubf, np.full(m, big), s_max])
    H = np.diag(np.concatenate([np.full(n, 1e-9), np.ones(m)]))
    g = np.zeros(n + m)
    tol = 1e-7 * (1.0 + np.minimum(np.abs(lbf), np.abs(ubf)))
    for make in _least_violation_solvers():
        res = make().solve(H, g, G, lo, hi)
        if not (res.ok and np.all(np.isfinite(res.x))):
            continue
        s = np.clip(res.x[n:], 0.0, None)
        if hard is not None:
            s[hard] = 0.0
        # the rows must hold with that slack (a failed or inaccurate solve is no relaxation)
        Cx = Cn @ res.x[:n]
        if np.any(Cx > ubf + s + tol) or np.any(Cx < lbf - s - tol):
            continue
        s = s * unit * norms
        return float(s.sum()), s
    return float("inf"), np.full(m, np.inf)


def _least_violation_solvers() -> list[Callable[[], QPSolver]]:
    makers: list[Callable[[], QPSolver]] = []
    if "daqp" in available_solvers():
        makers.append(lambda: make_solver("daqp", eps_abs=1e-10))
    makers.append(lambda: ProxQPSolver(eps_abs=1e-9))
    return makers


def raise_infeasible(
    C: np.ndarray,
    lb: np.ndarray,
    ub: np.ndarray,
    labels: list[str],
    level: int | None,
    name: str,
) -> None:
    """Raise the :class:`~wbqp.InfeasibleError` of rows with no common point, naming the
    rows the least violation lets give way (the most first) and by how much."""
    violation, slack = least_violation(C, lb, ub)
    order = np.argsort(-slack)
    big = [i for i in order if slack[i] > VIOLATION_TOL]
    # a marginal conflict: name the rows that give way most
    rows = big or [i for i in order[:5] if slack[i] > 0.0]
    conflicts = [labels[i] for i in rows]
    where = f" (found at level {level}, {name!r})" if level is not None else ""
    marginal = "" if big else "marginally: "
    raise InfeasibleError(
        f"the hard constraints cannot all be met{where}; {marginal}the least-violation "
        f"solution breaks: {', '.join(conflicts) or 'none'} (total violation "
        f"{violation:.3g}); no torque returned",
        level=level,
        conflicts=conflicts,
        violation=violation,
        details={labels[i]: float(slack[i]) for i in rows},
    )
