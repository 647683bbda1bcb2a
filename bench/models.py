"""Benchmark models made here: a larger fixed-base tree of 32 joints with two PORs."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

import wbqp


def chained_arms(n_trunk: int = 8, n_branch: int = 12, seed: int = 0) -> wbqp.Robot:
    """A trunk of ``n_trunk`` revolute joints and two branches of ``n_branch`` each
    (default 32 joints), with frames ``por1`` and ``por2`` at the branch tips.

    Axes alternate z, y, x along each chain (plus a fixed random twist per link), links are
    0.12 m, 1 kg; effort limits 200 N m, velocity 5 rad/s, positions +-3 rad.
    """
    rng = np.random.default_rng(seed)
    model = pin.Model()
    model.name = "chained_arms"
    joints = [pin.JointModelRZ, pin.JointModelRY, pin.JointModelRX]

    def chain(parent: int, count: int, prefix: str, offset: np.ndarray) -> int:
        for k in range(count):
            R = pin.utils.rotate("z", rng.uniform(-0.4, 0.4))
            placement = pin.SE3(R, offset if k == 0 else np.array([0.0, 0.0, 0.12]))
            jid = model.addJoint(
                parent,
                joints[k % 3](),
                placement,
                f"{prefix}{k}",
                np.array([200.0]),
                np.array([5.0]),
                np.array([-3.0]),
                np.array([3.0]),
            )
            inertia = pin.Inertia(1.0, np.array([0.0, 0.0, 0.06]), np.diag([5e-3, 5e-3, 1e-3]))
            model.appendBodyToJoint(jid, inertia, pin.SE3.Identity())
            parent = jid
        return parent

    trunk = chain(0, n_trunk, "trunk", np.zeros(3))
    tips = [
        chain(trunk, n_branch, "left", np.array([0.0, 0.1, 0.12])),
        chain(trunk, n_branch, "right", np.array([0.0, -0.1, 0.12])),
    ]
    for name, jid in zip(("por1", "por2"), tips, strict=True):
        model.addFrame(
            pin.Frame(name, jid, pin.SE3(np.eye(3), np.array([0, 0, 0.12])), pin.OP_FRAME)
        )
    q0 = np.tile([0.3, -0.4, 0.2], model.nq // 3 + 1)[: model.nq]
    return wbqp.Robot(model, name="chained_arms", q0=q0)
