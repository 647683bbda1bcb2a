"""The hierarchical QP cascade: levels solved in priority order under hard constraints.

Decision variable: the joint acceleration ``qdd`` (fixed base).  Level ``k`` is posed
in the null space of the levels above, ``qdd = qdd_{k-1} + Z_{k-1} z``, where the
columns of ``Z_{k-1}`` are an orthonormal basis of ``{x : J_i x = 0, i < k}`` (the
exact rows each earlier level achieved stay achieved).  With ``W = L L^T`` it solves::

    min_z  1/2 || L^T (J_k (qdd_{k-1} + Z z) - a_k) ||^2
           + 1/2 eps || z - z0 ||^2 + 1/2 mu || P_free z ||^2
    s.t.   lb <= C (qdd_{k-1} + Z z) <= ub          (every hard constraint)

``z0`` is the level's unconstrained minimum-norm least-squares solution (from an SVD
of ``A = L^T J_k Z``), and ``P_free`` projects onto the null space of ``A``, the
directions the level leaves to the levels below (``P_free z0 = 0``).  So with no
inequality active the optimum is exactly ``z0`` and the cascade reproduces the
closed-form law (Eq. 15, with the minimum-norm choice in every remaining freedom).
The two proximal terms (``eps = regularization * sigma_max^2``, default 1e-10, and
``mu = null_weight * sigma_max^2``, default 1e-6) only keep each QP strictly convex and
well conditioned; with active inequalities they bias the level's optimum by about
``mu`` relative, and only through constraints that couple its rows with its free
directions.  Torque follows from the equation of motion: ``tau_a = M qdd + eta - tau_ext``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ._linalg import RANK_RTOL, sqrtm_spd
from .constraints.base import Constraint
from .controllers import Controller, Wrenches
from .errors import InfeasibleError, InvalidTaskError, SolverError
from .robot import Robot
from .solvers import make_solver
from .solvers.base import INFEASIBLE, QPSolver
from .solvers.proxqp import ProxQPSolver
from .stack import Stack

_ACTIVE_TOL = 1e-7
_VIOLATION_TOL = 1e-6


@dataclass
class LevelReport:
    """What one level did at the last tick.

    Attributes:
        level: 1-based priority.
        name: the level's name.
        rows: number of task rows.
        freedom: size of the level's variable ``z`` (the null space left by the levels above).
        rank: rank of the level's rows within that freedom.
        residual: ``|| W^(1/2) (J qdd - a) ||`` at the returned ``qdd``.
        status: ``"solved"`` or ``"no freedom"`` (nothing left to choose).
        backend_status: the solver's own status.
        iterations: solver iterations.
        time_s: solver wall time (s).
        active: labels of the constraint rows active at this level's solution.
    """

    level: int
    name: str
    rows: int
    freedom: int
    rank: int
    residual: float
    status: str
    backend_status: str = ""
    iterations: int = 0
    time_s: float = 0.0
    active: list[str] = field(default_factory=list)


@dataclass
class CascadeReport:
    """The last tick of a :class:`CascadeQP`.

    Attributes:
        levels: one report per level.
        qdd: the commanded joint acceleration.
        tau: the returned actuator torque.
        active: constraint rows active at the final solution.
        max_violation: largest hard-constraint violation at the final solution (<= 0 when met).
    """

    levels: list[LevelReport]
    qdd: np.ndarray
    tau: np.ndarray
    active: list[str]
    max_violation: float


def _factor(W: np.ndarray) -> np.ndarray:
    """``L`` with ``W = L L^T`` (Cholesky; a symmetric square root if W is only semidefinite)."""
    try:
        return np.linalg.cholesky(W)
    except np.linalg.LinAlgError:
        return sqrtm_spd(W)


class CascadeQP(Controller):
    """Strict-priority cascade of QPs over the stack's levels, under hard constraints.

    Args:
        robot: the robot.
        stack: the priority levels.
        constraints: hard constraints (``TorqueLimits``, ``JointPositionLimits``, ...),
            applied at every level.
        solver: ``"proxqp"`` (default), ``"osqp"``, ``"daqp"`` or any installed qpsolvers name.
        regularization: relative weight ``eps / sigma_max^2`` of the proximal term.
        null_weight: relative weight ``mu / sigma_max^2`` of the extra proximal term on the
            directions the level leaves free (see the module docstring).
        rank_rtol: relative singular-value threshold for ranks and null spaces.
        solver_settings: passed to the backend (``eps_abs``, ``max_iter``).

    After each :meth:`compute`, :attr:`last` holds a :class:`CascadeReport`.
    """

    def __init__(
        self,
        robot: Robot,
        stack: Stack,
        constraints: Sequence[Constraint] = (),
        solver: str = "proxqp",
        *,
        regularization: float = 1e-10,
        null_weight: float = 1e-6,
        rank_rtol: float = RANK_RTOL,
        solver_settings: dict[str, Any] | None = None,
    ) -> None:
        super().__init__(robot, stack)
        constraints = list(constraints)
        for c in constraints:
            if not isinstance(c, Constraint):
                raise InvalidTaskError(
                    f"constraints must be wbqp constraint objects; got {type(c).__name__}"
                )
            c.bind(robot)
        for pname, pval in (("regularization", regularization), ("null_weight", null_weight)):
            if not (np.isfinite(pval) and pval > 0):
                raise InvalidTaskError(f"{pname} must be a finite number > 0; got {pval}")
        self.null_weight = float(null_weight)
        self.constraints = constraints
        self.regularization = float(regularization)
        self.rank_rtol = float(rank_rtol)
        self.solver_name = solver
        settings = dict(solver_settings or {})
        self._solvers: list[QPSolver] = [make_solver(solver, **settings) for _ in stack]
        self.last: CascadeReport | None = None

    def _inequalities(
        self, tau_ext: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]:
        nv = self.robot.nv
        if not self.constraints:
            return np.zeros((0, nv)), np.zeros(0), np.zeros(0), []
        parts = [c.inequalities(self.state, tau_ext) for c in self.constraints]
        C = np.vstack([p.C for p in parts])
        lb = np.concatenate([p.lb for p in parts])
        ub = np.concatenate([p.ub for p in parts])
        labels = [lab for p in parts for lab in p.labels]
        keep = np.isfinite(lb) | np.isfinite(ub)
        if not keep.all():
            C, lb, ub = C[keep], lb[keep], ub[keep]
            labels = [lab for lab, k in zip(labels, keep, strict=True) if k]
        return C, lb, ub, labels

    def compute(self, q: Any, v: Any, wrenches: Wrenches | None = None) -> np.ndarray:
        """Actuator torques ``tau_a`` (nv,) from the cascade; see the class docstring.

        Raises:
            InfeasibleError: the hard constraints cannot all be met (names the rows).
            SolverError: a backend did not converge, or returned a solution that
                violates a hard constraint.
            InvalidStateError: bad ``q``, ``v`` or ``wrenches``.
        """
        w6, tau_ext = self._begin(q, v, wrenches)
        state = self.state
        nv = self.robot.nv
        C, lb, ub, labels = self._inequalities(tau_ext)
        qdd = np.zeros(nv)
        Z = np.eye(nv)
        reports: list[LevelReport] = []
        for k, (level, rows) in enumerate(
            zip(self.stack, self.level_rows(w6), strict=True), start=1
        ):
            L = _factor(rows.W)
            LT_J = L.T @ rows.J
            n_free = Z.shape[1]
            if n_free == 0:
                reports.append(
                    LevelReport(
                        k,
                        level.name,
                        rows.a.shape[0],
                        0,
                        0,
                        float(np.linalg.norm(L.T @ (rows.J @ qdd - rows.a))),
                        "no freedom",
                    )
                )
                continue
            A = LT_J @ Z
            b = L.T @ rows.a - LT_J @ qdd
            U, s, Vt = np.linalg.svd(A, full_matrices=True)
            rank = int(np.sum(s > self.rank_rtol * s[0])) if s.size and s[0] > 0 else 0
            z0 = Vt[:rank].T @ ((U[:, :rank].T @ b) / s[:rank])
            scale = s[0] ** 2 if rank else 1.0
            eps = self.regularization * scale
            V_null = Vt[rank:].T
            H = A.T @ A + eps * np.eye(n_free) + (self.null_weight * scale) * (V_null @ V_null.T)
            g = -(A.T @ b) - eps * z0
            Cz = C @ Z
            Cq = C @ qdd
            res = self._solvers[k - 1].solve(H, g, Cz, lb - Cq, ub - Cq)
            if not res.ok:
                self._fail(k, level.name, res.status, res.backend_status, C, lb, ub, labels)
            qdd = qdd + Z @ res.x
            reports.append(
                LevelReport(
                    level=k,
                    name=level.name,
                    rows=rows.a.shape[0],
                    freedom=n_free,
                    rank=rank,
                    residual=float(np.linalg.norm(L.T @ (rows.J @ qdd - rows.a))),
                    status="solved",
                    backend_status=res.backend_status,
                    iterations=res.iterations,
                    time_s=res.time_s,
                    active=self._active(C @ qdd, lb, ub, labels),
                )
            )
            Z = Z @ V_null
        tau = state.M @ qdd + state.eta - tau_ext
        Cq = C @ qdd
        scale = 1.0 + np.maximum(
            np.abs(np.where(np.isfinite(lb), lb, 0)), np.abs(np.where(np.isfinite(ub), ub, 0))
        )
        viol = np.maximum(lb - Cq, Cq - ub) / scale if C.shape[0] else np.zeros(0)
        max_violation = float(viol.max()) if viol.size else -np.inf
        self.last = CascadeReport(
            reports, qdd, tau.copy(), self._active(Cq, lb, ub, labels), max_violation
        )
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
        return tau

    @staticmethod
    def _active(Cq: np.ndarray, lb: np.ndarray, ub: np.ndarray, labels: list[str]) -> list[str]:
        out = []
        for i, lab in enumerate(labels):
            tol_u = _ACTIVE_TOL * (1.0 + abs(ub[i])) if np.isfinite(ub[i]) else 0.0
            tol_l = _ACTIVE_TOL * (1.0 + abs(lb[i])) if np.isfinite(lb[i]) else 0.0
            if np.isfinite(ub[i]) and Cq[i] >= ub[i] - tol_u:
                out.append(f"{lab} upper")
            elif np.isfinite(lb[i]) and Cq[i] <= lb[i] + tol_l:
                out.append(f"{lab} lower")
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
        violation, slack = least_violation(C, lb, ub)
        if status == INFEASIBLE or violation > _VIOLATION_TOL:
            order = np.argsort(-slack)
            conflicts = [labels[i] for i in order if slack[i] > _VIOLATION_TOL]
            raise InfeasibleError(
                f"the hard constraints cannot all be met (found at level {level}, {name!r}); "
                f"the least-violation solution breaks: {', '.join(conflicts) or 'none (marginal)'} "
                f"(total violation {violation:.3g})",
                level=level,
                conflicts=conflicts,
                violation=violation,
                details={labels[i]: float(slack[i]) for i in order if slack[i] > _VIOLATION_TOL},
            )
        raise SolverError(
            f"solver {self.solver_name!r} did not solve level {level} ({name!r}): status "
            f"{status} ({backend_status}); no torque returned",
            solver=self.solver_name,
            status=status,
            level=level,
        )


def least_violation(C: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> tuple[float, np.ndarray]:
    """Least violation of ``lb <= C x <= ub``: ``min ||s||^2`` s.t. ``lb - s <= C x <= ub + s``.

    Returns the violation ``sum(s)`` and the slack per row (the rows that must give way).
    """
    m, n = C.shape
    if m == 0:
        return 0.0, np.zeros(0)
    big = 1e20
    lbf = np.where(np.isfinite(lb), lb, -big)
    ubf = np.where(np.isfinite(ub), ub, big)
    I = np.eye(m)
    G = np.block([[C, -I], [C, I], [np.zeros((m, n)), I]])
    lo = np.concatenate([np.full(m, -big), lbf, np.zeros(m)])
    hi = np.concatenate([ubf, np.full(m, big), np.full(m, big)])
    H = np.diag(np.concatenate([np.full(n, 1e-9), np.ones(m)]))
    res = ProxQPSolver(eps_abs=1e-9).solve(H, np.zeros(n + m), G, lo, hi)
    s = np.clip(res.x[n:], 0.0, None) if np.all(np.isfinite(res.x)) else np.full(m, np.inf)
    return float(s.sum()), s
