"""Closed-loop simulation: a controller, a physics backend, and a log.

The simulator holds each controller torque over one period ``dt`` (zero-order hold) and
lets a physics backend (:mod:`wbqp.physics`) advance the state.  The default backend
(``physics="pinocchio"``) integrates ``M qdd = tau_a - eta + sum_i J_i^T f_i`` (``f_i``:
contact wrenches) with semi-implicit Euler (default) or classical RK4; ``physics="mujoco"``
simulates the robot's URDF in MuJoCo.  Controllers with ``uses_force_feedback`` receive the
backend's measured contact wrenches of the current state.  The compliant contacts
(:class:`Contact`, :class:`PlaneContact`, :class:`SphereContact`) live in
:mod:`wbqp.compliant` and are re-exported here.
"""

from __future__ import annotations

import os
import sys
import time
import warnings
import zipfile
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, Protocol

import numpy as np

from ._params import number_param, vector_state
from ._progress import ProgressLine
from .compliant import Contact, PlaneContact, SphereContact
from .errors import (
    InvalidStackError,
    InvalidStateError,
    InvalidTaskError,
    ModelError,
    WBQPError,
    WBQPWarning,
)
from .model_state import ModelState
from .physics import Physics, PinocchioPhysics, make_physics
from .robot_model import Robot
from .stack import Stack

Integrator = Literal["semi-implicit", "rk4"]


class TorqueController(Protocol):
    """Anything with ``compute(q, v, wrenches) -> tau_a``."""

    def compute(self, q: Any, v: Any, wrenches: Any = None) -> np.ndarray: ...


