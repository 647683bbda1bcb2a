"""The solver contract: one dense QP ``min 1/2 x'Hx + g'x  s.t.  lb <= C x <= ub``."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

#: Bounds beyond this magnitude are treated as absent by every backend.
INF = 1e20

#: Normalised statuses.
SOLVED = "solved"
INFEASIBLE = "infeasible"
MAX_ITER = "max_iter"
FAILED = "failed"


@dataclass
class QPResult:
    """A backend's answer.

    Attributes:
        x: the primal solution (meaningful when ``status == "solved"``).
        status: ``"solved"``, ``"infeasible"``, ``"max_iter"`` or ``"failed"``.
        backend_status: the backend's own status text.
        iterations: the backend's iteration count.
        time_s: wall time of the backend call (s).
        dual: multipliers of the constraint rows (``None`` where the backend gives none);
            nonzero on the rows the backend holds at a bound.
    """

    x: np.ndarray
    status: str
    backend_status: str
    iterations: int
    time_s: float
    dual: np.ndarray | None = None

    @property
    def ok(self) -> bool:
        return self.status == SOLVED


class QPSolver(ABC):
    """A persistent QP backend: keep one per problem and call :meth:`solve` every tick.

    Backends keep their solver objects while the problem dimensions stay the same and
    warm-start from the previous solution.

    Args:
        eps_abs: absolute tolerance (primal and dual residuals, where the backend has one).
        max_iter: iteration cap.
    """

    name: ClassVar[str] = ""

    def __init__(self, *, eps_abs: float = 1e-10, max_iter: int = 10000) -> None:
        self.eps_abs = float(eps_abs)
        self.max_iter = int(max_iter)

    @abstractmethod
    def solve(
        self, H: np.ndarray, g: np.ndarray, C: np.ndarray, lb: np.ndarray, ub: np.ndarray
    ) -> QPResult:
        """Solve one QP; ``C`` may have zero rows, bounds may be infinite."""


def clip_bounds(lb: np.ndarray, ub: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Replace infinite bounds by ``-INF``/``INF``."""
    return np.clip(lb, -INF, INF), np.clip(ub, -INF, INF)
