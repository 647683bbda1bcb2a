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

Which types run here is declared next to each type (:func:`wbqp.kernel_specs.declare_kernel`)
and looked up by exact type (:func:`wbqp.kernel_specs.kernel_spec`); the packing reads only
the public attributes that the spec's kind names (``KernelSpec.reads``).  Stacks or
constraints of other types (user subclasses) run on the general path; the tests hold the two
paths to each other.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from . import _kernels as kernels
from ._linalg import weight_factor
from ._tree_dynamics import PackedTree, pack_tree
from .constraints.base import Constraint
from .contacts.base import RigidContact
from .kernel_specs import KernelSpec, kernel_spec
from .model_state import ModelState
from .robot_model import Robot
from .stack import Stack
from .tasks.base import check_task_rows

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
# the Cartesian kinds' tasks: their rows come from a frame slot's Jacobian, pose and drift
_CARTESIAN_KINDS = ("cartesian", "center_of_mass")


#: The kind of a task without a kernel spec in the fixed-base fused tick: Python calls its
#: ``rows()`` each tick and the kernel takes the rows as given.
PYTHON_ROWS = "python rows"

#: Whether a fixed base's fused tick forms the model quantities in its kernel when every
#: joint is revolute or prismatic (:mod:`wbqp._tree_dynamics`), rather than calling pinocchio
#: (the same quantities to round-off; ``False`` for the pinocchio calls, as the tests and
#: the warm-up's compile of the other kernels do).
COMPILED_TREE = True


def _task_kind(task: object) -> str:
    """A task's kernel kind, or :data:`PYTHON_ROWS` when its type has no task spec."""
    spec = kernel_spec(task)
    return spec.kind if spec is not None and spec.role == "task" else PYTHON_ROWS


def _spec(obj: object, role: str) -> KernelSpec:
    """``obj``'s kernel spec, which must be of ``role``; ``TypeError`` if it has none."""
    spec = kernel_spec(obj)
    if spec is None or spec.role != role:
        raise TypeError(f"FusedTick: {type(obj).__name__} has no fused {role} kernel")
    return spec


def supported(
    stack: Stack,
    constraints: Sequence[Constraint],
    robot: Any = None,
    contacts: Sequence[Any] = (),
    python_rows: bool = False,
) -> bool:
    """Whether every task, constraint and contact has a fused implementation on this path:
    a :class:`~wbqp.kernel_specs.KernelSpec` of its role, declared for its exact type (a
    subclass may redefine its rows), that runs on a fixed base or on a whole body (a
    floating base or contacts), and at most one set of torque limits.  With
    ``python_rows`` (a fixed base only), a task without a spec is taken too: its own
    ``rows()`` give its rows each tick (:data:`PYTHON_ROWS`)."""
    whole_body = bool(contacts) or (robot is not None and robot.floating_base)

    def fused(objs: Sequence[Any], role: str, others: bool = False) -> list[str] | None:
        kinds = []
        for obj in objs:
            spec = kernel_spec(obj)
            if spec is None and others:
                kinds.append(PYTHON_ROWS)
                continue
            if spec is None or spec.role != role or not spec.runs_on(whole_body):
                return None
            kinds.append(spec.kind)
        return kinds

    if whole_body and fused(contacts, "contact") is None:
        return False
    if fused(stack.tasks, "task", python_rows and not whole_body) is None:
        return False
    kinds = fused(constraints, "constraint")
    return kinds is not None and kinds.count("torque_limits") <= 1


_BoxRow = tuple[int, int, int, float, float, float, float]


def _box_rows(
    constraints: Sequence[Constraint],
) -> tuple[dict[str, Any] | None, list[_BoxRow], list[str]]:
    """The constraints' hard rows for the kernel: the torque limits' parameters (or
    ``None``), the box rows ``(BOX_* kind, velocity index, configuration index, p0, p1, p2,
    dt)`` in the constraints' order, and the box rows' labels."""
    torque: dict[str, Any] | None = None
    box: list[_BoxRow] = []
    labels: list[str] = []
    for c in constraints:
        spec = _spec(c, "constraint")
        p = spec.read(c)
        if spec.kind == "torque_limits":
            torque = p
            continue
        labels += p["labels"]
        if spec.kind == "velocity_box":
            v_max, A, dt = p["v_max"], p["max_deceleration"], p["dt"]
            box += [
                (kernels.BOX_VELOCITY, int(d), 0, v_max[i], A[i], 0.0, dt)
                for i, d in enumerate(p["dofs"])
            ]
        elif spec.kind == "position_box":
            dofs, dt = p["dofs"], p["dt"]
            rows = zip(
                dofs,
                p["q_indices"],
                p["q_min"],
                p["q_max"],
                p["max_deceleration"][dofs],
                strict=True,
            )
            box += [
                (kernels.BOX_POSITION, int(iv), int(iq), lo, hi, A, dt)
                for iv, iq, lo, hi, A in rows
            ]
        else:  # acceleration_box
            a_max = p["a_max"]
            box += [
                (kernels.BOX_ACCELERATION, i, 0, a_max[i], 0.0, 0.0, 1.0) for i in range(len(a_max))
            ]
    return torque, box, labels


