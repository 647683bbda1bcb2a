"""The robot model: a thin wrapper around a pinocchio model.

wbqp never attaches attributes to ``pin.Model``; everything it needs beyond the
model (names, limits, the initial configuration, the URDF's visual geometry)
lives on :class:`Robot`.
"""

from __future__ import annotations

import numbers
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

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
        mimic = [
            model.names[i]
            for i in range(1, model.njoints)
            if model.joints[i].shortname() == "JointModelMimic"
        ]
        if mimic:  # (pinocchio's computeMinverse and the kernels' nv columns do not take them)
            raise ModelError(
                f"mimic joints {mimic} are not supported: build the model without them (a URDF "
                "is read without mimic joints unless asked for), or lock them"
            )
        self.model = model
        self.name = name or model.name or "robot"
        self.nq = int(model.nq)
        self.nv = int(model.nv)
        if urdf_path is not None and not isinstance(urdf_path, (str, Path)):
            raise ModelError(f"urdf_path must be a path (str or Path) or None; got {urdf_path!r}")
        self.urdf_path = Path(urdf_path) if urdf_path is not None else None
        #: folders where the URDF's ``package://`` meshes are found (the viewer's search path)
        self.package_dirs: list[str] = []
        #: the SRDF the reference posture came from (``from_urdf(srdf=...)``), if any
        self.srdf_path: Path | None = None
        #: where the model came from: ``"urdf"``, ``"pinocchio"``, or the name of the source
        #: :func:`wbqp.robots.load` took it from (``"wbqp"``, ``"example-robot-data"``, ...)
        self.source = "urdf" if urdf_path is not None else "pinocchio"
        #: the legged robots' sole and foot frames (:data:`wbqp.robots.CONTACT_FRAMES`)
        self.contact_frames: tuple[ContactFrame, ...] = ()
        #: the arms' end-effector frames (:data:`wbqp.robots.END_EFFECTORS`)
        self.end_effectors: tuple[str, ...] = ()
        self.frames: list[str] = []
        self._frame_ids: dict[str, int] = {}
        self._refresh_frames()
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
        floating_base: bool | None = None,
        package_dirs: Sequence[str | Path] | None = None,
        srdf: str | Path | None = None,
        reference: str | None = None,
    ) -> Robot:
        """Load a robot from a URDF file (and optionally its SRDF).

        Args:
            path: the URDF file.
            name: a display name (default: the URDF's robot name).
            q0: the initial configuration; overrides ``reference``.
            floating_base: ``True`` adds a free-flyer root joint (the URDF's root link becomes
                the floating base), ``False`` does not; ``None`` (the default) takes it from
                the SRDF's ``<virtual_joint type="floating">`` when an SRDF is given, else
                a fixed base.
            package_dirs: folders in which the URDF's ``package://NAME/...`` mesh paths are
                looked up (``folder/NAME/...``), for the viewer.  Default: every folder
                above the URDF (a ``package://`` path resolves when its package folder sits
                under one of them, as in a ROS workspace or example-robot-data).
            srdf: an SRDF file: its ``group_state`` postures (``reference`` picks one) and
                its ``virtual_joint`` (floating base or not).  SRDFs carry no joint limits:
                the limits stay the URDF's (``effort``, ``velocity``, ``lower``/``upper``),
                except that the SRDF's ``passive_joint`` entries get a zero effort limit
                (no actuator there).
            reference: the SRDF posture to start from (``robot.q0``), e.g.
                ``"half_sitting"``.  ``None``: the SRDF's first posture in alphabetical
                order, if it has one (else ``pin.neutral``).

        Raises:
            ModelError: a file does not exist or cannot be parsed, or the SRDF lacks the
                ``reference`` posture (the message lists those it has).
        """
        if not isinstance(path, (str, Path)):
            raise ModelError(f"the URDF path must be a str or Path; got {path!r}")
        path = Path(path)
        if not path.is_file():
            raise ModelError(f"URDF file not found: {path}")
        srdf_path = _srdf_file(srdf)
        if floating_base is None:
            floating_base = srdf_path is not None and srdf_virtual_joint(srdf_path) == "floating"
        if not isinstance(floating_base, bool):
            raise ModelError(f"floating_base must be True, False or None; got {floating_base!r}")
        try:
            if floating_base:
                model = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
            else:
                model = pin.buildModelFromUrdf(str(path))
        except (RuntimeError, ValueError) as exc:
            raise ModelError(f"pinocchio could not load the URDF {path}: {exc}") from exc
        start = None
        if srdf_path is not None:
            postures = _srdf_postures(model, srdf_path)
            _zero_passive_efforts(model, srdf_path)
            if reference is not None and reference not in postures:
                raise ModelError(
                    f"the SRDF {srdf_path} has no posture {reference!r}; it has: "
                    f"{', '.join(postures) or 'none'}"
                )
            key = reference if reference is not None else next(iter(postures), None)
            start = None if key is None else postures[key]
        elif reference is not None:
            raise ModelError(f"reference={reference!r} names an SRDF posture: pass srdf=...")
        robot = cls(model, name=name, q0=start if q0 is None else q0, urdf_path=path)
        robot.srdf_path = srdf_path
        if package_dirs is None:
            robot.package_dirs = [str(p) for p in path.resolve().parents]
        else:
            robot.package_dirs = _package_dirs(package_dirs)
        return robot

    @classmethod
    def from_pinocchio(
        cls,
        model: Any,
        *,
        name: str | None = None,
        q0: Sequence[float] | np.ndarray | None = None,
        urdf_path: str | Path | None = None,
        package_dirs: Sequence[str | Path] | None = None,
    ) -> Robot:
        """Wrap a pinocchio model a user already holds: a ``pin.Model`` or a
        ``pinocchio.RobotWrapper`` (e.g. from ``example_robot_data.load``).

        The model is used as it is (not copied): do not modify it while controllers use it.
        From a ``RobotWrapper`` the initial configuration is its ``q0`` attribute when it
        has one (example-robot-data's loaders set it) and the URDF path its ``urdf``
        attribute (for the viewer); ``q0`` and ``urdf_path`` override them.

        Args:
            model: a ``pin.Model`` or an object with a ``model`` attribute holding one.
            name, q0, urdf_path: see :class:`Robot`.
            package_dirs: the viewer's search path for ``package://`` meshes (default:
                the folders above ``urdf_path``).

        Raises:
            ModelError: ``model`` is neither a ``pin.Model`` nor a wrapper of one, or
                ``urdf_path`` is not a file.
        """
        if isinstance(model, pin.Model):
            pin_model = model
        elif isinstance(getattr(model, "model", None), pin.Model):
            pin_model = model.model
            if q0 is None and getattr(model, "q0", None) is not None:
                q0 = np.asarray(model.q0, dtype=float)
            wrapped_urdf = getattr(model, "urdf", None)
            if urdf_path is None and isinstance(wrapped_urdf, (str, Path)):
                urdf_path = wrapped_urdf if Path(wrapped_urdf).is_file() else None
        else:
            raise ModelError(
                "Robot.from_pinocchio takes a pinocchio.Model or a pinocchio.RobotWrapper; "
                f"got {type(model).__name__}"
            )
        if urdf_path is not None and (
            not isinstance(urdf_path, (str, Path)) or not Path(urdf_path).is_file()
        ):
            raise ModelError(f"from_pinocchio: urdf_path is not a file: {urdf_path!r}")
        robot = cls(pin_model, name=name, q0=q0, urdf_path=urdf_path)
        robot.source = "pinocchio"
        if package_dirs is not None:
            robot.package_dirs = _package_dirs(package_dirs)
        elif robot.urdf_path is not None:
            robot.package_dirs = [str(p) for p in robot.urdf_path.resolve().parents]
        return robot

    def _refresh_frames(self) -> None:
        """Re-read the frame names (after frames were added to the model)."""
        self.frames = [f.name for f in self.model.frames]
        self._frame_ids = {}
        for i, frame in enumerate(self.model.frames):
            self._frame_ids.setdefault(frame.name, i)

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