# ----------------------------------------------------------------------------- log
@dataclass
class SimLog:
    """A simulated trajectory, one row per control tick.

    Attributes:
        t: times (s), shape (N,).
        q, v, tau: states and commanded actuator torques, (N, nq), (N, nv), (N, nv).
        positions: frame name -> (N, 3) world positions (m).
        rotations: frame name -> (N, 3, 3) world orientations.
        errors: task name -> (N, dim) task errors (``x_err`` of Cartesian tasks).
        wrenches: contact frame name -> (N, 6) contact wrenches (N, N m).
        meta: free-form metadata (law, scenario, dt).
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    positions: dict[str, np.ndarray] = field(default_factory=dict)
    rotations: dict[str, np.ndarray] = field(default_factory=dict)
    errors: dict[str, np.ndarray] = field(default_factory=dict)
    wrenches: dict[str, np.ndarray] = field(default_factory=dict)
    meta: dict[str, Any] = field(default_factory=dict)

    def save(self, path: str | Path) -> Path:
        """Write the log to a ``.npz`` file (no pickles) and return its path."""
        path = Path(path)
        arrays: dict[str, np.ndarray] = {"t": self.t, "q": self.q, "v": self.v, "tau": self.tau}
        for group in ("positions", "rotations", "errors", "wrenches"):
            for name, arr in getattr(self, group).items():
                arrays[f"{group}/{name}"] = arr
        keys = sorted(self.meta)
        arrays["meta_keys"] = np.array(keys, dtype=str)
        arrays["meta_values"] = np.array([str(self.meta[k]) for k in keys], dtype=str)
        np.savez_compressed(path, **arrays)  # type: ignore[arg-type]
        return path if path.suffix == ".npz" else path.with_suffix(path.suffix + ".npz")

    @classmethod
    def load(cls, path: str | Path) -> SimLog:
        """Read a log written by :meth:`save`.

        Raises:
            WBQPError: ``path`` is not a path, the file cannot be read, or it is not a log
                written by :meth:`save` (the message names the file and what is missing).
        """
        if not isinstance(path, (str, os.PathLike)):
            raise WBQPError(
                f"SimLog.load: path must be a file path (str or os.PathLike); got {path!r}"
            )
        p = Path(path)
        try:
            f = np.load(p, allow_pickle=False)
        except OSError as exc:
            raise WBQPError(
                f"SimLog.load: cannot read the log file {p} ({exc.strerror or exc})"
            ) from None
        except (ValueError, EOFError, zipfile.BadZipFile):
            raise WBQPError(
                f"SimLog.load: {p} is not a log written by SimLog.save (not an .npz archive)"
            ) from None
        if not isinstance(f, np.lib.npyio.NpzFile):
            raise WBQPError(
                f"SimLog.load: {p} is not a log written by SimLog.save (a single .npy array, "
                "not an .npz archive)"
            )
        with f:
            missing = [k for k in ("t", "q", "v", "tau", "meta_keys", "meta_values") if k not in f]
            if missing:
                raise WBQPError(
                    f"SimLog.load: {p} is not a log written by SimLog.save: it lacks the "
                    f"arrays {', '.join(missing)} (it has: {', '.join(f.files) or 'none'})"
                )
            groups = ("positions", "rotations", "errors", "wrenches")
            try:
                log = cls(t=f["t"], q=f["q"], v=f["v"], tau=f["tau"])
                for key in f.files:
                    if "/" in key:
                        group, name = key.split("/", 1)
                        if group not in groups:
                            raise WBQPError(
                                f"SimLog.load: {p} is not a log written by SimLog.save: "
                                f"unknown array group {group!r} (known: {', '.join(groups)})"
                            )
                        getattr(log, group)[name] = f[key]
                meta_keys, meta_values = f["meta_keys"].tolist(), f["meta_values"].tolist()
            except (ValueError, OSError, zipfile.BadZipFile) as exc:  # pickles, or damaged
                raise WBQPError(
                    f"SimLog.load: {p} is not a log written by SimLog.save ({exc})"
                ) from None
            if (
                not isinstance(meta_keys, list)
                or not isinstance(meta_values, list)
                or len(meta_keys) != len(meta_values)
            ):
                raise WBQPError(
                    f"SimLog.load: {p} is not a log written by SimLog.save: meta_keys and "
                    "meta_values must be two lists of equal length"
                )
            log.meta = dict(zip(meta_keys, meta_values, strict=True))
        return log


# ----------------------------------------------------------------------------- simulator
def _contact_list(contacts: Any) -> list[Contact]:
    """``contacts`` as a list of :class:`Contact` objects (any iterable of them)."""
    allowed = "a list of Contact objects (PlaneContact, SphereContact), possibly empty"
    if isinstance(contacts, Contact):
        raise InvalidTaskError(
            f"contacts must be {allowed}; got a single {type(contacts).__name__} "
            "(one contact: contacts=[contact])"
        )
    if contacts is None or isinstance(contacts, (str, bytes, Mapping)):
        raise InvalidTaskError(f"contacts must be {allowed}; got {contacts!r}")
    try:
        out = list(contacts)
    except TypeError:
        raise InvalidTaskError(
            f"contacts must be {allowed}; got {type(contacts).__name__}"
        ) from None
    for i, c in enumerate(out):
        if not isinstance(c, Contact):
            raise InvalidTaskError(f"contacts[{i}] must be a Contact object; got {c!r}")
    return out


def _event_list(events: Any) -> list[tuple[float, Callable[[], None]]]:
    """``events`` checked: ``(time, callback)`` pairs with a finite time and a callable."""
    allowed = "a list of (time, callback) pairs (time in s, callback() with no argument)"
    if events is None or isinstance(events, (str, bytes, Mapping)):
        raise InvalidTaskError(f"events must be {allowed}; got {events!r}")
    try:
        items = list(events)
    except TypeError:
        raise InvalidTaskError(f"events must be {allowed}; got {type(events).__name__}") from None
    out: list[tuple[float, Callable[[], None]]] = []
    for i, e in enumerate(items):
        if isinstance(e, (str, bytes)) or not isinstance(e, Sequence) or len(e) != 2:
            raise InvalidTaskError(f"events[{i}] must be a (time, callback) pair; got {e!r}")
        t_ev = number_param(e[0], f"events[{i}] time (s)")
        if not callable(e[1]):
            raise InvalidTaskError(
                f"events[{i}] callback must be callable (a function with no argument); got {e[1]!r}"
            )
        out.append((t_ev, e[1]))
    return out


class _Progress(ProgressLine):
    """A one-line progress bar on stderr (only for long runs on a terminal, or if forced)."""

    def __init__(self, total: float, enabled: bool) -> None:
        super().__init__(enabled)
        self.total = total

    def update(self, t: float, force: bool = False) -> None:
        wall = self.due(force)
        if wall is None:
            return
        frac = min(1.0, t / self.total) if self.total > 0 else 1.0
        self.draw(
            frac, f"{100 * frac:5.1f}%  t = {t:6.2f} / {self.total:.2f} s  ({wall:5.1f} s wall)"
        )

    def close(self) -> None:
        if self.enabled:
            self.update(self.total, force=True)
        self.end()


def _torque(tau: Any, nv: int, t: float) -> np.ndarray:
    """A controller's output as a float vector of ``nv`` torques."""
    try:
        arr = np.asarray(tau, dtype=float)
    except (TypeError, ValueError):
        arr = None
    if arr is None or arr.shape != (nv,):
        raise InvalidStackError(
            f"the controller's compute() returned {type(tau).__name__} "
            f"{'' if arr is None else f'of shape {arr.shape} '}at t = {t:.4f} s; "
            f"expected {nv} torques (shape ({nv},))"
        )
    return arr


