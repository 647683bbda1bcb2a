"""The task contract: a task turns a robot state into the rows (J, a, W) of its level."""

from __future__ import annotations

import copy
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.linalg.lapack import dpotrf, dpotri

from ..errors import InvalidTaskError, SolverError
from ..model_state import ModelState
from ..robot_model import Robot


@dataclass
class TaskRows:
    """One task's contribution to its priority level, at one tick.

    The task asks for ``J qdd = a`` in the norm ``W``, with (conventions page, Eq. 2/4)::

        a = Omega^-1 (f - f_star) - drift

    Attributes:
        J: m x nv task Jacobian (world-aligned for Cartesian tasks).
        drift: ``dJ v`` (m,), the task acceleration at ``qdd = 0``.
        f_star: spring-damper force ``B xd + K x_err`` (m,).
        omega_inv: inverse desired inertia (m x m); ``J M^-1 J^T`` for passive inertia.
        force: the measured load at the task (m,), zeros when none is given.
        W: the level's weight for this task (m x m, SPD).
        a: the desired task acceleration (m,).
        passive: whether the inertia is the robot's own (``Omega = Lambda``).
        error: the task error (pose error, or joint error ``q - q_ref``) (m,).
    """

    J: np.ndarray
    drift: np.ndarray
    f_star: np.ndarray
    omega_inv: np.ndarray
    force: np.ndarray
    W: np.ndarray
    a: np.ndarray
    passive: bool
    error: np.ndarray


def check_task_rows(rows: Any, name: str, dim: int, nv: int) -> None:
    """A task's rows as its level needs them: ``J`` (dim x nv), ``a`` (dim,) and ``W``
    (dim x dim), all finite.

    Raises:
        InvalidTaskError: a shape is wrong (a user's ``rows()``), naming the task.
        SolverError: a value is not finite at this state (status ``"non-finite"``).
    """
    for field, shape in (("J", (dim, nv)), ("a", (dim,)), ("W", (dim, dim))):
        value = getattr(rows, field, None)
        if not isinstance(value, np.ndarray) or value.shape != shape:
            got = getattr(value, "shape", type(value).__name__)
            raise InvalidTaskError(
                f"{name}: rows() gave {field} of shape {got}; expected {shape} (the task has "
                f"{dim} rows, the robot {nv} velocity coordinates)"
            )
        if not np.isfinite(value).all():
            raise SolverError(
                f"{name}: rows() gave a non-finite {field} at this state; no torque returned",
                solver="task rows",
                status="non-finite",
            )


class Task(ABC):
    """Base class of every task.

    Subclasses implement :meth:`bind` (check the parameters against the robot)
    and :meth:`rows`.  The weight ``W`` is the level's norm for this task: the
    level minimises ``|| W^(1/2) (J qdd - a) ||^2``.
    """

    #: A short name used in reports and error messages.
    name: str
    #: Bumped whenever a parameter or the target changes (compiled paths repack then).
    _version: int = 0
    #: A target change in progress: (start, end, ticks, ticks done), or None.
    _ramp: Any = None
    #: The tick token of the last :meth:`advance` under a :class:`~wbqp.Switch`.
    _ramp_token: object | None = None

    def replace(self, **params: Any) -> Task:
        """A copy of the task with some parameters changed (``K``, ``B``, ``W``, ...), and the
        same target (latched or set) and target ramp; for :meth:`wbqp.Switch.switch_to`.

        The parameters are validated like assignments; this task is never changed.

        Raises:
            InvalidTaskError: an unknown parameter, or an invalid value.
        """
        allowed = self._replaceable()
        unknown = sorted(set(params) - set(allowed))
        if unknown:
            raise InvalidTaskError(
                f"{self.name}: replace() cannot change {', '.join(unknown)}; "
                f"it changes {', '.join(allowed)}"
            )
        # (the bound robot model is shared, not copied)
        memo = {id(v): v for v in vars(self).values() if isinstance(v, Robot)}
        new = copy.deepcopy(self, memo)
        new._ramp_token = None
        for key, value in params.items():
            setattr(new, key, value)
        return new

    @property
    def version(self) -> int:
        """A counter bumped whenever a parameter or the target changes (read-only; the
        compiled paths repack a task when it moves)."""
        return self._version

    def _replaceable(self) -> tuple[str, ...]:
        """The parameters :meth:`replace` may change (validated, assignable properties)."""
        return ("K", "B", "W")

    def advance(self) -> None:
        """Move a ramped target change one tick on (controllers call this every tick)."""
        ramp = self._ramp
        if ramp is None:
            return
        start, end, total, done = ramp
        done += 1
        self._target = self._interpolate(start, end, done / total)
        self._ramp = None if done >= total else (start, end, total, done)
        self._version += 1

    def _interpolate(self, start: Any, end: Any, s: float) -> Any:
        """The target a fraction ``s`` of the way from ``start`` to ``end``."""
        return end

    @property
    @abstractmethod
    def dim(self) -> int:
        """Number of rows (known after :meth:`bind` for joint tasks)."""

    @abstractmethod
    def bind(self, robot: Robot) -> None:
        """Check the task against a robot (frames, sizes). Called by controllers."""

    @abstractmethod
    def rows(self, state: ModelState, wrenches: Mapping[str, np.ndarray]) -> TaskRows:
        """The task's rows at the current tick.

        Args:
            state: the tick's model quantities (already updated).
            wrenches: measured loads, frame name to a world-aligned 6-vector
                ``[force; moment]``.
        """

    @property
    def frames(self) -> tuple[str, ...]:
        """The frames the task acts on (empty for joint-space tasks)."""
        return ()


_LOWER: dict[int, tuple[np.ndarray, np.ndarray]] = {}


def _lower_indices(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Strictly-lower-triangle indices of an n x n matrix (cached: numpy's are slow to make)."""
    idx = _LOWER.get(n)
    if idx is None:
        idx = _LOWER[n] = np.tril_indices(n, -1)
    return idx


#: Relative damping of the passive weight's inverse (see :func:`weight_matrix`).
PASSIVE_W_DAMPING = 1e-9


def weight_matrix(
    W: np.ndarray | str, J: np.ndarray, M_inv: np.ndarray, S: np.ndarray | None = None
) -> np.ndarray:
    """The numeric weight: a fixed matrix, or ``Lambda`` for ``"passive"``.

    ``Lambda = (J M^-1 J^T + d I)^-1`` with ``d = PASSIVE_W_DAMPING * trace(J M^-1 J^T)``:
    the task's kinetic metric, kept positive definite and continuous through a singular
    configuration (a pseudo-inverse would drop a direction abruptly, and with it the task's
    rows in that direction).  Away from singularities it differs from the exact inverse by
    about ``1e-9`` relative.  ``S`` is ``J M^-1 J^T`` when the caller has it already.
    """
    if isinstance(W, str):
        S = J @ M_inv @ J.T if S is None else S.copy()
        # (a floor that keeps 1/d finite: a task whose Jacobian is zero has S = 0)
        d = PASSIVE_W_DAMPING * max(float(np.trace(S)), 1e-290)
        n = S.shape[0]
        S.flat[:: n + 1] += d
        c, info = dpotrf(S, lower=0, clean=1)
        if info == 0:
            inv, info = dpotri(c, lower=0)
            if info == 0:
                low = _lower_indices(n)
                inv[low] = inv.T[low]  # dpotri fills the upper triangle only
                return inv
        w, V = np.linalg.eigh(S)  # not reached for a positive definite S: a safe fallback
        return (V / np.clip(w, d, None)) @ V.T
    return W
