"""The constraint contract: a constraint turns a state into linear inequalities in ``qdd``."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import numpy as np

from ..errors import InvalidTaskError
from ..model_state import ModelState
from ..robot_model import Robot

#: Model limits at or beyond this magnitude mean "no limit" (pinocchio's default is 1.8e308).
_NO_LIMIT = 1e30


@dataclass
class Inequalities:
    """Rows ``lb <= C qdd <= ub`` (an infinite bound means no bound on that side).

    Attributes:
        C: m x nv.
        lb, ub: (m,).
        labels: one label per row, e.g. ``"TorqueLimits[elbow]"``.
    """

    C: np.ndarray
    lb: np.ndarray
    ub: np.ndarray
    labels: list[str] = field(default_factory=list)
    #: For torque rows (``C = M[dofs]``): the coordinates ``dofs``; a controller with contact
    #: forces adds their share ``-J_c^T f`` of those torques.
    torque_dofs: np.ndarray | None = None


class Constraint(ABC):
    """Base class of hard constraints (applied at every level of the cascade)."""

    name: str

    def __init__(self, robot: Robot) -> None:
        if not isinstance(robot, Robot):
            raise InvalidTaskError(
                f"{type(self).__name__} needs a wbqp.Robot; got {type(robot).__name__}"
            )
        self.robot = robot
        self.name = type(self).__name__

    def bind(self, robot: Robot) -> None:
        """Check that the constraint was made for this robot's model."""
        if robot.model is not self.robot.model and robot.nv != self.robot.nv:
            raise InvalidTaskError(
                f"{self.name} was built for a robot with nv={self.robot.nv}, "
                f"but the controller's robot has nv={robot.nv}"
            )

    @abstractmethod
    def inequalities(self, state: ModelState, tau_ext: np.ndarray) -> Inequalities:
        """The rows at the current tick (``tau_ext``: measured external joint torque)."""


def numeric_array(value: object, what: str) -> np.ndarray:
    """``np.asarray(value, dtype=float)``, or an ``InvalidTaskError`` saying ``what``."""
    if value is None or isinstance(value, (str, bytes, dict)):
        raise InvalidTaskError(f"{what}; got {value!r}")
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidTaskError(f"{what}; got {value!r}") from None


def fixed(name: str, doc: str) -> property:
    """A read-only attribute backed by ``_<name>`` (a read-only array or a number): a
    constraint's limits are fixed at construction, where they are validated and where the
    fused kernels pack them; build a new constraint (and controller) to change them."""
    return property(lambda self: getattr(self, "_" + name), doc=doc)


def row_labels() -> property:
    """A read-only ``labels`` attribute backed by ``_labels``: one label per row of
    :meth:`Constraint.inequalities`, in order, fixed at construction (a tuple)."""
    return property(
        lambda self: tuple(self._labels),
        doc="The labels of the rows, in the order of inequalities() (read-only).",
    )


def positive_vector(value: object, size: int, name: str) -> np.ndarray:
    """A limit vector: a scalar or ``size`` values, all finite and > 0."""
    arr = numeric_array(value, f"{name} must be a scalar or {size} numbers")
    if arr.ndim == 0:
        arr = np.full(size, float(arr))
    if arr.shape != (size,):
        raise InvalidTaskError(f"{name} must be a scalar or {size} values; got shape {arr.shape}")
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise InvalidTaskError(f"{name} must be finite and > 0; got {arr.tolist()}")
    return arr.copy()  # (the caller's array stays its own: the constraint freezes this one)
