"""Hard constraints: each turns a state into linear inequalities ``lb <= C qdd <= ub``."""

from .base import Constraint, Inequalities
from .joint_limits import JointAccelerationLimits, JointPositionLimits, JointVelocityLimits
from .torque import TorqueLimits

__all__ = [
    "Constraint",
    "Inequalities",
    "JointAccelerationLimits",
    "JointPositionLimits",
    "JointVelocityLimits",
    "TorqueLimits",
]
