"""The controller: a tick's path through the cascade's steps, and its options.

:class:`CascadeQP` checks its arguments, chooses the path of each tick (a fused kernel
when every task and constraint type has one, else the general numpy path), and hands
the tick's rows to the step that solves them: see :mod:`wbqp.cascade` for the modules.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import fields
from typing import Any, cast

import numpy as np

from .._fused_tick import FusedTick, WholeBodyTick, supported
from .._kernel_build import kernels_ready
from .._kernels import clip_torque
from .._linalg import RANK_RTOL, fro, relative_violation
from ..constraints.base import Constraint
from ..constraints.torque import TorqueLimits
from ..contacts.base import RigidContact
from ..controller import Controller, Wrenches
from ..errors import (
    InfeasibleError,
    InvalidOptionError,
    InvalidStackError,
    InvalidStateError,
    InvalidTaskError,
    SolverError,
)
from ..problem import Hierarchy
from ..robot_model import Robot
from ..solvers.base import INFEASIBLE
from ..stack import Stack
from .binding import WarmActiveSet
from .infeasibility import least_violation, raise_infeasible
from .lexicographic import MEETS_EVERY_ROW, UNCONSTRAINED, Unconstrained, kernel_reports
from .policies import TickRows, held_report, relax
from .qp_levels import QPLevels, nearest_feasible
from .reports import CascadeReport, LevelReport, _sigma_ratios, active_rows
from .rows import Inequalities, ProblemRows
from .settings import CascadeSettings
from .tolerances import ACTIVE_TOL, CONTACT_TOL, RESTORE_RTOL, VIOLATION_TOL


def _setting(name: str, doc: str) -> Any:
    """An attribute of the controller that reads ``settings.<name>`` and writes it, checked
    as at construction (the backend, made at construction, cannot change).

    Raises (on assignment):
        InvalidOptionError: the value is out of its range, or the option is the backend's.
    """

    def get(self: CascadeQP) -> Any:
        return getattr(self.settings, name)

    def put(self: CascadeQP, value: Any) -> None:
        if name in ("solver", "solver_settings"):
            raise InvalidOptionError(
                f"{name} is set when the controller is built (its backends are made then); "
                "build a new CascadeQP for another"
            )
        options = {f.name: getattr(self.settings, f.name) for f in fields(CascadeSettings)}
        options[name] = value
        setattr(self.settings, name, getattr(CascadeSettings.checked(**options), name))

    return property(get, put, doc=doc)


#: The paths whose torque a fused kernel returned with room inside every row (no clip).
_ROOM_INSIDE = ("compiled kernel", "whole-body kernel")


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
            in the fused kernel (:mod:`wbqp._fused_tick`) when every task and constraint type has
            one (the shipped ones do); ``False`` runs the general numpy path, the reference.
            In a fresh environment the kernels compile in the background first, and the
            ticks until then take the general path (:func:`wbqp.kernels_ready`).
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

        contacts: rigid contacts (``SurfaceContact``, ``PointContact``): their forces join
            the decision variable ``x = (qdd, f)`` and a contact level comes first.
        prox_iterations: a QP level's proximal steps, at most.

    After each :meth:`compute`, :attr:`last` holds a :class:`CascadeReport`; its options are
    in :attr:`settings` (also readable and writable as attributes of the same names).

    Raises:
        InvalidOptionError: an option out of its range.
        InvalidTaskError: constraints or contacts that are not lists of wbqp objects.
        InvalidStackError: ``stack`` is not a :class:`~wbqp.Stack`.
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
        self.settings = CascadeSettings.checked(
            solver=solver,
            solver_settings=solver_settings,
            null_weight=null_weight,
            prox_iterations=prox_iterations,
            rank_rtol=rank_rtol,
            active_set=active_set,
            on_infeasible=on_infeasible,
            hold_ticks=hold_ticks,
            time_limit_s=time_limit_s,
            damping=damping,
            regularization=regularization,
        )
        if not isinstance(stack, Stack):
            raise InvalidStackError(f"expected a wbqp.Stack; got {type(stack).__name__}")
        constraints = _bound_list(constraints, Constraint, "constraints", "constraint", robot)
        contacts = _contact_list(contacts, robot)
        super().__init__(robot, stack)
        self.constraints = constraints
        self.contacts = contacts
        if contacts:
            self.uses_force_feedback = False  # the contact forces are decision variables
        # the steps of a tick on the general path (module per step: see wbqp.cascade)
        rows = self._build = ProblemRows(robot, stack, self.state, contacts)
        self._unconstrained = Unconstrained(
            self.settings, rows.names, rows.nx, rows.max_rows, rows.contact_level
        )
        self._qp = QPLevels(self.settings, rows.names, rows.contact_level)
        self._exact = WarmActiveSet(self.settings, rows)
        # the fused ticks (the shipped types): steps 2-7 in one compiled call, attached once
        # the kernels are compiled (wbqp.kernels_ready; until then the general path)
        self._fused: FusedTick | None = None
        self._wb: WholeBodyTick | None = None
        self._kernels_due = compiled and (
            supported(stack, constraints, robot, contacts)
            if rows.contact_level
            else supported(stack, constraints, robot, python_rows=True)
        )
        self._attach_kernels()
        # the tick's state
        self._rows: TickRows | None = None  # the tick's problem (None: a kernel finished it)
        self._path = "numpy"  # CascadeReport.path of the last tick
        self._lazy = False  # whether a fused kernel finished the last tick (report built when read)
        self._last: CascadeReport | None = None  # (None after a kernel tick: built when read)
        self._sigma_pending: tuple[np.ndarray, np.ndarray, list[LevelReport]] | None = None
        self._clipped = 0.0
        self._clip_tau: np.ndarray | None = None
        self._held = 0
        self._last_valid: np.ndarray | None = None
        self._guess_wait = 0  # (binding ticks until the compiled guess is tried again)

    def _attach_kernels(self) -> None:
        """Build the fused tick (fixed base) or the whole body's, once the compiled kernels
        can run without compiling on this thread (:func:`wbqp.kernels_ready`)."""
        if not (self._kernels_due and kernels_ready()):
            return
        self._kernels_due = False
        robot, stack, constraints, rows = self.robot, self.stack, self.constraints, self._build
        fused: FusedTick
        if rows.contact_level:
            fused = self._wb = WholeBodyTick(
                robot,
                stack,
                constraints,
                self.state,
                self.contacts,  # type: ignore[arg-type]
                (rows.B, rows.c, rows.breaks, rows.Jc),
                rows.inv_mass,
            )
        else:
            fused = self._fused = FusedTick(robot, stack, constraints, self.state)
        self._share_mass(fused)

    # the settings, readable and writable as attributes (one object the solvers share)
    solver_name = _setting("solver", "The QP backend's name.")
    solver_settings = _setting("solver_settings", "The QP backend's settings.")
    null_weight = _setting("null_weight", "The tie-breaker's relative weight.")
    prox_iterations = _setting("prox_iterations", "A QP level's proximal steps, at most.")
    rank_rtol = _setting("rank_rtol", "The relative singular-value threshold.")
    active_set = _setting("active_set", "Whether binding ticks go to active sets first.")
    on_infeasible = _setting("on_infeasible", "'raise', 'relax' or 'hold'.")
    hold_ticks = _setting("hold_ticks", "How many ticks 'hold' may hold.")
    time_limit_s = _setting("time_limit_s", "The QP levels' wall-time budget per tick (s).")
    damping = _setting("damping", "(eps, lam) of the damped levels, or None.")
    regularization = _setting("regularization", "mu of the binding ticks' objective, or None.")

    # ------------------------------------------------------------------ reports
    @property
    def last(self) -> CascadeReport | None:
        """The report of the last tick (built on first access after a tick)."""
        pending = self._sigma_pending
        if pending is not None:
            self._sigma_pending = None
            _sigma_ratios(pending[0], pending[1], self.rank_rtol, pending[2])
        if self._last is None and self._lazy:
            if self._wb is not None:  # (a whole-body tick its fused tick finished)
                self._last = self._whole_body_report()
                self._split_forces()
            elif self._fused is not None:  # (a fixed base's tick that its fused tick finished)
                self._last = self._fused_report()
        if self._clip_tau is not None and self._last is not None:
            self._last.tau, self._last.clipped = self._clip_tau, self._clipped
            self._clip_tau = None
        if self._last is not None and not self._last.path:
            self._last.path = self._path
            # (every tick of a fixed base's fused tick took those rows as given; a held one
            # computed none)
            if self._fused is not None and self._path not in ("numpy", "held"):
                self._last.python_rows = self._fused.python_names
        return self._last

    def _fused_report(self) -> CascadeReport | None:
        """The report of a tick the fixed base's fused kernel finished (built when read)."""
        f = self._fused
        if f is None:  # (never: the path names the fused tick only when there is one)
            return None
        names = self._build.names
        active: list[str] = []
        worst = -float(f.out[0]) if self.constraints else -np.inf
        if self._path != "compiled kernel":  # (a binding tick: its rows at their bounds)
            cx, lb, ub = f.hard_rows()
            active = active_rows(cx, lb, ub, f.labels)
            worst = float(relative_violation(cx, lb, ub).max(initial=-np.inf))
        if self._path in ("compiled kernel", "compiled active set"):
            reports = kernel_reports(
                names, f.breaks, self.robot.nv, f.rank, f.freedom, f.res, int(f.out[2])
            )
            if self._path == "compiled kernel":
                status = MEETS_EVERY_ROW if self.constraints else UNCONSTRAINED
            else:
                status = (
                    f"compiled active set, certified ({f.active_set_solves} solves, "
                    f"{len(active)} rows)"
                )
            for rep in reports:
                rep.backend_status = status
                rep.active = list(active)
        else:  # (the exact active set's own levels)
            reports = self._exact.kernel_reports(f.breaks, f.res, self.robot.nv, names, active)
        _sigma_ratios(f.Bw, f.breaks, self.rank_rtol, reports)
        return CascadeReport(reports, f.qdd.copy(), f.tau.copy(), active, worst)

    def _whole_body_report(self) -> CascadeReport:
        """The report of a tick the whole body's fused kernel finished (built when read)."""
        wb = cast(WholeBodyTick, self._wb)
        active: list[str] = []
        worst = -float(wb.wout[0])
        if self._path == "whole-body kernel":
            reports = self._whole_body_levels(wb)
            # (wout[0], the smallest slack, is finite when some hard row exists)
            status = MEETS_EVERY_ROW if np.isfinite(wb.wout[0]) else UNCONSTRAINED
            for rep in reports:
                rep.backend_status = status
        else:  # (a binding tick the exact active set answered on the kernel's rows)
            C, lb, ub = wb.last_hard_matrix()
            cx = C @ wb.x
            active = active_rows(cx, lb, ub, wb.hard_labels())
            worst = float(relative_violation(cx, lb, ub).max(initial=-np.inf))
            reports = self._exact.kernel_reports(
                wb.breaks_all, wb.res_all, self._build.nx, self._build.names, active
            )
        _sigma_ratios(self._build.B, self._build.breaks, self.rank_rtol, reports)
        return CascadeReport(reports, wb.x.copy(), wb.tau.copy(), active, worst)

    def problem(self) -> Hierarchy:
        """The problem of the last tick, as this cascade posed it (copies): the levels'
        weighted rows and the hard rows over ``x = (qdd, f)`` (see :class:`wbqp.Hierarchy`).
        Solved lexicographically it gives ``last.x`` (``last.qdd`` without contacts).

        Raises:
            InvalidStateError: no tick has been computed yet.
        """
        tau_ext = self.tau_ext
        rows = self._build
        if self._rows is not None:
            B, c, breaks, tau_ext = self._rows
        elif self._lazy and self._wb is not None:
            B, c, breaks = rows.B, rows.c, rows.breaks
            rows.refresh_contact_rows()  # (the fused tick leaves them)
        elif self._lazy and self._fused is not None:
            f = self._fused
            B, c, breaks = f.Bw, f.cw, f.breaks
        else:
            raise InvalidStateError("problem(): no tick has been computed yet (call compute first)")
        C, lb, ub, labels = rows.inequalities(self.constraints, tau_ext)
        return Hierarchy(
            B=np.array(B, dtype=float),
            c=np.array(c, dtype=float),
            breaks=np.array(breaks, dtype=np.int64),
            level_names=tuple(self._build.names),
            C=np.array(C, dtype=float),
            lb=np.array(lb, dtype=float),
            ub=np.array(ub, dtype=float),
            labels=tuple(labels),
            nv=self.robot.nv,
        )

    # ------------------------------------------------------------------ a tick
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
            return self._infeasible(exc)
        if not (self._lazy and self._path in _ROOM_INSIDE):
            # (the fused shortcuts return only torques with room inside every row)
            self._exact_torque(tau)
        self._held = 0
        self._last_valid = tau.copy()
        if self._build.contact_level:
            self._split_forces()
        if self._kernels_due:  # (the next tick on the fused kernel, once it is compiled)
            self._attach_kernels()
        return tau

    def _infeasible(self, exc: InfeasibleError | SolverError) -> np.ndarray:
        """The ``on_infeasible`` policy of a tick that raised ``exc``."""
        policy = self.on_infeasible
        if policy == "raise" or self._rows is None:
            raise exc
        if isinstance(exc, SolverError) and exc.status != "constraint violated":
            if policy == "relax":
                raise exc  # a backend failure is not an infeasibility: nothing to relax
        if policy == "hold":
            if self._last_valid is None or self._held >= self.hold_ticks:
                raise exc
            self._held += 1
            self._last, self._path = held_report(exc, self._last_valid, self._held), "held"
            return self._last_valid.copy()
        exact = self._exact if self.active_set and kernels_ready() else None
        tau, self._last = relax(
            exc, self._rows, self._build, self.constraints, self._qp, self.settings, exact
        )
        self._path = "relaxed"
        self._held = 0
        self._exact_torque(tau, self._last.relaxed)
        if self._build.contact_level:
            self._split_forces()
        return tau

    def _compute(self, q: Any, v: Any, wrenches: Wrenches | None) -> np.ndarray:
        """One tick: the fused kernel when there is one (it may finish the tick), else the
        general path's steps 1-5; then, when a row binds, step 6 on the tick's rows."""
        self._rows = None
        self._sigma_pending = None
        self._last, self._lazy = None, False
        limit = self.settings.time_limit_s
        self._qp.deadline = None if limit is None else time.perf_counter() + limit
        if self._wb is not None and not wrenches:
            done = self._whole_body_tick(self._wb, q, v)
        elif self._fused is not None:
            done = self._fused_tick(self._fused, q, v, wrenches)
        else:
            self._path = "numpy"
            w6, tau_ext = self._begin(q, v, wrenches)
            B, c, breaks = self._build.weighted(self.level_rows(w6), tau_ext, self._ramp_token)
            self._rows = (B, c, breaks, tau_ext)
            x_u, reports = self._unconstrained.solve(B, c, breaks, self._build.identity)
            done = (x_u, reports)
        if isinstance(done, np.ndarray):
            return done
        return self._solve_rows(*done)

    def _whole_body_tick(
        self, wb: WholeBodyTick, q: Any, v: Any
    ) -> np.ndarray | tuple[np.ndarray, list[LevelReport]]:
        """The whole body's fused tick: the torque when no row binds; else the tick's rows
        (kept in ``_rows``), its unconstrained answer and reports."""
        rows = self._build
        tau_ext = self._fused_begin(wb, q, v, None)
        rows.advance_contacts(self._ramp_token)
        code = wb.wholebody(self.rank_rtol, *self.settings.damping_pair)
        if code:
            self._kernel_failure(code)
        if wb.out[3]:
            wb.warn_outside()
        if not (np.isfinite(wb.tau).all() and np.isfinite(wb.x).all()):
            self._kernel_failure(3)  # (a NaN would slip through the kernel's min, max)
        self._path = "whole-body kernel"
        held = wb.wout[2] <= CONTACT_TOL * wb.wout[3]
        if held and wb.wout[0] > ACTIVE_TOL:
            rows.normal[:] = wb.normal  # (the ramps' last normal forces)
            self._lazy = True
            return wb.tau.copy()
        # a row binds: the exact hierarchical active set, compiled, on the kernel's own rows
        if held and self.active_set and self._exact.solve_wholebody(wb, wb.x.copy()):
            rows.normal[:] = wb.normal
            self._path, self._lazy = self._exact.kind, True
            return wb.tau.copy()
        self._rows = (rows.B, rows.c, rows.breaks, tau_ext)
        rows.refresh_contact_rows()
        return wb.x.copy(), self._whole_body_levels(wb)

    def _whole_body_levels(self, wb: WholeBodyTick) -> list[LevelReport]:
        """The level reports of the whole body's unconstrained kernel solve."""
        rows = self._build
        return kernel_reports(
            self._build.names,
            rows.breaks,
            rows.nx,
            wb.rank_all,
            wb.freedom_all,
            wb.res_all,
            int(wb.wout[1]),
        )

    def _fused_tick(
        self, fused: FusedTick, q: Any, v: Any, wrenches: Wrenches | None
    ) -> np.ndarray | tuple[np.ndarray, list[LevelReport]]:
        """The fixed base's fused tick: the torque when no row binds or when its compiled
        active set certifies an answer; else the tick's rows (kept in ``_rows``), its
        unconstrained answer and reports."""
        tau_ext = self._fused_begin(fused, q, v, wrenches)
        s = self.settings
        code = fused.cascade(s.rank_rtol, *s.damping_pair)
        if code:
            self._kernel_failure(code)
        if fused.out[3]:
            fused.warn_outside()
        # The cascade without inequalities is done (compiled, exact).  If its answer meets
        # every hard constraint with room to spare, it is also the constrained lexicographic
        # optimum (each level's unconstrained optimal set then meets the feasible set).
        self._path = "compiled kernel"
        if fused.out[0] > ACTIVE_TOL:
            self._lazy = True
            return fused.tau.copy()
        # Some row binds: first the compiled active-set answer (warm-started with the last
        # tick's rows), used only when every level's optimality conditions certify it.
        x_u = fused.qdd.copy()  # the unconstrained solution (the active set overwrites it)
        if (
            s.active_set
            and self._guess_due()
            and s.damping is None
            and s.regularization is None
            and self._guess_certified(fused.active_set(s.rank_rtol, 3 * self.robot.nv + 3) == 1)
        ):
            self._path, self._lazy = "compiled active set", True
            return fused.tau.copy()
        # else the exact hierarchical active set, compiled, on the fused tick's own rows
        if s.active_set and self._exact.solve_fused(fused, x_u):
            self._path, self._lazy = self._exact.kind, True
            return fused.tau.copy()
        self._rows = (fused.Bw, fused.cw, fused.breaks, tau_ext)
        reports = kernel_reports(
            self._build.names,
            fused.breaks,
            self.robot.nv,
            fused.rank,
            fused.freedom,
            fused.res,
            int(fused.out[2]),
        )
        return x_u, reports

    #: Binding ticks between two tries of the compiled guess after it failed to certify.
    GUESS_RETRY = 16

    def _guess_due(self) -> bool:
        """Whether to try the compiled guess (the last tick's active rows) first: yes while
        it certifies; after it failed, only every ``GUESS_RETRY``-th binding tick.  A speed
        heuristic only (both answers are the exact optimum): on the paper's arm the guess
        certifies nearly every binding tick and costs less than the exact active set; on a
        Panda under tight torque limits it rarely does, and its attempt cost more than the
        exact solve."""
        self._guess_wait -= 1
        return self._guess_wait <= 0

    def _guess_certified(self, certified: bool) -> bool:
        self._guess_wait = 0 if certified else self.GUESS_RETRY
        return certified

    def _solve_rows(self, x: np.ndarray, reports: list[LevelReport]) -> np.ndarray:
        """Steps 6-8 on the tick's rows from the unconstrained answer ``x``: the binding
        rows' solve (exact active set, else the QPs), the torque, the report and the final
        checks."""
        B, c, breaks, tau_ext = cast(TickRows, self._rows)
        rows = self._build
        C, lb, ub, labels = rows.inequalities(self.constraints, tau_ext)
        active: list[str] = []
        viol = np.zeros(0)
        if C.shape[0]:
            slack = -relative_violation(C @ x, lb, ub)
            if np.all(slack > ACTIVE_TOL):  # no row active: nothing can bind
                for rep in reports:
                    rep.backend_status = MEETS_EVERY_ROW
                viol = -slack
            else:
                # (while a fresh install's kernels compile, binding ticks go to the QPs: the
                # exact active set is one of those kernels)
                found = (
                    self._exact.solve(B, c, breaks, C, lb, ub, x, labels)
                    if self.active_set and kernels_ready()
                    else None
                )
                if found is not None:
                    self._path = self._exact.kind
                    x, reports = found
                else:
                    self._path = "qp"
                    x, reports, viol = self._qp.screened(B, c, breaks, C, lb, ub, labels, slack)
                Cx = C @ x
                viol = relative_violation(Cx, lb, ub)
                active = active_rows(Cx, lb, ub, labels)
                if found is not None:
                    for rep in reports:  # (every level's answer is the final one)
                        rep.active = list(active)
        tau = rows.torque(x, tau_ext)
        max_violation = float(viol.max()) if viol.size else -np.inf
        # (each level's sigma_ratio: computed when `last` is read, from this tick's rows)
        self._sigma_pending = (B, breaks, reports)
        self._last = CascadeReport(reports, x, tau.copy(), active, max_violation)
        if max_violation > VIOLATION_TOL:
            tau = self._restore(B, c, breaks, tau_ext, (C, lb, ub, labels))
        if not np.all(np.isfinite(tau)):
            raise SolverError("non-finite torque", solver=self.solver_name, status="non-finite")
        if rows.contact_level:
            rows.check_contact_level(self._last.qdd, B, c, self._last.active)
        return tau

    def _restore(
        self,
        B: np.ndarray,
        c: np.ndarray,
        breaks: np.ndarray,
        tau_ext: np.ndarray,
        hard: Inequalities,
    ) -> np.ndarray:
        """The levels ended just outside a row (their backends' tolerances, amplified by a
        badly scaled row): restore feasibility with the smallest change of ``x`` (with
        contacts, one that keeps the contact level's rows), or prove there is none (then the
        constraints are, marginally, infeasible).  Returns the torque.

        Raises:
            SolverError: the nearest point inside the rows is farther than ``RESTORE_RTOL``.
            InfeasibleError: no point is inside the rows.
        """
        C, lb, ub, labels = hard
        last = cast(CascadeReport, self._last)
        x = last.qdd
        rows = self._build
        keep = rows.B[: rows.breaks[1]] if rows.contact_level else None
        res, d = nearest_feasible(C, lb, ub, x, keep)
        if res.status == INFEASIBLE and least_violation(C, lb, ub)[0] > 0.0:
            raise_infeasible(C, lb, ub, labels, None, "")
        dist = float(np.linalg.norm(d)) if d is not None else np.inf
        if dist > RESTORE_RTOL * (1.0 + float(np.linalg.norm(x))):
            self._violated(relative_violation(C @ x, lb, ub), labels)
        x_r = x + cast(np.ndarray, d)
        viol = relative_violation(C @ x_r, lb, ub)
        for k, rep in enumerate(last.levels[: len(self._build.names)]):
            r0, r1 = breaks[k], breaks[k + 1]
            rep.residual = fro(B[r0:r1] @ x_r - c[r0:r1])
        tau = rows.torque(x_r, tau_ext)
        self._last = CascadeReport(
            last.levels,
            x_r,
            tau.copy(),
            active_rows(C @ x_r, lb, ub, labels),
            float(viol.max()),
            restored=dist,
        )
        if self._last.max_violation > VIOLATION_TOL:
            self._violated(viol, labels)
        return tau

    def _violated(self, viol: np.ndarray, labels: list[str]) -> None:
        """Raise the ``SolverError`` of an answer that leaves a hard row (``viol``: each
        row's relative violation), naming the worst row."""
        worst = int(np.argmax(viol))
        raise SolverError(
            f"solver {self.solver_name!r} returned a solution that violates {labels[worst]} "
            f"(relative violation {float(viol[worst]):.3g}); no torque returned",
            solver=self.solver_name,
            status="constraint violated",
        )

    # ------------------------------------------------------------------ step 7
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
        ``last.forces`` each contact's force."""
        last = self._last
        if last is None or last.x is not None:
            return
        x, nv = last.qdd, self.robot.nv
        last.x, last.qdd = x, x[:nv].copy()
        last.forces.update(self._build.forces(x))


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
