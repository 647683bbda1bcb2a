"""Joint position, velocity and acceleration limits as bounds on ``qdd``."""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

from .._kernels import position_limit_bounds, velocity_limit_bounds
from .._params import frozen, number_param
from ..errors import InvalidTaskError, ModelError, WBQPWarning
from ..kernel_specs import KernelSpec, declare_kernel
from ..model_state import ModelState
from ..robot_model import Robot
from .base import _NO_LIMIT, Constraint, Inequalities, fixed, positive_vector, row_labels

_NO_POSITION_LIMIT = 1e9
#: A joint past its limit by no more than this (relative) is at it (round-off): no warning.
_ROUND_OFF = 1e-9


def _check_dt(dt: float, name: str) -> float:
    return number_param(dt, f"{name}: dt (the control period, s)", low=0.0, low_open=True)


def _scalar_dofs(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """Velocity and configuration indices of the 1-DOF joints whose nq equals nv."""
    iv, iq = [], []
    model = robot.model
    for j in range(1, model.njoints):
        jm = model.joints[j]
        if jm.nq == 1 and jm.nv == 1:
            iv.append(jm.idx_v)
            iq.append(jm.idx_q)
    return np.array(iv, dtype=int), np.array(iq, dtype=int)


# (the fused tick runs it on a fixed base only)
@declare_kernel(KernelSpec("acceleration_box", whole_body=False))
class JointAccelerationLimits(Constraint):
    """``-a_max <= qdd <= a_max`` (rad/s^2 or m/s^2).

    Args:
        robot: the robot.
        a_max: a scalar or nv positive values.
    """

    a_max = fixed("a_max", "Acceleration bounds (read-only).")
    labels = row_labels()

    def __init__(self, robot: Robot, a_max: Any) -> None:
        super().__init__(robot)
        self._a_max = frozen(positive_vector(a_max, robot.nv, "JointAccelerationLimits: a_max"))
        self._C = np.eye(robot.nv)
        self._labels = [f"JointAccelerationLimits[{n}]" for n in robot.dof_names]

    def inequalities(self, state: ModelState, tau_ext: np.ndarray) -> Inequalities:
        return Inequalities(C=self._C, lb=-self.a_max, ub=self.a_max.copy(), labels=self._labels)


# (the fused tick runs it on a fixed base only)
@declare_kernel(KernelSpec("velocity_box", whole_body=False))
class JointVelocityLimits(Constraint):
    """``|v + dt qdd| <= v_max``: the velocity after one control period stays in bounds.

    A joint already faster than ``v_max`` is slowed at up to ``max_deceleration`` (the
    bound never asks for more), instead of an infeasible one-period correction.

    On a floating base the rows cover the actuated coordinates (``robot.actuated``; the
    base's velocity is no joint's), and ``v_max``, ``max_deceleration`` have one value per
    actuated coordinate.

    Args:
        robot: the robot.
        dt: control period (s).
        v_max: a scalar or one positive value per (actuated) coordinate; default: the
            model's velocity limits.
        max_deceleration: the largest deceleration asked of a joint beyond ``v_max``
            (rad/s^2), scalar or one value per (actuated) coordinate.
    """

    dt = fixed("dt", "Control period (s; read-only).")
    v_max = fixed("v_max", "Velocity bounds of the covered coordinates (read-only).")
    max_deceleration = fixed("max_deceleration", "Deceleration beyond v_max (read-only).")
    labels = row_labels()

    def __init__(
        self,
        robot: Robot,
        dt: float = 1e-3,
        v_max: Any = None,
        max_deceleration: Any = 50.0,
    ) -> None:
        super().__init__(robot)
        self._dt = _check_dt(dt, "JointVelocityLimits")
        self.dofs = robot.actuated
        n = len(self.dofs)
        if v_max is None:
            v_max = robot.velocity_limit[self.dofs]
            bad = [
                robot.dof_names[self.dofs[i]]
                for i in np.flatnonzero(~((v_max > 0) & (v_max < _NO_LIMIT)))
            ]
            if bad:
                raise ModelError(
                    f"JointVelocityLimits: the model has no positive velocity limit for {bad}; "
                    "set <limit velocity=...> in the URDF or pass v_max"
                )
        self._v_max = frozen(positive_vector(v_max, n, "JointVelocityLimits: v_max"))
        self._max_deceleration = frozen(
            positive_vector(max_deceleration, n, "JointVelocityLimits: max_deceleration")
        )
        self._C = np.eye(robot.nv)[self.dofs]
        self._labels = [f"JointVelocityLimits[{robot.dof_names[i]}]" for i in self.dofs]
        self._warned: set[str] = set()

    def inequalities(self, state: ModelState, tau_ext: np.ndarray) -> Inequalities:
        v = state.v[self.dofs]
        if np.any(np.abs(v) > self.v_max * (1.0 + _ROUND_OFF)):
            self.warn_outside(state.v)
        lb, ub = np.empty(v.shape[0]), np.empty(v.shape[0])
        # (the fused tick's formula, one compiled function for both paths)
        velocity_limit_bounds(v, self.v_max, self.max_deceleration, self.dt, lb, ub)
        return Inequalities(C=self._C, lb=lb, ub=ub, labels=self._labels)

    def warn_outside(self, v: np.ndarray) -> None:
        """Warn that joints are faster than their limits (``v``: nv): once per joint, the
        first time it is."""
        if len(self._warned) == len(self.dofs):  # (every joint named already)
            return
        fast = np.abs(v[self.dofs]) > self.v_max * (1.0 + _ROUND_OFF)
        bad = [
            n for n in (self.robot.dof_names[i] for i in self.dofs[fast]) if n not in self._warned
        ]
        if bad:
            self._warned.update(bad)
            warnings.warn(
                f"JointVelocityLimits: {bad} move faster than v_max; they are slowed at up to "
                f"max_deceleration (each joint is named once)",
                WBQPWarning,
                stacklevel=4,
            )


@declare_kernel(KernelSpec("position_box"))
class JointPositionLimits(Constraint):
    """Position limits made viable: each joint can still stop before its limit.

    For a joint with limits ``[q_min, q_max]`` and a braking deceleration ``A``, the
    acceleration over the next period must keep the predicted position inside the
    limits and the predicted velocity low enough to stop at ``A`` before the limit
    (see ``wbqp._kernels._upper_acc``); likewise for the lower limit.  This makes the bound
    depend on ``dt``.  A state already beyond the braking curve is asked to brake at
    ``A``.  Joints without finite limits (continuous joints) get no rows.

    Args:
        robot: the robot.
        dt: control period (s).
        max_deceleration: ``A`` (rad/s^2), scalar or nv values; keep it within what the
            torque limits allow, or the constraints can conflict.
        margin: keep this far (rad or m) inside the model's limits.
    """

    dt = fixed("dt", "Control period (s; read-only).")
    q_min = fixed("q_min", "Lower position limits of the limited joints, margin in (read-only).")
    q_max = fixed("q_max", "Upper position limits of the limited joints, margin in (read-only).")
    max_deceleration = fixed("max_deceleration", "Braking deceleration, nv values (read-only).")
    margin = fixed("margin", "Distance kept inside the model's limits (read-only).")
    dofs = fixed("iv", "Velocity coordinates of the limited joints, one per row (read-only).")
    q_indices = fixed("iq", "Configuration coordinates of the limited joints (read-only).")
    labels = row_labels()

    def __init__(
        self, robot: Robot, dt: float = 1e-3, max_deceleration: Any = 10.0, margin: float = 0.0
    ) -> None:
        super().__init__(robot)
        self._dt = _check_dt(dt, "JointPositionLimits")
        A = positive_vector(max_deceleration, robot.nv, "JointPositionLimits: max_deceleration")
        margin = number_param(margin, "JointPositionLimits: margin (rad or m)", low=0.0)
        self._max_deceleration, self._margin = frozen(A), margin
        iv, iq = _scalar_dofs(robot)
        lo = robot.lower_position_limit[iq] + margin
        hi = robot.upper_position_limit[iq] - margin
        finite = (
            (np.abs(lo) < _NO_POSITION_LIMIT)
            & (np.abs(hi) < _NO_POSITION_LIMIT)
            & np.isfinite(lo)
            & np.isfinite(hi)
        )
        iv, iq, lo, hi = iv[finite], iq[finite], lo[finite], hi[finite]
        if np.any(lo >= hi):
            bad = [robot.dof_names[i] for i in iv[lo >= hi]]
            raise InvalidTaskError(f"JointPositionLimits: empty range after the margin for {bad}")
        self._iv, self._iq = frozen(iv), frozen(iq)
        self._q_min, self._q_max = frozen(lo), frozen(hi)
        self._A = A[iv]
        self._C = np.zeros((iv.size, robot.nv))
        self._C[np.arange(iv.size), iv] = 1.0
        self._labels = [f"JointPositionLimits[{robot.dof_names[i]}]" for i in iv]
        self._warned: set[str] = set()

    def inequalities(self, state: ModelState, tau_ext: np.ndarray) -> Inequalities:
        q = state.q[self._iq]
        v = state.v[self._iv]
        slack = _ROUND_OFF * (1.0 + np.abs(q))
        if np.any(q > self.q_max + slack) or np.any(q < self.q_min - slack):
            self.warn_outside(state.q)
        # (one compiled formula for both paths: wbqp._kernels._upper_acc)
        k = q.shape[0]
        lb, ub = np.empty(k), np.empty(k)
        position_limit_bounds(q, v, self.q_min, self.q_max, self._A, self.dt, lb, ub)
        return Inequalities(C=self._C, lb=lb, ub=ub, labels=self._labels)

    def warn_outside(self, q: np.ndarray) -> None:
        """Warn that joints are outside their position limits: once per joint, the first
        time it is (every joint that crosses is named)."""
        if len(self._warned) == len(self._iv):  # (every joint named already)
            return
        qi = q[self._iq]
        slack = _ROUND_OFF * (1.0 + np.abs(qi))
        out = (qi > self.q_max + slack) | (qi < self.q_min - slack)
        bad = [n for n in (self.robot.dof_names[i] for i in self._iv[out]) if n not in self._warned]
        if bad:
            self._warned.update(bad)
            worst = np.maximum(qi - self.q_max, self.q_min - qi)[out].max()
            warnings.warn(
                f"JointPositionLimits: {bad} are outside their limits (by up to {worst:.3g}); "
                "they are brought back at up to max_deceleration (each joint is named once)",
                WBQPWarning,
                stacklevel=4,
            )
