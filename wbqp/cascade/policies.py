"""What a tick does when the hard rows cannot all hold (``on_infeasible``): ``"hold"`` the
last valid torque for a few ticks, or ``"relax"`` the fewest rows, in a fixed order."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from .._linalg import relative_violation
from ..constraints.base import Constraint
from ..errors import InfeasibleError, SolverError
from ..solvers import available_solvers
from .infeasibility import least_violation
from .qp_levels import QPLevels
from .reports import CascadeReport, LevelReport, active_rows
from .rows import ProblemRows
from .settings import CascadeSettings
from .tolerances import VIOLATION_TOL

if TYPE_CHECKING:
    from .binding import WarmActiveSet

#: The tick's problem: the stacked weighted rows, the level breaks and ``tau_ext``.
TickRows = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def held_report(exc: Exception, last_valid: np.ndarray, held: int) -> CascadeReport:
    """The report of a tick that returned the last valid torque (``on_infeasible="hold"``),
    the ``held``-th in a row."""
    nv = last_valid.shape[0]
    report = CascadeReport([], np.full(nv, np.nan), last_valid.copy(), [], np.nan)
    report.held, report.error = held, f"{type(exc).__name__}: {exc}"
    return report


def relax(
    exc: Exception,
    tick: TickRows,
    rows: ProblemRows,
    constraints: Sequence[Constraint],
    qp: QPLevels,
    settings: CascadeSettings,
    exact: WarmActiveSet | None = None,
) -> tuple[np.ndarray, CascadeReport]:
    """``on_infeasible="relax"``: let the fewest rows give way, in a fixed order.

    The least violation is sought first with the torque rows and the contacts' force rows
    held (the joint position, velocity and acceleration rows give way: they are predictive,
    conservative bounds); only if that cannot make room do the held rows give way too.  The
    cascade then runs under the relaxed bounds (by the exact active set ``exact`` when given
    and it finishes every level, else by the QPs); ``report.relaxed`` says which rows moved,
    by how much.  Returns the torque and the report.

    Raises:
        the original ``exc`` when no relaxation gives a valid torque.
    """
    B, c, breaks, tau_ext = tick
    C, lb, ub, labels = rows.inequalities(constraints, tau_ext)
    # hard: the torque rows and the contacts' force rows (friction, unilateral: physics)
    physical = ("TorqueLimits[", *(f"{con.name}: " for con in rows.contacts))
    torque = np.array([lab.startswith(physical) for lab in labels], dtype=bool)
    violation, slack = least_violation(C, lb, ub, hard=torque)
    if not np.isfinite(violation):
        violation, slack = least_violation(C, lb, ub)
    if not np.isfinite(violation):
        raise exc
    # a little more room than the least (the least-violation point meets the relaxed rows
    # only to its solver's tolerance, and the backends need some interior)
    gives = slack > 0
    scale = 1.0 + np.minimum(np.abs(lb), np.abs(ub))
    room = np.where(gives, slack * (1.0 + 1e-3) + 1e-6 * scale, 0.0)
    lb2, ub2 = lb - room, ub + room
    found = None
    if exact is not None:
        try:
            found = exact.solve(B, c, breaks, C, lb2, ub2, np.zeros(C.shape[1]), labels)
        except InfeasibleError:
            found = None
    if found is not None:
        x, reports = found
    else:
        x, reports = _relaxed_cascade(qp, settings, (B, c, breaks), C, lb2, ub2, labels, exc)
    viol = relative_violation(C @ x, lb2, ub2)
    if viol.max(initial=-np.inf) > VIOLATION_TOL:
        raise exc
    tau = rows.torque(x, tau_ext)
    if not np.all(np.isfinite(tau)):
        raise exc
    Cx = C @ x
    at = active_rows(Cx, lb2, ub2, labels)
    if rows.contact_level:
        try:
            rows.check_contact_level(x, B, c, at)
        except InfeasibleError:
            raise exc from None
    report = CascadeReport(
        reports, x, tau.copy(), at, float(relative_violation(Cx, lb, ub).max(initial=-np.inf))
    )
    report.relaxed = {labels[i]: float(room[i]) for i in np.flatnonzero(gives)}
    report.error = f"{type(exc).__name__}: {exc}"
    return tau, report


def _relaxed_cascade(
    qp: QPLevels,
    settings: CascadeSettings,
    levels: tuple[np.ndarray, np.ndarray, np.ndarray],
    C: np.ndarray,
    lb: np.ndarray,
    ub: np.ndarray,
    labels: list[str],
    exc: Exception,
) -> tuple[np.ndarray, list[LevelReport]]:
    """The cascade under relaxed bounds.  Their feasible set is thin by construction (the
    least violation plus a margin), where iterative backends can stall: if the chosen
    backend fails, DAQP (an exact active-set method) gets a try when installed."""
    B, c, breaks = levels
    try:
        return qp.solve(B, c, breaks, C, lb, ub, labels)
    except (InfeasibleError, SolverError):
        if settings.solver == "daqp" or "daqp" not in available_solvers():
            raise exc from None
    try:
        with qp.daqp_instead():
            return qp.solve(B, c, breaks, C, lb, ub, labels)
    except (InfeasibleError, SolverError):
        raise exc from None
