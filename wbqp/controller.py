"""What every controller shares: state validation, the tick's model quantities, measured loads."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from typing import Any

import numpy as np

from ._params import vector_state
from .errors import InvalidStackError, InvalidStateError, ModelError, SolverError
from .model_state import ModelState
from .robot_model import Robot
from .stack import LevelRows, Stack

Wrenches = Mapping[str, Any]


class Controller(ABC):
    """Base class: ``compute(q, v, wrenches)`` returns actuator torques ``tau_a`` (nv,).

    Measured loads ``wrenches`` map a frame name to a world-aligned load at the frame's
    origin: a 6-vector ``[force; moment]`` (N, N m), or a 3-vector sized like the task on
    that frame (a force for a position task, a moment for an orientation task).  Their
    joint torque is ``tau_ext = sum_i J_i^T f_i``.

    Attributes:
        uses_force_feedback: whether ``compute`` uses measured loads (a simulator passes
            the contact wrenches only to controllers that do).
    """

    uses_force_feedback: bool = True

    def __init__(self, robot: Robot, stack: Stack) -> None:
        if not isinstance(robot, Robot):
            raise ModelError(f"expected a wbqp.Robot; got {type(robot).__name__}")
        if not isinstance(stack, Stack):
            raise InvalidStackError(f"expected a wbqp.Stack; got {type(stack).__name__}")
        stack.bind(robot)
        self.robot = robot
        self.stack = stack
        self.state = ModelState(robot)
        self._frame_axes: dict[str, set[str]] = {}
        for task in stack.tasks:
            axes = getattr(task, "axes", None)
            for frame in task.frames:
                self._frame_axes.setdefault(frame, set()).add(str(axes))
        self.tau_ext = np.zeros(robot.nv)
        self._loads_set = False
        self._tasks = stack.tasks

    def _wrench6(self, frame: str, value: Any) -> np.ndarray:
        self.robot.frame_id(frame)
        try:
            f = np.asarray(value, dtype=float)
        except (TypeError, ValueError) as exc:
            raise InvalidStateError(f"wrench at {frame!r} must be numeric; got {value!r}") from exc
        if f.ndim != 1 or f.shape[0] not in (3, 6):
            raise InvalidStateError(
                f"wrench at {frame!r} has shape {f.shape}; expected (6,) [force; moment] or (3,) "
                "sized like the task on that frame"
            )
        if not np.all(np.isfinite(f)):
            raise InvalidStateError(f"wrench at {frame!r} has non-finite entries: {f.tolist()}")
        if f.shape[0] == 6:
            return f.copy()
        axes = self._frame_axes.get(frame, set())
        out = np.zeros(6)
        if axes == {"position"}:
            out[:3] = f
        elif axes == {"orientation"}:
            out[3:] = f
        else:
            what = "no task" if not axes else f"tasks with axes {sorted(axes)}"
            raise InvalidStateError(
                f"wrench at {frame!r} is a 3-vector, but the frame has {what}: a 3-vector is only "
                "read as a force (position task) or a moment (orientation task); give a 6-vector "
                "[force; moment]"
            )
        return out

    def _begin(
        self, q: Any, v: Any, wrenches: Wrenches | None
    ) -> tuple[dict[str, np.ndarray], np.ndarray]:
        """Validate the inputs, update the model quantities, return the loads and ``tau_ext``."""
        q, v = self.robot.check_state(q, v)
        w6 = {} if wrenches is None else self._wrenches6(wrenches)
        self.state.update(q, v)
        self._advance_ramps()
        tau_ext = self.tau_ext
        tau_ext[:] = 0.0
        for frame, f in w6.items():
            tau_ext += self.state.frame(frame).J_world.T @ f
        self._loads_set = bool(w6)  # (a fused tick after this one clears the loads)
        return w6, tau_ext

    def _share_mass(self, fused: Any) -> None:
        """Let ``state`` and a newly attached fused tick share ``M`` and ``eta`` (the
        kernel's symmetric copies), starting from the last tick's values."""
        fused.M[:], fused.eta[:] = self.state.M, self.state.eta
        self.state.M, self.state.eta = fused.M, fused.eta

    def _fused_begin(self, fused: Any, q: Any, v: Any, wrenches: Wrenches | None) -> np.ndarray:
        """The fused path's start: validate, run the pinocchio calls, set targets and loads.

        Returns ``tau_ext``.  A state that is already a float vector of the right size goes
        straight to the kernel, which checks that it is finite.
        """
        robot = self.robot
        if not (type(q) is np.ndarray and q.dtype == np.float64 and q.shape == (robot.nq,)):
            q = vector_state(q, robot.nq, "q")
        if not (type(v) is np.ndarray and v.dtype == np.float64 and v.shape == (robot.nv,)):
            v = vector_state(v, robot.nv, "v")
        # every input is checked before anything moves on (a target ramp included)
        w6 = self._wrenches6(wrenches) if wrenches is not None else None
        if not fused.begin(q, v):
            robot.check_state(q, v)  # raises, naming the non-finite entries
        self._advance_ramps()
        tau_ext = self.tau_ext
        if w6:
            tau_ext[:] = 0.0
            for frame, f in w6.items():
                tau_ext += self.state.frame(frame).J_world.T @ f
            fused.prepare(w6, tau_ext)
            self._loads_set = True
        else:
            if self._loads_set:
                tau_ext[:] = 0.0
                self._loads_set = False
            fused.prepare(None, None)
        return tau_ext

    #: Set by :class:`~wbqp.Switch` while two controllers share a tick (and tasks).
    _ramp_token: object | None = None

    def _advance_ramps(self) -> None:
        """Move every ramped target change one tick on (once per tick, also for a task
        that two controllers share during a :class:`~wbqp.Switch` ramp)."""
        token = self._ramp_token
        for task in self._tasks:
            if task._ramp is not None:
                if token is not None:
                    if task._ramp_token is token:
                        continue
                    task._ramp_token = token
                task.advance()

    def _kernel_failure(self, code: int) -> None:
        """Raise the error of a failed fused tick (``wbqp._kernels.tick_rows`` codes)."""
        if code == 2:
            raise ModelError(
                "the mass matrix is not positive definite at this state: check the model's "
                "masses and inertias (every moving body needs mass and a PD inertia)"
            )
        raise SolverError(
            "the task rows are not finite at this state (a gain, target or load too large?); "
            "no torque returned",
            solver="kernel",
            status="non-finite",
        )

    def _wrenches6(self, wrenches: Any) -> dict[str, np.ndarray]:
        if not isinstance(wrenches, Mapping):
            raise InvalidStateError(
                "wrenches must be a mapping frame name -> load, or None; "
                f"got {type(wrenches).__name__}"
            )
        return {str(k): self._wrench6(str(k), f) for k, f in wrenches.items()}

    def level_rows(self, wrenches: Mapping[str, np.ndarray]) -> list[LevelRows]:
        """Every level's rows at the current tick (after ``_begin``)."""
        return [lvl.rows(self.state, wrenches) for lvl in self.stack]

    @abstractmethod
    def compute(self, q: Any, v: Any, wrenches: Wrenches | None = None) -> np.ndarray:
        """Actuator torques ``tau_a = u + eta`` for state ``(q, v)``, shape ``(nv,)``."""
