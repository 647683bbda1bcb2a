"""Checks of task gains against the control period."""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

from .._linalg import sqrtm_spd
from .._params import number_param
from ..errors import InvalidStackError, ModelError, WBQPWarning
from ..model_state import ModelState
from ..robot import Robot
from ..stack import Stack
from .cartesian import CartesianImpedance
from .joint import JointImpedance


def _max_rate(Omega_inv: np.ndarray, G: np.ndarray) -> float:
    """The largest eigenvalue of ``Omega^-1 G`` (``G`` symmetric PSD): of
    ``S G S`` with ``S = Omega^-1/2``, the same spectrum."""
    S = sqrtm_spd(Omega_inv)
    return float(np.linalg.eigvalsh(S @ (0.5 * (G + G.T)) @ S)[-1])


def check_gains(
    robot: Robot, stack: Stack, dt: float, q: Any = None, *, warn: bool = True
) -> list[str]:
    """Tasks whose stiffness and damping cannot be stable at the control period ``dt``.

    Each task's closed loop is ``Omega xdd + B xd + K x_err = 0``, stepped every ``dt``
    (semi-implicit Euler).  Along a direction with ``k = Omega^-1 K`` and ``b = Omega^-1 B``
    the step is stable only if ``b dt < 2`` and ``k dt^2 + 2 b dt < 4`` (Jury's test on
    ``z^2 - (2 - b dt - k dt^2) z + (1 - b dt)``); this checks the largest rates (a sufficient
    test of instability when ``K`` and ``B`` share eigenvectors, and a warning sign
    otherwise).  Passive inertias are evaluated at ``q`` (default ``robot.q0``).

    Returns one message per task that fails, and with ``warn`` issues each as a
    :class:`wbqp.WBQPWarning`.
    """
    dt = number_param(dt, "dt (the control period, s)", low=0.0, low_open=True)
    if not isinstance(robot, Robot):
        raise ModelError(f"check_gains: robot must be a wbqp.Robot; got {type(robot).__name__}")
    if not isinstance(stack, Stack):
        raise InvalidStackError(
            f"check_gains: stack must be a wbqp.Stack; got {type(stack).__name__}"
        )
    stack.bind(robot)
    state = ModelState(robot)
    state.update(
        robot.q0 if q is None else robot.check_state(q, np.zeros(robot.nv))[0], np.zeros(robot.nv)
    )
    out: list[str] = []
    for task in stack.tasks:
        if isinstance(task, CartesianImpedance):
            J = task._quantities(state).J_world[task._sel]
            Oi = J @ state.M_inv @ J.T if task.passive else task._omega_inv
        elif isinstance(task, JointImpedance):
            Oi = state.M_inv if task._omega_inv is None else task._omega_inv
        else:
            continue
        if Oi is None:
            continue
        k = _max_rate(Oi, task.K)
        b = _max_rate(Oi, task.B)
        if b * dt >= 2.0 or k * dt**2 + 2.0 * b * dt >= 4.0:
            msg = (
                f"{task.name}: K and B cannot be stable at dt = {dt:g} s with this inertia "
                f"(largest rates k = {k:.3g} 1/s^2, b = {b:.3g} 1/s; a semi-implicit step "
                f"needs b dt < 2 and k dt^2 + 2 b dt < 4, here {k * dt**2 + 2 * b * dt:.3g}): "
                "lower the gains, or use a desired inertia or a shorter period"
            )
            out.append(msg)
            if warn:
                warnings.warn(msg, WBQPWarning, stacklevel=2)
    return out