@dataclass(frozen=True)
class ContactFrame:
    """A frame at which a legged robot touches the ground: a sole (a rectangle) or a foot
    (a point).

    Attributes:
        frame: the frame's name in the model.  With ``parent`` set, a frame of that name is
            added to the model at ``offset`` (m) in the ``parent`` frame (e.g. a sole under
            an ankle link); otherwise the model must already have it.
        shape: ``"surface"`` (a rectangular sole: origin at its centre, z the outward
            normal of the ground, x forward; :class:`wbqp.SurfaceContact`) or ``"point"``
            (a foot: only the origin matters; :class:`wbqp.PointContact`).
        half_length, half_width: a sole's half extents (m) along the frame's x and y.
        parent: the frame under which ``frame`` is added, or ``None``.
        offset: ``frame``'s position (m) in ``parent``'s axes (with ``parent`` only).
    """

    frame: str
    shape: Literal["surface", "point"] = "point"
    half_length: float = 0.0
    half_width: float = 0.0
    parent: str | None = None
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        if not isinstance(self.frame, str) or not self.frame:
            raise ModelError(f"ContactFrame.frame must be a frame name; got {self.frame!r}")
        if self.shape not in ("surface", "point"):
            raise ModelError(
                f"ContactFrame {self.frame!r}: shape must be 'surface' or 'point'; "
                f"got {self.shape!r}"
            )
        for key in ("half_length", "half_width"):
            value = getattr(self, key)
            if (
                isinstance(value, (bool, np.bool_))
                or not isinstance(value, numbers.Real)
                or not np.isfinite(float(value))
                or value < 0
            ):
                raise ModelError(
                    f"ContactFrame {self.frame!r}: {key} must be a finite number >= 0 (m); "
                    f"got {value!r}"
                )
            object.__setattr__(self, key, float(value))
        if self.parent is not None and (not isinstance(self.parent, str) or not self.parent):
            raise ModelError(
                f"ContactFrame {self.frame!r}: parent must be a frame name or None; "
                f"got {self.parent!r}"
            )
        if self.shape == "surface" and (self.half_length <= 0 or self.half_width <= 0):
            raise ModelError(
                f"ContactFrame {self.frame!r}: a surface needs half_length and half_width > 0 (m)"
            )
        try:
            offset = np.asarray(self.offset)
        except (TypeError, ValueError):
            offset = np.full(1, np.nan)
        if (
            offset.shape != (3,)
            or not np.issubdtype(offset.dtype, np.number)
            or not np.all(np.isfinite(offset))
        ):
            raise ModelError(
                f"ContactFrame {self.frame!r}: offset must be 3 finite numbers (m); "
                f"got {self.offset!r}"
            )
        object.__setattr__(self, "offset", tuple(float(x) for x in offset))


