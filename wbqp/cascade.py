"""The hierarchical QP cascade: levels solved in priority order under hard constraints.

Decision variable: the joint acceleration ``qdd`` (fixed base).  Level ``k`` is posed
in the null space of the levels above, ``qdd = qdd_{k-1} + Z_{k-1} z``, where the
columns of ``Z_{k-1}`` are an orthonormal basis of ``{x : J_i x = 0, i < k}`` (the
rows each earlier level achieved stay achieved exactly).  With ``W = L L^T`` and
``A = L^T J_k Z_{k-1} = U S V^T`` (SVD, rank ``r``; ``V = [V_r V_f]``), the level solves::

    min_z  || L^T (J_k (qdd_{k-1} + Z z) - a_k) ||^2 + mu || V_f^T z ||^2
    s.t.   lb <= C (qdd_{k-1} + Z z) <= ub          (every hard constraint)

in the scaled coordinates ``z = V_r S_r^-1 y_r + V_f mu^(-1/2) y_f``, where it becomes a
least-distance problem ``min 1/2 ||y - y0||^2`` with an identity Hessian: every backend
sees a perfectly conditioned QP, however rank-deficient the level is.  ``y0`` is the
level's unconstrained minimum-norm least-squares solution, so with no inequality
active the result is exactly the closed-form law (Eq. 15).  ``V_f`` spans the
directions the level leaves free for the levels below; ``mu = null_weight *
sigma_max^2`` (default 1e-6) only breaks the tie among them; under active inequalities
the free directions are re-centred where the last solve put them (proximal-point
steps) until the level's rows stop moving, so the tie-breaker does not bias the level.
Each backend answer is polished on its active set into an exact KKT point when it can
be (see :func:`wbqp.certify._polish`).  Lower levels may exceed a bound that the levels above hold
exactly by ``_WIDEN`` = 1e-9 (relative): the room the backends need to see a sliver as
feasible.  What the
stack leaves free at the end goes to a final minimum-norm level (``min ||qdd||^2``).
Torque follows from the equation of motion: ``tau_a = M qdd + eta - tau_ext``.

Per tick, the cascade is first solved without inequalities in a compiled kernel
(:func:`wbqp._kernels.lexicographic_ls`, the same rank rule); if that solution leaves every
hard constraint with room (relative slack above 1e-7), it is the constrained optimum too
and no QP runs.  Otherwise the QPs above are solved on a working set of rows (those whose
slack is below 1e-3 at the unconstrained solution), grown until every row holds.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any, cast

import numpy as np
from scipy.linalg.lapack import dpotrf

from . import active_set
from ._kernels import (
    clip_torque,
    level_null_bases,
    lexicographic_ls,
    lexicographic_ls_basis,
)
from ._linalg import (
    RANK_RTOL,
    check_damping,
    cutoff,
    damped_gain,
    fro,
    relative_violation,
    sqrtm_spd,
)
from ._params import number_param
from ._tick import FusedTick, WholeBodyTick, supported
from .certify import _exact_level, _inside, _nnls, _polish, _vertex
from .constraints.base import Constraint
from .constraints.torque import TorqueLimits
from .contacts.base import RigidContact
from .controllers import Controller, Wrenches
from .errors import (
    InfeasibleError,
    InvalidStackError,
    InvalidStateError,
    InvalidTaskError,
    SolverError,
)
from .infeasibility import least_violation
from .problem import NO_BOUND, Hierarchy
from .reports import CascadeReport, LevelReport, _sigma_ratios
from .robot import Robot
from .solvers import available_solvers, make_solver
from .solvers.base import INFEASIBLE, QPSolver
from .solvers.proxqp import ProxQPSolver
from .stack import Stack
from .tasks.joint import JointImpedance
from .tasks.wholebody import ContactForces

_ACTIVE_TOL = 1e-7
_VIOLATION_TOL = 1e-6
#: How far (relative to ``1 + ||qdd||``) the end of the cascade may be moved onto the hard
#: rows when the levels' backends left it just outside them.
_RESTORE_RTOL = 1e-4
#: The contact level's rows must hold to this (relative to 1 + its largest right-hand side).
_CONTACT_TOL = 1e-6
_EXACT_TRIES = 3
#: Rows whose relative slack at the unconstrained solution is below this enter the QPs.
_SCREEN = 1e-3
_SCREEN_ROUNDS = 8
_WIDEN = 1e-9
#: At most this many working sets in the whole body's active set (then the QPs): from last
#: tick's active rows, and from only the rows violated now (a cold start, which rarely
#: converges in a few changes).
_AS_ITERATIONS = 10
_AS_COLD_ITERATIONS = 4
#: A row whose bound lies this close to y = 0 (unit-sized level problem) passes through it.
_HELD = 1e-8


def _violation(Cq: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> np.ndarray:
    """Relative violation of each row (negative: the slack); a missing side is a huge bound."""
    return relative_violation(Cq, lb, ub)


def _factor_flag(
    W: np.ndarray, cache: dict[int, tuple[np.ndarray, np.ndarray, bool]] | None = None
) -> tuple[np.ndarray, bool]:
    """``(L, is_identity)``.  With a ``cache``, the factor of the same weight array as last time
    (a task's fixed ``W``; task parameters are read-only) is reused."""
    if cache is not None:
        hit = cache.get(id(W))
        if hit is not None and hit[0] is W:
            return hit[1], hit[2]
    n = W.shape[0]
    identity = bool(np.array_equal(W, np.eye(n)))
    if identity:
        L = W
    else:
        # LAPACK directly: numpy's cholesky costs ~10x more on these small matrices.
        L, info = dpotrf(W, lower=1, clean=1)
        if info != 0:
            L = sqrtm_spd(W)
    if cache is not None:
        if len(cache) > 64:
            cache.clear()
        cache[id(W)] = (W, L, identity)  # holding W keeps its id from being reused
    return L, identity


class CascadeQP(Controller):
    """Strict-priority cascade of QPs over the stack's levels, under hard constraints.

    Args:
        robot: the robot.
        stack: the priority levels.
        constraints: hard constraints (``TorqueLimits``, ``JointPositionLimits``, ...),
            applied at every level.
        solver: ``"proxqp"`` (default), ``"osqp"``, ``"daqp"`` or any installed qpsolvers name.
        null_weight: relative weight ``mu / sigma_max^2`` of the directions a level leaves
            free (a tie-breaker; see the module docstring).
        rank_rtol: relative singular-value threshold for ranks and null spaces.
        solver_settings: passed to the backend (``eps_abs``, ``max_iter``).
        compiled: compute the task rows, the unconstrained cascade and the constraint check
            in the fused kernel (:mod:`wbqp._tick`) when every task and constraint type has
            one (the shipped ones do); ``False`` runs the general numpy path, the reference.
        active_set: on the compiled path, when a limit binds, try the compiled active-set
            answer first (the last tick's active rows at their bounds, corrected by primal
            and dual checks) and use it only when every level's KKT conditions certify it;
            otherwise, or with ``False``, the levels are solved as QPs by ``solver``.
        on_infeasible: what a tick does when the hard constraints cannot all be met (or an
            answer ends outside them): ``"raise"`` (default) an ``InfeasibleError`` /
            ``SolverError``; ``"relax"`` lets the fewest rows give way (the joint position,
            velocity and acceleration rows first, the torque rows only if those cannot make
            room), solves under the relaxed bounds and says so in ``last.relaxed``;
            ``"hold"`` returns the last valid torque for up to ``hold_ticks`` ticks in a row
            (``last.held``), then raises.
        hold_ticks: see ``on_infeasible="hold"``.
        time_limit_s: a wall-time budget per tick for the QP levels (each backend call is
            also capped by its iteration limit, ``solver_settings["max_iter"]``).  When it is
            spent, a level below the first keeps the levels above's solution (reported as
            ``"unsolved (time limit)"``, ``last.degraded``); at level 1 a ``SolverError`` with
            status ``"time limit"`` is raised.  The compiled paths are not interrupted.
        damping: ``(eps, lam)``: near a singularity, each level's step along a singular value
            ``s`` of its rows (in the null space of the levels above) below ``eps`` times the
            largest is damped, ``1/s -> s / (s^2 + l^2)`` with ``l`` growing to ``lam`` times
            the largest as ``s -> 0`` (as in :class:`ClosedForm`); the null spaces handed to
            lower levels stay exact.  Away from singularities the torque is unchanged.  Under
            active limits the levels' QPs aim at the damped solution; the compiled active-set
            path is not used.  ``None`` (default): no damping.
        regularization: ``mu`` in ``(0, 1]``: on a tick where a hard row binds, each task
            level (not the contact level) also pays ``(mu s_max)^2 ||x - x_u||^2`` on the
            moves the levels above leave it, where ``x_u`` is the tick's unconstrained answer
            and ``s_max`` the level's largest singular value there: the exact active set then
            finds that objective's optimum.  It changes nothing when no row binds (the answer
            is then ``x_u``); where binding rows leave a level only directions its rows barely
            see, it keeps the answer from an excursion along them (a strict level would buy a
            tiny residual with a huge acceleration of a light joint: the humanoid pushed
            backwards, its soles' yaw moment at the cone's limit, spun its wrist at 10 rad/s).
            As in damped least squares, a direction whose singular value on the binding face
            is ``s`` is realised by ``s^2 / (s^2 + (mu s_max)^2)``: fully above ``10 mu
            s_max``, damped below.  The price is a level residual above the exact optimum on
            such ticks, the more the farther the constrained optimum lies from ``x_u``.  Needs
            ``active_set=True``.  ``None`` (default): the exact lexicographic optimum.

    After each :meth:`compute`, :attr:`last` holds a :class:`CascadeReport`.
    """

    def __init__(
        self,
        robot: Robot,
        stack: Stack,
        constraints: Sequence[Constraint] = (),
        solver: str = "proxqp",
        *,
        null_weight: float = 1e-6,
        prox_iterations: int = 50,
        rank_rtol: float = RANK_RTOL,
        solver_settings: dict[str, Any] | None = None,
        compiled: bool = True,
        active_set: bool = True,
        on_infeasible: str = "raise",
        hold_ticks: int = 10,
        time_limit_s: float | None = None,
        damping: tuple[float, float] | None = None,
        contacts: Sequence[RigidContact] = (),
        regularization: float | None = None,
    ) -> None:
        # every argument is checked before the stack is bound to the robot
        self.damping = check_damping(damping, InvalidTaskError)
        self.regularization = (
            None
            if regularization is None
            else number_param(regularization, "regularization", low=0.0, high=1.0, low_open=True)
        )
        if self.regularization is not None and not active_set:
            raise InvalidTaskError(
                "regularization needs active_set=True (it is the exact active set's objective "
                "on binding ticks; the QP levels have none)"
            )
        if on_infeasible not in ("raise", "relax", "hold"):
            raise InvalidTaskError(
                f"on_infeasible must be 'raise', 'relax' or 'hold'; got {on_infeasible!r}"
            )
        self.on_infeasible = on_infeasible
        self.hold_ticks = int(number_param(hold_ticks, "hold_ticks", low=1, integer=True))
        self.time_limit_s = (
            None
            if time_limit_s is None
            else number_param(time_limit_s, "time_limit_s (s)", low=0.0, low_open=True)
        )
        self.null_weight = number_param(null_weight, "null_weight", low=0.0, low_open=True)
        self.prox_iterations = int(
            number_param(prox_iterations, "prox_iterations", low=1, integer=True)
        )
        self.rank_rtol = number_param(
            rank_rtol, "rank_rtol", low=0.0, high=1.0, low_open=True, high_open=True
        )
        if solver_settings is not None and not isinstance(solver_settings, dict):
            raise InvalidTaskError(
                f"solver_settings must be a dict or None; got {type(solver_settings).__name__}"
            )
        self.solver_name = solver
        self._solver_settings = dict(solver_settings or {})
        if not isinstance(stack, Stack):
            raise InvalidStackError(f"expected a wbqp.Stack; got {type(stack).__name__}")
        self._solvers: list[QPSolver] = [
            make_solver(solver, **self._solver_settings) for _ in range(len(stack) + 1)
        ]
        constraints = _bound_list(constraints, Constraint, "constraints", "constraint", robot)
        contacts = _contact_list(contacts, robot)
        super().__init__(robot, stack)
        self.contacts = contacts
        self._setup_contacts(contacts)
        self.active_set = bool(active_set)
        self.constraints = constraints
        self._clipped = 0.0
        self._clip_tau: np.ndarray | None = None
        self._deadline: float | None = None
        self._held = 0
        self._last_valid: np.ndarray | None = None
        self._daqp_solvers: list[QPSolver] = []
        self._rows: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None
        nx = self._nx
        self._eye = np.eye(nx)
        self._zeros = np.zeros(nx)
        dims = [sum(t.dim for t in level.tasks) for level in stack]
        # levels whose rows are J = I (one joint-space task): with W = I no SVD is needed
        self._joint_level = [
            len(level.tasks) == 1 and isinstance(level.tasks[0], JointImpedance) and nx == robot.nv
            for level in stack
        ]
        if self._contact_level:
            dims = [self._contact_dim, *dims]
            self._joint_level = [False, *self._joint_level]
        self._breaks = np.concatenate([[0], np.cumsum(dims)]).astype(np.int64)
        m_total, m_max, nv = int(self._breaks[-1]), max(dims), nx
        self._B = np.zeros((m_total, nv))
        self._c = np.zeros(m_total)
        self._ws = {
            "x": np.zeros(nv),
            "P": np.zeros((nv, nv)),
            "A": np.zeros((m_max, nv)),
            "Wt": np.zeros((nv, m_max)),
            "V": np.zeros((m_max, m_max)),
            "s": np.zeros(m_max),
            "rank": np.zeros(len(dims), dtype=np.int64),
            "freedom": np.zeros(len(dims), dtype=np.int64),
            "identity": np.zeros(len(dims), dtype=np.int64),
        }
        self._factors: dict[int, tuple[np.ndarray, np.ndarray, bool]] = {}
        self._nothing = np.zeros(0)
        self._no_ps = np.zeros((1, 1, 1))
        self._last: CascadeReport | None = None
        self._sigma_pending: tuple[np.ndarray, np.ndarray, list[LevelReport]] | None = None
        self._last_fused = False
        self._path = "numpy"  # (CascadeReport.path of the last tick)
        self._fused = (
            FusedTick(robot, stack, constraints, self.state)
            if compiled and not self._contact_level and supported(stack, constraints, robot)
            else None
        )
        if self._fused is not None:
            self.state.M, self.state.eta = self._fused.M, self._fused.eta
        self._wb = (
            WholeBodyTick(
                robot,
                stack,
                constraints,
                self.state,
                contacts,  # type: ignore[arg-type]
                (self._B, self._c, self._breaks, self._Jc),
                self._inv_mass,
            )
            if compiled and self._contact_level and supported(stack, constraints, robot, contacts)
            else None
        )
        self._last_wb = False
        # the last certified working set: (number of rows, {row: side})
        self._wb_S: tuple[Any, dict[int, int]] = (None, {})
        self._zbuf: np.ndarray | None = None  # the active set's null-space bases
        # the exact active set's last answer and the rows' layout it was found for
        self._as_start: np.ndarray | None = None
        self._as_layout: tuple[bool, ...] | None = None
        if self._wb is not None:
            self.state.M, self.state.eta = self._wb.M, self._wb.eta

    def _inequalities(
        self, tau_ext: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]:
        nv = self.robot.nv
        if self._contact_level:
            C, lb, ub, labels = self._contact_inequalities(tau_ext)
        elif not self.constraints:
            return np.zeros((0, nv)), np.zeros(0), np.zeros(0), []
        else:
            parts = [c.inequalities(self.state, tau_ext) for c in self.constraints]
            C = np.vstack([p.C for p in parts])
            lb = np.concatenate([p.lb for p in parts])
            ub = np.concatenate([p.ub for p in parts])
            labels = [lab for p in parts for lab in p.labels]
        keep = np.isfinite(lb) | np.isfinite(ub)
        if not keep.all():
            C, lb, ub = C[keep], lb[keep], ub[keep]
            labels = [lab for lab, k in zip(labels, keep, strict=True) if k]
        # A missing side becomes a huge finite bound, so relative slacks stay numbers.
        np.clip(lb, -NO_BOUND, NO_BOUND, out=lb)
        np.clip(ub, -NO_BOUND, NO_BOUND, out=ub)
        return C, lb, ub, labels

    @property
    def last(self) -> CascadeReport | None:
        """The report of the last tick (built on first access after a tick)."""
        pending = self._sigma_pending
        if pending is not None:
            self._sigma_pending = None
            _sigma_ratios(pending[0], pending[1], self.rank_rtol, pending[2])
        if self._last is None and self._last_wb:
            self._last = self._wb_report()
            self._split_forces()
        if self._last is None and self._last_fused:
            f = self._fused
            if f is None:  # (set together with _last_fused; never None here)
                return None
            reports = self._kernel_reports(f.rank, f.freedom, f.res, int(f.out[2]))
            active: list[str] = []
            if self._last_active:
                cx, lb, ub = f.hard_rows()
                active = self._active(cx, lb, ub, f.labels)
                status = (
                    f"compiled active set, certified ({f.active_set_solves} solves, "
                    f"{len(active)} rows)"
                )
                worst = self._fused_violation(f)
            else:
                status = (
                    "unconstrained optimum meets every constraint"
                    if self.constraints
                    else "unconstrained (compiled kernel)"
                )
                worst = -float(f.out[0]) if self.constraints else -np.inf
            for rep in reports:
                rep.backend_status = status
                rep.active = list(active)
            _sigma_ratios(f.Bw, f.breaks, self.rank_rtol, reports)
            self._last = CascadeReport(reports, f.qdd.copy(), f.tau.copy(), active, worst)
        if self._clip_tau is not None and self._last is not None:
            self._last.tau, self._last.clipped = self._clip_tau, self._clipped
            self._clip_tau = None
        if self._last is not None and not self._last.path:
            self._last.path = self._path
        return self._last

    def problem(self) -> Hierarchy:
        """The problem of the last tick, as this cascade posed it (copies): the levels'
        weighted rows and the hard rows over ``x = (qdd, f)`` (see :class:`wbqp.Hierarchy`).
        Solved lexicographically it gives ``last.x`` (``last.qdd`` without contacts).

        Raises:
            InvalidStateError: no tick has been computed yet.
        """
        tau_ext = self.tau_ext
        if self._rows is not None:
            B, c, breaks, tau_ext = self._rows
        elif self._last_wb:
            B, c, breaks = self._B, self._c, self._breaks
            for i, contact in enumerate(self.contacts):  # (the fused tick leaves them)
                self._contact_rows[i] = contact.rows(self.state) if contact.active else None
        elif self._last_fused and self._fused is not None:
            f = self._fused
            B, c, breaks = f.Bw, f.cw, f.breaks
        else:
            raise InvalidStateError("problem(): no tick has been computed yet (call compute first)")
        C, lb, ub, labels = self._inequalities(tau_ext)
        return Hierarchy(
            B=np.array(B, dtype=float),
            c=np.array(c, dtype=float),
            breaks=np.array(breaks, dtype=np.int64),
            level_names=tuple(self._names),
            C=np.array(C, dtype=float),
            lb=np.array(lb, dtype=float),
            ub=np.array(ub, dtype=float),
            labels=tuple(labels),
            nv=self.robot.nv,
        )

    @staticmethod
    def _fused_violation(f: FusedTick) -> float:
        cx, lb, ub = f.hard_rows()
        return float(_violation(cx, lb, ub).max(initial=-np.inf))

    def compute(self, q: Any, v: Any, wrenches: Wrenches | None = None) -> np.ndarray:
        """Actuator torques ``tau_a`` (nv,) from the cascade; see the class docstring.

        Raises:
            InfeasibleError: the hard constraints cannot all be met (names the rows), unless
                ``on_infeasible`` says otherwise.
            SolverError: a backend did not converge, or returned a solution that
                violates a hard constraint (``on_infeasible`` applies to the latter too).
            InvalidStateError: bad ``q``, ``v`` or ``wrenches``.
        """
        if self.contacts and wrenches:
            frames = {c.frame for c in self.contacts}
            bad = sorted(frames & {str(k) for k in wrenches}) if isinstance(wrenches, dict) else []
            if bad:
                raise InvalidStateError(
                    f"wrenches at contact frames {bad}: a contact's force is a decision variable "
                    "of the cascade, not a measured load; give loads at other frames only"
                )
        self._clipped, self._clip_tau = 0.0, None
        try:
            tau = self._compute(q, v, wrenches)
        except (InfeasibleError, SolverError) as exc:
            if self.on_infeasible == "raise" or self._rows is None:
                raise
            if isinstance(exc, SolverError) and exc.status != "constraint violated":
                if self.on_infeasible == "relax":
                    raise  # a backend failure is not an infeasibility: nothing to relax
            if self.on_infeasible == "hold":
                return self._hold(exc)
            tau = self._relax(exc)
            self._exact_torque(tau, self._last.relaxed if self._last is not None else None)
            if self._contact_level:
                self._split_forces()
            return tau
        if not (self._last_wb or (self._last_fused and not self._last_active)):
            # (the fused shortcuts return only torques with room inside every row)
            self._exact_torque(tau)
        self._held = 0
        self._last_valid = tau.copy()
        if self._contact_level:
            self._split_forces()
        return tau

    def _exact_torque(self, tau: np.ndarray, relaxed: dict[str, float] | None = None) -> None:
        """Put ``tau`` exactly inside its torque limits (in place), and remember the change for
        ``last.clipped``.

        Every hard row has been checked already (to 1e-6 relative to the row's own bound,
        ``tau_max - eta + tau_ext``): what is left outside is the solvers' tolerance, however
        it reads in N m, and it is clipped whatever its size.  After
        ``on_infeasible="relax"`` the torque rows named in ``relaxed`` (which were let give
        way, by the amount reported there) keep their excess; every other one is clipped."""
        names = self.robot.dof_names
        for con in self.constraints:  # (the list a caller may have changed since)
            if not isinstance(con, TorqueLimits):
                continue
            lo, hi = con.tau_min, con.tau_max
            if relaxed:
                gave = np.array([f"TorqueLimits[{names[d]}]" in relaxed for d in con.dofs])
                if gave.any():
                    lo, hi = np.where(gave, -np.inf, lo), np.where(gave, np.inf, hi)
            change = clip_torque(tau, con.dofs, lo, hi, np.inf)
            if change > self._clipped:
                self._clipped = change
        if self._clipped:
            last = self._last
            if last is not None:
                last.tau, last.clipped = tau.copy(), self._clipped
            else:  # (a lazily built report: `last` takes this torque)
                self._clip_tau = tau.copy()

    def _split_forces(self) -> None:
        """With contacts: ``last.qdd`` is ``qdd``, ``last.x`` the whole decision vector,
        ``last.forces`` each contact's force; the normal forces are kept for the ramps."""
        last = self._last
        if last is None or last.x is not None:
            return
        x, nv = last.qdd, self.robot.nv
        last.x, last.qdd = x, x[:nv].copy()
        for i, contact in enumerate(self.contacts):
            f = x[self._slices[i]].copy()
            last.forces[contact.name] = f
            self._normal[i] = contact.normal_force(f, self.state) if contact.active else 0.0

    def _hold(self, exc: Exception) -> np.ndarray:
        """``on_infeasible="hold"``: the last valid torque, for up to ``hold_ticks`` ticks."""
        if self._last_valid is None or self._held >= self.hold_ticks:
            raise exc
        self._held += 1
        nv = self.robot.nv
        report = CascadeReport([], np.full(nv, np.nan), self._last_valid.copy(), [], np.nan)
        report.held, report.error = self._held, f"{type(exc).__name__}: {exc}"
        self._last, self._last_fused = report, False
        self._path = "held"
        return self._last_valid.copy()

    def _relax(self, exc: Exception) -> np.ndarray:
        """``on_infeasible="relax"``: let the fewest rows give way, in a fixed order.

        The least violation is sought first with the torque rows held (the joint position,
        velocity and acceleration rows give way: they are predictive, conservative bounds);
        only if that cannot make room do the torque rows give way too.  The cascade then
        runs under the relaxed bounds; ``last.relaxed`` says which rows moved, by how much.
        """
        B, c, breaks, tau_ext = self._rows  # type: ignore[misc]
        C, lb, ub, labels = self._inequalities(tau_ext)
        # hard: the torque rows and the contacts' force rows (friction, unilateral: physics)
        physical = ("TorqueLimits[", *(f"{c.name}: " for c in self.contacts))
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
        qdd, reports = self._relaxed_cascade(B, c, breaks, C, lb2, ub2, labels, exc)
        viol = _violation(C @ qdd, lb2, ub2)
        if viol.max(initial=-np.inf) > _VIOLATION_TOL:
            raise exc
        tau = self._torque(qdd, tau_ext)
        if not np.all(np.isfinite(tau)):
            raise exc
        if self._contact_level:
            try:
                self._check_contact_level(qdd, B, c, labels)
            except InfeasibleError:
                raise exc from None
        report = CascadeReport(
            reports,
            qdd,
            tau.copy(),
            self._active(C @ qdd, lb2, ub2, labels),
            float(_violation(C @ qdd, lb, ub).max(initial=-np.inf)),
        )
        report.relaxed = {labels[i]: float(room[i]) for i in np.flatnonzero(gives)}
        report.error = f"{type(exc).__name__}: {exc}"
        self._last, self._last_fused = report, False
        self._path = "relaxed"
        self._held = 0
        return tau

    def _relaxed_cascade(
        self,
        B: np.ndarray,
        c: np.ndarray,
        breaks: np.ndarray,
        C: np.ndarray,
        lb: np.ndarray,
        ub: np.ndarray,
        labels: list[str],
        exc: Exception,
    ) -> tuple[np.ndarray, list[LevelReport]]:
        """The cascade under relaxed bounds.  Their feasible set is thin by construction (the
        least violation plus a margin), where iterative backends can stall: if the chosen
        backend fails, DAQP (an exact active-set method) gets a try when installed."""
        try:
            return self._cascade(B, c, breaks, C, lb, ub, labels)
        except (InfeasibleError, SolverError):
            if self.solver_name == "daqp" or "daqp" not in available_solvers():
                raise exc from None
        own = self._solvers
        if not self._daqp_solvers:
            self._daqp_solvers = [make_solver("daqp") for _ in range(len(self._names) + 1)]
        self._solvers = self._daqp_solvers
        try:
            return self._cascade(B, c, breaks, C, lb, ub, labels)
        except (InfeasibleError, SolverError):
            raise exc from None
        finally:
            self._solvers = own

    def _compute(self, q: Any, v: Any, wrenches: Wrenches | None) -> np.ndarray:
        self._rows = None
        self._sigma_pending = None
        limit = self.time_limit_s
        self._deadline = None if limit is None else time.perf_counter() + limit
        self._last, self._last_fused, self._last_active = None, False, False
        self._last_wb = False
        self._path = "numpy"
        fused, wb = self._fused, self._wb
        if wb is not None and not wrenches:
            # the whole body's fused tick; when a row binds, the QPs below take its rows
            tau_ext = self._fused_begin(wb, q, v, None)
            self._advance_contacts()
            code = wb.wholebody(self.rank_rtol, *(self.damping or (0.0, 0.0)))
            if code:
                self._kernel_failure(code)
            if wb.out[3]:
                wb.warn_outside()
            if not (np.isfinite(wb.tau).all() and np.isfinite(wb.x).all()):
                self._kernel_failure(3)  # (a NaN would slip through the kernel's min, max)
            held = wb.wout[2] <= _CONTACT_TOL * wb.wout[3]
            if held and wb.wout[0] > _ACTIVE_TOL:
                self._last_wb = True
                self._path = "whole-body kernel"
                self._normal[:] = wb.normal  # (the ramps' last normal forces)
                return wb.tau.copy()
            B, c, breaks = self._B, self._c, self._breaks
            self._rows = (B, c, breaks, tau_ext)
            qdd = wb.x.copy()
            reports = self._kernel_reports(wb.rank_all, wb.freedom_all, wb.res_all, int(wb.wout[1]))
            for i, contact in enumerate(self.contacts):
                self._contact_rows[i] = contact.rows(self.state) if contact.active else None
        elif fused is not None:
            tau_ext = self._fused_begin(fused, q, v, wrenches)
            deps, dlam = self.damping or (0.0, 0.0)
            code = fused.cascade(self.rank_rtol, deps, dlam)
            if code:
                self._kernel_failure(code)
            if fused.out[3]:
                fused.warn_outside()
            # The cascade without inequalities is done (compiled, exact).  If its answer meets
            # every hard constraint with room to spare, it is also the constrained
            # lexicographic optimum (each level's unconstrained optimal set then meets the
            # feasible set), and no QP is needed; otherwise the levels are solved as QPs.
            if fused.out[0] > _ACTIVE_TOL:
                self._last_fused = True
                self._path = "compiled kernel"
                return fused.tau.copy()
            # Some row binds: first the compiled active-set answer (warm-started with the last
            # tick's rows), used only when every level's optimality conditions certify it.
            qdd = fused.qdd.copy()  # the unconstrained solution (the active set reuses F_X)
            if (
                self.active_set
                and self.damping is None
                and self.regularization is None
                and fused.active_set(self.rank_rtol, 3 * self.robot.nv + 3) == 1
            ):
                self._last_fused = True
                self._last_active = True
                self._path = "compiled active set"
                return fused.tau.copy()
            B, c, breaks = fused.Bw, fused.cw, fused.breaks
            self._rows = (B, c, breaks, tau_ext)
            reports = self._kernel_reports(fused.rank, fused.freedom, fused.res, int(fused.out[2]))
        else:
            w6, tau_ext = self._begin(q, v, wrenches)
            B, c, breaks = self._weighted_rows(self.level_rows(w6))
            self._rows = (B, c, breaks, tau_ext)
            qdd, reports = self._unconstrained(B, c, breaks)
        C, lb, ub, labels = self._inequalities(tau_ext)
        active: list[str] = []
        viol = self._nothing
        if C.shape[0]:
            slack = -_violation(C @ qdd, lb, ub)
            if np.all(slack > _ACTIVE_TOL):  # no row active: nothing can bind
                if fused is not None:
                    self._path = "compiled kernel" if wb is None else "whole-body kernel"
                for rep in reports:
                    rep.backend_status = "unconstrained optimum meets every constraint"
                viol = -slack
            else:
                found = None
                if (
                    self._wb is not None
                    and self.active_set
                    and self.damping is None
                    and self.regularization is None
                ):
                    found = self._wb_active_set(B, c, breaks, C, lb, ub, qdd, reports)
                    if found is not None:
                        self._path = "whole-body active set"
                if found is None and self.active_set:
                    found = self._exact_active_set(B, c, breaks, C, lb, ub, qdd, labels)
                    if found is not None:
                        self._path = (
                            "exact active set"
                            if self.regularization is None
                            else "regularised active set"
                        )
                if found is not None:
                    qdd, reports = found
                    viol = _violation(C @ qdd, lb, ub)
                    rows_at = self._active(C @ qdd, lb, ub, labels)
                    for rep in reports:  # (every level's answer is the final one)
                        rep.active = list(rows_at)
                else:
                    self._path = "qp"
                    qdd, reports, viol = self._screened(B, c, breaks, C, lb, ub, labels, slack)
                    if self._wb is not None:  # the next tick's active set starts here
                        Cq = C @ qdd
                        at = np.flatnonzero(viol > -_ACTIVE_TOL)
                        self._wb_S = (
                            self._row_layout(),
                            {int(j): 1 if Cq[j] >= 0.5 * (lb[j] + ub[j]) else -1 for j in at},
                        )
                active = self._active(C @ qdd, lb, ub, labels)
        tau = self._torque(qdd, tau_ext)
        max_violation = float(viol.max()) if viol.size else -np.inf
        # (each level's sigma_ratio: computed when `last` is read, from this tick's rows)
        self._sigma_pending = (B, breaks, reports)
        self._last = CascadeReport(reports, qdd, tau.copy(), active, max_violation)
        if max_violation > _VIOLATION_TOL:
            # The levels ended just outside a row (their backends' tolerances, amplified by a
            # badly scaled row): restore feasibility with the smallest change of qdd, or
            # prove there is none (then the constraints are, marginally, infeasible).
            moved = self._restore(C, lb, ub, qdd, labels)
            if moved is not None:
                qdd_r, dist = moved
                viol = _violation(C @ qdd_r, lb, ub)
                for k, rep in enumerate(reports[: len(self._names)]):
                    r0, r1 = breaks[k], breaks[k + 1]
                    rep.residual = fro(B[r0:r1] @ qdd_r - c[r0:r1])
                tau = self._torque(qdd_r, tau_ext)
                report = CascadeReport(
                    reports,
                    qdd_r,
                    tau.copy(),
                    self._active(C @ qdd_r, lb, ub, labels),
                    float(viol.max()),
                    restored=dist,
                )
                self._last = report
                max_violation = report.max_violation
        if max_violation > _VIOLATION_TOL:
            worst = labels[int(np.argmax(viol))]
            raise SolverError(
                f"solver {self.solver_name!r} returned a solution that violates {worst} "
                f"(relative violation {max_violation:.3g}); no torque returned",
                solver=self.solver_name,
                status="constraint violated",
            )
        if not np.all(np.isfinite(tau)):
            raise SolverError("non-finite torque", solver=self.solver_name, status="non-finite")
        if self._contact_level:
            self._check_contact_level(self._last.qdd, B, c, labels)
        return tau

    def _check_contact_level(
        self, x: np.ndarray, B: np.ndarray, c: np.ndarray, labels: list[str]
    ) -> None:
        """The contact level is physics (the floating base's equation of motion, the held
        contacts): a least-squares compromise there is no torque the robot can use.

        Raises:
            InfeasibleError: the level's rows are not met (the hard constraints leave no
                motion that keeps the contacts and the base dynamics).
        """
        r1 = int(self._breaks[1])
        res = B[:r1] @ x - c[:r1]
        scale = 1.0 + float(np.abs(c[:r1]).max(initial=0.0))
        worst = float(np.abs(res).max(initial=0.0))
        if worst > _CONTACT_TOL * scale:
            active = self._last.active if self._last is not None else []
            raise InfeasibleError(
                "the contacts cannot be held under the hard constraints: the contact level "
                f"(base dynamics, contact accelerations) is off by {worst:.3g} (in m/s^2) "
                f"with the rows {', '.join(active[:6]) or 'none'} active; no torque returned",
                level=1,
                conflicts=list(active),
                violation=worst,
            )

    def _weighted_rows(self, level_rows: list) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every level's weighted rows ``L^T J`` and ``L^T a`` (``W = L L^T``), stacked; with
        contacts, the contact level first and the force columns after ``qdd``'s."""
        B, c, breaks = self._B, self._c, self._breaks
        first = 0
        if self._contact_level:
            self._fill_contact_level(B, c)
            first = 1
        nv = self.robot.nv
        for k0, rows in enumerate(level_rows):
            k = k0 + first
            L, identity = _factor_flag(rows.W, self._factors)
            r0, r1 = breaks[k], breaks[k + 1]
            self._ws["identity"][k] = identity and self._joint_level[k]
            force_tasks = self._force_tasks[k0]
            if force_tasks:  # rows on the contact forces: the full-width J of the level
                J = np.zeros((r1 - r0, self._nx))
                J[:, :nv] = rows.J
                for offset, cols in force_tasks:
                    J[offset + np.arange(cols.size), cols] = 1.0
                B[r0:r1] = J if identity else L.T @ J
                c[r0:r1] = rows.a if identity else L.T @ rows.a
            elif self._nf == 0:
                if identity:
                    B[r0:r1] = rows.J
                    c[r0:r1] = rows.a
                else:
                    np.matmul(L.T, rows.J, out=B[r0:r1])
                    np.matmul(L.T, rows.a, out=c[r0:r1])
            else:
                B[r0:r1, :nv] = rows.J if identity else L.T @ rows.J
                c[r0:r1] = rows.a if identity else L.T @ rows.a
        return B, c, breaks

    # --------------------------------------------------------------------- contacts
    def _setup_contacts(self, contacts: list[RigidContact]) -> None:
        """Sizes and columns: ``x = (qdd, f_1, ..., f_k)``; a contact level when the robot
        has a floating base (its equation of motion's unactuated rows) or contacts."""
        robot = self.robot
        nv = robot.nv
        self._slices: list[slice] = []
        col = nv
        for contact in contacts:
            self._slices.append(slice(col, col + contact.dim))
            col += contact.dim
        self._nx = col
        self._nf = col - nv
        self._contact_level = bool(contacts) or robot.floating_base
        self._contact_dim = robot.n_base + self._nf
        self._Jc = np.zeros((self._nf, nv))
        self._ineq_buf: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._contact_rows: list[Any] = [None] * len(contacts)
        self._normal = np.zeros(len(contacts))
        mass = float(sum(inertia.mass for inertia in robot.model.inertias))
        self._weight = mass * float(np.linalg.norm(robot.model.gravity.linear))
        self._inv_mass = 1.0 / mass if mass > 0 else 1.0
        names = [level.name for level in self.stack]
        self._names = (["contacts"] if self._contact_level else []) + names
        by_id = {id(c): s for c, s in zip(contacts, self._slices, strict=True)}
        self._force_tasks: list[list[tuple[int, np.ndarray]]] = []
        for level in self.stack:
            found, offset = [], 0
            for task in level.tasks:
                if isinstance(task, ContactForces):
                    cols: list[int] = []
                    for contact in task.contacts:
                        if id(contact) not in by_id:
                            raise InvalidStackError(
                                f"{task.name!r} regularises contact {contact.name!r}, which is "
                                "not in this controller's contacts"
                            )
                        sl = by_id[id(contact)]
                        cols.extend(range(sl.start, sl.stop))
                    found.append((offset, np.asarray(cols, dtype=np.int64)))
                offset += task.dim
            self._force_tasks.append(found)
        if contacts:
            self.uses_force_feedback = False  # the contact forces are decision variables

    def _fill_contact_level(self, B: np.ndarray, c: np.ndarray) -> None:
        """The contact level's rows: the unactuated rows of the equation of motion
        ``M_b qdd + h_b = J_c,b^T f + tau_ext,b``, then each active contact's
        ``J_c qdd = -dJ_c v - kd J_c v`` (an inactive contact's rows are zero)."""
        state, nv, nb = self.state, self.robot.nv, self.robot.n_base
        Jc = self._Jc
        self._advance_contacts()
        for i, contact in enumerate(self.contacts):
            sl = slice(self._slices[i].start - nv, self._slices[i].stop - nv)
            if contact.active:
                rows = contact.rows(state)
                Jc[sl] = rows.J
                self._contact_rows[i] = rows
            else:
                Jc[sl] = 0.0
                self._contact_rows[i] = None
        if nb:
            # (divided by the robot's mass: m/s^2 like the contact rows, a better-conditioned
            # level; the level is solved exactly, so the scale does not change its answer)
            inv_m = self._inv_mass
            B[:nb, :nv] = inv_m * state.M[:nb]
            B[:nb, nv:] = -inv_m * Jc[:, :nb].T
            c[:nb] = inv_m * (self.tau_ext[:nb] - state.eta[:nb])
        r = nb
        for i, contact in enumerate(self.contacts):
            m = contact.dim
            rows = self._contact_rows[i]
            B[r : r + m] = 0.0
            if rows is None:  # released: its force is zero (not a free variable)
                sl = self._slices[i]
                B[r : r + m, sl] = np.eye(m)
                c[r : r + m] = 0.0
            else:
                B[r : r + m, :nv] = rows.J
                c[r : r + m] = -rows.drift - contact.kd * rows.velocity
            r += m

    def _row_layout(self) -> tuple[bool, ...]:
        """What the hard rows' order depends on between ticks: which contacts are active
        (the constraints' rows are fixed)."""
        return tuple(r is not None for r in self._contact_rows)

    def _advance_contacts(self) -> None:
        """One tick of every contact's force ramp (once per tick, also for a contact that
        two controllers share during a :class:`~wbqp.Switch`)."""
        token = self._ramp_token
        share = self._weight / max(1, sum(c.active for c in self.contacts))
        for i, contact in enumerate(self.contacts):
            if token is None or contact._ramp_token is not token:
                contact._ramp_token = token
                contact.advance(self._normal[i], self._weight, share)

    def _wb_active_set(
        self,
        B: np.ndarray,
        c: np.ndarray,
        breaks: np.ndarray,
        C: np.ndarray,
        lb: np.ndarray,
        ub: np.ndarray,
        x0: np.ndarray,
        reports: list[LevelReport],
    ) -> tuple[np.ndarray, list[LevelReport]] | None:
        """A binding whole-body tick by a certified active set, before the QPs.

        A working set ``S`` of rows, each at one of its bounds (first last tick's rows that
        still bind or are violated, and the rows the unconstrained answer ``x0`` violates),
        is held as a top level of equalities above the contact level and the task levels;
        the null-space-basis kernel solves the cascade under it.  The most violated row
        joins ``S``; then each level ``k`` (and the final minimum-norm level) must satisfy
        its KKT conditions over ``x + null(B_<k)`` under ``S``'s rows as inequalities:
        ``Z_k^T (g_k + C_S^T D lam) = 0`` with ``lam >= 0`` (NNLS; ``D`` the rows' sides,
        ``g_k`` the level's gradient, ``Z_k`` a basis of the levels above's null space).
        Each level's optimal set lies in ``x + null(B_<k)`` (a least-squares level's optimal
        set has one value of ``B_j x``), so this certifies ``x`` as the lexicographic
        optimum; a level without such multipliers drops the row of ``S`` whose least-squares
        multiplier has the wrong sign the most.  Returns ``None`` (the QPs take the tick)
        when no certified answer is found within the iteration cap.
        """
        nx = B.shape[1]
        nlev = len(breaks) - 1
        # the levels above's null spaces (the ranks as the kernel found them)
        wb = cast(WholeBodyTick, self._wb)
        if self._zbuf is None:
            self._zbuf = np.zeros((nlev + 1, nx, nx))
        Zb = self._zbuf
        last_free = level_null_bases(B, breaks, wb.rank_all, Zb)
        free = [*(int(f) for f in wb.freedom_all), last_free]
        Zs = [Zb[k, :, : free[k]] for k in range(nlev + 1)]

        def grad(k: int, x: np.ndarray) -> np.ndarray:  # level k's gradient; then ||x||^2/2
            if k == nlev:
                return x
            Bk = B[breaks[k] : breaks[k + 1]]
            return Bk.T @ (Bk @ x - c[breaks[k] : breaks[k + 1]])

        tol = _ACTIVE_TOL
        viol0 = _violation(C @ x0, lb, ub)
        S: dict[int, int] = {}
        layout, last = self._wb_S
        if layout == self._row_layout():  # (the same rows: no contact made or broken)
            for j, side in last.items():
                if viol0[j] > -_SCREEN:
                    S[j] = side
        cap = _AS_ITERATIONS if S else _AS_COLD_ITERATIONS
        for j in np.flatnonzero(viol0 > tol).tolist():
            if j not in S:
                S[j] = 1 if (C[j] @ x0) > ub[j] else -1
        x = x0
        solves = 0
        seen: set[frozenset[tuple[int, int]]] = set()
        for _ in range(cap):
            key = frozenset(S.items())
            if key in seen:
                return None  # the working set cycles: the QPs take the tick
            seen.add(key)
            idx = np.fromiter(S.keys(), dtype=np.int64, count=len(S))
            sides = np.fromiter(S.values(), dtype=np.float64, count=len(S))
            CS = C[idx]
            bS = np.where(sides > 0, ub[idx], lb[idx])
            BB = np.vstack([CS, B])
            cc = np.concatenate([bS, c])
            bb = np.concatenate([[0], breaks + len(idx)]).astype(np.int64)
            xx = np.zeros(nx)
            rk = np.zeros(nlev + 1, dtype=np.int64)
            fr = np.zeros(nlev + 1, dtype=np.int64)
            lexicographic_ls_basis(BB, cc, bb, self.rank_rtol, xx, rk, fr, 0.0, 0.0, 0)
            solves += 1
            x = xx
            if len(idx) and np.any(np.abs(CS @ x - bS) > _WIDEN * (1.0 + np.abs(bS))):
                return None  # the working set's rows cannot all be held at once
            v = _violation(C @ x, lb, ub)
            over = np.flatnonzero(v > _WIDEN)
            if over.size:  # every violated row joins (at the bound it passes)
                Cx = C @ x
                for j in over.tolist():
                    if j in S:
                        return None
                    S[j] = 1 if Cx[j] > ub[j] else -1
                continue
            # dual feasibility, level by level (the contact level, the tasks, minimum norm);
            # a row with a positive multiplier at a level is met by every optimum of that
            # level: below it, the row is an equality (a multiplier of either sign)
            # (every test is scale-free: a level's optimum does not depend on its weight's
            # size, nor a row's on its units: unit outward normals, and each level's
            # gradient against the size of its terms, ||B_k|| (||B_k x|| + ||c_k||))
            drop = -1
            norms = np.linalg.norm(CS, axis=1)
            G = (CS * (sides / np.maximum(norms, 1e-300))[:, None]).T  # (nx x |S|)
            equal = np.zeros(len(idx), dtype=bool)
            for k in range(nlev + 1):
                Z = Zs[k]
                if Z.shape[1] == 0 or not len(idx):
                    continue
                g = Z.T @ grad(k, x)
                A = Z.T @ G
                if k < nlev:
                    Bk, ck = B[breaks[k] : breaks[k + 1]], c[breaks[k] : breaks[k + 1]]
                    size = fro(Bk) * (fro(Bk @ x) + fro(ck))
                else:  # the minimum-norm level, 1/2 ||x||^2
                    size = fro(x)
                scale = max(size, 1e-300)
                if float(np.linalg.norm(g)) <= 1e-10 * scale:
                    continue
                sol = _nnls(np.hstack([A, -A[:, equal]]), -g)  # (equalities: lam+ - lam-)
                lam = None
                if sol is not None:
                    lam = sol[: len(idx)].copy()
                    lam[equal] -= sol[len(idx) :]
                if lam is not None and np.linalg.norm(A @ lam + g) <= 1e-8 * scale:
                    equal |= lam > 1e-9 * max(1.0, float(np.abs(lam).max()))
                    continue
                w = np.linalg.lstsq(A, -g, rcond=None)[0]
                w[equal] = np.inf  # (equalities may take either sign)
                drop = int(np.argmin(w))
                if w[drop] >= 0.0:
                    return None  # no sign to fix: not certifiable here
                break
            if drop >= 0:
                del S[int(idx[drop])]
                continue
            self._wb_S = (self._row_layout(), S)
            status = f"active set, certified ({solves} solves, {len(idx)} rows held)"
            for k, rep in enumerate(reports):  # (the kernel's levels: ranks and freedoms)
                r0, r1 = (breaks[k], breaks[k + 1]) if k < nlev else (0, 0)
                rep.residual = fro(B[r0:r1] @ x - c[r0:r1]) if k < nlev else fro(x)
                rep.backend_status = status
            return x.copy(), reports
        return None

    def _exact_active_set(
        self,
        B: np.ndarray,
        c: np.ndarray,
        breaks: np.ndarray,
        C: np.ndarray,
        lb: np.ndarray,
        ub: np.ndarray,
        x_u: np.ndarray,
        labels: list[str],
    ) -> tuple[np.ndarray, list[LevelReport]] | None:
        """A binding tick by the exact hierarchical active set (:mod:`wbqp.active_set`).

        Its feasible start is sought from the last tick's answer when the rows' layout is the
        same (fewer working-set changes; the answer does not depend on the start), else from
        the unconstrained solution ``x_u``.  Returns ``None`` (the QPs take the tick) when a
        level did not converge.

        Raises:
            InfeasibleError: the hard rows have no common point (names the rows that must
                give way).
        """
        layout = self._row_layout()
        start = self._as_start if self._as_layout == layout else None
        try:
            result = active_set.solve(
                B,
                c,
                breaks,
                C,
                lb,
                ub,
                x_u if start is None else start,
                self.rank_rtol,
                damping=self.damping,
                first_damped=1 if self._contact_level else 0,
                regularization=self.regularization,
                x_ref=x_u,
            )
        except active_set.Infeasible:
            # (found before the first level is solved: it is the first level's problem)
            self._raise_infeasible(C, lb, ub, labels, 1, self._names[0])
            raise  # (not reached: _raise_infeasible raises)
        if result.failed_level is not None:
            return None
        x = result.x
        for i, rows in enumerate(self._contact_rows):  # a released contact's force is zero
            if rows is None:
                x[self._slices[i]] = 0.0
        self._as_start, self._as_layout = x.copy(), layout
        Cx = C @ x
        rows_at = self._active(Cx, lb, ub, labels)
        if self._wb is not None:  # the whole body's active set starts here next tick
            at = np.flatnonzero(_violation(Cx, lb, ub) > -_ACTIVE_TOL)
            self._wb_S = (layout, {int(j): 1 if Cx[j] >= 0.5 * (lb[j] + ub[j]) else -1 for j in at})
        changes = sum(r.changes for r in result.levels)
        kind = "exact active set" if self.regularization is None else "regularised active set"
        status = f"{kind} ({changes} working-set changes)"
        reports: list[LevelReport] = []
        nlev = len(breaks) - 1
        for k, name in enumerate(self._names):
            lev = result.levels[k]
            r0, r1 = breaks[k], breaks[k + 1]
            reports.append(
                LevelReport(
                    level=k + 1,
                    name=name,
                    rows=int(r1 - r0),
                    freedom=lev.freedom,
                    rank=lev.rank,
                    residual=fro(B[r0:r1] @ x - c[r0:r1]),
                    status="solved" if lev.freedom else "no freedom",
                    backend_status=status,
                    iterations=lev.changes,
                    time_s=result.time_s if k == 0 else 0.0,
                    active=list(rows_at),
                )
            )
        last = result.levels[nlev]
        if last.freedom:
            reports.append(
                LevelReport(
                    nlev + 1,
                    "minimum norm",
                    self._nx,
                    last.freedom,
                    last.freedom,
                    fro(x),
                    "solved",
                    status,
                    iterations=last.changes,
                    active=list(rows_at),
                )
            )
        return x.copy(), reports

    def _wb_report(self) -> CascadeReport:
        """The report of a tick the whole body's fused kernel finished (built when read)."""
        wb = cast(WholeBodyTick, self._wb)
        reports = self._kernel_reports(wb.rank_all, wb.freedom_all, wb.res_all, int(wb.wout[1]))
        status = (
            "unconstrained optimum meets every constraint"
            if np.isfinite(wb.wout[0])  # (some hard row exists)
            else "unconstrained (compiled kernel)"
        )
        for rep in reports:
            rep.backend_status = status
        _sigma_ratios(self._B, self._breaks, self.rank_rtol, reports)
        return CascadeReport(reports, wb.x.copy(), wb.tau.copy(), [], -float(wb.wout[0]))

    def _contact_inequalities(
        self, tau_ext: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]:
        """The constraints' rows widened to ``x`` (torque rows gain ``-J_c^T f``), then each
        active contact's force rows (friction, normal force)."""
        nv, nx = self.robot.nv, self._nx
        parts = [con.inequalities(self.state, tau_ext) for con in self.constraints]
        active = [(i, r) for i, r in enumerate(self._contact_rows) if r is not None]
        m = sum(p.C.shape[0] for p in parts) + sum(r.F.shape[0] for _, r in active)
        buf = self._ineq_buf
        if buf is None or buf[0].shape[0] != m:  # (sizes change only when a contact does)
            buf = self._ineq_buf = (np.zeros((m, nx)), np.empty(m), np.empty(m))
        C, lb, ub = buf
        labels: list[str] = []
        r0 = 0
        for p in parts:
            r1 = r0 + p.C.shape[0]
            C[r0:r1, :nv] = p.C
            if p.torque_dofs is not None and self._nf:
                C[r0:r1, nv:] = -self._Jc[:, p.torque_dofs].T
            else:
                C[r0:r1, nv:] = 0.0
            lb[r0:r1], ub[r0:r1] = p.lb, p.ub
            labels.extend(p.labels)
            r0 = r1
        for i, rows in active:
            r1 = r0 + rows.F.shape[0]
            C[r0:r1] = 0.0
            C[r0:r1, self._slices[i]] = rows.F
            lb[r0:r1], ub[r0:r1] = rows.lo, rows.hi
            labels.extend(rows.labels)
            r0 = r1
        # (the buffers themselves: every row is rewritten each tick, and the caller's
        # in-place clipping of the bounds only touches this tick's values)
        return C, lb, ub, labels

    def _torque(self, x: np.ndarray, tau_ext: np.ndarray) -> np.ndarray:
        """``tau_a = M qdd + eta - tau_ext - J_c^T f`` (zero on a floating base's rows, which
        the contact level holds at zero)."""
        state, nv = self.state, self.robot.nv
        tau = state.M @ x[:nv] + state.eta - tau_ext
        if self._nf:
            tau -= self._Jc.T @ x[nv:]
        nb = self.robot.n_base
        if nb:
            tau[:nb] = 0.0
        return tau

    def _screened(
        self,
        B: np.ndarray,
        c: np.ndarray,
        breaks: np.ndarray,
        C: np.ndarray,
        lb: np.ndarray,
        ub: np.ndarray,
        labels: list[str],
        slack: np.ndarray,
    ) -> tuple[np.ndarray, list[LevelReport], np.ndarray]:
        """The constrained cascade on a working set of rows, grown until every row holds.

        The QPs see only the rows that bind or nearly bind at the unconstrained solution
        (``slack`` below ``_SCREEN``), plus any row a later answer violates.  A lexicographic
        optimum of fewer rows that meets all of them is the optimum with all of them (each
        level's optimal value can only rise with more rows, and this point attains the
        lower one), so the result is the same as with every row, with far smaller QPs.
        """
        work = slack < _SCREEN
        spent: list[tuple[float, int]] = []  # each level's time and iterations, every round

        def tally(reports: list[LevelReport]) -> list[LevelReport]:
            """Add the earlier rounds' time and iterations to each level's report."""
            for k, rep in enumerate(reports):
                if k < len(spent):
                    rep.time_s += spent[k][0]
                    rep.iterations += spent[k][1]
                    spent[k] = (rep.time_s, rep.iterations)
                else:
                    spent.append((rep.time_s, rep.iterations))
            return reports

        for _ in range(_SCREEN_ROUNDS):
            idx = np.flatnonzero(work)
            qdd, reports = self._cascade(
                B, c, breaks, C[idx], lb[idx], ub[idx], [labels[i] for i in idx]
            )
            tally(reports)
            viol = _violation(C @ qdd, lb, ub)
            missing = (viol > _WIDEN) & ~work
            if not missing.any():
                return qdd, reports, viol
            work |= missing | (viol > -_SCREEN)
        qdd, reports = self._cascade(B, c, breaks, C, lb, ub, labels)
        return qdd, tally(reports), _violation(C @ qdd, lb, ub)

    def _unconstrained(
        self, B: np.ndarray, c: np.ndarray, breaks: np.ndarray
    ) -> tuple[np.ndarray, list[LevelReport]]:
        """The cascade without inequalities, in the compiled kernel (exact; SVD rank rule)."""
        ws = self._ws
        if self._contact_level:  # many variables (qdd and forces): the null-space basis form
            free = lexicographic_ls_basis(
                B,
                c,
                breaks,
                self.rank_rtol,
                ws["x"],
                ws["rank"],
                ws["freedom"],
                *(self.damping or (0.0, 0.0)),
                1,  # (the contact level is physics: never damped)
            )
            qdd = ws["x"].copy()
            res = B @ qdd - c
            norms = [fro(res[breaks[k] : breaks[k + 1]]) for k in range(len(self._names))]
            return qdd, self._kernel_reports(ws["rank"], ws["freedom"], [*norms, fro(qdd)], free)
        free = lexicographic_ls(
            B,
            c,
            breaks,
            self.rank_rtol,
            ws["x"],
            ws["P"],
            ws["A"],
            ws["Wt"],
            ws["V"],
            ws["s"],
            ws["rank"],
            ws["freedom"],
            ws["identity"],
            self._no_ps,
            False,
            *(self.damping or (0.0, 0.0)),
        )
        qdd = ws["x"].copy()
        res = B @ qdd - c
        norms = [fro(res[breaks[k] : breaks[k + 1]]) for k in range(len(self._names))]
        return qdd, self._kernel_reports(ws["rank"], ws["freedom"], [*norms, fro(qdd)], free)

    def _kernel_reports(
        self, rank: np.ndarray, freedom: np.ndarray, residual: Any, free: int
    ) -> list[LevelReport]:
        """Level reports of the unconstrained cascade (ranks, freedoms, residuals per level;
        ``residual[-1]`` is ``||qdd||``, the final minimum-norm level's)."""
        breaks = self._breaks
        reports = []
        for k, name in enumerate(self._names):
            f = int(freedom[k])
            reports.append(
                LevelReport(
                    level=k + 1,
                    name=name,
                    rows=int(breaks[k + 1] - breaks[k]),
                    freedom=f,
                    rank=int(rank[k]),
                    residual=float(residual[k]),
                    status="solved" if f else "no freedom",
                    backend_status="unconstrained (compiled kernel)",
                )
            )
        if free:
            reports.append(
                LevelReport(
                    len(reports) + 1,
                    "minimum norm",
                    self._nx,
                    int(free),
                    int(free),
                    float(residual[len(self._names)]),
                    "solved",
                    "unconstrained (compiled kernel)",
                )
            )
        return reports

    def _cascade(
        self,
        B: np.ndarray,
        c: np.ndarray,
        breaks: np.ndarray,
        C: np.ndarray,
        lb: np.ndarray,
        ub: np.ndarray,
        labels: list[str],
    ) -> tuple[np.ndarray, list[LevelReport]]:
        """Every level in priority order, then the final minimum-norm level."""
        qdd = np.zeros(self._nx)
        Z = self._eye
        reports: list[LevelReport] = []
        for k, name in enumerate(self._names, start=1):
            r0, r1 = breaks[k - 1], breaks[k]
            qdd, Z, rep = self._solve_level(k, name, B[r0:r1], c[r0:r1], qdd, Z, C, lb, ub, labels)
            reports.append(rep)
        if Z.shape[1]:
            # The final minimum-norm level: min ||qdd||^2 over what the stack leaves free.
            k = len(reports) + 1
            qdd_in = qdd
            qdd, _, rep = self._solve_level(
                k, "minimum norm", self._eye, self._zeros, qdd, Z, C, lb, ub, labels
            )
            if rep.status != "solved":
                # what remains must not keep arbitrary values: its exact least-distance point
                exact = _min_norm_exact(qdd_in, Z, C, lb, ub)
                if exact is not None:
                    qdd = exact
                    rep.status, rep.certified = "solved", True
                    rep.backend_status += "; exact least-distance point (Lawson-Hanson LDP)"
                    rep.residual = fro(qdd)
                    rep.active = self._active(C @ qdd, lb, ub, labels)
            reports.append(rep)
        return qdd, reports

    def _solve_level(
        self,
        k: int,
        name: str,
        A_full: np.ndarray,
        b_full: np.ndarray,
        qdd: np.ndarray,
        Z: np.ndarray,
        C: np.ndarray,
        lb: np.ndarray,
        ub: np.ndarray,
        labels: list[str],
    ) -> tuple[np.ndarray, np.ndarray, LevelReport]:
        """One level: ``min ||A_full qdd - b_full||^2`` over ``qdd + Z z`` under the constraints.

        Returns the new ``qdd``, the null-space basis left for the next level, and the report.
        """
        rows, n_free = A_full.shape[0], Z.shape[1]
        if n_free == 0:
            residual = fro(A_full @ qdd - b_full)
            return qdd, Z, LevelReport(k, name, rows, 0, 0, residual, "no freedom")
        A = A_full @ Z
        b = b_full - A_full @ qdd
        U, s, Vt = np.linalg.svd(A, full_matrices=True)
        tol = cutoff(s[0] if s.size else 0.0, self.rank_rtol, fro(A_full))
        rank = int(np.sum(s > tol))
        V_null = Vt[rank:].T
        # Scaled coordinates z = D y: the level's QP is min 1/2 ||y - y0||^2.
        c_free = 1.0 / np.sqrt(self.null_weight * (s[0] ** 2 if rank else 1.0))
        D = np.hstack([Vt[:rank].T / s[:rank], c_free * V_null])
        y0 = np.concatenate([U[:, :rank].T @ b, np.zeros(n_free - rank)])
        if self.damping is not None and rank and not (k == 1 and self._contact_level):
            # the damped level optimum (as in the unconstrained kernel): the QP aims there
            y0[:rank] *= damped_gain(s[:rank], max(float(s[0]), fro(A_full)), self.damping)
        Cq = C @ qdd
        lo, hi = lb - Cq, ub - Cq
        if k > 1:
            # z = 0 (the level above's solution) must stay feasible, with a sliver of
            # interior: a bound that the previous solve met only to within its
            # tolerance, or holds exactly, is widened to _WIDEN (relative) beyond it.
            slack = _WIDEN * (1.0 + np.abs(Cq))
            lo = np.minimum(lo, -slack)
            hi = np.maximum(hi, slack)
        # Unit rows: the backend's tolerances become distances in y, whatever the scaling.
        Cy = (C @ Z) @ D
        norms = np.linalg.norm(Cy, axis=1)
        # A row with no reach into this level's space (up to round-off, relative to the row
        # and to the largest scale in D) is a constant: check it, then leave it out.
        d_max = max(1.0 / s[rank - 1] if rank else 0.0, c_free if rank < n_free else 0.0)
        dead = norms <= np.maximum(1e-12 * np.linalg.norm(C, axis=1) * d_max, 1e-300)
        if np.any(dead & ((lo > 0) | (hi < 0))):
            self._fail(k, name, "infeasible", "constant row", C, lb, ub, labels)
        norms[dead] = 1.0
        Cy[dead] = 0.0
        lo[dead], hi[dead] = -1.0, 1.0
        # ... and a unit-sized problem (y = sy * y'), so absolute tolerances act relatively.
        sy = max(1.0, float(np.abs(y0).max()))
        Cy /= norms[:, None]
        lo /= norms * sy
        hi /= norms * sy
        y0 /= sy
        # Rows that pass through y = 0 (held by the levels above), judged in this unit-sized
        # problem's distances, where they matter.
        held = (hi <= _HELD) | (lo >= -_HELD) if k > 1 else np.zeros(lo.shape, dtype=bool)
        solver = self._solver(k)
        H = np.eye(n_free)
        iters, t, backend, status = 0, 0.0, "", "solved"
        y: np.ndarray | None = None
        # whether y is proven to be the level's optimum (its KKT conditions hold): the
        # vertex or exact certificate, or a certified QP answer with no free directions (the
        # QP is then the level's own problem) or with no row near a bound (y = y0)
        optimal = False
        if k > 1:
            # When the levels above leave no real room (a sliver around z = 0, common with
            # several torque limits active), the optimum is usually the projection of y0
            # onto the rows held at z = 0: certify that first, without a backend call.
            cand, certified = _vertex(y0, Cy, lo, hi, held)
            if certified and rank < n_free:
                # the vertex holds the tie-breaker's bias on the free directions: remove it
                cand, certified = _exact_level(cand, y0, Cy, lo, hi, rank, held)
            if certified:
                y, backend = cand, "certified at the levels above's solution"
                optimal = True
        w_prev = None
        exact_tries = 0
        for _ in range(self.prox_iterations if y is None else 0):
            if self._deadline is not None and time.perf_counter() > self._deadline:
                # the tick's time budget is spent: keep what is certified so far
                if y is not None:
                    break
                if k == 1:
                    raise SolverError(
                        f"the tick's time limit ({self.time_limit_s:g} s) was reached before "
                        f"level 1 ({name!r}) was solved; no torque returned",
                        solver=self.solver_name,
                        status="time limit",
                        level=1,
                    )
                y = np.zeros(n_free)
                status = "unsolved (time limit): kept the levels above's solution"
                break
            res = solver.solve(H, -y0, Cy, lo, hi)
            iters, t, backend = iters + res.iterations, t + res.time_s, res.backend_status
            cand, Cy_y, certified = _polish(res.x, res.dual, y0, Cy, lo, hi, held)
            usable = certified or _inside(res, Cy_y, lo, hi)
            fallback = self._fallback(k) if not usable else None
            if fallback is not None and fallback is not solver:
                # an iterative backend that stalls on a thin or degenerate level: DAQP, an
                # exact active-set method, gets the same unit problem once
                res = fallback.solve(H, -y0, Cy, lo, hi)
                iters, t = iters + res.iterations, t + res.time_s
                backend = f"{backend}; daqp fallback: {res.backend_status}"
                cand, Cy_y, certified = _polish(res.x, res.dual, y0, Cy, lo, hi, held)
                usable = certified or _inside(res, Cy_y, lo, hi)
                if usable:  # the level's remaining proximal steps go to DAQP too (the
                    solver = fallback  # stalled backend would spend its cap on each)
            if not usable:
                why = res.status if not res.ok else "answer outside the constraints"
                if y is not None:  # an earlier proximal step was solved: keep it
                    break
                if k == 1:
                    self._fail(k, name, why, res.backend_status, C, lb, ub, labels)
                # Below level 1, z = 0 (the levels above's solution) is feasible and exact
                # for them: keep it, and say so in the report.
                y = np.zeros(n_free)
                status = f"unsolved ({why}): kept the levels above's solution"
                break
            y = cand
            optimal = certified and rank == n_free
            if rank < n_free and exact_tries < _EXACT_TRIES:
                exact_tries += 1
                exact, exact_ok = _exact_level(y, y0, Cy, lo, hi, rank, held)
                if exact_ok:  # the unbiased level optimum: no more proximal steps
                    y, backend, optimal = exact, backend + "; exact on its active set", True
                    break
            w = y[:rank]
            near = np.any(Cy_y >= hi - 1e-6) or np.any(Cy_y <= lo + 1e-6)
            optimal = optimal or (certified and not near)
            if not near or (
                w_prev is not None
                and np.linalg.norm(w - w_prev) <= 1e-11 * (1.0 + np.linalg.norm(w))
            ):
                break
            # Proximal-point step: re-centre the free directions where they are now, so
            # their tie-breaking weight does not bias the level's own rows.
            y0[rank:] = y[rank:]
            w_prev = w
        y_final = y if y is not None else np.zeros(n_free)
        z = D @ (sy * y_final)
        qdd = qdd + Z @ z
        report = LevelReport(
            level=k,
            name=name,
            rows=rows,
            freedom=n_free,
            rank=rank,
            residual=fro(A_full @ qdd - b_full),
            status=status,
            backend_status=backend,
            iterations=iters,
            time_s=t,
            active=self._active(C @ qdd, lb, ub, labels),
            certified=optimal and status == "solved",
        )
        if status != "solved":
            # Safe degradation: the level keeps the levels above's solution and hands its own
            # directions on unset, so the levels below and the final minimum-norm level decide
            # them (none is left at the value a tie-breaker or a failed solve gave it).
            return qdd, Z, report
        return qdd, Z @ V_null, report

    def _restore(
        self, C: np.ndarray, lb: np.ndarray, ub: np.ndarray, qdd: np.ndarray, labels: list[str]
    ) -> tuple[np.ndarray, float] | None:
        """The point of ``lb <= C x <= ub`` nearest to ``qdd`` (rows normalised), if it is
        within ``_RESTORE_RTOL * (1 + ||qdd||)``; ``None`` if it is farther.

        Raises:
            InfeasibleError: an exact active-set solve finds no point inside the rows at all
                (marginal infeasibility: the least violation is tiny but not zero).
        """
        # (with contacts the move keeps the contact level's rows: the equation of motion's
        # base rows and the contact accelerations)
        hold = self._B[: self._breaks[1]] if self._contact_level else None
        res, d = _nearest_feasible(C, lb, ub, qdd, hold)
        if res.status == INFEASIBLE and least_violation(C, lb, ub)[0] > 0.0:
            self._raise_infeasible(C, lb, ub, labels, None, "")
        if d is None:
            return None
        dist = float(np.linalg.norm(d))
        if dist > _RESTORE_RTOL * (1.0 + float(np.linalg.norm(qdd))):
            return None
        return qdd + d, dist

    def _raise_infeasible(
        self,
        C: np.ndarray,
        lb: np.ndarray,
        ub: np.ndarray,
        labels: list[str],
        level: int | None,
        name: str,
    ) -> None:
        violation, slack = least_violation(C, lb, ub)
        order = np.argsort(-slack)
        big = [i for i in order if slack[i] > _VIOLATION_TOL]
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

    def _fallback(self, k: int) -> QPSolver | None:
        """Level ``k``'s DAQP fallback (``None`` when DAQP is the backend or not installed)."""
        if self.solver_name == "daqp" or "daqp" not in available_solvers():
            return None
        while len(self._daqp_solvers) < k:
            self._daqp_solvers.append(make_solver("daqp"))
        fallback = self._daqp_solvers[k - 1]
        return None if fallback is self._solvers[k - 1] else fallback

    def _solver(self, k: int) -> QPSolver:
        """The persistent backend of level ``k`` (one more for the final minimum-norm level)."""
        while len(self._solvers) < k:
            self._solvers.append(make_solver(self.solver_name, **self._solver_settings))
        return self._solvers[k - 1]

    @staticmethod
    def _active(Cq: np.ndarray, lb: np.ndarray, ub: np.ndarray, labels: list[str]) -> list[str]:
        if not labels:
            return []
        with np.errstate(invalid="ignore"):
            upper = Cq >= ub - _ACTIVE_TOL * (1.0 + np.abs(ub))
            lower = ~upper & (Cq <= lb + _ACTIVE_TOL * (1.0 + np.abs(lb)))
        out = [f"{labels[i]} upper" for i in np.flatnonzero(upper & np.isfinite(ub))]
        out += [f"{labels[i]} lower" for i in np.flatnonzero(lower & np.isfinite(lb))]
        return out

    def _fail(
        self,
        level: int,
        name: str,
        status: str,
        backend_status: str,
        C: np.ndarray,
        lb: np.ndarray,
        ub: np.ndarray,
        labels: list[str],
    ) -> None:
        """Raise the right error for a failed level: infeasible constraints, or the solver."""
        res, _ = _nearest_feasible(C, lb, ub, np.zeros(C.shape[1]))
        violation, _slack = least_violation(C, lb, ub)
        if (res.status == INFEASIBLE and violation > 0.0) or violation > _VIOLATION_TOL:
            self._raise_infeasible(C, lb, ub, labels, level, name)
        note = (
            f" although the constraints can be met (least violation {violation:.2g})"
            if status == INFEASIBLE
            else ""
        )
        raise SolverError(
            f"solver {self.solver_name!r} did not solve level {level} ({name!r}): status "
            f"{status} ({backend_status}){note}; no torque returned",
            solver=self.solver_name,
            status=status,
            level=level,
        )


def _nearest_feasible(
    C: np.ndarray, lb: np.ndarray, ub: np.ndarray, x: np.ndarray, E: np.ndarray | None = None
) -> tuple[Any, np.ndarray | None]:
    """``d`` minimising ``||d||`` with ``lb <= C (x + d) <= ub`` (rows normalised, aimed a
    little inside the rows that have room) and, with ``E``, ``E d = 0`` (rows the move must
    not change: the contact level's physics), solved by DAQP (an exact active-set method, so
    an ``"infeasible"`` status is a proof) or ProxQP when DAQP is not installed.

    Returns the backend's result and ``d`` (``None`` unless solved and finite).
    """
    norms = np.linalg.norm(C, axis=1)
    norms = np.where(norms > 0.0, norms, 1.0)
    Cn = C / norms[:, None]
    Cx = Cn @ x
    # a missing side (stored as a huge bound) is no bound
    lb = np.where(lb <= -NO_BOUND, -np.inf, lb)
    ub = np.where(ub >= NO_BOUND, np.inf, ub)
    unit = max(1.0, float(np.abs(x).max(initial=0.0)))
    lo, hi = (lb / norms - Cx) / unit, (ub / norms - Cx) / unit
    with np.errstate(invalid="ignore"):
        inset = np.minimum(1e-10 * (1.0 + np.abs(lb / norms) / unit), 0.25 * (hi - lo))
    inset = np.where(np.isfinite(inset), np.maximum(inset, 0.0), 0.0)
    lo = np.where(np.isfinite(lo), lo + inset, -np.inf)
    hi = np.where(np.isfinite(hi), hi - inset, np.inf)
    n = C.shape[1]
    if E is not None and E.shape[0]:
        en = np.linalg.norm(E, axis=1)
        keep = en > 0.0
        Cn = np.vstack([Cn, E[keep] / en[keep, None]])
        zero = np.zeros(int(keep.sum()))
        lo, hi = np.concatenate([lo, zero]), np.concatenate([hi, zero])
    solver = make_solver("daqp", eps_abs=1e-12) if "daqp" in available_solvers() else ProxQPSolver()
    res = solver.solve(np.eye(n), np.zeros(n), Cn, lo, hi)
    if not (res.ok and np.all(np.isfinite(res.x))):
        return res, None
    return res, unit * res.x


def _min_norm_exact(
    x: np.ndarray, Z: np.ndarray, C: np.ndarray, lb: np.ndarray, ub: np.ndarray
) -> np.ndarray | None:
    """The point of ``x + span(Z)`` (``Z`` orthonormal columns) nearest the origin within the
    hard rows, exactly (Lawson & Hanson's LDP, :func:`wbqp.active_set.nearest_feasible`);
    the rows that ``x`` holds get the lower levels' sliver of room (``_WIDEN``).  ``None``
    when there is no such point."""
    CZ, Cx = C @ Z, C @ x
    norms = np.linalg.norm(CZ, axis=1)
    live = norms > 1e-12 * np.maximum(np.linalg.norm(C, axis=1), 1e-300)
    room = _WIDEN * (1.0 + np.abs(Cx))
    lo = np.minimum(lb - Cx, -room)[live] / norms[live]
    hi = np.maximum(ub - Cx, room)[live] / norms[live]
    lo = np.where(lb[live] <= -NO_BOUND, -NO_BOUND, lo)
    hi = np.where(ub[live] >= NO_BOUND, NO_BOUND, hi)
    try:
        z, _ = active_set.nearest_feasible(CZ[live] / norms[live, None], lo, hi, -(Z.T @ x))
    except active_set.Infeasible:
        return None
    return x + Z @ z


def _bound_list(items: Any, kind: type, what: str, noun: str, robot: Any) -> list[Any]:
    """``items`` checked: a list or tuple of ``kind`` objects, each bound to the robot."""
    if isinstance(items, kind) or not isinstance(items, (list, tuple)):
        raise InvalidTaskError(
            f"{what} must be a list or tuple of wbqp {noun} objects (may be empty); "
            f"got {type(items).__name__}"
        )
    out: list[Any] = list(items)
    for item in out:
        if not isinstance(item, kind):
            raise InvalidTaskError(f"{what} must be wbqp {noun} objects; got {type(item).__name__}")
        if isinstance(robot, Robot):
            cast(Any, item).bind(robot)  # (Constraint.bind or RigidContact.bind)
    return out


def _contact_list(contacts: Any, robot: Any) -> list[RigidContact]:
    """``contacts`` checked: a list or tuple of distinct rigid contacts with distinct names,
    on frames of the robot."""
    out = _bound_list(
        contacts, RigidContact, "contacts", "contact (SurfaceContact, PointContact)", robot
    )
    names = [c.name for c in out]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup or len({id(c) for c in out}) != len(out):
        raise InvalidTaskError(f"contacts must be distinct, with distinct names; repeated: {dup}")
    return out
