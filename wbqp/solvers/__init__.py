"""QP backends behind one small interface (:class:`QPSolver`).

Native backends (persistent, warm-started): ``"proxqp"`` (default), ``"osqp"``,
``"daqp"`` (optional extra ``wbqp[daqp]``).  Any other solver name that
``qpsolvers`` has installed works through a generic fallback.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from .._params import number_param
from ..errors import InvalidOptionError, UnknownSolverError
from .base import QPResult, QPSolver

_NATIVE: dict[str, Callable[..., QPSolver]] = {}
_MISSING: dict[str, str] = {}

try:
    from .proxqp import ProxQPSolver

    _NATIVE["proxqp"] = ProxQPSolver
except ImportError as exc:  # pragma: no cover - proxsuite is a hard dependency
    _MISSING["proxqp"] = f"pip install proxsuite ({exc})"
try:
    from .osqp_backend import OSQPSolver

    _NATIVE["osqp"] = OSQPSolver
except ImportError as exc:  # pragma: no cover - osqp is a hard dependency
    _MISSING["osqp"] = f"pip install osqp ({exc})"
try:
    from .daqp_backend import DAQPSolver

    _NATIVE["daqp"] = DAQPSolver
except ImportError:  # optional extra
    _MISSING["daqp"] = "pip install 'wbqp[daqp]'"


def _qpsolvers_names() -> list[str]:
    try:
        import qpsolvers
    except ImportError:  # pragma: no cover - qpsolvers is a hard dependency
        return []
    return sorted(qpsolvers.available_solvers)


def native_solvers() -> list[str]:
    """Installed native backends, default first."""
    return [n for n in ("proxqp", "daqp", "osqp") if n in _NATIVE]


def available_solvers() -> list[str]:
    """Every solver name :func:`make_solver` accepts on this machine."""
    return native_solvers() + [n for n in _qpsolvers_names() if n not in _NATIVE]


def make_solver(name: str, **settings: Any) -> QPSolver:
    """A new backend instance by name.

    Raises:
        UnknownSolverError: the name is not installed; the message lists those that are.
    """
    if not isinstance(name, str):
        raise UnknownSolverError(
            f"solver must be a name (str); got {name!r}; installed: "
            f"{', '.join(available_solvers())}",
            solver=repr(name),
        )
    unknown = sorted(set(settings) - {"eps_abs", "max_iter"})
    if unknown:
        raise InvalidOptionError(
            f"solver_settings: unknown key(s) {', '.join(map(repr, unknown))}; every backend "
            "takes 'eps_abs' (absolute tolerance, > 0) and 'max_iter' (iteration cap, >= 1)"
        )
    if "eps_abs" in settings:
        settings["eps_abs"] = number_param(
            settings["eps_abs"],
            "solver_settings['eps_abs']",
            low=0.0,
            low_open=True,
            error=InvalidOptionError,
        )
    if "max_iter" in settings:
        settings["max_iter"] = int(
            number_param(
                settings["max_iter"],
                "solver_settings['max_iter']",
                low=1,
                integer=True,
                error=InvalidOptionError,
            )
        )
    if name in _NATIVE:
        return _NATIVE[name](**settings)
    if name in _qpsolvers_names():
        from .generic import QpsolversSolver

        return QpsolversSolver(name, **settings)
    hint = f" (to install it: {_MISSING[name]})" if name in _MISSING else ""
    raise UnknownSolverError(
        f"unknown QP solver {name!r}{hint}; installed: {', '.join(available_solvers())}",
        solver=str(name),
    )


__all__ = ["QPResult", "QPSolver", "available_solvers", "make_solver", "native_solvers"]
