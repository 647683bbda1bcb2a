"""Forward-dynamics simulation with pinocchio (ABA), compliant contacts and a log.

The simulator holds each controller torque over one period ``dt`` (zero-order hold)
and integrates ``M qdd = tau_a - eta + sum_i J_i^T f_i`` (``f_i``: contact wrenches)
with semi-implicit Euler (default) or classical RK4.  Controllers with
``uses_force_feedback`` receive the contact wrenches of the current state as the
measured loads.
"""

from __future__ import annotations

import sys
import time
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, Protocol

import numpy as np
import pinocchio as pin

from .errors import InvalidStateError, InvalidTaskError
from .model_state import ModelState
from .robot import Robot
from .stack import Stack

Integrator = Literal["semi-implicit", "rk4"]


class TorqueController(Protocol):
    """Anything with ``compute(q, v, wrenches) -> tau_a``."""

    def compute(self, q: Any, v: Any, wrenches: Any = None) -> np.ndarray: ...


# ----------------------------------------------------------------------------- contacts
class Contact(ABC):
    """A compliant contact between a robot frame's origin and a fixed obstacle.

    The force is a unilateral spring-damper along the obstacle's normal, with a
    regularised Coulomb friction force in the tangent plane.

    Args:
        frame: the robot frame whose origin touches the obstacle.
        stiffness: normal stiffness (N/m).
        damping: normal damping (N s/m); the normal force never pulls.
        friction: Coulomb coefficient (0 for none).
        slip_speed: tangential speed (m/s) below which friction grows linearly.
    """

    def __init__(
        self,
        frame: str,
        *,
        stiffness: float = 2000.0,
        damping: float = 20.0,
        friction: float = 0.0,
        slip_speed: float = 1e-3,
    ) -> None:
        for name, value in (("stiffness", stiffness), ("damping", damping), ("friction", friction)):
            if not np.isfinite(value) or value < 0:
                raise InvalidTaskError(f"contact at {frame!r}: {name} must be >= 0; got {value}")
        if not (np.isfinite(slip_speed) and slip_speed > 0):
            raise InvalidTaskError(f"contact at {frame!r}: slip_speed must be > 0")
        self.frame = frame
        self.stiffness = float(stiffness)
        self.damping = float(damping)
        self.friction = float(friction)
        self.slip_speed = float(slip_speed)

    @abstractmethod
    def penetration(self, p: np.ndarray) -> tuple[float, np.ndarray]:
        """Penetration depth (m, > 0 in contact) and the outward unit normal at ``p``."""

    def wrench(self, p: np.ndarray, p_dot: np.ndarray) -> np.ndarray:
        """World-aligned ``[force; moment]`` at the frame origin (the moment is zero)."""
        depth, n = self.penetration(p)
        out = np.zeros(6)
        if depth <= 0.0:
            return out
        vn = float(n @ p_dot)
        fn = max(0.0, self.stiffness * depth - self.damping * vn)
        force = fn * n
        if self.friction > 0.0 and fn > 0.0:
            vt = p_dot - vn * n
            speed = float(np.linalg.norm(vt))
            if speed > 0.0:
                force -= self.friction * fn * min(1.0, speed / self.slip_speed) * vt / speed
        out[:3] = force
        return out


class PlaneContact(Contact):
    """A half-space obstacle: the plane through ``point`` with outward ``normal``."""

    def __init__(self, frame: str, point: Sequence[float], normal: Sequence[float], **kw: float):
        super().__init__(frame, **kw)
        n = np.asarray(normal, dtype=float)
        if n.shape != (3,) or not np.linalg.norm(n) > 0:
            raise InvalidTaskError("PlaneContact: normal must be a non-zero 3-vector")
        self.point = np.asarray(point, dtype=float).reshape(3)
        self.normal = n / np.linalg.norm(n)

    def penetration(self, p: np.ndarray) -> tuple[float, np.ndarray]:
        return float(-(p - self.point) @ self.normal), self.normal


class SphereContact(Contact):
    """A fixed spherical object (``center``, ``radius``) that the frame can press on."""

    def __init__(self, frame: str, center: Sequence[float], radius: float, **kw: float):
        super().__init__(frame, **kw)
        if not (np.isfinite(radius) and radius > 0):
            raise InvalidTaskError("SphereContact: radius must be > 0")
        self.center = np.asarray(center, dtype=float).reshape(3)
        self.radius = float(radius)

    def penetration(self, p: np.ndarray) -> tuple[float, np.ndarray]:
        d = p - self.center
        dist = float(np.linalg.norm(d))
        n = d / dist if dist > 0 else np.array([0.0, 0.0, 1.0])
        return self.radius - dist, n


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
        """Read a log written by :meth:`save`."""
        with np.load(Path(path), allow_pickle=False) as f:
            log = cls(t=f["t"], q=f["q"], v=f["v"], tau=f["tau"])
            for key in f.files:
                if "/" in key:
                    group, name = key.split("/", 1)
                    getattr(log, group)[name] = f[key]
            log.meta = dict(zip(f["meta_keys"].tolist(), f["meta_values"].tolist(), strict=True))
        return log