def _srdf_file(srdf: Any) -> Path | None:
    if srdf is None:
        return None
    if not isinstance(srdf, (str, Path)):
        raise ModelError(f"the SRDF path must be a str, Path or None; got {srdf!r}")
    srdf = Path(srdf)
    if not srdf.is_file():
        raise ModelError(f"SRDF file not found: {srdf}")
    return srdf


def _package_dirs(dirs: Any) -> list[str]:
    if isinstance(dirs, (str, Path)):
        dirs = [dirs]
    try:
        out = [str(Path(d)) for d in dirs]
    except TypeError:
        raise ModelError(
            f"package_dirs must be a sequence of folders (str or Path); got {dirs!r}"
        ) from None
    return out


def srdf_virtual_joint(srdf: str | Path) -> str | None:
    """The type of an SRDF's first ``<virtual_joint>`` (``"floating"``, ``"fixed"``,
    ``"planar"``), or ``None`` if it declares none (comments are ignored)."""
    text = re.sub(r"<!--.*?-->", "", Path(srdf).read_text(errors="replace"), flags=re.S)
    match = re.search(r"<virtual_joint\b[^>]*\btype\s*=\s*[\"']([^\"']+)", text)
    return match.group(1) if match else None


def _srdf_postures(model: pin.Model, srdf: Path) -> dict[str, np.ndarray]:
    """The SRDF's ``group_state`` postures, as full configurations (pinocchio fills the
    joints a posture leaves out with their neutral values), normalised."""
    try:
        pin.loadReferenceConfigurations(model, str(srdf), False)
    except (RuntimeError, ValueError) as exc:
        raise ModelError(f"pinocchio could not read the SRDF {srdf}: {exc}") from exc
    return {
        str(e.key()): pin.normalize(model, np.array(e.data(), dtype=float))
        for e in model.referenceConfigurations
    }


def _zero_passive_efforts(model: pin.Model, srdf: Path) -> None:
    text = re.sub(r"<!--.*?-->", "", srdf.read_text(errors="replace"), flags=re.S)
    effort = np.array(model.effortLimit, dtype=float)
    for name in re.findall(r"<passive_joint\b[^>]*\bname\s*=\s*[\"']([^\"']+)", text):
        if model.existJointName(name):
            j = model.joints[model.getJointId(name)]
            effort[j.idx_v : j.idx_v + j.nv] = 0.0
    model.effortLimit = effort
