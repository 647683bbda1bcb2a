"""The compiled kernels' first run: compiling (or loading) them all now, :func:`warm_up`.

Without it, the first run in a fresh environment builds them in the background while the
controllers take the general path (:mod:`wbqp._kernel_build`, :func:`wbqp.kernels_ready`).
Kept apart from the tick (``wbqp._fused_tick``) because compiling runs whole controllers
(``CascadeQP``, ``ClosedForm``), which themselves build on the tick: the tick's module imports
no controller.
"""

from __future__ import annotations

from typing import Any, cast

import numpy as np

from ._kernel_build import _BUILD, kernels_cached, kernels_ready
from .stack import Stack
from .tasks.cartesian import CartesianImpedance
from .tasks.joint import JointImpedance

__all__ = ["kernels_cached", "kernels_ready", "warm_up"]


def warm_up() -> None:
    """Compile (or load from numba's cache) every tick kernel now, in this process: on the
    shipped arm a tick without and one with a binding limit, and the closed form; on the
    shipped humanoid a standing tick on both feet (the whole body's kernel).  About 30-60 s
    in a fresh environment, under a second once cached."""
    local = _BUILD.local
    local.foreground = True  # (this thread's controllers compile their kernels now)
    try:
        _warm_up()
    finally:
        local.foreground = False
    _BUILD.state = "ready"  # (every kernel is loaded in this process now)


def _warm_up() -> None:
    from .cascade import CascadeQP
    from .closed_form import ClosedForm
    from .constraints.torque import TorqueLimits
    from .robots import load

    arm = load("bifurcated")

    def stack() -> Stack:
        return Stack(
            CartesianImpedance("por1", K=45.0, B=25.0),
            CartesianImpedance("por2", K=20.0, B=25.0, axes="position", W="passive"),
            JointImpedance(K=1.0, B=2.0),
        )

    v = np.zeros(arm.nv)
    law = ClosedForm(arm, stack())
    law.compute(arm.q0, v)
    c = CascadeQP(arm, stack(), [TorqueLimits(arm)])
    c.compute(arm.q0, v)
    # the same ticks on pinocchio's model quantities (the kernels of a centre-of-mass task,
    # of rows from Python, of joints other than revolute or prismatic)
    for controller in (law, c):
        if controller._fused is not None:
            controller._fused.tree = None
            controller.compute(arm.q0, v)
    # a limit that binds at q0 (gravity alone exceeds it on one joint): the active-set kernel
    tau_max = np.full(arm.nv, 1e3)
    g = np.abs(c.state.eta)
    j = int(np.argmax(g))
    tau_max[j] = 0.9 * g[j]
    CascadeQP(arm, stack(), [TorqueLimits(arm, tau_max=tau_max)]).compute(arm.q0, v)
    # the same tick regularised: the exact hierarchical active set on the fused tick's rows
    limits = [TorqueLimits(arm, tau_max=tau_max)]
    CascadeQP(arm, stack(), limits, regularization=0.02).compute(arm.q0, v)
    from .contacts.surface import SurfaceContact
    from .tasks.wholebody import CenterOfMass

    body = load("humanoid")
    feet = [SurfaceContact(f, 0.11, 0.06) for f in ("left_sole", "right_sole")]
    levels = Stack([CenterOfMass(K=100.0, B=20.0)], [JointImpedance(K=1.0, B=2.0)])
    standing = CascadeQP(body, levels, [TorqueLimits(body)], contacts=feet)
    standing.compute(body.q0, np.zeros(body.nv))
    # a torque limit that binds standing (70 % of the largest joint torque): the exact active
    # set on the whole body's fused rows (its hard rows' and finish kernels)
    need = np.abs(cast(Any, standing.last).tau[body.actuated])
    tight = np.array(body.effort_limit[body.actuated], dtype=float)
    k = int(np.argmax(need))
    tight[k] = 0.7 * need[k]
    feet = [SurfaceContact(f, 0.11, 0.06) for f in ("left_sole", "right_sole")]
    bound = CascadeQP(body, levels, [TorqueLimits(body, tau_max=tight)], contacts=feet)
    bound.compute(body.q0, np.zeros(body.nv))


_BUILD.loader = warm_up  # (the background build's thread loads the kernels with it)


if __name__ == "__main__":  # the background build's process (wbqp._kernel_build)
    warm_up()
