"""The model quantities of a tick, compiled: a tree of one-degree-of-freedom joints.

A fixed-base arm's fused tick needs from pinocchio the mass matrix, the nonlinear effects,
the joint Jacobians and their time derivative, and the task frames' poses: five calls from
Python (``crba``, ``nonLinearEffects``, ``computeJointJacobiansTimeVariation``,
``updateFramePlacements`` and a copy per frame), each with its own pass over the tree and
its own call overhead, about a third of the arm's tick.  For a tree whose joints are all
revolute or prismatic (the arms of example-robot-data are), :func:`wbqp._kernels.tree_terms`
computes the
same quantities in one compiled pass, inside the tick's kernel
(:func:`wbqp._kernels.tick_cascade_tree`).  Any other joint (a floating base, a spherical
or planar joint, a mimic) keeps the pinocchio calls: :func:`pack_tree` returns ``None``.

The conventions are pinocchio's (Featherstone's spatial algebra, world frame, linear part
first): joint ``i``'s placement ``oMi = oMi[parent] jointPlacement[i] X_J(q_i)``; its world
Jacobian column ``J_i = [p_i x a_i; a_i]`` (revolute, world axis ``a_i`` through the joint's
origin ``p_i``) or ``[a_i; 0]`` (prismatic); the body's spatial velocity
``v_i = v_parent + J_i qd_i``; ``dJ_i = v_i x J_i`` (the motion cross product); the spatial
acceleration at ``qdd = 0`` with gravity ``a_i = a_parent + dJ_i qd_i``, ``a_0 = -g`` (pinocchio's
``model.gravity``, a spatial motion: its angular part is zero but for a hand-built model).
Then, with each body's world spatial inertia ``Y_i`` (mass ``m``, first moment ``h = m c``,
rotational inertia about the world origin ``I_O = R I_c R^T + m (|c|^2 1 - c c^T)``):

* nonlinear effects (RNEA at ``qdd = 0``): ``f_i = Y_i a_i + v_i x* (Y_i v_i)``, summed from
  the leaves, ``nle_i = J_i . f_i`` (pinocchio's ``nonLinearEffects``);
* the mass matrix (CRBA in the world frame): ``M[j, i] = J_j . (Yc_i J_i)`` for each
  ancestor ``j`` of ``i`` (``i`` included), with ``Yc_i`` the subtree's composite inertia,
  plus the rotor ``armature`` on the diagonal (pinocchio's ``crba``).

``tests/test_tree_dynamics.py`` checks every quantity against pinocchio on the shipped
arms and random trees (unaligned axes, prismatic and unbounded joints, armature, gravity).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from ._kernels import (
    FRAME_CONSTANTS,
    JOINT_CONSTANTS,
    JOINT_INTS,
    JOINT_SCRATCH,
    PRISMATIC,
    REVOLUTE,
    REVOLUTE_UNBOUNDED,
)

_KINDS = {
    "JointModelRX": REVOLUTE,
    "JointModelRY": REVOLUTE,
    "JointModelRZ": REVOLUTE,
    "JointModelRevoluteUnaligned": REVOLUTE,
    "JointModelRUBX": REVOLUTE_UNBOUNDED,
    "JointModelRUBY": REVOLUTE_UNBOUNDED,
    "JointModelRUBZ": REVOLUTE_UNBOUNDED,
    "JointModelRevoluteUnboundedUnaligned": REVOLUTE_UNBOUNDED,
    "JointModelPX": PRISMATIC,
    "JointModelPY": PRISMATIC,
    "JointModelPZ": PRISMATIC,
    "JointModelPrismaticUnaligned": PRISMATIC,
}


class PackedTree:
    """A pinocchio model's tree packed for :func:`wbqp._kernels.tree_terms` (see
    :func:`pack_tree`).

    Attributes:
        ints: ``[n_joints, nv, n_frames]``, then per joint (universe first)
            ``JOINT_INTS`` columns, then each frame's joint.
        floats: gravity (6: linear, angular), armature (nv), per joint
            ``JOINT_CONSTANTS``, per frame ``FRAME_CONSTANTS``, then per joint
            ``JOINT_SCRATCH`` (written by each tick).
        J, dJ, M, nle: the tick's quantities, written by the kernel (``J``, ``dJ``
            6 x nv world frame as pinocchio's ``data.J``, ``data.dJ``; ``M`` full).
    """

    def __init__(self, ints: np.ndarray, floats: np.ndarray, nv: int) -> None:
        self.ints, self.floats = ints, floats
        self.J = np.zeros((6, nv))
        self.dJ = np.zeros((6, nv))
        self.M = np.zeros((nv, nv))
        self.nle = np.zeros(nv)


def unsupported_joints(model: Any) -> list[str]:
    """The names of the model's joints :func:`wbqp._kernels.tree_terms` does not handle (empty: all
    revolute or prismatic, one degree of freedom each)."""
    return [
        model.names[i] for i in range(1, model.njoints) if model.joints[i].shortname() not in _KINDS
    ]


def pack_tree(model: Any, frame_ids: Sequence[int]) -> PackedTree | None:
    """Pack ``model`` and the frames ``frame_ids`` (in slot order) for
    :func:`wbqp._kernels.tree_terms`; ``None`` when a joint is not revolute or prismatic
    (:func:`unsupported_joints`) or its axis is not a unit vector.  The model is read here,
    once: a controller built on it does not see later changes of the model."""
    if unsupported_joints(model):
        return None
    nj, nv, nf = model.njoints, model.nv, len(frame_ids)
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))  # (the joints' motion subspaces)
    ints = np.zeros(3 + nj * JOINT_INTS + nf, dtype=np.int64)
    ints[:3] = nj, nv, nf
    table = ints[3 : 3 + nj * JOINT_INTS].reshape(nj, JOINT_INTS)
    table[0] = (-1, 0, 0, 0)
    n_const = 6 + nv + nj * JOINT_CONSTANTS + nf * FRAME_CONSTANTS
    floats = np.zeros(n_const + nj * JOINT_SCRATCH)
    floats[:6] = model.gravity.vector  # (linear, angular)
    floats[6 : 6 + nv] = model.armature
    consts = floats[6 + nv : 6 + nv + nj * JOINT_CONSTANTS].reshape(nj, JOINT_CONSTANTS)
    for i in range(1, nj):
        jm = model.joints[i]
        kind = _KINDS[jm.shortname()]
        table[i] = (model.parents[i], kind, jm.idx_q, jm.idx_v)
        S = np.asarray(data.joints[i].S).reshape(6)
        axis = S[:3] if kind == PRISMATIC else S[3:]
        if abs(np.linalg.norm(axis) - 1.0) > 1e-12:
            return None  # (pinocchio takes a scaled axis as given: a scaled joint speed)
        placement = model.jointPlacements[i]
        inertia = model.inertias[i]
        consts[i, 0:3] = axis
        consts[i, 3:12] = placement.rotation.reshape(9)
        consts[i, 12:15] = placement.translation
        consts[i, 15] = inertia.mass
        consts[i, 16:19] = inertia.lever
        consts[i, 19:28] = inertia.inertia.reshape(9)
    o = 6 + nv + nj * JOINT_CONSTANTS
    frames = floats[o : o + nf * FRAME_CONSTANTS].reshape(max(nf, 1), -1)[:nf]
    for s, fid in enumerate(frame_ids):
        frame = model.frames[fid]
        ints[3 + nj * JOINT_INTS + s] = frame.parentJoint
        frames[s, :9] = frame.placement.rotation.reshape(9)
        frames[s, 9:12] = frame.placement.translation
    return PackedTree(ints, floats, nv)