class Simulator:
    """Closed-loop forward dynamics of a robot driven by a torque controller.

    Args:
        robot: the robot.
        controller: any object with ``compute(q, v, wrenches) -> tau_a``.
        dt: control and integration period (s), default 1 ms.
        integrator: ``"semi-implicit"`` (symplectic Euler) or ``"rk4"``.
        contacts: compliant contacts with the environment.
        log_frames: frames whose pose is logged (default: every task frame of the
            controller's stack, and every contact frame).
        substeps: integration steps per control period (the torque is held over them):
            stiff compliant contacts (a foot on the ground) need a shorter step than the
            controller's ``dt``.
        disturbance: ``disturbance(t, q, v) -> {frame: wrench}``: external loads
            (world-aligned ``[force; moment]`` at the frame's origin, N and N m) that act
            on the robot and are not measured (a push); ``None``: none.
        base_torques: what a floating-base robot does with a command on its six unactuated
            coordinates (no actuator drives the base: a real robot cannot apply them):
            ``"reject"`` (default) raises an :class:`InvalidStateError` when the controller
            commands more than round-off there (``|tau_base| > 1e-9 (1 + max |tau|)``);
            ``"project"`` sets them to zero and warns once.  Round-off is zeroed in both
            cases, so the simulated robot is always underactuated.
        physics: the physics backend: ``"pinocchio"`` (default: pinocchio's ABA with the
            compliant ``contacts``), ``"mujoco"`` (MuJoCo built from the robot's URDF, its
            floor from the horizontal ``contacts``, see :class:`wbqp.MujocoPhysics`;
            ``pip install 'wbqp[mujoco]'``), or a :class:`wbqp.Physics` object (your own
            simulator, or a configured :class:`wbqp.MujocoPhysics`).  MuJoCo reports the
            measured contact wrenches at the controller's contact and task frames.

    Attributes:
        physics: the backend (a :class:`wbqp.Physics`).

    Raises:
        ModelError: ``robot`` is not a :class:`wbqp.Robot`.
        InvalidStackError: ``controller`` has no ``compute`` method, or was built for a
            robot of another size.
        InvalidTaskError: a bad ``dt``, ``integrator``, ``contacts`` or ``log_frames``.
        InvalidOptionError: an unknown ``physics``, or ``"mujoco"`` without mujoco.
        UnknownFrameError: a contact or logged frame that the robot does not have.
    """

    def __init__(
        self,
        robot: Robot,
        controller: TorqueController,
        *,
        dt: float = 1e-3,
        integrator: Integrator = "semi-implicit",
        contacts: Iterable[Contact] = (),
        log_frames: Sequence[str] | None = None,
        substeps: int = 1,
        disturbance: Callable[[float, np.ndarray, np.ndarray], Any] | None = None,
        base_torques: str = "reject",
        physics: str | Physics = "pinocchio",
    ) -> None:
        if not isinstance(robot, Robot):
            raise ModelError(f"Simulator: robot must be a wbqp.Robot; got {type(robot).__name__}")
        if not callable(getattr(controller, "compute", None)):
            raise InvalidStackError(
                "Simulator: controller must have a compute(q, v, wrenches) method (a wbqp "
                f"controller such as CascadeQP or ClosedForm); got {type(controller).__name__}"
            )
        ctrl_robot = getattr(controller, "robot", None)
        if isinstance(ctrl_robot, Robot) and (ctrl_robot.nq, ctrl_robot.nv) != (robot.nq, robot.nv):
            raise InvalidStackError(
                f"Simulator: the controller was built for robot {ctrl_robot.name!r} "
                f"(nq={ctrl_robot.nq}, nv={ctrl_robot.nv}), but the simulated robot "
                f"{robot.name!r} has nq={robot.nq}, nv={robot.nv}"
            )
        dt = number_param(dt, "dt (s)", low=0.0, low_open=True)
        if not isinstance(integrator, str) or integrator not in ("semi-implicit", "rk4"):
            raise InvalidTaskError(
                f"integrator must be 'semi-implicit' or 'rk4'; got {integrator!r}"
            )
        self.substeps = int(number_param(substeps, "substeps", low=1, integer=True))
        if disturbance is not None and not callable(disturbance):
            raise InvalidTaskError(
                "disturbance must be a callable (t, q, v) -> {frame: wrench} or None; got "
                f"{type(disturbance).__name__}"
            )
        self.disturbance = disturbance
        if base_torques not in ("reject", "project"):
            raise InvalidTaskError(
                f"base_torques must be 'reject' or 'project'; got {base_torques!r}"
            )
        self.base_torques = base_torques
        self._base_warned = False
        self._t = 0.0
        contact_list = _contact_list(contacts)
        for c in contact_list:
            robot.frame_id(c.frame)
        stack = getattr(controller, "stack", None)
        if log_frames is None:
            tasks = getattr(stack, "tasks", None) or []
            frames = [f for t in tasks for f in getattr(t, "frames", ())]
            frames += [c.frame for c in contact_list]
        else:
            if isinstance(log_frames, (str, bytes)):
                raise InvalidTaskError(
                    f"log_frames must be a list of frame names; got the string {log_frames!r} "
                    f"(one frame: log_frames=[{log_frames!r}])"
                )
            try:
                frames = list(log_frames)
            except TypeError:
                raise InvalidTaskError(
                    f"log_frames must be a list of frame names (or None: the task and contact "
                    f"frames); got {type(log_frames).__name__}"
                ) from None
        for f in frames:
            robot.frame_id(f)
        self.robot = robot
        self.controller = controller
        self._gains_checked = False
        self.dt = dt
        self.integrator = integrator
        self.contacts = contact_list
        self.log_frames = list(dict.fromkeys(frames))
        self._state = ModelState(robot)
        self.physics = make_physics(
            physics,
            robot,
            contacts=contact_list,
            integrator=integrator,
            wrench_frames=_wrench_frames(controller),
        )

    def _underactuated(self, tau: np.ndarray, t: float) -> np.ndarray:
        """``tau`` with its floating base's coordinates zero (see ``base_torques``)."""
        nb = self.robot.n_base
        base = tau[:nb]
        if not base.any():
            return tau
        worst = float(np.abs(base).max())
        if worst > 1e-9 * (1.0 + float(np.abs(tau).max())):
            if self.base_torques == "reject":
                raise InvalidStateError(
                    f"the controller commanded {worst:.3g} N (N m) on the floating base's "
                    f"unactuated coordinates at t = {t:.4f} s (tau[:{nb}] = "
                    f"{np.array2string(base, precision=3)}); no actuator drives the base. "
                    "Return zeros there (wbqp's controllers do), or pass "
                    "Simulator(..., base_torques='project') to drop them"
                )
            if not self._base_warned:
                self._base_warned = True
                warnings.warn(
                    f"Simulator: the controller commands {worst:.3g} N (N m) on the floating "
                    f"base (t = {t:.4f} s); they are set to zero (base_torques='project', "
                    "warned once)",
                    WBQPWarning,
                    stacklevel=3,
                )
        tau = tau.copy()
        tau[:nb] = 0.0
        return tau

    def contact_wrenches(self, q: np.ndarray, v: np.ndarray) -> dict[str, np.ndarray]:
        """The measured contact wrenches at state ``(q, v)``, per frame (world-aligned
        ``[force; moment]`` at the frame's origin; see :meth:`wbqp.Physics.wrenches`)."""
        physics = self.physics
        if isinstance(physics, PinocchioPhysics):
            return physics.contact_wrenches(q, v)
        physics.reset(q, v)
        return physics.wrenches()

    def _disturbance(self, q: np.ndarray, v: np.ndarray) -> dict[str, np.ndarray]:
        out = self.disturbance(self._t, q, v) if self.disturbance is not None else None
        if not out:
            return {}
        if not isinstance(out, dict):
            raise InvalidStateError(
                f"disturbance must return a dict frame -> wrench; got {type(out).__name__}"
            )
        loads = {}
        for frame, f in out.items():
            self.robot.frame_id(frame)
            arr = vector_state(f, 6, f"disturbance at {frame!r}")
            loads[frame] = arr
        return loads

    def step(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One control period with the torque held (``substeps`` steps of the physics
        backend): returns the next ``(q, v)``.  On a floating base the base's coordinates of
        ``tau`` are checked as ``base_torques`` says (see the class docstring)."""
        if self.robot.n_base:
            tau = self._underactuated(tau, self._t)
        physics = self.physics
        loads = None if self.disturbance is None else self._disturbance
        physics.reset(q, v)
        if self.substeps == 1:
            physics.step(tau, self.dt, loads)
        else:
            h = self.dt / self.substeps
            for _ in range(self.substeps):
                physics.step(tau, h, loads)
        return physics.state()

    def run(
        self,
        duration: float,
        q0: Any = None,
        v0: Any = None,
        *,
        events: Sequence[tuple[float, Callable[[], None]]] = (),
        progress: bool | None = None,
        observer: Callable[[float, np.ndarray], None] | None = None,
        realtime: bool = False,
    ) -> SimLog:
        """Simulate for ``duration`` seconds from ``(q0, v0)`` (default: ``robot.q0``, rest).

        Args:
            events: ``(time, callback)`` pairs run once when the clock passes ``time``
                (e.g. a target change).
            progress: show a progress bar on stderr; default: for runs over 3 s on a terminal.
            observer: called as ``observer(t, q)`` every tick (keep it cheap, e.g.
                :meth:`wbqp.viewer.LivePlayer.push`).
            realtime: pace the loop so simulated time does not run ahead of wall time.

        Raises:
            InvalidTaskError: a bad ``duration``, ``events`` or ``observer``.
            InvalidStateError: a bad ``q0`` or ``v0``, or the simulated state stopped being
                finite.
            InvalidStackError: the controller returned a torque of the wrong size.
        """
        robot = self.robot
        duration = number_param(duration, "duration (s)", low=0.0)
        q = robot.q0.copy() if q0 is None else vector_state(q0, robot.nq, "q0")
        v = np.zeros(robot.nv) if v0 is None else vector_state(v0, robot.nv, "v0")
        pending = sorted(_event_list(events), key=lambda e: e[0])
        if observer is not None and not callable(observer):
            raise InvalidTaskError(
                f"observer must be None or callable as observer(t, q); got {observer!r}"
            )
        stack = getattr(self.controller, "stack", None)
        if isinstance(stack, Stack) and not self._gains_checked:
            # warn (once per simulator) about gains that cannot be stable at this period
            from .tasks.checks import check_gains

            check_gains(robot, stack, self.dt, q)
            self._gains_checked = True
        n = round(duration / self.dt) + 1
        if progress is None:
            progress = duration > 3.0 and sys.stderr.isatty()
        bar = _Progress(duration, bool(progress))
        t_arr = np.arange(n) * self.dt
        Q = np.zeros((n, robot.nq))
        V = np.zeros((n, robot.nv))
        TAU = np.zeros((n, robot.nv))
        pos = {f: np.zeros((n, 3)) for f in self.log_frames}
        rot = {f: np.zeros((n, 3, 3)) for f in self.log_frames}
        tasks = list(getattr(getattr(self.controller, "stack", None), "tasks", []))
        errs = {t.name: np.zeros((n, t.dim)) for t in tasks if hasattr(t, "error") and t.frames}
        wr = {f: np.zeros((n, 6)) for f in self.physics.wrench_frames}
        uses_ff = bool(getattr(self.controller, "uses_force_feedback", False))
        wall0 = time.perf_counter()
        for i in range(n):
            t = t_arr[i]
            if realtime:
                ahead = t - (time.perf_counter() - wall0)
                if ahead > 0.002:
                    time.sleep(ahead)
            while pending and pending[0][0] <= t + 1e-12:
                pending.pop(0)[1]()
            w = self.contact_wrenches(q, v)
            tau = self.controller.compute(q, v, w if (uses_ff and w) else None)
            if not (type(tau) is np.ndarray and tau.shape == (robot.nv,)):
                tau = _torque(tau, robot.nv, t)
            if robot.n_base:
                tau = self._underactuated(tau, float(t))
            Q[i], V[i], TAU[i] = q, v, tau
            if observer is not None:
                observer(t, q)
            for f, arr in w.items():
                if f not in wr:
                    wr[f] = np.zeros((n, 6))
                wr[f][i] = arr
            if self.log_frames or errs:
                # reuse the controller's model quantities when it computed them at this state
                shared = getattr(self.controller, "state", None)
                if (
                    isinstance(shared, ModelState)
                    and shared.robot is robot
                    and (np.array_equal(shared.q, q) and np.array_equal(shared.v, v))
                ):
                    state = shared
                else:
                    state = self._state
                    state.update(q, v)
                for f in self.log_frames:
                    pose = state.frame(f).pose
                    pos[f][i] = pose.translation
                    rot[f][i] = pose.rotation
                for task in tasks:
                    if task.name in errs:
                        errs[task.name][i] = task.error(state.frame(task.frames[0]).pose)
            if i + 1 < n:
                self._t = float(t)
                q, v = self.step(q, v, tau)
                if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
                    raise InvalidStateError(f"the simulation diverged at t = {t:.4f} s")
            bar.update(t)
        bar.close()
        meta = {
            "dt": self.dt,
            "integrator": self.integrator,
            "controller": type(self.controller).__name__,
            "physics": self.physics.name,
        }
        law = getattr(self.controller, "law", None)
        if law is not None:
            meta["law"] = law
        return SimLog(t_arr, Q, V, TAU, pos, rot, errs, wr, meta)


def _wrench_frames(controller: Any) -> list[str]:
    """Where a contact-sensing backend reports loads: the controller's contact frames, then
    its tasks' frames (a contact is reported at the first frame on its body)."""
    frames = [str(c.frame) for c in getattr(controller, "contacts", None) or []]
    tasks = getattr(getattr(controller, "stack", None), "tasks", None) or []
    frames += [str(f) for t in tasks for f in getattr(t, "frames", ())]
    return list(dict.fromkeys(frames))


__all__ = ["Contact", "PlaneContact", "SimLog", "Simulator", "SphereContact"]
