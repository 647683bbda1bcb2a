"""One tick's problem, as the cascade poses it: what every solver strategy consumes.

The decision variable is ``x = (qdd, f_1, ..., f_k)``: the joint accelerations (``nv``),
then each contact's force.  Level ``k`` asks ``B_k x ~ c_k`` in its norm (``B_k = L^T J_k``,
``c_k = L^T a_k`` with ``W_k = L L^T``, Eq. 15's weighted rows); the levels are solved in
priority order, each over the optimal set of the levels above, and a final level minimises
``||x||^2`` over what is left.  Every level is subject to the hard rows ``lb <= C x <= ub``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._linalg import relative_violation

#: A missing side of a hard row is stored as this bound (so relative slacks stay numbers).
NO_BOUND = 1e300


@dataclass(frozen=True)
class Hierarchy:
    """A tick's lexicographic problem (arrays are copies, read-only).

    Attributes:
        B, c: every level's weighted rows and right-hand sides, level by level.
        breaks: level ``k`` owns rows ``breaks[k]:breaks[k+1]`` (``len(level_names) + 1``
            entries).
        level_names: the levels' names (with contacts or a floating base the first is
            ``"contacts"``: the floating base's equation of motion and the contacts' rows).
        C, lb, ub: the hard rows; a missing side is ``±NO_BOUND``.
        labels: one label per hard row (``"TorqueLimits[elbow]"``, ``"left_sole: CoP x+"``).
        nv: the number of joint accelerations at the front of ``x``.
    """

    B: np.ndarray
    c: np.ndarray
    breaks: np.ndarray
    level_names: tuple[str, ...]
    C: np.ndarray
    lb: np.ndarray
    ub: np.ndarray
    labels: tuple[str, ...]
    nv: int

    def __post_init__(self) -> None:
        for name in ("B", "c", "breaks", "C", "lb", "ub"):
            getattr(self, name).flags.writeable = False

    @property
    def nx(self) -> int:
        """The size of ``x``."""
        return int(self.B.shape[1])

    def level(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Level ``k``'s rows ``(B_k, c_k)`` (0-based)."""
        r0, r1 = int(self.breaks[k]), int(self.breaks[k + 1])
        return self.B[r0:r1], self.c[r0:r1]

    def violation(self, x: np.ndarray) -> np.ndarray:
        """Each hard row's violation at ``x`` relative to ``1 + |bound|`` (<= 0: met)."""
        return relative_violation(self.C @ x, self.lb, self.ub)


__all__ = ["NO_BOUND", "Hierarchy"]
