"""Checks of task gains against the control period."""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

from .._linalg import sqrtm_spd
from .._params import number_param
from ..errors import InvalidStackError, InvalidTaskError, ModelError, WBQPWarning
from ..model_state import ModelState
from ..robot_model import Robot
from ..stack import Stack
from .cartesian import CartesianImpedance
from .joint import JointImpedance


def _max_rate(Omega_inv: np.ndarray, G: np.ndarray) -> float:
    """The largest eigenvalue of ``Omega^-1 G`` (``G`` symmetric PSD): of
    ``S G S`` with ``S = Omega^-1/2``, the same spectrum."""
    S = sqrtm_spd(Omega_inv)
    return float(np.linalg.eigvalsh(S @ (0.5 * (G + G.T)) @ S)[-1])


def _state_at(robot: Robot, q: Any) -> ModelState:
    """The model quantities at ``q`` (default ``robot.q0``), at rest."""
    state = ModelState(robot)
    state.update(
        robot.q0 if q is None else robot.check_state(q, np.zeros(robot.nv))[0], np.zeros(robot.nv)
    )
    return state


def _inverse_inertia(task: CartesianImpedance | JointImpedance, state: ModelState) -> np.ndarray:
    """``Omega^-1`` of a task's closed loop ``Omega xdd + B xd + K x_err = 0`` at ``state``:
    ``J M^-1 J^T`` for a passive inertia (for a posture, ``M^-1`` on the coordinates it
    covers), the desired one's inverse otherwise (a posture's default: unit inertia)."""
    if isinstance(task, CartesianImpedance):
        if task._omega_inv is not None:
            return task._omega_inv
        J = task._quantities(state).J_world[task._sel]
        return J @ state.M_inv @ J.T
    if task._omega_inv is not None:
        return task._omega_inv
    sel = task._sel
    return state.M_inv if sel is None else state.M_inv[np.ix_(sel, sel)]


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
    state = _state_at(robot, q)
    out: list[str] = []
    for task in stack.tasks:
        if not isinstance(task, (CartesianImpedance, JointImpedance)):
            continue
        Oi = _inverse_inertia(task, state)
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


def critical_damping(robot: Robot, task: Any, *, zeta: float = 1.0, q: Any = None) -> np.ndarray:
    """A damping matrix ``B`` that damps every mode of the task's impedance by ``zeta``.

    The task's closed loop is ``Omega xdd + B xd + K x_err = 0``, with ``Omega`` its inertia at
    ``q`` (default ``robot.q0``): the passive ``Lambda = (J M^-1 J^T)^-1``, or the desired
    inertia.  With ``A = Omega^-1/2 K Omega^-1/2``, ``B = 2 zeta Omega^1/2 A^1/2 Omega^1/2``
    gives each mode of ``A`` (stiffness ``k``) the damping ``2 zeta sqrt(k)``: ``zeta = 1`` is
    critical damping on every mode at once (the factorization design, Albu-Schaeffer, Ott,
    Frese and Hirzinger, ICRA 2003), where one scalar ``B`` over-damps the light directions and
    under-damps the heavy ones.  A passive inertia changes with the configuration: ``B`` is
    exact at ``q`` and approximate near it.

    A joint posture (:class:`JointImpedance`) has unit inertia unless it was given one
    (``B = 2 zeta K^1/2``), or ``M`` with ``inertia="passive"``.

    Args:
        robot: the robot.
        task: a :class:`CartesianImpedance` (or :class:`CenterOfMass`, :class:`BaseOrientation`)
            or :class:`JointImpedance`, with its ``K``.
        zeta: the damping ratio (> 0).
        q: the configuration (default ``robot.q0``).

    Returns:
        ``B``, symmetric positive definite, of the task's size.

    Raises:
        InvalidTaskError: ``zeta`` not > 0, or a task without an impedance.
        ModelError: ``robot`` is not a :class:`wbqp.Robot`.
    """
    zeta = number_param(zeta, "zeta (the damping ratio)", low=0.0, low_open=True)
    if not isinstance(robot, Robot):
        raise ModelError(
            f"critical_damping: robot must be a wbqp.Robot; got {type(robot).__name__}"
        )
    if not isinstance(task, (CartesianImpedance, JointImpedance)):
        raise InvalidTaskError(
            "critical_damping: task must be a CartesianImpedance (or CenterOfMass, "
            f"BaseOrientation) or a JointImpedance; got {type(task).__name__}"
        )
    task.bind(robot)
    K = 0.5 * (task.K + task.K.T)
    Oi = _inverse_inertia(task, _state_at(robot, q))
    w = np.linalg.eigvalsh(0.5 * (Oi + Oi.T))
    if not (w[0] > 1e-12 * max(w[-1], 1e-300)):
        raise InvalidTaskError(
            f"critical_damping: {task.name!r} is singular at this configuration (its inverse "
            f"inertia's eigenvalues span {w[0]:.3g} to {w[-1]:.3g}): no inertia to damp along "
            "the lost direction; pass another q"
        )
    Si = sqrtm_spd(0.5 * (Oi + Oi.T))  # Omega^-1/2
    S = np.linalg.inv(Si)  # Omega^1/2
    with np.errstate(over="ignore", invalid="ignore"):
        B = 2.0 * zeta * S @ sqrtm_spd(Si @ K @ Si) @ S
    return _finite_damping(0.5 * (B + B.T), task, zeta)


def _finite_damping(B: np.ndarray, task: Any, zeta: float) -> np.ndarray:
    """``B``, or a clear error when the damping overflowed the float range."""
    if not np.all(np.isfinite(B)):
        raise InvalidTaskError(
            f"critical_damping: the damping of {task.name!r} at zeta = {zeta:.3g} is not "
            "finite (it overflows the float range): give a zeta and a stiffness of a "
            "physical size"
        )
    return B
