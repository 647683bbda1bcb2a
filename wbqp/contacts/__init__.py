"""Rigid contacts of the whole-body cascade: their forces are decision variables.

A contact turns a robot state into three things: the rows of its rigid-contact condition
(``J_c qdd + dJ_c v = -kd J_c v``), its Jacobian's share of the equation of motion
(``M qdd + h = S^T tau + J_c^T f``), and linear inequalities on its force (friction,
unilateral normal force).  :class:`wbqp.CascadeQP` (``contacts=[...]``) stacks them.
"""

from .base import ContactRows, RigidContact
from .point import PointContact
from .surface import SurfaceContact, wrench_cone

__all__ = ["ContactRows", "PointContact", "RigidContact", "SurfaceContact", "wrench_cone"]
