"""The robot model: a thin wrapper around a pinocchio model.

wbqp never attaches attributes to ``pin.Model``; everything it needs beyond the
model (names, limits, the initial configuration, the URDF's visual geometry)
lives on :class:`Robot`.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ._params import vector_state
from .errors import ModelError, UnknownFrameError


class Robot:
    """A robot model: fixed base, or floating base (a free-flyer root joint).

    Args:
        model: a pinocchio model.  A model whose first joint is a free flyer
            (``pin.JointModelFreeFlyer``) is a floating-base robot: ``q`` starts with the base
            position and unit quaternion ``(x, y, z, qx, qy, qz, qw)`` in the world, ``v`` with
            the base twist in the base frame ``(v, omega)``; configurations move with
            ``pin.integrate`` and compare with ``pin.difference``.
        name: a display name (defaults to the model's name).
        q0: the initial configuration, shape ``(nq,)`` (defaults to ``pin.neutral``).
        urdf_path: the URDF the model came from (the viewer loads its visuals).

    Attributes:
        model: the pinocchio model (do not modify it while controllers use it).
        nq, nv: configuration and velocity sizes.
        frames: every frame name of the model, in pinocchio's order.
        dof_names: one label per velocity coordinate (the joint's name, suffixed with
            an index for multi-DOF joints).
        floating_base: whether the root joint is a free flyer.
        n_base: 6 for a floating base (the unactuated velocity coordinates), else 0.
        actuated: indices of the actuated velocity coordinates (``n_base .. nv - 1``).
    """

    def __init__(
        self,
        model: pin.Model,
        *,
        name: str | None = None,
        q0: Sequence[float] | np.ndarray | None = None,
        urdf_path: str | Path | None = None,
    ) -> None:
        if not isinstance(model, pin.Model):
            raise ModelError(f"Robot needs a pinocchio.Model; got {type(model).__name__}")
        if model.nv == 0:
            raise ModelError("the model has no degrees of freedom")
        self.model = model
        self.name = name or model.name or "robot"
        self.nq = int(model.nq)
        self.nv = int(model.nv)
        if urdf_path is not None and not isinstance(urdf_path, (str, Path)):
            raise ModelError(f"urdf_path must be a path (str or Path) or None; got {urdf_path!r}")
        self.urdf_path = Path(urdf_path) if urdf_path is not None else None
        #: folders where the URDF's ``package://`` meshes are found (the viewer's search path)
        self.package_dirs: list[str] = []
        self.frames: list[str] = [f.name for f in model.frames]
        self._frame_ids: dict[str, int] = {}
        for i, frame in enumerate(model.frames):
            self._frame_ids.setdefault(frame.name, i)
        self.dof_names: list[str] = []
        for j in range(1, model.njoints):
            jname = model.names[j]
            nvj = model.joints[j].nv
            if nvj == 1:
                self.dof_names.append(jname)
            else:
                self.dof_names.extend(f"{jname}[{k}]" for k in range(nvj))
        self.floating_base = (
            model.njoints > 1 and model.joints[1].shortname() == "JointModelFreeFlyer"
        )
        self.n_base = 6 if self.floating_base else 0
        #: the total mass (kg) and weight (N, with the model's gravity)
        self.mass = float(sum(inertia.mass for inertia in model.inertias))
        self.weight = self.mass * float(np.linalg.norm(model.gravity.linear))
        self.actuated = np.arange(self.n_base, self.nv)
        self.q0 = (
            pin.neutral(model).copy() if q0 is None else vector_state(q0, self.nq, "q0").copy()
        )
        if self.floating_base:
            quat = self.q0[3:7]
            norm = float(np.linalg.norm(quat))
            if abs(norm - 1.0) > 1e-6:
                raise ModelError(
                    f"q0[3:7] is the base quaternion (qx, qy, qz, qw) and must have unit norm; "
                    f"got norm {norm:.6g}"
                )

    @classmethod
    def from_urdf(
        cls,
        path: str | Path,
        *,
        name: str | None = None,
        q0: Sequence[float] | np.ndarray | None = None,
        floating_base: bool = False,
    ) -> Robot:
        """Load a robot from a URDF file; ``floating_base=True`` adds a free-flyer root joint
        (the URDF's root link becomes the floating base).

        Raises:
            ModelError: the file does not exist or pinocchio cannot parse it.
        """
        if not isinstance(path, (str, Path)):
            raise ModelError(f"the URDF path must be a str or Path; got {path!r}")
        path = Path(path)
        if not path.is_file():
            raise ModelError(f"URDF file not found: {path}")
        try:
            if floating_base:
                model = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
            else:
                model = pin.buildModelFromUrdf(str(path))
        except (RuntimeError, ValueError) as exc:
            raise ModelError(f"pinocchio could not load the URDF {path}: {exc}") from exc
        return cls(model, name=name, q0=q0, urdf_path=path)

    @property
    def base_frame(self) -> str:
        """The body frame of the root joint (a floating base's root link, e.g. the pelvis)."""
        for f in self.model.frames:
            if f.parentJoint == 1 and f.type == pin.FrameType.BODY:
                return str(f.name)
        raise ModelError("the model has no body on its root joint")

    def frame_id(self, name: str) -> int:
        """The pinocchio index of a frame.

        Raises:
            UnknownFrameError: the frame does not exist (the message lists those that do).
        """
        try:
            return self._frame_ids[name]
        except (KeyError, TypeError):
            raise UnknownFrameError(str(name), self.frames) from None

    def has_frame(self, name: str) -> bool:
        """Whether the model has a frame of that name."""
        return name in self._frame_ids

    @property
    def effort_limit(self) -> np.ndarray:
        """Actuator torque limits from the model (N m or N), shape ``(nv,)``."""
        return np.asarray(self.model.effortLimit, dtype=float).copy()

    @property
    def velocity_limit(self) -> np.ndarray:
        """Joint velocity limits from the model (rad/s or m/s), shape ``(nv,)``."""
        return np.asarray(self.model.velocityLimit, dtype=float).copy()

    @property
    def lower_position_limit(self) -> np.ndarray:
        """Lower joint position limits from the model, shape ``(nq,)``."""
        return np.asarray(self.model.lowerPositionLimit, dtype=float).copy()

    @property
    def upper_position_limit(self) -> np.ndarray:
        """Upper joint position limits from the model, shape ``(nq,)``."""
        return np.asarray(self.model.upperPositionLimit, dtype=float).copy()

    def check_state(self, q: Any, v: Any) -> tuple[np.ndarray, np.ndarray]:
        """Validate a state: finite vectors of shapes ``(nq,)`` and ``(nv,)``.

        Raises:
            InvalidStateError: wrong shape or non-finite entries.
        """
        return vector_state(q, self.nq, "q"), vector_state(v, self.nv, "v")

    def __repr__(self) -> str:
        base = ", floating base" if self.floating_base else ""
        return f"Robot({self.name!r}, nq={self.nq}, nv={self.nv}{base}, frames={len(self.frames)})"
