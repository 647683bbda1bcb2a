"""Ramped switching between controllers: add, remove or reorder tasks, or change weights,
without a torque jump.

A strict hierarchy changes its answer abruptly when a task appears, disappears or changes
its weight: a new task at level ``k`` takes freedom from every level below it in one tick.
:class:`Switch` runs the old and the new controller side by side for ``ramp_ticks`` ticks and
returns the blend of their torques,

    tau = (1 - s) tau_old + s tau_new,      s = i / ramp_ticks,  i = 1 .. ramp_ticks,

then drops the old controller.  At a given state the joint acceleration is affine in the
torque (``qdd = M^-1 (tau + tau_ext - eta)``), so the blend's ``qdd`` is the same blend of
the two controllers' accelerations: every hard row (a linear inequality in ``qdd``) that
both controllers meet, the blend meets too.  Each tick's torque changes by at most
``|tau_new - tau_old| / ramp_ticks`` from the switch itself, on top of the state's motion.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .controller import Controller, Wrenches
from .errors import InvalidStackError, InvalidTaskError, ModelError
from .stack import Stack


class Switch:
    """A controller that can be replaced by another one over a ramp, without a torque jump.

    Args:
        controller: the controller to start with (a :class:`~wbqp.CascadeQP`,
            :class:`~wbqp.ClosedForm` or any :class:`~wbqp.Controller`).

    Example::

        ctrl = wbqp.Switch(wbqp.CascadeQP(robot, wbqp.Stack(por1, posture), limits))
        ...
        # add POR 2 at level 2, blended in over 200 ticks (0.2 s at 1 kHz)
        ctrl.switch_to(wbqp.CascadeQP(robot, wbqp.Stack(por1, por2, posture), limits), 200)

    Both controllers are computed on every tick of a ramp (twice the time per tick).  Tasks
    that both stacks share are the same objects: their target ramps advance once per tick.
    A weight change is a switch to a stack holding the task with the new weight
    (``task.replace(W=...)`` makes that copy, keeping its target).

    Attributes:
        controller: the controller in charge (the new one once a switch has started).
        blend: the new controller's share ``s`` of the last torque (1 outside a ramp).
    """

    def __init__(self, controller: Controller) -> None:
        self._check(controller, "controller")
        self.controller = controller
        self._old: Controller | None = None
        self._ticks = 0
        self._done = 0
        self.blend = 1.0

    @staticmethod
    def _check(controller: Any, what: str) -> None:
        if not isinstance(controller, Controller):
            raise InvalidStackError(
                f"{what} must be a wbqp controller (CascadeQP, ClosedForm, ...); "
                f"got {type(controller).__name__}"
            )

    @property
    def robot(self) -> Any:
        return self.controller.robot

    @property
    def stack(self) -> Stack:
        """The stack of the controller in charge."""
        return self.controller.stack

    @property
    def state(self) -> Any:
        return self.controller.state

    @property
    def tau_ext(self) -> np.ndarray:
        return self.controller.tau_ext

    @property
    def last(self) -> Any:
        """The report of the controller in charge (``None`` for controllers without one)."""
        return getattr(self.controller, "last", None)

    @property
    def uses_force_feedback(self) -> bool:  # type: ignore[override]
        old = self._old
        return bool(self.controller.uses_force_feedback) or (
            old is not None and bool(old.uses_force_feedback)
        )

    @property
    def switching(self) -> bool:
        """Whether a ramp is in progress."""
        return self._old is not None

    def switch_to(self, controller: Controller, ramp_ticks: int) -> None:
        """Hand over to ``controller``, blending its torque in over ``ramp_ticks`` ticks.

        A switch during a ramp starts from the torque blend of that moment: the controller
        that was ramping out is dropped, the one that was ramping in becomes the old one.
        ``ramp_ticks = 0`` switches at the next tick.

        Raises:
            InvalidStackError: not a controller.
            ModelError: the new controller drives another robot model.
            InvalidTaskError: ``ramp_ticks`` is not an integer >= 0.
        """
        self._check(controller, "switch_to's controller")
        if controller.robot.model is not self.controller.robot.model and (
            controller.robot.nq != self.controller.robot.nq
            or controller.robot.nv != self.controller.robot.nv
        ):
            raise ModelError(
                "switch_to: the new controller drives another robot "
                f"(nq={controller.robot.nq}, nv={controller.robot.nv}; this one has "
                f"nq={self.controller.robot.nq}, nv={self.controller.robot.nv})"
            )
        if isinstance(ramp_ticks, bool) or not isinstance(ramp_ticks, (int, np.integer)):
            raise InvalidTaskError(f"ramp_ticks must be an integer >= 0; got {ramp_ticks!r}")
        if ramp_ticks < 0:
            raise InvalidTaskError(f"ramp_ticks must be an integer >= 0; got {ramp_ticks}")
        if controller is self.controller:
            return
        self._old = self.controller if ramp_ticks > 0 else None
        self.controller = controller
        self._ticks = int(ramp_ticks)
        self._done = 0

    def compute(self, q: Any, v: Any, wrenches: Wrenches | None = None) -> np.ndarray:
        """Actuator torques: the controller in charge's, blended with the old one's in a ramp.

        Raises:
            WBQPError: whatever either controller raises (no torque is returned then; the
                ramp does not advance).
        """
        old, new = self._old, self.controller
        if old is None:
            self.blend = 1.0
            return new.compute(q, v, wrenches)
        token = object()  # shared target ramps advance once in this tick
        old._ramp_token = new._ramp_token = token
        try:
            tau_old = old.compute(q, v, wrenches)
            tau_new = new.compute(q, v, wrenches)
        finally:
            old._ramp_token = new._ramp_token = None
        s = (self._done + 1) / self._ticks
        self._done += 1
        if self._done >= self._ticks:
            self._old = None
        self.blend = s
        return (1.0 - s) * tau_old + s * tau_new

    def __repr__(self) -> str:
        ramp = f", ramping {self._done}/{self._ticks}" if self._old is not None else ""
        return f"Switch({type(self.controller).__name__}{ramp})"
