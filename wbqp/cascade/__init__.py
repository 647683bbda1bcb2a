"""The hierarchical QP cascade: levels solved in strict priority order under hard rows.

A tick's steps, one module each:

- :mod:`~wbqp.cascade.controller`: :class:`CascadeQP`, its checks, and the path of a tick
  (a fused kernel of :mod:`wbqp._fused_tick` when every type has one, else the general path);
- :mod:`~wbqp.cascade.settings`: the options, checked once (:class:`CascadeSettings`);
- :mod:`~wbqp.cascade.rows`: the general path's problem, the levels' weighted rows and the
  hard rows over ``x = (qdd, f)`` (a contact level first on a whole body), and the torque;
- :mod:`~wbqp.cascade.lexicographic`: the levels without inequalities, exactly (compiled);
- :mod:`~wbqp.cascade.binding` and :mod:`~wbqp.cascade.active_set`: a binding tick by the
  exact hierarchical active set;
- :mod:`~wbqp.cascade.qp_levels`: the levels as QPs, the last resort, with
  :mod:`~wbqp.cascade.certify` making backend answers exact KKT points;
- :mod:`~wbqp.cascade.infeasibility` and :mod:`~wbqp.cascade.policies`: rows with no
  common point, and ``on_infeasible``;
- :mod:`~wbqp.cascade.reports`: what a tick reports; :mod:`~wbqp.cascade.tolerances`: the
  tolerances.
"""

from .controller import CascadeQP
from .settings import CascadeSettings

__all__ = ["CascadeQP", "CascadeSettings"]
