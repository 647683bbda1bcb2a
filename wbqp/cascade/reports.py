"""What a tick of the cascade reports: per level, and for the whole tick.

``CascadeQP.last`` is a :class:`CascadeReport`; its ``levels`` are :class:`LevelReport`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._linalg import cutoff, fro
from .tolerances import ACTIVE_TOL

#: A level whose kept singular values span more than this ratio is flagged near-singular.
NEAR_SINGULAR = 1e-3
#: The values of ``CascadeReport.path``.
PATHS = (
    "compiled kernel",
    "whole-body kernel",
    "numpy",
    "compiled active set",
    "exact active set",
    "regularised active set",
    "qp",
    "held",
    "relaxed",
)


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
        status: ``"solved"``, ``"no freedom"`` (nothing left to choose), or
            ``"unsolved (...)"`` when the backend failed below level 1 and the level kept the
            solution of the levels above (feasible, and exact for them).
        backend_status: the solver's own status.
        iterations: solver iterations (over every screening round of the tick).
        time_s: solver wall time (s; over every screening round of the tick).
        active: labels of the constraint rows active at this level's solution.
        sigma_ratio: the smallest singular value the level keeps over its largest (of its
            weighted rows in the space the levels above leave): 1 for well-conditioned rows,
            towards 0 near a singular configuration (``near_singular`` below 1e-3).
        certified: whether the level's answer is proven optimal (its KKT conditions hold on
            the active rows found, or no row binds).  ``False`` when the QP's proximal steps
            stopped (converged or at their cap) without a certificate: the answer meets
            every row and is the backend's best, but may sit above the level's optimum.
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
    sigma_ratio: float = 1.0
    certified: bool = True

    @property
    def near_singular(self) -> bool:
        """Whether the level's rows are nearly singular in the space the levels above leave
        (``sigma_ratio`` below :data:`NEAR_SINGULAR`): its accelerations grow like
        ``1 / sigma`` there."""
        return self.sigma_ratio < NEAR_SINGULAR


@dataclass
class CascadeReport:
    """The last tick of a :class:`CascadeQP`.

    Attributes:
        levels: one report per level.
        qdd: the commanded joint acceleration.
        tau: the returned actuator torque.
        active: constraint rows active at the final solution.
        max_violation: largest hard-constraint violation at the final solution (<= 0 when met).
        relaxed: with ``on_infeasible="relax"``, the rows that had to give way and by how much
            (in the row's units: N m for torque rows, rad/s^2 for the joint rows); empty when
            the constraints held as given.
        held: with ``on_infeasible="hold"``, how many ticks in a row returned the last valid
            torque (0: this tick's torque is this tick's solution).
        error: the error the policy handled (``None`` when there was none).
        forces: with contacts, each contact's force (world-aligned, at its frame: ``[force;
            moment]`` for a surface contact, a force for a point contact; N, N m).
        x: with contacts, the whole decision vector ``(qdd, f_1, ..., f_k)`` (the
            constraint rows act on it); ``None`` without.
        restored: how far (2-norm, in the units of ``qdd``) the cascade's answer was moved onto
            the hard rows because its levels' backends left it just outside them (more than
            the 1e-6 relative tolerance of the QP path); 0 when it was not.  With contacts the
            move is of ``x = (qdd, f)``, and the norm mixes rad/s^2 (m/s^2) and N (N m).
        clipped: the largest change (N m or N) made to ``tau`` to put it exactly inside its
            torque limits, when the solution met them only to the solvers' tolerance (1e-6
            relative to the torque row's bound ``tau_max - eta + tau_ext``); 0 when ``tau``
            met them as computed.  The returned torque always
            satisfies ``tau_min <= tau <= tau_max`` exactly, unless ``relaxed`` names a torque
            row.
        path: which path computed the tick (one of ``PATHS``): ``"compiled kernel"`` (the arm's
            fused tick, no row binding), ``"whole-body kernel"`` (the fused tick of a floating
            base or contacts, no row binding), ``"numpy"`` (the general path, for constraints
            without a kernel spec, tasks without one on a floating base, ``compiled=False``
            or measured loads on a floating base; no row binding), ``"compiled active set"``
            (a binding tick certified in the fused kernel), ``"exact active set"`` and
            ``"regularised active set"`` (:mod:`wbqp.cascade.active_set`), ``"qp"`` (the QP
            backends), ``"held"`` and ``"relaxed"`` (the ``on_infeasible`` policies).
        python_rows: on a fixed base's fused tick, the tasks whose type has no kernel spec
            (a user's task type): their own ``rows()`` gave their rows, which the compiled
            tick took as given; empty otherwise.
    """

    levels: list[LevelReport]
    qdd: np.ndarray
    tau: np.ndarray
    active: list[str]
    max_violation: float
    relaxed: dict[str, float] = field(default_factory=dict)
    held: int = 0
    error: str | None = None
    restored: float = 0.0
    forces: dict[str, np.ndarray] = field(default_factory=dict)
    x: np.ndarray | None = None
    clipped: float = 0.0
    path: str = ""
    python_rows: tuple[str, ...] = ()

    @property
    def degraded(self) -> bool:
        """Whether a level below the first kept the solution above it (backend failure)."""
        return any(r.status.startswith("unsolved") for r in self.levels)

    @property
    def uncertified(self) -> list[str]:
        """The levels whose answers are not proven optimal (``LevelReport.certified``)."""
        return [r.name for r in self.levels if not r.certified]


def _sigma_ratios(
    B: np.ndarray, breaks: np.ndarray, rtol: float, reports: list[LevelReport]
) -> None:
    """Fill each task level's ``sigma_ratio``: kept singular values of ``B_k Z_k`` (``Z_k`` an
    orthonormal basis of what the levels above leave), smallest over largest."""
    n = B.shape[1]
    Z = np.eye(n)
    for k in range(len(breaks) - 1):
        if k >= len(reports) or Z.shape[1] == 0:
            break
        Bk = B[breaks[k] : breaks[k + 1]]
        A = Bk @ Z
        _, s, Vt = np.linalg.svd(A, full_matrices=True)
        tol = cutoff(s[0] if s.size else 0.0, rtol, fro(Bk))
        kept = s[s > tol]
        if kept.size:
            reports[k].sigma_ratio = float(kept[-1] / kept[0])
        Z = Z @ Vt[kept.size :].T


def active_rows(Cx: np.ndarray, lb: np.ndarray, ub: np.ndarray, labels: list[str]) -> list[str]:
    """The labels of the rows at a bound at ``C x`` (within ``ACTIVE_TOL``, relative),
    each with the side it is at (``"... upper"``, ``"... lower"``)."""
    if not labels:
        return []
    with np.errstate(invalid="ignore"):
        upper = Cx >= ub - ACTIVE_TOL * (1.0 + np.abs(ub))
        lower = ~upper & (Cx <= lb + ACTIVE_TOL * (1.0 + np.abs(lb)))
    out = [f"{labels[i]} upper" for i in np.flatnonzero(upper & np.isfinite(ub))]
    out += [f"{labels[i]} lower" for i in np.flatnonzero(lower & np.isfinite(lb))]
    return out