def _float_shapes(
    nv: int, nq: int, nf: int, nt: int, mm: int, mt: int, ml: int, nlev: int, nr: int, nb: int
) -> dict[int, tuple[int, ...]]:
    """The shape of every float field of the fused tick's workspace (``wbqp._kernels``
    defines the fields): ``nf`` frame slots, ``nt`` tasks of at most ``mm`` rows, ``mt``
    task rows, ``ml`` rows in the largest level, ``nlev`` levels, ``nr`` hard rows, ``nb``
    box rows."""
    ma = max(ml, nv)
    return {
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
        kernels.F_LEVEL_SVD_V_WARM: (nlev, ml, ml),
    }


def _int_workspace(
    nv: int,
    nq: int,
    nf: int,
    nt: int,
    mm: int,
    mt: int,
    ml: int,
    nlev: int,
    nb: int,
    torque: bool,
    kernel_frames: int,
) -> np.ndarray:
    """The fused tick's integer workspace: the header (sizes, and each array's offset), then
    the task table, the level breaks, ranks, freedoms and identity flags, the box rows and
    the active set's arrays (``wbqp._kernels`` defines the fields)."""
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
    ib = np.zeros(kernels.N_INT_HEADER + sum(int_parts.values()) + 1, dtype=np.int64)
    o = kernels.N_INT_HEADER
    for k, n in int_parts.items():
        ib[k] = o
        o += n
    header = {
        kernels.I_NV: nv,
        kernels.I_NQ: nq,
        kernels.I_N_FRAMES: nf,
        kernels.I_N_TASKS: nt,
        kernels.I_MAX_TASK_DIM: mm,
        kernels.I_N_LEVELS: nlev,
        kernels.I_N_TASK_ROWS: mt,
        kernels.I_MAX_LEVEL_DIM: ml,
        kernels.I_HAS_TORQUE: torque,
        kernels.I_N_BOX: nb,
        kernels.I_Q_IS_V: nq == nv,
        kernels.I_N_KERNEL_FRAMES: kernel_frames,
    }
    for k, value in header.items():
        ib[k] = value
    return ib


