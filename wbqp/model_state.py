"""Per-tick model quantities, computed once and shared by every task and constraint."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .robot import Robot

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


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

    After :meth:`update`, ``M`` (symmetric mass matrix), ``M_inv``, ``eta``
    (Coriolis, centrifugal and gravity torques, ``pin.nonLinearEffects``) are
    filled; frame quantities are computed on first request and cached until the
    next update, so a frame used by several tasks is computed once.
    """

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        self.q = np.zeros(robot.nq)
        self.v = np.zeros(robot.nv)
        self.M = np.zeros((robot.nv, robot.nv))
        self.M_inv = np.zeros((robot.nv, robot.nv))
        self.eta = np.zeros(robot.nv)
        self._zero_a = np.zeros(robot.nv)
        self._lower = np.tril_indices(robot.nv, -1)
        self._frames: dict[str, FrameQuantities] = {}
        self.tick = 0

    def update(self, q: np.ndarray, v: np.ndarray) -> None:
        """Recompute the dynamics and kinematics at state ``(q, v)`` (validated by the caller)."""
        model, data = self.model, self.data
        self.q[:] = q
        self.v[:] = v
        # crba and computeMinverse fill only the upper triangle: mirror it.
        pin.crba(model, data, q)
        self.M[:] = data.M
        self.M[self._lower] = self.M.T[self._lower]
        pin.computeMinverse(model, data, q)
        self.M_inv[:] = data.Minv
        self.M_inv[self._lower] = self.M_inv.T[self._lower]
        self.eta[:] = pin.nonLinearEffects(model, data, q, v)
        # Last, so that data.oMi, data.v and data.a describe (q, v, qdd = 0).
        pin.forwardKinematics(model, data, q, v, self._zero_a)
        pin.computeJointJacobians(model, data)
        pin.updateFramePlacements(model, data)
        self._frames.clear()
        self.tick += 1

    def frame(self, name: str) -> FrameQuantities:
        """Pose, Jacobian, twist and drift of a frame (computed once per tick)."""
        fq = self._frames.get(name)
        if fq is None:
            fid = self.robot.frame_id(name)
            model, data = self.model, self.data
            J = pin.getFrameJacobian(model, data, fid, _LWA)
            fq = FrameQuantities(
                pose=data.oMf[fid].copy(),
                J_world=J,
                twist_world=J @ self.v,
                drift_world=pin.getFrameClassicalAcceleration(model, data, fid, _LWA).vector.copy(),
            )
            self._frames[name] = fq
        return fq
