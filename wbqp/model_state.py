"""Per-tick model quantities, computed once and shared by every task and constraint."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ._kernels import symmetrize_upper
from .robot_model import Robot

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
#: The key of the centre of mass in the per-tick frame cache (not a frame name: it has a space).
_COM = "centre of mass"


@dataclass
class FrameQuantities:
    """One frame's kinematics at the current state (world-aligned, origin at the frame).

    Attributes:
        pose: the frame's placement in the world.
        J_world: 6 x nv Jacobian, ``[linear; angular]``, LOCAL_WORLD_ALIGNED.
        twist_world: ``J_world @ v``.
        drift_world: ``dJ v``, the frame's classical acceleration at ``qdd = 0``.
    """

    pose: pin.SE3
    J_world: np.ndarray
    twist_world: np.ndarray
    drift_world: np.ndarray


class ModelState:
    """The model quantities of one control tick.

    After :meth:`update`, ``M`` (symmetric mass matrix) and ``eta`` (Coriolis,
    centrifugal and gravity torques, ``pin.nonLinearEffects``) are filled; ``M_inv``
    and the frame quantities are computed on first request and cached until the next
    update, so a frame used by several tasks is computed once.
    """

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        self.model = robot.model
        #: pinocchio's data as the last pinocchio call left it (:attr:`data` is current)
        self.raw_data = robot.model.createData()
        self.q = np.zeros(robot.nq)
        self.v = np.zeros(robot.nv)
        self.M = np.zeros((robot.nv, robot.nv))
        self._M_inv = np.zeros((robot.nv, robot.nv))
        self._M_inv_valid = False
        self.eta = np.zeros(robot.nv)
        self._zero_a = np.zeros(robot.nv)
        self._frames: dict[str, FrameQuantities] = {}
        self._accelerations = True
        self._kinematics = True
        self._dynamics = True
        self.tick = 0

    def update(self, q: np.ndarray, v: np.ndarray) -> None:
        """Recompute the dynamics and kinematics at state ``(q, v)`` (validated by the caller)."""
        model, data = self.model, self.raw_data
        self.q[:] = q
        self.v[:] = v
        # crba fills only the upper triangle: mirror it.
        pin.crba(model, data, q)
        symmetrize_upper(data.M, self.M)
        self.eta[:] = pin.nonLinearEffects(model, data, q, v)
        # Last, so that data.oMi, data.v and data.a describe (q, v, qdd = 0).
        pin.forwardKinematics(model, data, q, v, self._zero_a)
        pin.computeJointJacobians(model, data)
        pin.updateFramePlacements(model, data)
        self.mark_updated()

    def mark_updated(self, accelerations: bool = True, kinematics: bool = True) -> None:
        """Forget the cached quantities of the previous tick (after the pinocchio calls).

        ``accelerations=False``: the calls did not include ``forwardKinematics`` at
        ``(q, v, 0)`` (the fused tick forms the frames' drifts from ``data.dJ``), so
        ``data.a`` is stale; the first frame or centre-of-mass request of the tick runs it.
        ``kinematics=False``: no pinocchio call was made at this state (the fused tick
        formed the model quantities itself, :mod:`wbqp._tree_dynamics`); the first frame
        or centre-of-mass request of the tick runs the kinematics.
        """
        self._frames.clear()
        self._accelerations = accelerations and kinematics
        self._kinematics = self._dynamics = kinematics
        self._M_inv_valid = False
        self.tick += 1

    @property
    def M_inv(self) -> np.ndarray:
        """``M^-1`` (symmetric; ``pin.computeMinverse``, computed on first use in a tick)."""
        if not self._M_inv_valid:
            pin.computeMinverse(self.model, self.raw_data, self.q)
            symmetrize_upper(self.raw_data.Minv, self._M_inv)
            self._M_inv_valid = True
        return self._M_inv

    def com(self) -> FrameQuantities:
        """The centre of mass as a frame: ``pose`` its position (identity rotation), the
        3 x nv ``J_world`` (``pin.jacobianCenterOfMass``, as the linear rows of a 6 x nv
        array whose angular rows are zero), its velocity and its drift ``dJ_com v`` (the
        centre of mass acceleration at ``qdd = 0``); computed once per tick."""
        fq = self._frames.get(_COM)
        if fq is None:
            self._current_accelerations()
            model, data = self.model, self.raw_data
            nv = self.robot.nv
            J = np.zeros((6, nv))
            # from the tick's kinematics (update ran forwardKinematics at (q, v, 0) and
            # computeJointJacobians): no second pass over the tree
            J[:3] = pin.jacobianCenterOfMass(model, data, False).reshape(3, nv)
            pin.centerOfMass(model, data, pin.KinematicLevel.ACCELERATION, False)
            twist = np.zeros(6)
            twist[:3] = data.vcom[0]
            drift = np.zeros(6)
            drift[:3] = data.acom[0]
            fq = FrameQuantities(
                pose=pin.SE3(np.eye(3), data.com[0].copy()),
                J_world=J,
                twist_world=twist,
                drift_world=drift,
            )
            self._frames[_COM] = fq
        return fq

    def _current_accelerations(self) -> None:
        """Make ``data.v`` and ``data.a`` describe ``(q, v, qdd = 0)``, and the joint
        Jacobians and frame placements this state's (see mark_updated)."""
        if not self._accelerations:
            pin.forwardKinematics(self.model, self.raw_data, self.q, self.v, self._zero_a)
            self._accelerations = True
        if not self._kinematics:
            pin.computeJointJacobians(self.model, self.raw_data)
            pin.updateFramePlacements(self.model, self.raw_data)
            self._kinematics = True

    @property
    def data(self) -> pin.Data:
        """pinocchio's data at this tick's state, as :meth:`update` leaves it: ``M`` (upper
        triangle) and ``nle``, the kinematics at ``(q, v, qdd = 0)``, the joint Jacobians
        and the frame placements.  After a fused tick that formed the model quantities in
        its kernel (no pinocchio call, :mod:`wbqp._tree_dynamics`), they are computed on
        this first access."""
        if not self._dynamics:
            pin.crba(self.model, self.raw_data, self.q)
            pin.nonLinearEffects(self.model, self.raw_data, self.q, self.v)
            self._dynamics = True
        self._current_accelerations()
        return self.raw_data

    @property
    def mass(self) -> float:
        """The robot's total mass (kg)."""
        return float(self.raw_data.mass[0]) if self.raw_data.mass[0] > 0 else self.robot.mass

    def frame(self, name: str) -> FrameQuantities:
        """Pose, Jacobian, twist and drift of a frame (computed once per tick)."""
        fq = self._frames.get(name)
        if fq is None:
            self._current_accelerations()
            fid = self.robot.frame_id(name)
            model, data = self.model, self.raw_data
            # (a 6-vector when nv = 1: eigenpy returns column vectors as 1-D arrays)
            J = pin.getFrameJacobian(model, data, fid, _LWA).reshape(6, self.robot.nv)
            fq = FrameQuantities(
                pose=data.oMf[fid].copy(),
                J_world=J,
                twist_world=J @ self.v,
                drift_world=pin.getFrameClassicalAcceleration(model, data, fid, _LWA).vector.copy(),
            )
            self._frames[name] = fq
        return fq
