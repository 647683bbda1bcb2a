"""Tasks: each turns a robot state into the rows ``(J, a, W)`` of its priority level."""

from .base import Task, TaskRows
from .cartesian import CartesianImpedance
from .joint import JointImpedance

__all__ = ["CartesianImpedance", "JointImpedance", "Task", "TaskRows"]
