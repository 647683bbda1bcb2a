"""The paper's closed-form laws as controllers (the analytic references of the cascade)."""

from __future__ import annotations

from typing import Any, Literal

import numpy as np

from . import laws
from ._fused_tick import FusedTick, supported
from ._kernel_build import kernels_ready
from ._linalg import RANK_RTOL, check_damping
from ._params import number_param
from .controller import Controller, Wrenches
from .errors import InvalidOptionError, InvalidStackError
from .robot_model import Robot
from .stack import LevelRows, Stack
from .tasks.base import Task
from .tasks.joint import JointImpedance
from .tasks.wholebody import ContactForces

Law = Literal["platt", "platt_zero_force", "sentis_khatib", "single_priority"]
LAWS: tuple[str, ...] = ("platt", "platt_zero_force", "sentis_khatib", "single_priority")


class ClosedForm(Controller):
    """A closed-form law on a stack of two operational-space levels and an optional posture
    level.

    The laws are written on the tasks' rows (``J``, ``a``, ``W``; ``f_star`` and the drift
    for the passive laws), so levels 1 and 2 take any :class:`wbqp.Task` whose rows are an
    impedance: the shipped ``CartesianImpedance``, ``CenterOfMass`` or a user's subclass of
    ``Task`` (which runs on the numpy path).

    Laws (``tau_a = u + eta`` in every case):

    - ``"platt"``: Eq. 18 (force feedback).  ``u = M qdd - tau_ext``, ``qdd`` from Eq. 15 with
      the posture's desired acceleration as ``beta``; measured loads enter each task's ``a``.
    - ``"platt_zero_force"``: Eq. 26; needs passive inertias, uses no measured load;
      the posture's desired acceleration is ``gamma``.
    - ``"sentis_khatib"``: Eq. 22 as printed, ``u = J1^T Lambda1 a1 + J21^T Lambda21 a2``,
      plus the posture projected into both tasks' dynamically consistent null space,
      minus ``tau_ext`` (measured loads are cancelled like in Eq. 18).
    - ``"single_priority"``: Eq. 29 (signs corrected): levels 1 and 2 stacked in one
      Jacobian, passive inertia, the posture's ``B`` as joint damping in the null space.

    Args:
        robot: the robot.
        stack: level 1 and level 2 hold operational-space tasks (several per level are
            stacked; not a ``JointImpedance`` or ``ContactForces``); an optional level 3 holds
            one :class:`JointImpedance`.
        law: one of :data:`LAWS`.
        rank_rtol: relative rank threshold of the pseudo-inverses.
        damping: ``(eps, lam)``: damped least-squares inverses for singular values below
            ``eps`` times the largest, with damping up to ``lam`` times the largest
            (:func:`wbqp._linalg.damped_inverse`; e.g. ``(0.05, 0.02)``): bounded torques
            through a singular configuration, exact elsewhere.  Off by default (the paper's
            law as printed); when set, the law runs on the numpy path.
        compiled: run ``"platt"`` in the fused kernel (:func:`wbqp._kernels.tick_platt`, Eq. 15
            on compiled task rows); ``False`` evaluates :mod:`wbqp.laws` on the tasks' numpy
            rows (the reference the tests compare it with).  In a fresh environment the
            kernels compile in the background first (:func:`wbqp.kernels_ready`).

    Raises:
        InvalidStackError: the stack does not have that shape, the law needs passive
            inertias and a task has a desired one, or the robot has a floating base.
        InvalidOptionError: an unknown law, or ``damping`` out of its range.
    """

    def __init__(
        self,
        robot: Robot,
        stack: Stack,
        law: Law = "platt",
        *,
        rank_rtol: float = RANK_RTOL,
        compiled: bool = True,
        damping: tuple[float, float] | None = None,
    ) -> None:
        if law not in LAWS:
            raise InvalidOptionError(f"unknown law {law!r}; choose one of {', '.join(LAWS)}")
        damping = check_damping(damping, InvalidOptionError)
        self.damping = damping
        self.rank_rtol = number_param(
            rank_rtol,
            "rank_rtol",
            low=0.0,
            high=1.0,
            low_open=True,
            high_open=True,
            error=InvalidOptionError,
        )
        if not isinstance(stack, Stack):
            raise InvalidStackError(f"expected a wbqp.Stack; got {type(stack).__name__}")
        self.law = law
        if not 2 <= len(stack) <= 3:
            raise InvalidStackError(
                f"ClosedForm takes two Cartesian levels plus an optional posture level; "
                f"the stack has {len(stack)} levels"
            )
        for i in (0, 1):
            for t in stack[i].tasks:
                if isinstance(t, JointImpedance | ContactForces) or not isinstance(t, Task):
                    raise InvalidStackError(
                        f"ClosedForm: level {i + 1} must hold operational-space tasks (a "
                        "CartesianImpedance, or any wbqp.Task whose rows are an impedance: "
                        f"its own subclass included); {t.name!r} is a {type(t).__name__}"
                    )
                if law in ("platt_zero_force", "single_priority") and not getattr(
                    t, "passive", True
                ):
                    raise InvalidStackError(
                        f"law {law!r} realises passive inertias only; task {t.name!r} has a "
                        "desired inertia (use law='platt' or inertia='passive')"
                    )
        if len(stack) == 3:
            posture = stack[2].tasks
            if len(posture) != 1 or not isinstance(posture[0], JointImpedance):
                raise InvalidStackError(
                    "ClosedForm: level 3 must be a single JointImpedance (the posture whose "
                    "desired acceleration is the paper's free term beta/gamma)"
                )
        # the passive laws' tasks whose passivity shows only in their rows: checked per tick
        self._passive_unknown = [
            (i, j)
            for i in (0, 1)
            for j, t in enumerate(stack[i].tasks)
            if law in ("platt_zero_force", "single_priority") and not hasattr(t, "passive")
        ]
        super().__init__(robot, stack)  # (binds the stack: after every check above)
        if robot.floating_base:
            raise InvalidStackError(
                f"ClosedForm: {robot.name} has a floating base; the closed-form laws assume "
                "every coordinate is actuated (their torque would push on the base's six "
                "unactuated coordinates). Use CascadeQP with contacts: with no inequality "
                "active it gives wbqp.laws.prioritized over the contact level"
            )
        self.uses_force_feedback = law in ("platt", "sentis_khatib")
        self.qdd: np.ndarray | None = None
        # Eq. 18 runs in the fused kernel (wbqp._fused_tick) when every task type has one,
        # once the kernels are compiled (wbqp.kernels_ready; until then wbqp.laws)
        self._fused: FusedTick | None = None
        self._kernels_due = (
            compiled
            and damping is None
            and law == "platt"
            and not robot.floating_base
            and supported(stack, (), robot)
        )
        self._attach_kernels()

    def _attach_kernels(self) -> None:
        """Build the fused tick once the compiled kernels can run without compiling here."""
        if self._kernels_due and kernels_ready():
            self._kernels_due = False
            fused = self._fused = FusedTick(self.robot, self.stack, (), self.state)
            self._share_mass(fused)

    def compute(self, q: Any, v: Any, wrenches: Wrenches | None = None) -> np.ndarray:
        """Actuator torques ``tau_a`` (nv,) of the chosen law.

        ``wrenches`` are used by ``"platt"`` and ``"sentis_khatib"`` (force feedback) and
        ignored by the passive laws, which need no force sensing.
        """
        if wrenches is not None and not self.uses_force_feedback:
            self._wrenches6(wrenches)  # checked (a bad load is an error), then not used
            wrenches = None
        fused = self._fused
        if fused is not None:
            self._fused_begin(fused, q, v, wrenches)
            code = fused.platt(self.rank_rtol, len(self.stack) == 3)
            if code:
                self._kernel_failure(code)
            self.qdd = fused.qdd.copy()
            return fused.tau.copy()
        tau = self._numpy_law(q, v, wrenches)
        if self._kernels_due:  # (the next tick on the fused kernel, once it is compiled)
            self._attach_kernels()
        return tau

    def _numpy_law(self, q: Any, v: Any, wrenches: Wrenches | None) -> np.ndarray:
        """The chosen law on the tasks' numpy rows (:mod:`wbqp.laws`)."""
        w6, tau_ext = self._begin(q, v, wrenches if self.uses_force_feedback else None)
        rows = self.level_rows(w6)
        l1, l2 = rows[0], rows[1]
        for i, j in self._passive_unknown:  # (a task type that says so only in its rows)
            if not rows[i].tasks[j].passive:
                raise InvalidStackError(
                    f"law {self.law!r} realises passive inertias only; the rows of task "
                    f"{self.stack[i].tasks[j].name!r} have a desired inertia (passive=False)"
                )
        beta = rows[2].a if len(rows) == 3 else None
        M, eta = self.state.M, self.state.eta
        W1 = None if np.array_equal(l1.W, np.eye(l1.W.shape[0])) else l1.W
        rt = self.rank_rtol
        dmp = self.damping
        if self.law == "platt":
            u = laws.platt_dual_priority(
                M, l1.J, l2.J, l1.a, l2.a, W=l2.W, beta=beta, W1=W1, rtol=rt, damping=dmp
            )
            u = u - tau_ext
        elif self.law == "platt_zero_force":
            u = laws.platt_zero_force(
                M,
                l1.J,
                l2.J,
                _cat(l1, "f_star"),
                _cat(l2, "f_star"),
                _cat(l1, "drift"),
                _cat(l2, "drift"),
                W=l2.W,
                gamma=beta,
                W1=W1,
                rtol=rt,
                damping=dmp,
            )
        elif self.law == "sentis_khatib":
            u = (
                laws.sentis_khatib(M, l1.J, l2.J, l1.a, l2.a, beta=beta, rtol=rt, damping=dmp)
                - tau_ext
            )
        else:
            J = np.vstack([l1.J, l2.J])
            f_star = np.concatenate([_cat(l1, "f_star"), _cat(l2, "f_star")])
            dJv = np.concatenate([_cat(l1, "drift"), _cat(l2, "drift")])
            posture = self.stack[2].tasks[0] if len(rows) == 3 else None
            Bj = posture.B if isinstance(posture, JointImpedance) else None
            u = laws.single_priority(M, J, f_star, dJv, Bj=Bj, v=self.state.v, rtol=rt, damping=dmp)
        self.qdd = self.state.M_inv @ (u + tau_ext)
        return u + eta


def _cat(level: LevelRows, attr: str) -> np.ndarray:
    return np.concatenate([getattr(t, attr) for t in level.tasks])
