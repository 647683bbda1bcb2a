"""The cascade's options, checked once: one object that the controller and its solvers
share (a change through the controller's attributes reaches them all)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from .._linalg import RANK_RTOL, check_damping
from .._params import number_param
from ..errors import InvalidOptionError
from ..solvers import make_solver

#: The values of ``on_infeasible``.
POLICIES = ("raise", "relax", "hold")


@dataclass
class CascadeSettings:
    """The options of :class:`wbqp.CascadeQP` (see its docstring for each one's meaning)."""

    solver: str = "proxqp"
    solver_settings: dict[str, Any] = field(default_factory=dict)
    null_weight: float = 1e-6
    prox_iterations: int = 50
    rank_rtol: float = RANK_RTOL
    active_set: bool = True
    on_infeasible: str = "raise"
    hold_ticks: int = 10
    time_limit_s: float | None = None
    damping: tuple[float, float] | None = None
    regularization: float | None = None

    @classmethod
    def checked(
        cls,
        *,
        solver: str,
        solver_settings: Any,
        null_weight: Any,
        prox_iterations: Any,
        rank_rtol: Any,
        active_set: Any,
        on_infeasible: Any,
        hold_ticks: Any,
        time_limit_s: Any,
        damping: Any,
        regularization: Any,
    ) -> CascadeSettings:
        """The settings, each checked.

        Raises:
            InvalidOptionError: an option out of its range (the message says which, and
                what is allowed).
        """
        if not isinstance(active_set, bool):
            raise InvalidOptionError(f"active_set must be True or False; got {active_set!r}")
        damping = check_damping(damping, InvalidOptionError)
        if regularization is not None:
            regularization = number_param(
                regularization,
                "regularization",
                low=0.0,
                high=1.0,
                low_open=True,
                error=InvalidOptionError,
            )
            if not active_set:
                raise InvalidOptionError(
                    "regularization needs active_set=True (it is the exact active set's "
                    "objective on binding ticks; the QP levels have none)"
                )
        if on_infeasible not in POLICIES:
            raise InvalidOptionError(
                f"on_infeasible must be 'raise', 'relax' or 'hold'; got {on_infeasible!r}"
            )
        if time_limit_s is not None:
            time_limit_s = number_param(
                time_limit_s, "time_limit_s (s)", low=0.0, low_open=True, error=InvalidOptionError
            )
        if solver_settings is not None and not isinstance(solver_settings, dict):
            raise InvalidOptionError(
                f"solver_settings must be a dict or None; got {type(solver_settings).__name__}"
            )
        make_solver(solver, **(solver_settings or {}))  # (an unknown name or key raises here)
        return cls(
            solver=solver,
            solver_settings=dict(solver_settings or {}),
            null_weight=number_param(
                null_weight, "null_weight", low=0.0, low_open=True, error=InvalidOptionError
            ),
            prox_iterations=int(
                number_param(
                    prox_iterations,
                    "prox_iterations",
                    low=1,
                    integer=True,
                    error=InvalidOptionError,
                )
            ),
            rank_rtol=number_param(
                rank_rtol,
                "rank_rtol",
                low=0.0,
                high=1.0,
                low_open=True,
                high_open=True,
                error=InvalidOptionError,
            ),
            active_set=bool(active_set),
            on_infeasible=on_infeasible,
            hold_ticks=int(
                number_param(
                    hold_ticks, "hold_ticks", low=1, integer=True, error=InvalidOptionError
                )
            ),
            time_limit_s=time_limit_s,
            damping=damping,
            regularization=regularization,
        )

    @property
    def damping_pair(self) -> tuple[float, float]:
        """``(eps, lam)`` as the kernels take it (``(0, 0)``: no damping)."""
        return self.damping or (0.0, 0.0)
