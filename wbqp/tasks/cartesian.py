"""Cartesian impedance at a point of reference (POR)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Literal

import numpy as np
import pinocchio as pin

from .._params import frozen, matrix_param
from ..errors import InvalidTaskError
from ..kernel_specs import KernelSpec, declare_kernel
from ..model_state import FrameQuantities, ModelState
from ..robot_model import Robot
from .base import Task, TaskRows, weight_matrix

Axes = Literal["pose", "position", "orientation"]
_SLICES = {"pose": slice(0, 6), "position": slice(0, 3), "orientation": slice(3, 6)}


def _as_rotation(R: Any, name: str) -> np.ndarray:
    R = np.asarray(R, dtype=float)
    if R.shape != (3, 3) or not np.all(np.isfinite(R)):
        raise InvalidTaskError(
            f"{name}: a rotation must be a finite 3x3 matrix; got shape {R.shape}"
        )
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
        raise InvalidTaskError(f"{name}: the 3x3 matrix is not a rotation (R R^T != I or det < 0)")
    # Re-orthonormalise (closest rotation) so log3 stays exact.
    U, _, Vt = np.linalg.svd(R)
    return U @ Vt


def _ticks(value: Any, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
        raise InvalidTaskError(f"{name}: ramp_ticks must be a whole number >= 0; got {value!r}")
    return int(value)


@declare_kernel(KernelSpec("cartesian"))
class CartesianImpedance(Task):
    """Impedance at a frame: ``Omega xdd + f_star = f`` with ``f_star = B xd + K x_err`` (Eq. 2-5).

    The level row is ``J qdd = a``, ``a = Omega^-1 (f - f_star) - dJ v``, where
    ``J`` is the frame's LOCAL_WORLD_ALIGNED Jacobian (rows ``[linear; angular]``
    selected by ``axes``), ``dJ v`` its classical acceleration at ``qdd = 0``, and
    the pose error is ``x_err = [p - p_ref ; log3(R R_ref^T)]`` (world-aligned).

    Args:
        frame: name of the POR frame in the robot model.
        K: stiffness, N/m for position rows and N m/rad for orientation rows; a scalar,
            a vector (diagonal) or a full PSD matrix of the task's size.
        B: damping, N s/m and N m s/rad; same forms as ``K``.
        axes: ``"pose"`` (6 rows), ``"position"`` (3) or ``"orientation"`` (3).
        inertia: ``"passive"`` (the robot's own ``Lambda = (J M^-1 J^T)^-1``, needs no
            force sensing) or an SPD desired inertia ``Omega`` (kg, kg m^2); measured
            wrenches at the frame enter ``a`` in both cases when they are given.
        W: the level's weight for this task: ``None`` (identity), a scalar, vector or SPD
            matrix, or ``"passive"`` (``Lambda``, recomputed every tick).
        target: the reference: ``None`` latches the pose seen at the first tick; otherwise
            a ``pin.SE3``, a 4x4 homogeneous matrix, a 3-vector (position tasks) or a 3x3
            rotation (orientation tasks).
        name: the task's name in reports (defaults to ``"<frame>:<axes>"``).
    """

    def __init__(
        self,
        frame: str,
        K: Any,
        B: Any,
        *,
        axes: Axes = "pose",
        inertia: Any = "passive",
        W: Any = None,
        target: Any = None,
        name: str | None = None,
    ) -> None:
        if not isinstance(frame, str) or not frame:
            raise InvalidTaskError(f"frame must be a non-empty frame name; got {frame!r}")
        if not isinstance(axes, str) or axes not in _SLICES:
            raise InvalidTaskError(
                f"axes must be one of 'pose', 'position', 'orientation'; got {axes!r}"
            )
        if name is not None and (not isinstance(name, str) or not name):
            raise InvalidTaskError(f"name must be a non-empty string or None; got {name!r}")
        self.frame = frame
        self.axes: Axes = axes
        self._sel = _SLICES[axes]
        self._dim = 6 if axes == "pose" else 3
        self.name = name or f"{frame}:{axes}"
        self.K = K
        self.B = B
        if isinstance(inertia, str):
            if inertia != "passive":
                raise InvalidTaskError(
                    f"{self.name}: inertia must be 'passive' or an SPD matrix; got {inertia!r}"
                )
            self._inertia: np.ndarray | str = "passive"
            self._omega_inv: np.ndarray | None = None
        else:
            self._inertia = frozen(
                matrix_param(inertia, self._dim, f"{self.name}: inertia", definite=True)
            )
            self._omega_inv = np.linalg.inv(self._inertia)
        self.W = W
        self._no_force = np.zeros(self._dim)
        self._no_force.flags.writeable = False
        self._target: pin.SE3 | None = None
        if target is not None:
            self.set_target(target)

    @property
    def dim(self) -> int:
        return self._dim

    @property
    def K(self) -> np.ndarray:
        """Stiffness (m x m, read-only array); assign a scalar, vector or matrix to change it."""
        return self._K

    @K.setter
    def K(self, value: Any) -> None:
        self._K = frozen(matrix_param(value, self._dim, f"{self.name}: K"))
        self._version += 1

    @property
    def B(self) -> np.ndarray:
        """Damping (m x m, read-only array); assign a scalar, vector or matrix to change it."""
        return self._B

    @B.setter
    def B(self, value: Any) -> None:
        self._B = frozen(matrix_param(value, self._dim, f"{self.name}: B"))
        self._version += 1

    @property
    def W(self) -> np.ndarray | str:
        """The level weight: an SPD matrix (read-only array) or ``"passive"``; assignable."""
        return self._W

    @W.setter
    def W(self, value: Any) -> None:
        if value is None:
            W: np.ndarray | str = frozen(np.eye(self._dim))
        elif isinstance(value, str):
            if value != "passive":
                raise InvalidTaskError(
                    f"{self.name}: W must be None, 'passive' or an SPD matrix; got {value!r}"
                )
            W = "passive"
        else:
            W = frozen(matrix_param(value, self._dim, f"{self.name}: W", definite=True))
        self._W = W
        self.W_passive = isinstance(W, str)
        self._version += 1

    @property
    def frames(self) -> tuple[str, ...]:
        return (self.frame,)

    @property
    def passive(self) -> bool:
        """Whether the task uses the robot's own inertia (``Omega = Lambda``)."""
        return isinstance(self._inertia, str)

    @property
    def inertia(self) -> np.ndarray | str:
        """The desired inertia as given: ``"passive"`` or the SPD matrix ``Omega`` (m x m,
        read-only).  Fixed at construction (the compiled tick packs it once); for another,
        build a new task (``task.replace`` does not take it)."""
        return self._inertia

    @property
    def axis_rows(self) -> slice:
        """The rows of the frame's ``[linear; angular]`` 6-row Jacobian (and of a wrench at
        the frame) that the task uses: ``axes`` as a slice (read-only)."""
        return self._sel

    @property
    def omega_inv(self) -> np.ndarray | None:
        """The inverse desired inertia ``Omega^-1`` (m x m, read-only), ``None`` for the
        passive inertia (then ``J M^-1 J^T``, formed every tick)."""
        if self._omega_inv is None:
            return None
        view = self._omega_inv.view()
        view.flags.writeable = False
        return view

    @property
    def target(self) -> pin.SE3 | None:
        """The reference pose (``None`` until latched or set)."""
        return None if self._target is None else self._target.copy()

    def latch_target(self, state: ModelState) -> bool:
        """With no target yet, take the pose of this tick's ``state`` as the target (as
        :meth:`rows` does at the first tick).  Returns whether it did."""
        if self._target is not None:
            return False
        self._target = self._quantities(state).pose.copy()
        self._version += 1
        return True

    def set_target(self, target: Any, ramp_ticks: int = 0) -> None:
        """Set the reference: ``pin.SE3``, 4x4 matrix, 3-vector (position) or 3x3 (orientation).

        With ``ramp_ticks = N > 0`` the reference moves there over the next ``N`` control
        ticks (position linearly, rotation along the geodesic), so the torque does not jump.
        The old target stays in place if the new one is invalid.
        """
        new = self._parse_target(target)
        n = _ticks(ramp_ticks, self.name)
        if n and self._target is not None:
            self._ramp = (self._target.copy(), new, n, 0)
        else:
            self._ramp = None
            self._target = new
        self._version += 1

    def _interpolate(self, start: pin.SE3, end: pin.SE3, s: float) -> pin.SE3:
        p = start.translation + s * (end.translation - start.translation)
        R = start.rotation @ pin.exp3(s * pin.log3(start.rotation.T @ end.rotation))
        return pin.SE3(R, p)

    def _parse_target(self, target: Any) -> pin.SE3:
        where = f"{self.name}: target"
        if isinstance(target, pin.SE3):
            p = np.array(target.translation)
            if not np.all(np.isfinite(p)):
                raise InvalidTaskError(f"{where} has a non-finite translation: {p.tolist()}")
            return pin.SE3(_as_rotation(target.rotation, where), p)
        try:
            arr = np.asarray(target, dtype=float)
        except (TypeError, ValueError) as exc:
            raise InvalidTaskError(
                f"{where} must be a pin.SE3 or an array; got {target!r}"
            ) from exc
        if arr.shape == (4, 4):
            if not np.all(np.isfinite(arr)) or not np.allclose(arr[3], [0, 0, 0, 1]):
                raise InvalidTaskError(f"{where}: not a homogeneous transform (last row 0 0 0 1)")
            return pin.SE3(_as_rotation(arr[:3, :3], where), arr[:3, 3].copy())
        if arr.shape == (3,) and self.axes == "position":
            if not np.all(np.isfinite(arr)):
                raise InvalidTaskError(f"{where} has non-finite entries")
            base = self._target.rotation if self._target is not None else np.eye(3)
            return pin.SE3(base.copy(), arr.copy())
        if arr.shape == (3, 3) and self.axes == "orientation":
            base = self._target.translation if self._target is not None else np.zeros(3)
            return pin.SE3(_as_rotation(arr, where), np.array(base))
        allowed = "a pin.SE3 or a 4x4 homogeneous matrix"
        if self.axes == "position":
            allowed += ", or a 3-vector position (m)"
        elif self.axes == "orientation":
            allowed += ", or a 3x3 rotation matrix"
        raise InvalidTaskError(f"{where} has shape {arr.shape}; expected {allowed}")

    def bind(self, robot: Robot) -> None:
        robot.frame_id(self.frame)

    def error(self, pose: pin.SE3) -> np.ndarray:
        """The task error ``x_err`` (rows selected by ``axes``) of a frame pose."""
        target = self._target
        if target is None:
            return np.zeros(self._dim)
        if self.axes == "position":
            return pose.translation - target.translation
        rot = pin.log3(pose.rotation @ target.rotation.T)
        if self.axes == "orientation":
            return rot
        err = np.empty(6)
        err[:3] = pose.translation - target.translation
        err[3:] = rot
        return err

    def _quantities(self, state: ModelState) -> FrameQuantities:
        """The kinematics the task acts on (a frame's; the centre of mass for that task)."""
        return state.frame(self.frame)

    def rows(self, state: ModelState, wrenches: Mapping[str, np.ndarray]) -> TaskRows:
        fq = self._quantities(state)
        if self._target is None:
            self._target = fq.pose.copy()
            self._version += 1
        sel = self._sel
        J = fq.J_world[sel]
        drift = fq.drift_world[sel]
        err = self.error(fq.pose)
        f_star = self.B @ fq.twist_world[sel] + self.K @ err
        # J M^-1 J^T: the passive inertia's inverse, and the base of the passive weight
        S: np.ndarray | None
        if self._omega_inv is None:
            S = omega_inv = J @ state.M_inv @ J.T
        else:
            omega_inv = self._omega_inv
            S = J @ state.M_inv @ J.T if self.W_passive else None
        wrench = wrenches.get(self.frame)
        if wrench is None:
            a = -(omega_inv @ f_star) - drift
            force = self._no_force
        else:
            force = wrench[sel].copy()
            a = omega_inv @ (force - f_star) - drift
        return TaskRows(
            J=J,
            drift=drift,
            f_star=f_star,
            omega_inv=omega_inv,
            force=force,
            W=weight_matrix(self.W, J, state.M_inv, S),
            a=a,
            passive=self._omega_inv is None,
            error=err,
        )

    def __repr__(self) -> str:
        return f"CartesianImpedance({self.frame!r}, axes={self.axes!r}, name={self.name!r})"
