"""Actuator torque limits."""

from __future__ import annotations

from typing import Any

import numpy as np

from .._params import frozen
from ..errors import InvalidTaskError, ModelError
from ..kernel_specs import KernelSpec, declare_kernel
from ..model_state import ModelState
from ..robot_model import Robot
from .base import (
    _NO_LIMIT,
    Constraint,
    Inequalities,
    fixed,
    numeric_array,
    positive_vector,
    row_labels,
)


@declare_kernel(KernelSpec("torque_limits"))
class TorqueLimits(Constraint):
    """``tau_min <= tau_a <= tau_max`` with ``tau_a = M qdd + eta - tau_ext``.

    Linear in ``qdd``: ``tau_min - eta + tau_ext <= M qdd <= tau_max - eta + tau_ext``
    (N m for revolute joints, N for prismatic ones).

    Args:
        robot: the robot.
        tau_max: upper limits (scalar or one value per actuated coordinate: nv on a fixed
            base, nv - 6 on a floating base); default: the model's effort limits.
        tau_min: lower limits; default ``-tau_max``.

    Raises:
        ModelError: no ``tau_max`` given and the model has a joint without a positive
            effort limit.
    """

    tau_max = fixed("tau_max", "Upper torque limits (N m or N; read-only).")
    tau_min = fixed("tau_min", "Lower torque limits (N m or N; read-only).")
    labels = row_labels()

    def __init__(self, robot: Robot, tau_max: Any = None, tau_min: Any = None) -> None:
        super().__init__(robot)
        # the actuated coordinates (all of them on a fixed base; a floating base's six
        # coordinates have no actuator, the equation of motion holds them instead)
        self.dofs = robot.actuated
        nv = len(self.dofs)
        if tau_max is None:
            eff = robot.effort_limit[self.dofs]
            bad = [
                robot.dof_names[self.dofs[i]]
                for i in np.flatnonzero(~((eff > 0) & (eff < _NO_LIMIT)))
            ]
            if bad:
                raise ModelError(
                    f"TorqueLimits: the model has no positive effort limit for {bad}; "
                    "set <limit effort=...> in the URDF or pass tau_max"
                )
            tau_max = eff
        self._tau_max = frozen(positive_vector(tau_max, nv, "TorqueLimits: tau_max"))
        if tau_min is None:
            self._tau_min = frozen(-self.tau_max)
        else:
            tmin = numeric_array(tau_min, f"TorqueLimits: tau_min must be a scalar or {nv} numbers")
            tmin = np.full(nv, float(tmin)) if tmin.ndim == 0 else tmin
            if tmin.shape != (nv,) or not np.all(np.isfinite(tmin)):
                raise InvalidTaskError(
                    f"TorqueLimits: tau_min must be a scalar or {nv} finite values"
                )
            if np.any(tmin >= self.tau_max):
                raise InvalidTaskError(
                    "TorqueLimits: tau_min must be below tau_max for every joint"
                )
            self._tau_min = frozen(tmin.copy())
        self._labels = [f"TorqueLimits[{robot.dof_names[i]}]" for i in self.dofs]
        self._all = robot.n_base == 0

    def inequalities(self, state: ModelState, tau_ext: np.ndarray) -> Inequalities:
        offset = tau_ext - state.eta
        if self._all:
            return Inequalities(
                C=state.M,
                lb=self.tau_min + offset,
                ub=self.tau_max + offset,
                labels=self._labels,
                torque_dofs=self.dofs,
            )
        d = self.dofs
        return Inequalities(
            C=state.M[d],
            lb=self.tau_min + offset[d],
            ub=self.tau_max + offset[d],
            labels=self._labels,
            torque_dofs=d,
        )
