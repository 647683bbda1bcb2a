"""Step 4 on the general path: a tick's problem as the cascade poses it.

The decision variable is ``x = (qdd, f_1, ..., f_k)``: the joint accelerations, then each
contact's force.  On a floating base, or with contacts, a **contact level** comes first:
the unactuated rows of the equation of motion ``M_b qdd + h_b = J_c,b^T f + tau_ext,b``,
then each active contact's ``J_c qdd = -dJ_c v - kd J_c v``.  Each task level ``k`` gives
its weighted rows ``B_k = L^T J_k`` and ``c_k = L^T a_k`` (``W = L L^T``), and the hard
rows are ``lb <= C x <= ub`` (the constraints' rows widened to ``x``, then the contacts'
force rows).  The torque follows from the equation of motion,
``tau_a = M qdd + eta - tau_ext - J_c^T f``.

:class:`ProblemRows` keeps these buffers across ticks; the fused kernels
(:mod:`wbqp._fused_tick`) fill the same ``B``, ``c`` and ``J_c`` of a whole body.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from .._linalg import weight_factor
from ..constraints.base import Constraint
from ..contacts.base import RigidContact
from ..errors import InfeasibleError, InvalidStackError
from ..model_state import ModelState
from ..problem import NO_BOUND
from ..robot_model import Robot
from ..stack import LevelRows, Stack
from ..tasks.joint import JointImpedance
from ..tasks.wholebody import ContactForces
from .tolerances import CONTACT_TOL

Inequalities = tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]


class ProblemRows:
    """The levels' weighted rows and the hard rows of one controller, in buffers kept
    across ticks.

    Attributes:
        nx: size of ``x`` (``nv`` plus the contacts' force components).
        nf: number of force components.
        contact_level: whether a contact level comes first (floating base or contacts).
        names: the levels' names (``"contacts"`` first when there is a contact level).
        slices: each contact's columns in ``x``.
        B, c, breaks: the stacked weighted rows and where each level starts.
        Jc: the active contacts' Jacobians (zero rows for a released contact).
        contact_rows: each contact's rows this tick (``None`` when released).
        normal: each contact's last normal force (for its force ramp).
        identity: per level, whether its rows are ``I qdd`` with ``W = I``.
    """

    def __init__(
        self, robot: Robot, stack: Stack, state: ModelState, contacts: Sequence[RigidContact]
    ) -> None:
        self.robot, self.stack, self.state = robot, stack, state
        self.contacts = list(contacts)
        nv = robot.nv
        self.slices: list[slice] = []
        col = nv
        for contact in self.contacts:
            self.slices.append(slice(col, col + contact.dim))
            col += contact.dim
        self.nx = col
        self.nf = col - nv
        self.contact_level = bool(self.contacts) or robot.floating_base
        self.Jc = np.zeros((self.nf, nv))
        self.contact_rows: list[Any] = [None] * len(self.contacts)
        self.normal = np.zeros(len(self.contacts))
        #: the robot's weight (N), shared among the contacts' force ramps
        self.weight = robot.weight
        self.inv_mass = 1.0 / robot.mass if robot.mass > 0 else 1.0
        self.names = (["contacts"] if self.contact_level else []) + [lvl.name for lvl in stack]
        self._force_tasks = self._force_columns()
        dims = [sum(t.dim for t in level.tasks) for level in stack]
        # levels whose rows are J = I (one joint-space task): with W = I no SVD is needed
        joint_level = [
            len(level.tasks) == 1 and isinstance(level.tasks[0], JointImpedance) and col == nv
            for level in stack
        ]
        if self.contact_level:
            dims = [robot.n_base + self.nf, *dims]
            joint_level = [False, *joint_level]
        self._joint_level = joint_level
        self.breaks = np.concatenate([[0], np.cumsum(dims)]).astype(np.int64)
        self.B = np.zeros((int(self.breaks[-1]), self.nx))
        self.c = np.zeros(int(self.breaks[-1]))
        self.identity = np.zeros(len(dims), dtype=np.int64)
        self.max_rows = max(dims)
        self._factors: dict[int, tuple[np.ndarray, np.ndarray, bool]] = {}
        self._ineq_buf: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    def _force_columns(self) -> list[list[tuple[int, np.ndarray]]]:
        """Per level, each :class:`ContactForces` task's row offset and force columns."""
        by_id = {id(c): s for c, s in zip(self.contacts, self.slices, strict=True)}
        out: list[list[tuple[int, np.ndarray]]] = []
        for level in self.stack:
            found, offset = [], 0
            for task in level.tasks:
                if isinstance(task, ContactForces):
                    cols: list[int] = []
                    for contact in task.contacts:
                        if id(contact) not in by_id:
                            raise InvalidStackError(
                                f"{task.name!r} regularises contact {contact.name!r}, which is "
                                "not in this controller's contacts"
                            )
                        sl = by_id[id(contact)]
                        cols.extend(range(sl.start, sl.stop))
                    found.append((offset, np.asarray(cols, dtype=np.int64)))
                offset += task.dim
            out.append(found)
        return out

    # ------------------------------------------------------------------ the levels
    def weighted(
        self, level_rows: list[LevelRows], tau_ext: np.ndarray, token: object | None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every level's weighted rows ``L^T J`` and ``L^T a`` (``W = L L^T``), stacked;
        with contacts, the contact level first (its force ramps advanced one tick) and the
        force columns after ``qdd``'s."""
        B, c, breaks = self.B, self.c, self.breaks
        first = 0
        if self.contact_level:
            self.advance_contacts(token)
            self.fill_contact_level(tau_ext)
            first = 1
        nv = self.robot.nv
        for k0, rows in enumerate(level_rows):
            k = k0 + first
            L, identity = weight_factor(rows.W, self._factors)
            r0, r1 = breaks[k], breaks[k + 1]
            self.identity[k] = identity and self._joint_level[k]
            force_tasks = self._force_tasks[k0]
            if force_tasks:  # rows on the contact forces: the full-width J of the level
                J = np.zeros((r1 - r0, self.nx))
                J[:, :nv] = rows.J
                for offset, cols in force_tasks:
                    J[offset + np.arange(cols.size), cols] = 1.0
                B[r0:r1] = J if identity else L.T @ J
                c[r0:r1] = rows.a if identity else L.T @ rows.a
            elif self.nf == 0:
                if identity:
                    B[r0:r1] = rows.J
                    c[r0:r1] = rows.a
                else:
                    np.matmul(L.T, rows.J, out=B[r0:r1])
                    np.matmul(L.T, rows.a, out=c[r0:r1])
            else:
                B[r0:r1, :nv] = rows.J if identity else L.T @ rows.J
                c[r0:r1] = rows.a if identity else L.T @ rows.a
        return B, c, breaks

    def fill_contact_level(self, tau_ext: np.ndarray) -> None:
        """The contact level's rows: the unactuated rows of the equation of motion
        ``M_b qdd + h_b = J_c,b^T f + tau_ext,b``, then each active contact's
        ``J_c qdd = -dJ_c v - kd J_c v`` (an inactive contact's rows say ``f = 0``)."""
        state, nv, nb = self.state, self.robot.nv, self.robot.n_base
        B, c, Jc = self.B, self.c, self.Jc
        self.refresh_contact_rows()
        for i, rows in enumerate(self.contact_rows):
            sl = slice(self.slices[i].start - nv, self.slices[i].stop - nv)
            Jc[sl] = 0.0 if rows is None else rows.J
        if nb:
            # (divided by the robot's mass: m/s^2 like the contact rows, a better-conditioned
            # level; the level is solved exactly, so the scale does not change its answer)
            inv_m = self.inv_mass
            B[:nb, :nv] = inv_m * state.M[:nb]
            B[:nb, nv:] = -inv_m * Jc[:, :nb].T
            c[:nb] = inv_m * (tau_ext[:nb] - state.eta[:nb])
        r = nb
        for i, contact in enumerate(self.contacts):
            m = contact.dim
            rows = self.contact_rows[i]
            B[r : r + m] = 0.0
            if rows is None:  # released: its force is zero (not a free variable)
                B[r : r + m, self.slices[i]] = np.eye(m)
                c[r : r + m] = 0.0
            else:
                B[r : r + m, :nv] = rows.J
                c[r : r + m] = -rows.drift - contact.kd * rows.velocity
            r += m

    def refresh_contact_rows(self) -> None:
        """Each contact's rows at this tick's state (``None`` for a released contact)."""
        for i, contact in enumerate(self.contacts):
            self.contact_rows[i] = contact.rows(self.state) if contact.active else None

    def advance_contacts(self, token: object | None) -> None:
        """One tick of every contact's force ramp (once per tick, also for a contact that
        two controllers share during a :class:`~wbqp.Switch`, which sets ``token``)."""
        share = self.weight / max(1, sum(c.active for c in self.contacts))
        for i, contact in enumerate(self.contacts):
            if token is None or contact._ramp_token is not token:
                contact._ramp_token = token
                contact.advance(self.normal[i], self.weight, share)

    def layout(self) -> tuple[bool, ...]:
        """What the hard rows' order depends on between ticks: which contacts are active
        (the constraints' rows are fixed; read from the contacts, as
        :meth:`refresh_contact_rows` would find them: a fused tick does not refresh them)."""
        return tuple(bool(c.active) for c in self.contacts)

    def check_contact_level(
        self, x: np.ndarray, B: np.ndarray, c: np.ndarray, active: list[str]
    ) -> None:
        """The contact level is physics (the floating base's equation of motion, the held
        contacts): a least-squares compromise there is no torque the robot can use.

        Raises:
            InfeasibleError: the level's rows are not met (the hard constraints leave no
                motion that keeps the contacts and the base dynamics).
        """
        r1 = int(self.breaks[1])
        res = B[:r1] @ x - c[:r1]
        scale = 1.0 + float(np.abs(c[:r1]).max(initial=0.0))
        worst = float(np.abs(res).max(initial=0.0))
        if worst > CONTACT_TOL * scale:
            raise InfeasibleError(
                "the contacts cannot be held under the hard constraints: the contact level "
                f"(base dynamics, contact accelerations) is off by {worst:.3g} (in m/s^2) "
                f"with the rows {', '.join(active[:6]) or 'none'} active; no torque returned",
                level=1,
                conflicts=list(active),
                violation=worst,
            )

    # ------------------------------------------------------------------ the hard rows
    def inequalities(self, constraints: Sequence[Constraint], tau_ext: np.ndarray) -> Inequalities:
        """``(C, lb, ub, labels)``: the hard rows over ``x``, rows with no finite side left
        out, and a missing side as the huge finite bound ``NO_BOUND`` (so relative slacks
        stay numbers)."""
        if self.contact_level:
            C, lb, ub, labels = self._contact_inequalities(constraints, tau_ext)
        elif not constraints:
            nv = self.robot.nv
            return np.zeros((0, nv)), np.zeros(0), np.zeros(0), []
        else:
            parts = [con.inequalities(self.state, tau_ext) for con in constraints]
            C = np.vstack([p.C for p in parts])
            lb = np.concatenate([p.lb for p in parts])
            ub = np.concatenate([p.ub for p in parts])
            labels = [lab for p in parts for lab in p.labels]
        keep = np.isfinite(lb) | np.isfinite(ub)
        if not keep.all():
            C, lb, ub = C[keep], lb[keep], ub[keep]
            labels = [lab for lab, k in zip(labels, keep, strict=True) if k]
        np.clip(lb, -NO_BOUND, NO_BOUND, out=lb)
        np.clip(ub, -NO_BOUND, NO_BOUND, out=ub)
        return C, lb, ub, labels

    def _contact_inequalities(
        self, constraints: Sequence[Constraint], tau_ext: np.ndarray
    ) -> Inequalities:
        """The constraints' rows widened to ``x`` (torque rows gain ``-J_c^T f``), then each
        active contact's force rows (friction, normal force)."""
        nv, nx = self.robot.nv, self.nx
        parts = [con.inequalities(self.state, tau_ext) for con in constraints]
        active = [(i, r) for i, r in enumerate(self.contact_rows) if r is not None]
        m = sum(p.C.shape[0] for p in parts) + sum(r.F.shape[0] for _, r in active)
        buf = self._ineq_buf
        if buf is None or buf[0].shape[0] != m:  # (sizes change only when a contact does)
            buf = self._ineq_buf = (np.zeros((m, nx)), np.empty(m), np.empty(m))
        C, lb, ub = buf
        labels: list[str] = []
        r0 = 0
        for p in parts:
            r1 = r0 + p.C.shape[0]
            C[r0:r1, :nv] = p.C
            if p.torque_dofs is not None and self.nf:
                C[r0:r1, nv:] = -self.Jc[:, p.torque_dofs].T
            else:
                C[r0:r1, nv:] = 0.0
            lb[r0:r1], ub[r0:r1] = p.lb, p.ub
            labels.extend(p.labels)
            r0 = r1
        for i, rows in active:
            r1 = r0 + rows.F.shape[0]
            C[r0:r1] = 0.0
            C[r0:r1, self.slices[i]] = rows.F
            lb[r0:r1], ub[r0:r1] = rows.lo, rows.hi
            labels.extend(rows.labels)
            r0 = r1
        # (the buffers themselves: every row is rewritten each tick, and the caller's
        # in-place clipping of the bounds only touches this tick's values)
        return C, lb, ub, labels

    # ------------------------------------------------------------------ step 7
    def torque(self, x: np.ndarray, tau_ext: np.ndarray) -> np.ndarray:
        """``tau_a = M qdd + eta - tau_ext - J_c^T f`` (zero on a floating base's rows, which
        the contact level holds at zero)."""
        state, nv = self.state, self.robot.nv
        tau = state.M @ x[:nv] + state.eta - tau_ext
        if self.nf:
            tau -= self.Jc.T @ x[nv:]
        nb = self.robot.n_base
        if nb:
            tau[:nb] = 0.0
        return tau

    def zero_released_forces(self, x: np.ndarray) -> None:
        """A released contact's force is exactly zero (in place)."""
        for i, contact in enumerate(self.contacts):
            if not contact.active:
                x[self.slices[i]] = 0.0

    def forces(self, x: np.ndarray) -> dict[str, np.ndarray]:
        """Each contact's force in ``x``; the normal forces are kept for the ramps."""
        out = {}
        for i, contact in enumerate(self.contacts):
            f = x[self.slices[i]].copy()
            out[contact.name] = f
            self.normal[i] = contact.normal_force(f, self.state) if contact.active else 0.0
        return out