class _PinocchioViews:
    """The pinocchio ``data`` arrays a tick reads, held as numpy views.

    Each access of a ``data`` attribute from Python builds a new numpy wrapper (about
    0.6 us); pinocchio's Python bindings return views of ``data``'s own memory, which
    ``data`` keeps for its lifetime, so they are taken once here.  If a pinocchio build
    returned copies instead (checked here, with ``np.shares_memory`` of two accesses),
    every tick reads them afresh, as before.
    """

    def __init__(self, data: Any, nv: int, frame_ids: Sequence[int]) -> None:
        self.data, self.nv, self.frame_ids = data, nv, list(frame_ids)
        oMf = data.oMf
        fid = self.frame_ids[0] if self.frame_ids else 0
        self.held = all(
            np.shares_memory(a(), a())
            for a in (
                lambda: data.M,
                lambda: data.nle,
                lambda: data.J,
                lambda: data.dJ,
                lambda: oMf[fid].rotation,
                lambda: oMf[fid].translation,
            )
        )
        self._arrays = self._fresh()
        self._poses = [(oMf[f].rotation, oMf[f].translation) for f in self.frame_ids]

    def _fresh(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        d, nv = self.data, self.nv
        # (a 6-vector when nv = 1: eigenpy returns column vectors as 1-D arrays)
        return d.J.reshape(6, nv), d.dJ.reshape(6, nv), d.M, d.nle

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``data.J``, ``data.dJ`` (6 x nv), ``data.M`` (upper triangle), ``data.nle``."""
        return self._arrays if self.held else self._fresh()

    def frame_poses(self, fH: np.ndarray) -> None:
        """Copy each frame's ``data.oMf`` into ``fH[slot]`` (after updateFramePlacements)."""
        if self.held:
            for s, (R, p) in enumerate(self._poses):
                fH[s, :3, :3] = R
                fH[s, :3, 3] = p
        else:
            oMf = self.data.oMf
            for s, fid in enumerate(self.frame_ids):
                fH[s] = oMf[fid].homogeneous


class FusedTick:
    """The workspace and the per-tick calls of the fused path (see the module docstring).

    Attributes (views into the workspace, valid after :meth:`run`):
        M, eta: the symmetric mass matrix and nonlinear effects (shared with ``state``).
        Bw, cw: the weighted rows ``F J`` and ``F a`` of all levels, level by level.
        J, a: the unweighted task rows.
        qdd, tau: the solution and the torque.
        breaks: level ``k`` owns rows ``breaks[k]:breaks[k+1]``.
    """

    #: whether this tick's kernel can form the model quantities itself (COMPILED_TREE)
    compiled_tree = True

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
        # (typed Any: each task is read through the attributes its spec's kind names)
        self.tasks: list[Any] = list(stack.tasks)
        self.kinds = [_task_kind(task) for task in self.tasks]
        # frame slots: the tasks' and the contacts' frames (Jacobians formed by the kernel),
        # then the centre of mass when a task needs it (its Jacobian given by pinocchio)
        frames: list[str] = []
        for task, kind in zip(self.tasks, self.kinds, strict=True):
            if kind == "cartesian" and task.frame not in frames:
                frames.append(task.frame)
        for f in contact_frames:
            if f not in frames:
                frames.append(f)
        self.frame_ids = [robot.frame_id(f) for f in frames]
        self.com_slot = -1
        if "center_of_mass" in self.kinds:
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
        torque, self.box, box_labels = _box_rows(constraints)
        # (the constraints that warn, after a tick that flagged a state outside a limit)
        self.position_limits: list[Any] = [
            c for c in constraints if _spec(c, "constraint").kind == "position_box"
        ]
        self.velocity_limits: list[Any] = [
            c for c in constraints if _spec(c, "constraint").kind == "velocity_box"
        ]
        nb = len(self.box)
        nr = (nv if torque is not None else 0) + nb
        # labels of the hard rows in the kernel's order: torque rows, then the box rows
        self.labels: list[str] = []
        if torque is not None:  # (torque rows on every coordinate; a floating base's are free)
            self.labels = [f"(base {i})" for i in range(robot.n_base)] + list(torque["labels"])
        self.labels += box_labels
        shapes = _float_shapes(nv, nq, nf, nt, mm, mt, ml, nlev, nr, nb)
        sizes = [int(np.prod(shapes[k])) for k in range(kernels.N_FLOAT_FIELDS)]
        self.lay = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
        self.fb = np.zeros(int(sum(sizes)) + 1)

        def view(k: int) -> np.ndarray:
            o = int(self.lay[k])
            return self.fb[o : o + sizes[k]].reshape(shapes[k])

        self.view = view
        self.ib = ib = _int_workspace(
            nv, nq, nf, nt, mm, mt, ml, nlev, nb, torque is not None, len(self.frame_ids)
        )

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
        view(kernels.F_LEVEL_SVD_V_WARM)[:] = np.eye(ml)  # (the first tick's Jacobi start)
        if self.com_slot >= 0:
            self.fH[self.com_slot] = np.eye(4)  # (a point: its rotation stays the identity)
        self.Jf = view(kernels.F_FRAME_JAC)
        self._frame_supports(model, view(kernels.F_FRAME_SUPPORT))
        # constraints
        if torque is not None:
            tmin, tmax = view(kernels.F_TAU_MIN), view(kernels.F_TAU_MAX)
            tmin[:], tmax[:] = -np.inf, np.inf
            dofs = torque["dofs"]
            tmin[dofs], tmax[dofs] = torque["tau_min"], torque["tau_max"]
        if nb:
            bi = iview(kernels.I_BOX_ROWS, (nb, 3))
            bf = view(kernels.F_BOX_PARAMS)
            for r, (box_kind, iv, iq, p0, p1, p2, dt) in enumerate(self.box):
                bi[r] = (box_kind, iv, iq)
                bf[r] = (p0, p1, p2, dt)
        self._row0 = self._task_table(nq, nv)
        self._ident = ident
        self._alone = self._lone_joint_tasks(stack)
        #: the tasks whose rows their own ``rows()`` give (no kernel spec), and their rows
        self.python_rows = [
            (task, self._row0[t])
            for t, (task, kind) in enumerate(zip(self.tasks, self.kinds, strict=True))
            if kind == PYTHON_ROWS
        ]
        self.python_names = tuple(task.name for task, _ in self.python_rows)
        self._factors: dict[int, tuple[np.ndarray, np.ndarray, bool]] = {}
        self._versions = [-1] * nt
        #: the tasks the kernel computes (a spec), with their indices
        self._spec_tasks = [
            (t, task) for t, task in enumerate(self.tasks) if self.kinds[t] != PYTHON_ROWS
        ]
        self._zero_a = np.zeros(nv)
        self._pinocchio_reads(state)
        self._loads = False
        self._joint_gives_err = [
            t for t, kind in enumerate(self.kinds) if kind == "joint" and nq != nv
        ]
        # the tasks that take a measured load at their frame, and their first rows
        self._load_rows = [
            (task, self._row0[t])
            for t, (task, kind) in enumerate(zip(self.tasks, self.kinds, strict=True))
            if kind in _CARTESIAN_KINDS
        ]
        #: the hard rows over ``qdd`` as a matrix, for the exact active set (hard_matrix)
        self._hard_C = np.zeros((nr, nv))

    def _frame_supports(self, model: Any, fmask: np.ndarray) -> None:
        """``fmask[s, j] = 1`` where velocity column ``j`` moves frame slot ``s``'s frame."""
        for s, fid in enumerate(self.frame_ids):
            parent = model.frames[fid].parentJoint
            for j in model.supports[parent]:
                if j == 0:
                    continue
                jm = model.joints[j]
                fmask[s, jm.idx_v : jm.idx_v + jm.nv] = 1.0

    def _pinocchio_reads(self, state: ModelState) -> None:
        """How :meth:`begin` reads pinocchio.  Without a centre-of-mass task (pinocchio's
        CoM drift needs ``data.a``) the kernel forms the frames' drifts from ``data.dJ``:
        one pinocchio call in place of forwardKinematics, computeJointJacobians and a call
        per frame; ``state`` then computes ``data.a`` only if something asks it for a
        frame's drift (``ModelState.mark_updated``)."""
        self.drift_from_dJ = self.com_slot < 0
        self.ib[kernels.I_DRIFT_FROM_DJ] = self.drift_from_dJ
        self._pin = _PinocchioViews(state.raw_data, self.robot.nv, self.frame_ids)
        self.fH[:, 3, 3] = 1.0  # (the poses' last rows: the views copy the upper 3 x 4)
        #: the packed tree when the kernel forms the model quantities itself (every joint
        #: revolute or prismatic, no centre-of-mass task, no task rows from Python, which
        #: read ``state`` before the kernel runs); else ``None``: the pinocchio calls
        self.tree: PackedTree | None = None
        self._tree_args: tuple[np.ndarray, ...] | None = None  # (built at the first tick)
        if COMPILED_TREE and self.compiled_tree and self.drift_from_dJ and not self.python_rows:
            self.tree = pack_tree(self.robot.model, self.frame_ids)

    def _lone_joint_tasks(self, stack: Stack) -> dict[int, int]:
        """Task index -> level of each joint task alone in its level: with ``W = I`` such a
        level needs no SVD (``I_LEVEL_IDENTITY``, set by :meth:`_pack` from its ``W``)."""
        alone: dict[int, int] = {}
        t = 0
        for k, lvl in enumerate(stack):
            if len(lvl.tasks) == 1 and self.kinds[t] == "joint":
                alone[t] = k
            t += len(lvl.tasks)
        return alone

    def _task_table(self, nq: int, nv: int) -> list[int]:
        """The task table's static columns (kind, first row, size, frame slot, first axis or
        column); returns each task's first row."""
        row = 0
        slot = dict(self.slots)
        row0: list[int] = []
        for t, (task, kind) in enumerate(zip(self.tasks, self.kinds, strict=True)):
            tab = self.table[t]
            tab[kernels.T_FIRST_ROW], tab[kernels.T_DIM] = row, task.dim
            if kind == PYTHON_ROWS:
                tab[kernels.T_KIND] = kernels.KIND_GIVEN
            elif kind in _CARTESIAN_KINDS:
                tab[kernels.T_KIND] = kernels.KIND_CARTESIAN
                com = kind == "center_of_mass"
                tab[kernels.T_FRAME_SLOT] = self.com_slot if com else slot[task.frame]
                tab[kernels.T_FIRST_AXIS] = task.axis_rows.start
            else:
                tab[kernels.T_KIND] = kernels.KIND_JOINT
                tab[kernels.T_ERROR_GIVEN] = nq != nv
                cols = task.coordinates
                tab[kernels.T_FIRST_COLUMN] = 0 if cols is None else int(cols[0])
            row0.append(row)
            row += task.dim
        return row0

    # -- parameters ---------------------------------------------------------------------------

    def _pack(self, t: int) -> None:
        """Copy task ``t``'s parameters into the workspace (at first use, and after a change)."""
        task = self.tasks[t]
        p = _spec(task, "task").read(task)
        m = p["dim"]
        tab = self.table[t]
        self.view(kernels.F_TASK_K)[t, :m, :m] = p["K"]
        self.view(kernels.F_TASK_B)[t, :m, :m] = p["B"]
        tab[kernels.T_PASSIVE_INERTIA] = p["passive"]
        if not p["passive"]:
            self.view(kernels.F_TASK_OMEGA_INV)[t, :m, :m] = p["omega_inv"]
        W = p["W"]
        level = self._alone.get(t)
        if level is not None:  # (a joint task alone in its level: J = I)
            self._ident[level] = bool(np.array_equal(W, np.eye(self.robot.nv)))
        if isinstance(W, str):  # (only Cartesian tasks have the passive weight)
            tab[kernels.T_WEIGHT_KIND] = kernels.W_PASSIVE
        elif np.array_equal(W, np.eye(m)):
            tab[kernels.T_WEIGHT_KIND] = kernels.W_IDENTITY
        else:
            tab[kernels.T_WEIGHT_KIND] = kernels.W_FIXED
            self.view(kernels.F_TASK_WEIGHT_FACTOR)[t, :m, :m] = weight_factor(W)[0].T
        target = p["target"]
        if target is not None and self.kinds[t] in _CARTESIAN_KINDS:
            self.view(kernels.F_TASK_TARGET_POS)[t] = target.translation
            self.view(kernels.F_TASK_TARGET_ROT)[t] = target.rotation
        elif target is not None:
            self.view(kernels.F_TASK_TARGET_Q)[t] = target
        self._versions[t] = p["version"]

    # -- the tick -----------------------------------------------------------------------------

    def begin(self, q: np.ndarray, v: np.ndarray) -> bool:
        """Copy a finite state into ``state`` and make the pinocchio calls of the tick (the
        kernel then symmetrises ``M`` and copies ``eta``).  ``False`` if ``q`` or ``v`` has a
        non-finite entry (nothing computed)."""
        st = self.state
        if not kernels.copy_state(q, v, st.q, st.v):
            return False
        if self.tree is not None:  # (the kernel forms the model quantities)
            st.mark_updated(kinematics=False)
            return True
        q, v = st.q, st.v
        model, data = st.model, st.raw_data
        pin.crba(model, data, q)
        pin.nonLinearEffects(model, data, q, v)
        if self.drift_from_dJ:  # (data.J and data.dJ; the kernel forms the drifts)
            pin.computeJointJacobiansTimeVariation(model, data, q, v)
        else:
            pin.forwardKinematics(model, data, q, v, self._zero_a)
            pin.computeJointJacobians(model, data)
        pin.updateFramePlacements(model, data)
        st.mark_updated(accelerations=not self.drift_from_dJ)
        self._pin.frame_poses(self.fH)
        if not self.drift_from_dJ:
            for s, fid in enumerate(self.frame_ids):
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
        versions = self._versions
        for t, task in self._spec_tasks:
            if task.version != versions[t]:  # (new, or changed since it was packed)
                task.latch_target(st)  # (a task without a target takes this tick's)
                self._pack(t)
        for t in self._joint_gives_err:
            task = self.tasks[t]
            r0 = self._row0[t]
            self.err[r0 : r0 + task.dim] = task.error(st.q)
        if forces:
            self.force[:] = 0.0
            for task, r0 in self._load_rows:
                if task.frame in forces:
                    self.force[r0 : r0 + task.dim] = forces[task.frame][task.axis_rows]
            self.tau_ext[:] = tau_ext
            self._loads = True
        elif self._loads:
            self.force[:] = 0.0
            self.tau_ext[:] = 0.0
            self._loads = False
        if self.python_rows:
            self._python_rows(forces or {})

    def _python_rows(self, forces: dict[str, np.ndarray]) -> None:
        """The rows of the tasks without a kernel spec, from their own ``rows()`` at this
        tick's state (``M`` and ``eta`` made current first: the kernel forms them later),
        weighted ``F J``, ``F a`` with ``F = L^T``, ``W = L L^T``, as the kernel would."""
        st, d = self.state, self.state.raw_data
        kernels.symmetrize_upper(d.M, st.M)
        st.eta[:] = d.nle
        nv = self.robot.nv
        for task, r0 in self.python_rows:
            rows = task.rows(st, forces)
            r1 = r0 + task.dim
            check_task_rows(rows, task.name, task.dim, nv)
            self.J[r0:r1] = rows.J
            self.a[r0:r1] = rows.a
            L, identity = weight_factor(rows.W, self._factors)
            if identity:
                self.Bw[r0:r1] = rows.J
                self.cw[r0:r1] = rows.a
            else:
                np.matmul(L.T, rows.J, out=self.Bw[r0:r1])
                np.matmul(L.T, rows.a, out=self.cw[r0:r1])

    def _kernel_args(self) -> tuple[np.ndarray, ...]:
        """The arrays a tick kernel takes before its scalars: the workspace, the state, then
        the packed tree (the ``*_tree`` kernels) or pinocchio's ``J, dJ, M, nle``."""
        st, tr = self.state, self.tree
        if tr is not None:
            if self._tree_args is None:
                self._tree_args = (
                    self.fb, self.lay, self.ib, st.q, st.v, tr.ints, tr.floats,
                    tr.J, tr.dJ, tr.M, tr.nle,
                )  # fmt: skip
            return self._tree_args
        return (self.fb, self.lay, self.ib, st.q, st.v, *self._pin.arrays())

    def cascade(self, rtol: float, deps: float = 0.0, dlam: float = 0.0) -> int:
        kernel: Any = kernels.tick_cascade if self.tree is None else kernels.tick_cascade_tree
        return int(kernel(*self._kernel_args(), rtol, deps, dlam))

    def platt(self, rtol: float, has_beta: bool) -> int:
        kernel: Any = kernels.tick_platt if self.tree is None else kernels.tick_platt_tree
        return int(kernel(*self._kernel_args(), rtol, has_beta))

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

    def hard_matrix(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(C, lb, ub)``: the tick's hard rows ``lb <= C qdd <= ub`` (the torque rows, then the
        box rows; a missing side ``±1e300``), as the exact active set takes them (views)."""
        kernels.hard_rows_into(self.fb, self.lay, self.ib, self._hard_C)
        return self._hard_rows

    @functools.cached_property
    def _hard_rows(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self._hard_C, self.view(kernels.F_HARD_LB), self.view(kernels.F_HARD_UB)

    def finish(self, x: np.ndarray) -> None:
        """Take ``x`` as the tick's answer: its torque, the hard rows' values and smallest
        slack (``out[0]``) and the levels' residuals, as the fused tick's own answers."""
        st = self.state
        kernels.finish_tick(self.fb, self.lay, self.ib, st.q, st.v, x)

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

    The cascade's own row buffers ``B``, ``c`` and ``Jc`` are written in place.  A tick on
    which a row binds goes to the exact active set on these rows and the kernel's hard rows
    (:meth:`hard_matrix`), whose answer :meth:`finish` takes; failing that, to the general
    path with these rows.
    """

    compiled_tree = False  # (tick_wholebody takes pinocchio's quantities)

    def __init__(
        self,
        robot: Robot,
        stack: Stack,
        constraints: Sequence[Constraint],
        state: ModelState,
        contacts: Sequence[RigidContact],
        rows: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
        inv_mass: float,
    ) -> None:
        super().__init__(robot, stack, constraints, state, [c.frame for c in contacts])
        self.B, self.c, self.breaks_all, self.Jc = rows
        nc = len(contacts)
        self.contacts = list(contacts)
        self.ci = np.zeros((nc, 5), dtype=np.int64)  # slot, dim, rotate, active, rows
        self.cf = np.zeros(nc)  # kd
        # a surface contact's force rows act on the wrench in its frame (the kernel rotates
        # them), a point contact's on the world-aligned force; the last row: the normal force
        params = [_spec(c, "contact").read(c) for c in contacts]
        rotates = [int(_spec(c, "contact").kind == "surface") for c in contacts]
        nr = max([p["force_rows"].shape[0] for p in params], default=1)
        self.cU = np.zeros((nc, nr, 6))
        self.clo = np.full((nc, nr), -np.inf)
        self.chi = np.zeros((nc, nr))
        for i, (p, rotate) in enumerate(zip(params, rotates, strict=True)):
            U = p["force_rows"]
            self.cU[i, : U.shape[0], : U.shape[1]] = U
            self.ci[i] = (self.slots[p["frame"]], p["dim"], rotate, 1, U.shape[0])
        self.wb = np.array([float(robot.n_base), inv_mass])
        nlev = self.breaks_all.shape[0] - 1
        self.x = np.zeros(self.B.shape[1])
        self.rank_all = np.zeros(nlev, dtype=np.int64)
        self.freedom_all = np.zeros(nlev, dtype=np.int64)
        self.res_all = np.zeros(nlev + 1)
        self.normal = np.zeros(nc)
        self.wout = np.zeros(4)
        # the hard rows over x for the exact active set (wbqp._kernels.wholebody_hard_rows)
        most = (robot.nv if self.ib[kernels.I_HAS_TORQUE] else 0) + len(self.box) + nc * nr
        self._wC = np.zeros((max(most, 1), self.B.shape[1]))
        self._wlb = np.zeros(max(most, 1))
        self._wub = np.zeros(max(most, 1))
        self._wsrc = np.zeros(max(most, 1), dtype=np.int64)
        self._wviews: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self.hard_count = 0

    def hard_matrix(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(C, lb, ub)``: the tick's hard rows ``lb <= C x <= ub`` over ``x = (qdd, f)``, as
        the exact active set takes them (after :meth:`wholebody`; views of buffers kept
        across ticks, one set per row count: :func:`wbqp._kernels.wholebody_hard_rows`)."""
        nr = int(
            kernels.wholebody_hard_rows(
                self.fb,
                self.lay,
                self.ib,
                self.wb,
                self.ci,
                self.cU,
                self.clo,
                self.chi,
                self.Jc,
                self._wC,
                self._wlb,
                self._wub,
                self._wsrc,
            )
        )
        self.hard_count = nr
        return self.last_hard_matrix()

    def last_hard_matrix(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The rows the last :meth:`hard_matrix` built (views; nothing recomputed)."""
        nr = self.hard_count
        views = self._wviews.get(nr)
        if views is None:
            views = self._wviews[nr] = (self._wC[:nr], self._wlb[:nr], self._wub[:nr])
        return views

    def hard_labels(self) -> list[str]:
        """The labels of :meth:`hard_matrix`'s last rows (as ``CascadeQP`` names them)."""
        state = self.state
        own = len(self.labels)
        mr = self.cU.shape[1]
        names: list[str] = []
        contact_labels: dict[int, list[str]] = {}
        for s in self._wsrc[: self.hard_count].tolist():
            if s < own:
                names.append(self.labels[s])
                continue
            i, k = divmod(s - own, mr)
            if i not in contact_labels:
                contact_labels[i] = list(self.contacts[i].rows(state).labels)
            names.append(contact_labels[i][k])
        return names

    def finish(self, x: np.ndarray) -> None:
        """Take ``x`` (found by the exact active set on :meth:`hard_matrix`'s rows) as the
        tick's answer: a released contact's force exactly zero, then its torque, residuals,
        normal forces and slacks as :meth:`wholebody` gives them."""
        self.x[:] = x
        st = self.state
        kernels.wholebody_finish(
            self.fb,
            self.lay,
            self.ib,
            st.q,
            st.v,
            self.wb,
            self.ci,
            self.cU,
            self.clo,
            self.chi,
            self.Jc,
            self.B,
            self.c,
            self.breaks_all,
            self.x,
            self.res_all,
            self.normal,
            self.wout,
        )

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
        J, dJ, M, nle = self._pin.arrays()
        return int(
            kernels.tick_wholebody(
                self.fb,
                self.lay,
                self.ib,
                st.q,
                st.v,
                J,
                dJ,
                M,
                nle,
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
