"""The fused per-tick path: the stack's rows, weights and hard-constraint check in one kernel.

A task turns a robot state into the rows ``(J, a, W)`` of its level (``Task.rows``), and a
constraint into linear inequalities (``Constraint.inequalities``); those methods are the
reference definitions.  For the shipped task and constraint types, :class:`FusedTick`
packs their parameters once into a flat workspace and computes the same quantities every
tick in compiled code (:mod:`wbqp._kernels`): the rows of every task, the weighted rows
``F J``, ``F a`` (``F^T F = W``), the unconstrained cascade or the closed form of Eq. 15,
the torque, and the smallest relative slack of the hard rows.  Python does only the
pinocchio calls (mass matrix, nonlinear effects, kinematics, frame poses and drifts) and
copies no array that the kernel can read in place.

Stacks or constraints of other types (user subclasses) run on the general path; the tests
hold the two paths to each other.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from . import _kernels as kernels
from .constraints.base import Constraint
from .constraints.joint_limits import (
    JointAccelerationLimits,
    JointPositionLimits,
    JointVelocityLimits,
)
from .constraints.torque import TorqueLimits
from .contacts.point import PointContact
from .contacts.surface import SurfaceContact
from .model_state import ModelState
from .robot import Robot
from .stack import Stack
from .tasks.cartesian import CartesianImpedance
from .tasks.joint import JointImpedance
from .tasks.wholebody import BaseOrientation, CenterOfMass

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_SEL0 = {"pose": 0, "position": 0, "orientation": 3}


def supported(
    stack: Stack,
    constraints: Sequence[Constraint],
    robot: Any = None,
    contacts: Sequence[Any] = (),
) -> bool:
    """Whether every task, constraint and contact has a fused implementation (exact types
    only: a subclass may redefine its rows).

    A whole body (a floating base or contacts) adds :class:`CenterOfMass` and
    :class:`BaseOrientation` to the tasks and the shipped contacts, and takes torque and
    joint position limits (its other constraints and contact force tasks run on the
    general path)."""
    whole_body = bool(contacts) or (robot is not None and robot.floating_base)
    tasks: tuple[type, ...] = (CartesianImpedance, JointImpedance)
    allowed: tuple[type, ...] = (
        TorqueLimits,
        JointVelocityLimits,
        JointPositionLimits,
        JointAccelerationLimits,
    )
    if whole_body:
        tasks += (CenterOfMass, BaseOrientation)
        allowed = (TorqueLimits, JointPositionLimits)
        if not all(type(c) in (SurfaceContact, PointContact) for c in contacts):
            return False
    if not all(type(t) in tasks for t in stack.tasks):
        return False
    kinds = [type(c) for c in constraints]
    if kinds.count(TorqueLimits) > 1:
        return False
    return all(k in allowed for k in kinds)


def _weight_factor(W: np.ndarray) -> np.ndarray:
    """``F`` with ``F^T F = W``: ``L^T`` of the Cholesky factor ``W = L L^T``."""
    return np.linalg.cholesky(W).T


class FusedTick:
    """The workspace and the per-tick calls of the fused path (see the module docstring).

    Attributes (views into the workspace, valid after :meth:`run`):
        M, eta: the symmetric mass matrix and nonlinear effects (shared with ``state``).
        Bw, cw: the weighted rows ``F J`` and ``F a`` of all levels, level by level.
        J, a: the unweighted task rows.
        qdd, tau: the solution and the torque.
        breaks: level ``k`` owns rows ``breaks[k]:breaks[k+1]``.
    """

    def __init__(
        self,
        robot: Robot,
        stack: Stack,
        constraints: Sequence[Constraint],
        state: ModelState,
        contact_frames: Sequence[str] = (),
    ) -> None:
        self.robot, self.stack, self.state = robot, stack, state
        model = robot.model
        nv, nq = robot.nv, robot.nq
        self.tasks: list[CartesianImpedance | JointImpedance] = [
            task for task in stack.tasks if isinstance(task, (CartesianImpedance, JointImpedance))
        ]
        if len(self.tasks) != len(stack.tasks):
            raise TypeError("FusedTick: the stack has task types without a fused kernel")
        # frame slots: the tasks' and the contacts' frames (Jacobians formed by the kernel),
        # then the centre of mass when a task needs it (its Jacobian given by pinocchio)
        frames: list[str] = []
        for task in self.tasks:
            if (
                isinstance(task, CartesianImpedance)
                and not isinstance(task, CenterOfMass)
                and task.frame not in frames
            ):
                frames.append(task.frame)
        for f in contact_frames:
            if f not in frames:
                frames.append(f)
        self.frame_ids = [robot.frame_id(f) for f in frames]
        self.com_slot = -1
        if any(isinstance(task, CenterOfMass) for task in self.tasks):
            self.com_slot = len(frames)
        self.slots = {f: i for i, f in enumerate(frames)}
        nf = len(frames) + (self.com_slot >= 0)
        nt = len(self.tasks)
        dims = [task.dim for task in self.tasks]
        level_dims = [lvl.dim for lvl in stack]
        mm = max([6, *dims])
        mt = int(sum(dims))
        ml = max(level_dims)
        nlev = len(stack)
        self.box: list[tuple[int, int, int, float, float, float, float]] = []
        torque: TorqueLimits | None = None
        for c in constraints:
            if isinstance(c, TorqueLimits):
                torque = c
            elif isinstance(c, JointVelocityLimits):
                self.box += [
                    (kernels.BOX_VELOCITY, int(d), 0, c.v_max[i], c.max_deceleration[i], 0.0, c.dt)
                    for i, d in enumerate(c.dofs)
                ]
            elif isinstance(c, JointPositionLimits):
                self.box += [
                    (kernels.BOX_POSITION, int(iv), int(iq), lo, hi, A, c.dt)
                    for iv, iq, lo, hi, A in zip(c._iv, c._iq, c.q_min, c.q_max, c._A, strict=True)
                ]
            elif isinstance(c, JointAccelerationLimits):
                self.box += [
                    (kernels.BOX_ACCELERATION, i, 0, c.a_max[i], 0.0, 0.0, 1.0) for i in range(nv)
                ]
        nb = len(self.box)
        self.position_limits = [c for c in constraints if isinstance(c, JointPositionLimits)]
        self.velocity_limits = [c for c in constraints if isinstance(c, JointVelocityLimits)]
        nr = (nv if torque is not None else 0) + nb
        ma = max(ml, nv)
        # labels of the hard rows in the kernel's order: torque rows, then the box rows
        self.labels: list[str] = []
        if torque is not None:  # (torque rows on every coordinate; a floating base's are free)
            self.labels = [f"(base {i})" for i in range(robot.n_base)] + list(torque._labels)
        for c in constraints:
            if not isinstance(c, TorqueLimits):
                self.labels += list(c._labels)  # type: ignore[attr-defined]
        shapes: dict[int, tuple[int, ...]] = {
            kernels.F_MASS: (nv, nv),
            kernels.F_MASS_CHOL: (nv, nv),
            kernels.F_ETA: (nv,),
            kernels.F_FRAME_JAC: (nf, 6, nv),
            kernels.F_FRAME_POSE: (nf, 4, 4),
            kernels.F_FRAME_DRIFT: (nf, 6),
            kernels.F_FRAME_SUPPORT: (nf, nv),
            kernels.F_TASK_K: (nt, mm, mm),
            kernels.F_TASK_B: (nt, mm, mm),
            kernels.F_TASK_OMEGA_INV: (nt, mm, mm),
            kernels.F_TASK_WEIGHT_FACTOR: (nt, mm, mm),
            kernels.F_TASK_TARGET_POS: (nt, 3),
            kernels.F_TASK_TARGET_ROT: (nt, 3, 3),
            kernels.F_TASK_TARGET_Q: (nt, nq),
            kernels.F_ROWS_J: (mt, nv),
            kernels.F_ROWS_A: (mt,),
            kernels.F_WEIGHTED_J: (mt, nv),
            kernels.F_WEIGHTED_A: (mt,),
            kernels.F_ROWS_ERROR: (mt,),
            kernels.F_ROWS_LOAD: (mt,),
            kernels.F_TAU_EXT: (nv,),
            kernels.F_QDD: (nv,),
            kernels.F_LS_PROJECTOR: (nv, nv),
            kernels.F_LEVEL_SVD_A: (ml, nv),
            kernels.F_LEVEL_SVD_WT: (nv, ml),
            kernels.F_LEVEL_SVD_V: (ml, ml),
            kernels.F_LEVEL_SVD_S: (ml,),
            kernels.F_TASK_LAMBDA_INV: (mm, mm),
            kernels.F_TASK_LINV_JT: (nv, mm),
            kernels.F_TASK_TWIST: (max(mm, nv),),
            kernels.F_TASK_NET_FORCE: (max(mm, nv),),
            kernels.F_ROWS_SOLVE: (max(mm, nv),),
            kernels.F_LEVEL_RESIDUAL: (nlev + 1,),
            kernels.F_TAU_MIN: (nv,),
            kernels.F_TAU_MAX: (nv,),
            kernels.F_BOX_PARAMS: (nb, 4),
            kernels.F_TAU: (nv,),
            kernels.F_TICK_STATUS: (4,),
            kernels.F_PLATT_J1_PINV: (nv, ml),
            kernels.F_PLATT_J2HAT: (nv, ml),
            kernels.F_PLATT_N1: (nv, nv),
            kernels.F_PLATT_N2HAT: (nv, nv),
            kernels.F_PLATT_J2N1: (ml, nv),
            kernels.F_SCRATCH_NV_1: (nv,),
            kernels.F_SCRATCH_NV_2: (nv,),
            kernels.F_PASSIVE_W_CHOL: (mm, mm),
            kernels.F_ORIENTATION_ERROR: (12,),
            kernels.F_HARD_LB: (nr,),
            kernels.F_HARD_UB: (nr,),
            kernels.F_HARD_CX: (nr,),
            kernels.F_NULL_PROJECTORS: (nlev + 1, nv, nv),
            kernels.F_ACTIVE_B: (nv + mt, nv),
            kernels.F_ACTIVE_C: (nv + mt,),
            kernels.F_MULT_GRADIENT: (nv,),
            kernels.F_MULT_PROJ_GRADIENT: (nv,),
            kernels.F_MULT_PROJ_ROWS: (nv, nv),
            kernels.F_MULT_SVD_WT: (nv, nv),
            kernels.F_MULT_SVD_V: (nv, nv),
            kernels.F_MULT_SVD_S: (nv,),
            kernels.F_ACTIVE_MULTIPLIERS: (nv,),
            kernels.F_ACTIVE_SVD_A: (ma, nv),
            kernels.F_ACTIVE_SVD_WT: (nv, ma),
            kernels.F_ACTIVE_SVD_V: (ma, ma),
            kernels.F_ACTIVE_SVD_S: (ma,),
        }
        sizes = [int(np.prod(shapes[k])) for k in range(kernels.N_FLOAT_FIELDS)]
        self.lay = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
        self.fb = np.zeros(int(sum(sizes)) + 1)

        def view(k: int) -> np.ndarray:
            o = int(self.lay[k])
            return self.fb[o : o + sizes[k]].reshape(shapes[k])

        self.view = view
        # integer workspace: header, then the task table, breaks, rank, freedom, identity, box
        int_parts = {
            kernels.I_TASK_TABLE: nt * kernels.TASK_COLS,
            kernels.I_LEVEL_BREAKS: nlev + 1,
            kernels.I_LEVEL_RANK: nlev,
            kernels.I_LEVEL_FREEDOM: nlev,
            kernels.I_LEVEL_IDENTITY: nlev,
            kernels.I_BOX_ROWS: nb * 3,
            kernels.I_ACTIVE_ROWS: nv,
            kernels.I_ACTIVE_SIDES: nv,
            kernels.I_ACTIVE_BREAKS: nlev + 2,
            kernels.I_ACTIVE_RANK: nlev + 1,
            kernels.I_ACTIVE_FREEDOM: nlev + 1,
            kernels.I_ACTIVE_IDENTITY: nlev + 1,
        }
        total = kernels.N_INT_HEADER + sum(int_parts.values())
        self.ib = np.zeros(total + 1, dtype=np.int64)
        o = kernels.N_INT_HEADER
        for k, n in int_parts.items():
            self.ib[k] = o
            o += n
        ib = self.ib
        ib[kernels.I_NV], ib[kernels.I_NQ], ib[kernels.I_N_FRAMES], ib[kernels.I_N_TASKS] = (
            nv,
            nq,
            nf,
            nt,
        )
        (
            ib[kernels.I_MAX_TASK_DIM],
            ib[kernels.I_N_LEVELS],
            ib[kernels.I_N_TASK_ROWS],
            ib[kernels.I_MAX_LEVEL_DIM],
        ) = mm, nlev, mt, ml
        ib[kernels.I_HAS_TORQUE], ib[kernels.I_N_BOX], ib[kernels.I_Q_IS_V] = (
            torque is not None,
            nb,
            nq == nv,
        )
        ib[kernels.I_N_KERNEL_FRAMES] = len(self.frame_ids)

        def iview(k: int, shape: tuple[int, ...]) -> np.ndarray:
            o = int(ib[k])
            return ib[o : o + int(np.prod(shape))].reshape(shape)

        self.table = iview(kernels.I_TASK_TABLE, (nt, kernels.TASK_COLS))
        self.breaks = iview(kernels.I_LEVEL_BREAKS, (nlev + 1,))
        self.rank = iview(kernels.I_LEVEL_RANK, (nlev,))
        self.freedom = iview(kernels.I_LEVEL_FREEDOM, (nlev,))
        self.act = iview(kernels.I_ACTIVE_ROWS, (nv,))
        self.side = iview(kernels.I_ACTIVE_SIDES, (nv,))
        ident = iview(kernels.I_LEVEL_IDENTITY, (nlev,))
        self.breaks[:] = np.concatenate([[0], np.cumsum(level_dims)])
        # named views
        self.M, self.eta = view(kernels.F_MASS), view(kernels.F_ETA)
        self.J, self.a, self.Bw, self.cw = (
            view(kernels.F_ROWS_J),
            view(kernels.F_ROWS_A),
            view(kernels.F_WEIGHTED_J),
            view(kernels.F_WEIGHTED_A),
        )
        self.err, self.force, self.tau_ext = (
            view(kernels.F_ROWS_ERROR),
            view(kernels.F_ROWS_LOAD),
            view(kernels.F_TAU_EXT),
        )
        self.qdd, self.tau, self.out, self.res = (
            view(kernels.F_QDD),
            view(kernels.F_TAU),
            view(kernels.F_TICK_STATUS),
            view(kernels.F_LEVEL_RESIDUAL),
        )
        self.fH, self.fD = view(kernels.F_FRAME_POSE), view(kernels.F_FRAME_DRIFT)
        if self.com_slot >= 0:
            self.fH[self.com_slot] = np.eye(4)  # (a point: its rotation stays the identity)
        self.Jf = view(kernels.F_FRAME_JAC)
        # frame supports: joint columns that move each frame
        fmask = view(kernels.F_FRAME_SUPPORT)
        for s, fid in enumerate(self.frame_ids):
            parent = model.frames[fid].parentJoint
            for j in model.supports[parent]:
                if j == 0:
                    continue
                jm = model.joints[j]
                fmask[s, jm.idx_v : jm.idx_v + jm.nv] = 1.0
        # constraints
        if torque is not None:
            tmin, tmax = view(kernels.F_TAU_MIN), view(kernels.F_TAU_MAX)
            tmin[:], tmax[:] = -np.inf, np.inf
            tmin[torque.dofs], tmax[torque.dofs] = torque.tau_min, torque.tau_max
        if nb:
            bi = iview(kernels.I_BOX_ROWS, (nb, 3))
            bf = view(kernels.F_BOX_PARAMS)
            for r, (kind, iv, iq, p0, p1, p2, dt) in enumerate(self.box):
                bi[r] = (kind, iv, iq)
                bf[r] = (p0, p1, p2, dt)
        # task rows: static parts
        row = 0
        slot = dict(self.slots)
        self._row0: list[int] = []
        for t, task in enumerate(self.tasks):
            tab = self.table[t]
            tab[kernels.T_FIRST_ROW], tab[kernels.T_DIM] = row, task.dim
            if isinstance(task, CartesianImpedance):
                tab[kernels.T_KIND] = kernels.KIND_CARTESIAN
                com = isinstance(task, CenterOfMass)
                tab[kernels.T_FRAME_SLOT] = self.com_slot if com else slot[task.frame]
                tab[kernels.T_FIRST_AXIS] = _SEL0[task.axes]
            else:
                tab[kernels.T_KIND] = kernels.KIND_JOINT
                tab[kernels.T_ERROR_GIVEN] = nq != nv
                tab[kernels.T_FIRST_COLUMN] = 0 if task._sel is None else int(task._sel[0])
            self._row0.append(row)
            row += task.dim
        for k, lvl in enumerate(stack):
            only = lvl.tasks[0] if len(lvl.tasks) == 1 else None
            ident[k] = isinstance(only, JointImpedance) and bool(np.array_equal(only.W, np.eye(nv)))
        self._versions = [-1] * nt
        self._zero_a = np.zeros(nv)
        self._loads = False
        self._joint_gives_err = [
            t for t, task in enumerate(self.tasks) if isinstance(task, JointImpedance) and nq != nv
        ]

    # -- parameters ---------------------------------------------------------------------------

    def _pack(self, t: int) -> None:
        """Copy task ``t``'s parameters into the workspace (at first use, and after a change)."""
        task = self.tasks[t]
        m = task.dim
        tab = self.table[t]
        for field, value in (
            (kernels.F_TASK_K, task.K),
            (kernels.F_TASK_B, task.B),
        ):
            self.view(field)[t, :m, :m] = value
        if isinstance(task, CartesianImpedance):
            tab[kernels.T_PASSIVE_INERTIA] = task.passive
            if not task.passive:
                self.view(kernels.F_TASK_OMEGA_INV)[t, :m, :m] = task._omega_inv
            W = task.W
            if isinstance(W, str):
                tab[kernels.T_WEIGHT_KIND] = kernels.W_PASSIVE
            elif np.array_equal(W, np.eye(m)):
                tab[kernels.T_WEIGHT_KIND] = kernels.W_IDENTITY
            else:
                tab[kernels.T_WEIGHT_KIND] = kernels.W_FIXED
                self.view(kernels.F_TASK_WEIGHT_FACTOR)[t, :m, :m] = _weight_factor(W)
            target = task._target
            if target is not None:
                self.view(kernels.F_TASK_TARGET_POS)[t] = target.translation
                self.view(kernels.F_TASK_TARGET_ROT)[t] = target.rotation
        else:
            tab[kernels.T_PASSIVE_INERTIA] = task._omega_inv is None
            if task._omega_inv is not None:
                self.view(kernels.F_TASK_OMEGA_INV)[t, :m, :m] = task._omega_inv
            if np.array_equal(task.W, np.eye(m)):
                tab[kernels.T_WEIGHT_KIND] = kernels.W_IDENTITY
            else:
                tab[kernels.T_WEIGHT_KIND] = kernels.W_FIXED
                self.view(kernels.F_TASK_WEIGHT_FACTOR)[t, :m, :m] = _weight_factor(task.W)
            if task._target is not None:
                self.view(kernels.F_TASK_TARGET_Q)[t] = task._target
        self._versions[t] = task._version

    # -- the tick -----------------------------------------------------------------------------

    def begin(self, q: np.ndarray, v: np.ndarray) -> bool:
        """Copy a finite state into ``state`` and make the pinocchio calls of the tick (the
        kernel then symmetrises ``M`` and copies ``eta``).  ``False`` if ``q`` or ``v`` has a
        non-finite entry (nothing computed)."""
        st = self.state
        if not kernels.copy_state(q, v, st.q, st.v):
            return False
        q, v = st.q, st.v
        model, data = st.model, st.data
        pin.crba(model, data, q)
        pin.nonLinearEffects(model, data, q, v)
        pin.forwardKinematics(model, data, q, v, self._zero_a)
        pin.computeJointJacobians(model, data)
        pin.updateFramePlacements(model, data)
        st.mark_updated()
        oMf = data.oMf
        for s, fid in enumerate(self.frame_ids):
            self.fH[s] = oMf[fid].homogeneous
            self.fD[s] = pin.getFrameClassicalAcceleration(model, data, fid, _LWA).vector
        c = self.com_slot
        if c >= 0:  # as ModelState.com(): from this tick's kinematics
            self.Jf[c, :3] = pin.jacobianCenterOfMass(model, data, False).reshape(3, -1)
            pin.centerOfMass(model, data, pin.KinematicLevel.ACCELERATION, False)
            self.fH[c, :3, 3] = data.com[0]
            self.fD[c, :3] = data.acom[0]
        return True

    def prepare(self, forces: dict[str, np.ndarray] | None, tau_ext: np.ndarray | None) -> None:
        """Latch missing targets, repack changed parameters, set the measured loads."""
        st = self.state
        for t, task in enumerate(self.tasks):
            if task._target is None:
                if isinstance(task, CartesianImpedance):
                    task._target = task._quantities(st).pose.copy()
                else:
                    task._target = st.q.copy()
                task._version += 1
            if task._version != self._versions[t]:
                self._pack(t)
        for t in self._joint_gives_err:
            task = self.tasks[t]
            r0 = self._row0[t]
            err = -pin.difference(st.model, st.q, task._target)
            self.err[r0 : r0 + task.dim] = err if task._sel is None else err[task._sel]
        if forces:
            self.force[:] = 0.0
            for t, task in enumerate(self.tasks):
                if isinstance(task, CartesianImpedance) and task.frame in forces:
                    r0 = self._row0[t]
                    sel = task._sel
                    self.force[r0 : r0 + task.dim] = forces[task.frame][sel]
            self.tau_ext[:] = tau_ext
            self._loads = True
        elif self._loads:
            self.force[:] = 0.0
            self.tau_ext[:] = 0.0
            self._loads = False

    def _J(self) -> np.ndarray:
        """pinocchio's joint Jacobians ``data.J`` (6 x nv; a 6-vector when nv = 1), no copy."""
        J = self.state.data.J
        return J if J.ndim == 2 else J.reshape(6, 1)

    def cascade(self, rtol: float, deps: float = 0.0, dlam: float = 0.0) -> int:
        st = self.state
        d = st.data
        J = self._J()
        return int(
            kernels.tick_cascade(
                self.fb, self.lay, self.ib, st.q, st.v, J, d.M, d.nle, rtol, deps, dlam
            )
        )

    def platt(self, rtol: float, has_beta: bool) -> int:
        st, d = self.state, self.state.data
        return int(
            kernels.tick_platt(
                self.fb, self.lay, self.ib, st.q, st.v, self._J(), d.M, d.nle, rtol, has_beta
            )
        )

    def active_set(self, rtol: float, max_iter: int) -> int:
        """After :meth:`cascade` found an active row: 1 with a certified active-set answer,
        else the kernel's code (<= 0; see :func:`wbqp._kernels.tick_active_set`)."""
        st = self.state
        return int(kernels.tick_active_set(self.fb, self.lay, self.ib, st.q, st.v, rtol, max_iter))

    def hard_rows(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(C x, lb, ub)`` of the hard rows at the kernel's last answer (views)."""
        return (
            self.view(kernels.F_HARD_CX),
            self.view(kernels.F_HARD_LB),
            self.view(kernels.F_HARD_UB),
        )

    @property
    def active_set_solves(self) -> int:
        """How many working sets the last :meth:`active_set` call solved."""
        return int(self.ib[kernels.I_ACTIVE_SET_SOLVES])

    def warn_outside(self) -> None:
        """After a tick whose kernel flagged a state outside a limit: each constraint warns
        once (naming the joints)."""
        flags = int(self.out[3])
        st = self.state
        if flags & 1:
            for pc in self.position_limits:
                pc.warn_outside(st.q)
        if flags & 2:
            for vc in self.velocity_limits:
                vc.warn_outside(st.v)


class WholeBodyTick(FusedTick):
    """The fused path of a whole body (a floating base, contacts): the task rows as
    :class:`FusedTick`, then the contact level, the cascade over ``x = (qdd, f)``, the torque
    and the check of every hard row (torque, joint position and contact force rows) in one
    kernel, :func:`wbqp._kernels.tick_wholebody`.

    The cascade's own row buffers ``B``, ``c`` and ``Jc`` are written in place, so a tick
    on which a row binds goes on to the QPs with these rows.
    """

    def __init__(
        self,
        robot: Robot,
        stack: Stack,
        constraints: Sequence[Constraint],
        state: ModelState,
        contacts: Sequence[SurfaceContact | PointContact],
        rows: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
        inv_mass: float,
    ) -> None:
        super().__init__(robot, stack, constraints, state, [c.frame for c in contacts])
        self.B, self.c, self.breaks_all, self.Jc = rows
        nc = len(contacts)
        self.contacts = list(contacts)
        self.ci = np.zeros((nc, 5), dtype=np.int64)  # slot, dim, rotate, active, rows
        self.cf = np.zeros(nc)  # kd
        nr = max([17 if isinstance(c, SurfaceContact) else 5 for c in contacts], default=1)
        self.cU = np.zeros((nc, nr, 6))
        self.clo = np.full((nc, nr), -np.inf)
        self.chi = np.zeros((nc, nr))
        for i, contact in enumerate(self.contacts):
            if isinstance(contact, SurfaceContact):
                # the wrench cone in the contact frame, then the normal force f_z
                U = np.vstack([contact._U, [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]])
                rotate = 1
            else:
                U, rotate = contact._F, 0  # (world rows)
            self.cU[i, : U.shape[0], : U.shape[1]] = U
            self.ci[i] = (self.slots[contact.frame], contact.dim, rotate, 1, U.shape[0])
        self.wb = np.array([float(robot.n_base), inv_mass])
        nlev = self.breaks_all.shape[0] - 1
        self.x = np.zeros(self.B.shape[1])
        self.rank_all = np.zeros(nlev, dtype=np.int64)
        self.freedom_all = np.zeros(nlev, dtype=np.int64)
        self.res_all = np.zeros(nlev + 1)
        self.normal = np.zeros(nc)
        self.wout = np.zeros(4)

    def wholebody(self, rtol: float, deps: float, dlam: float) -> int:
        """The tick (after :meth:`begin` and :meth:`prepare`, with the contacts' ramps
        advanced): the code of :func:`wbqp._kernels.tick_wholebody`."""
        for i, contact in enumerate(self.contacts):
            active = contact.active
            self.ci[i, 3] = active
            self.cf[i] = contact.kd
            if active:
                r = self.ci[i, 4] - 1  # the normal force's row (a ramp moves its bounds)
                upper = contact.normal_upper()
                self.clo[i, r], self.chi[i, r] = min(contact.f_min, upper), upper
        st = self.state
        d = st.data
        return int(
            kernels.tick_wholebody(
                self.fb,
                self.lay,
                self.ib,
                st.q,
                st.v,
                self._J(),
                d.M,
                d.nle,
                rtol,
                deps,
                dlam,
                self.wb,
                self.ci,
                self.cf,
                self.cU,
                self.clo,
                self.chi,
                self.Jc,
                self.B,
                self.c,
                self.breaks_all,
                self.x,
                self.rank_all,
                self.freedom_all,
                self.res_all,
                self.normal,
                self.wout,
            )
        )
