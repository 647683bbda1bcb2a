"""The compiled kernels' first run: whether numba's cache holds them, and compiling them.

Kept apart from the tick (``wbqp._fused_tick``) because compiling runs whole controllers
(``CascadeQP``, ``ClosedForm``), which themselves build on the tick: the tick's module imports
no controller.
"""

from __future__ import annotations

import numpy as np

from . import _kernels
from .stack import Stack
from .tasks.cartesian import CartesianImpedance
from .tasks.joint import JointImpedance


def kernels_cached() -> bool:
    """Whether numba's on-disk cache already holds the tick kernels (so no compile is due).

    Looks for the cache index files numba writes (``_kernels.tick_cascade-<line>.py*.nbi``)
    next to the module, or under ``NUMBA_CACHE_DIR`` when set); a miss only means a notice.
    """
    import os
    from pathlib import Path

    user = os.environ.get("NUMBA_CACHE_DIR")  # numba then caches only there
    roots = [Path(user)] if user else [Path(_kernels.__file__).parent / "__pycache__"]
    names = ("tick_cascade", "tick_wholebody")
    return all(
        any(any(r.rglob(f"_kernels.{name}-*.nbi")) for r in roots if r.is_dir()) for name in names
    )


def warm_up() -> None:
    """Compile (or load from numba's cache) every tick kernel: on the shipped arm a tick
    without and one with a binding limit, and the closed form; on the shipped humanoid a
    standing tick on both feet (the whole body's kernel)."""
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
    ClosedForm(arm, stack()).compute(arm.q0, v)
    c = CascadeQP(arm, stack(), [TorqueLimits(arm)])
    c.compute(arm.q0, v)
    # a limit that binds at q0 (gravity alone exceeds it on one joint): the active-set kernel
    tau_max = np.full(arm.nv, 1e3)
    g = np.abs(c.state.eta)
    j = int(np.argmax(g))
    tau_max[j] = 0.9 * g[j]
    CascadeQP(arm, stack(), [TorqueLimits(arm, tau_max=tau_max)]).compute(arm.q0, v)
    from .contacts.surface import SurfaceContact
    from .tasks.wholebody import CenterOfMass

    body = load("humanoid")
    feet = [SurfaceContact(f, 0.11, 0.06) for f in ("left_sole", "right_sole")]
    levels = Stack([CenterOfMass(K=100.0, B=20.0)], [JointImpedance(K=1.0, B=2.0)])
    standing = CascadeQP(body, levels, [TorqueLimits(body)], contacts=feet)
    standing.compute(body.q0, np.zeros(body.nv))