# ----------------------------------------------------------------------------- simulator
class _Progress:
    """A one-line progress bar on stderr (only for long runs on a terminal, or if forced)."""

    def __init__(self, total: float, enabled: bool) -> None:
        self.total = total
        self.enabled = enabled
        self._last = 0.0
        self._t0 = time.perf_counter()

    def update(self, t: float, force: bool = False) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if not force and now - self._last < 0.2:
            return
        self._last = now
        frac = min(1.0, t / self.total) if self.total > 0 else 1.0
        bar = "#" * int(30 * frac)
        sys.stderr.write(
            f"\r[{bar:<30}] {100 * frac:5.1f}%  t = {t:6.2f} / {self.total:.2f} s"
            f"  ({now - self._t0:5.1f} s wall)"
        )
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled:
            self.update(self.total, force=True)
            sys.stderr.write("\n")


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
    ) -> None:
        if not (np.isfinite(dt) and dt > 0):
            raise InvalidTaskError(f"dt must be a positive number of seconds; got {dt}")
        if integrator not in ("semi-implicit", "rk4"):
            raise InvalidTaskError(
                f"integrator must be 'semi-implicit' or 'rk4'; got {integrator!r}"
            )
        self.robot = robot
        self.controller = controller
        self._gains_checked = False
        self.dt = float(dt)
        self.integrator = integrator
        self.contacts = list(contacts)
        for c in self.contacts:
            robot.frame_id(c.frame)
        stack = getattr(controller, "stack", None)
        if log_frames is None:
            log_frames = [] if stack is None else [f for t in stack.tasks for f in t.frames]
            log_frames += [c.frame for c in self.contacts]
        self.log_frames = list(dict.fromkeys(log_frames))
        for f in self.log_frames:
            robot.frame_id(f)
        self._state = ModelState(robot)
        self._data = robot.model.createData()

    def contact_wrenches(self, q: np.ndarray, v: np.ndarray) -> dict[str, np.ndarray]:
        """Contact wrenches at state ``(q, v)``, summed per frame."""
        out: dict[str, np.ndarray] = {}
        if not self.contacts:
            return out
        model, data = self.robot.model, self._data
        pin.forwardKinematics(model, data, q, v)
        pin.updateFramePlacements(model, data)
        for c in self.contacts:
            fid = self.robot.frame_id(c.frame)
            p = data.oMf[fid].translation
            p_dot = pin.getFrameVelocity(model, data, fid, pin.LOCAL_WORLD_ALIGNED).linear
            w = c.wrench(p, p_dot)
            out[c.frame] = out[c.frame] + w if c.frame in out else w
        return out

    def _accel(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        model, data = self.robot.model, self._data
        tau_total = tau
        if self.contacts:
            w = self.contact_wrenches(q, v)
            if w:
                pin.computeJointJacobians(model, data, q)
                tau_total = tau.copy()
                for frame, f in w.items():
                    J = pin.getFrameJacobian(
                        model, data, self.robot.frame_id(frame), pin.LOCAL_WORLD_ALIGNED
                    )
                    tau_total += J.T @ f
        return pin.aba(model, data, q, v, tau_total)

    def step(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One period with the torque held: returns the next ``(q, v)``."""
        model, dt = self.robot.model, self.dt
        if self.integrator == "semi-implicit":
            v1 = v + dt * self._accel(q, v, tau)
            return pin.integrate(model, q, dt * v1), v1
        # classical RK4 on (q, v), configurations moved with pin.integrate
        k1v, k1a = v, self._accel(q, v, tau)
        q2 = pin.integrate(model, q, 0.5 * dt * k1v)
        k2v = v + 0.5 * dt * k1a
        k2a = self._accel(q2, k2v, tau)
        q3 = pin.integrate(model, q, 0.5 * dt * k2v)
        k3v = v + 0.5 * dt * k2a
        k3a = self._accel(q3, k3v, tau)
        q4 = pin.integrate(model, q, dt * k3v)
        k4v = v + dt * k3a
        k4a = self._accel(q4, k4v, tau)
        dq = dt / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v)
        return pin.integrate(model, q, dq), v + dt / 6.0 * (k1a + 2 * k2a + 2 * k3a + k4a)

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
            InvalidStateError: the simulated state stopped being finite.
        """
        robot = self.robot
        q = robot.q0.copy() if q0 is None else robot.check_state(q0, np.zeros(robot.nv))[0]
        v = np.zeros(robot.nv) if v0 is None else robot.check_state(robot.q0, v0)[1]
        stack = getattr(self.controller, "stack", None)
        if isinstance(stack, Stack) and not self._gains_checked:
            # warn (once per simulator) about gains that cannot be stable at this period
            from .tasks.checks import check_gains

            check_gains(robot, stack, self.dt, q)
            self._gains_checked = True
        if not (np.isfinite(duration) and duration >= 0):
            raise InvalidTaskError(f"duration must be >= 0 seconds; got {duration}")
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
        wr = {c.frame: np.zeros((n, 6)) for c in self.contacts}
        pending = sorted(events, key=lambda e: e[0])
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
            Q[i], V[i], TAU[i] = q, v, tau
            if observer is not None:
                observer(t, q)
            for f, arr in w.items():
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
                q, v = self.step(q, v, tau)
                if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
                    raise InvalidStateError(f"the simulation diverged at t = {t:.4f} s")
            bar.update(t)
        bar.close()
        meta = {
            "dt": self.dt,
            "integrator": self.integrator,
            "controller": type(self.controller).__name__,
        }
        law = getattr(self.controller, "law", None)
        if law is not None:
            meta["law"] = law
        return SimLog(t_arr, Q, V, TAU, pos, rot, errs, wr, meta)


__all__ = ["Contact", "PlaneContact", "SimLog", "Simulator", "SphereContact"]
