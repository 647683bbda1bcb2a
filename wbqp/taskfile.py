"""Task-stack files: a robot, priority levels of tasks, hard constraints and run settings in TOML.

Read with the standard library's ``tomllib``: the file is data only (no code runs, nothing is
imported or unpickled).  The format, by example (``tasks/regrasp.toml`` is the paper's
scenario)::

    name = "regrasp"

    [robot]
    name = "bifurcated"            # a shipped model, or: urdf = "my_arm.urdf" (relative path)
                                   # floating_base = true: a free-flyer root (URDF robots;
                                   # the shipped ones know theirs)

    [settings]
    dt = 0.001                     # control and integration period (s)
    duration = 10.0                # simulated time (s)
    solver = "proxqp"              # the cascade's QP backend
    integrator = "semi-implicit"   # or "rk4"
    substeps = 1                   # integration steps per control period

    [initial]                      # optional; default: the robot's q0, at rest
    q = [0.0, 0.4, ...]
    v = [0.0, ...]
    base_offset = [0, 0, -0.002]   # floating base: added to q's base position (m)

    [[contacts]]                   # rigid contacts of the cascade (force variables)
    type = "surface"               # or "point" (normal = [0, 0, 1])
    frame = "left_sole"            # name (default: the frame), mu, f_min, f_max, kd
    half_length = 0.11
    half_width = 0.06

    [[levels]]                     # level 1 (highest priority)
    name = "hold POR 1"
    [[levels.tasks]]
    type = "cartesian"             # or "joint", "com", "base_orientation", "contact_forces"
    frame = "por1"
    axes = "pose"                  # "pose", "position" or "orientation"
    K = [45, 45, 45, 10, 10, 10]   # scalar, vector (diagonal) or matrix (list of rows)
    B = [25, 25, 25, 5, 5, 5]
    inertia = "passive"            # or an SPD matrix / vector (desired inertia)
    W = "passive"                  # absent: identity; or an SPD matrix / vector
    target = { position = [0.9, 1.0, 0.0], rotation = [[1, 0, 0], [0, 1, 0], [0, 0, 1]] }
                                   # absent: hold the pose of the first tick; a 3-vector for
                                   # position tasks, a 3x3 matrix for orientation tasks

    [[constraints]]
    type = "torque"                # tau_max (absent: the URDF's efforts), tau_min
    [[constraints]]
    type = "joint_position"        # dt (absent: settings.dt), max_deceleration, margin
    [[constraints]]
    type = "joint_velocity"        # dt, v_max (absent: the URDF's limits)
    [[constraints]]
    type = "joint_acceleration"    # a_max

    [[events]]                     # timed target changes
    t = 0.5
    task = "por2:position"         # a task's name
    target = [0.9, 1.05, 0.0]
    ramp_ticks = 0                 # > 0: the target moves there over that many ticks

    [[sim.ground]]                 # the simulated world: compliant planes under frames
    frames = ["left_sole_front_left", ...]   # or frame = "..."
    point = [0, 0, 0]
    normal = [0, 0, 1]
    stiffness = 4e4                # N/m; damping (N s/m), friction, slip_speed (m/s)
    [[sim.push]]                   # an unmeasured force (world, N) on a frame
    frame = "right_hand"
    force = [0, -20, 0]
    t_start = 1.0                  # s; t_end (absent: to the end)

:func:`load_stack` returns a :class:`StackFile`; :func:`dump_stack` writes one back.  A file
that cannot be loaded raises :class:`wbqp.TaskFileError` naming the file, the key, the line
(found in the text when the parser does not give it) and what was expected; nothing is
half-loaded.
"""

from __future__ import annotations

import math
import os
import re
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from . import robots as shipped_robots
from ._params import number_param, vector_state
from .cascade import CascadeQP
from .closed_form import LAWS, ClosedForm
from .constraints import (
    Constraint,
    JointAccelerationLimits,
    JointPositionLimits,
    JointVelocityLimits,
    TorqueLimits,
)
from .contacts import PointContact, RigidContact, SurfaceContact
from .controllers import Controller
from .errors import InvalidStackError, ModelError, TaskFileError, WBQPError
from .robot import Robot
from .sim import Contact, PlaneContact, SimLog, Simulator
from .solvers import available_solvers
from .stack import Level, Stack
from .tasks import CartesianImpedance, JointImpedance, Task
from .tasks.checks import critical_damping
from .tasks.wholebody import BaseOrientation, CenterOfMass, ContactForces

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

#: Controllers a stack file can run: the cascade and every closed-form law.
CONTROLLERS: tuple[str, ...] = ("cascade", *LAWS)
TASK_TYPES = ("cartesian", "joint", "com", "base_orientation", "contact_forces")
CONSTRAINT_TYPES = ("torque", "joint_position", "joint_velocity", "joint_acceleration")
CONTACT_TYPES = ("surface", "point")
INTEGRATORS = ("semi-implicit", "rk4")
_TOP_KEYS = (
    "name",
    "robot",
    "settings",
    "initial",
    "contacts",
    "levels",
    "constraints",
    "events",
    "sim",
)


@dataclass
class TargetEvent:
    """At time ``t`` (s), set the target of the task named ``task`` (moved there over
    ``ramp_ticks`` control ticks when > 0)."""

    t: float
    task: str
    target: Any
    ramp_ticks: int = 0


@dataclass
class Push:
    """An unmeasured external force on ``frame``: ``force`` (N, world-aligned, at the frame's
    origin) while ``t_start <= t < t_end`` (s)."""

    frame: str
    force: Any
    t_start: float = 0.0
    t_end: float = math.inf


class _Pushes:
    """The simulator's ``disturbance`` callable for a list of pushes (summed per frame)."""

    def __init__(self, pushes: Sequence[Push]) -> None:
        self._items = [
            (
                p.frame,
                np.concatenate([np.asarray(p.force, dtype=float), np.zeros(3)]),
                p.t_start,
                p.t_end,
            )
            for p in pushes
        ]

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> dict[str, np.ndarray]:
        out: dict[str, np.ndarray] = {}
        for frame, wrench, t0, t1 in self._items:
            if t0 <= t < t1:
                out[frame] = out[frame] + wrench if frame in out else wrench.copy()
        return out


@dataclass
class StackFile:
    """Everything a task-stack file describes, built and checked.

    Attributes:
        name: the stack's name (the file's stem by default).
        path: the file it came from (``None`` for text).
        robot: the robot.
        stack: the priority levels (tasks bound to the robot).
        constraints: the hard constraints.
        solver: the cascade's QP backend.
        dt: control and integration period (s).
        duration: simulated time (s).
        integrator: ``"semi-implicit"`` or ``"rk4"``.
        q0, v0: the initial state.
        events: timed target changes.
        contacts: the cascade's rigid contacts (``[[contacts]]``).
        substeps: integration steps per control period.
        regularization: the cascade's ``regularization`` on binding ticks (``None``: none).
        ground: the simulated compliant contacts (``[[sim.ground]]``, one per frame).
        pushes: the simulated unmeasured pushes (``[[sim.push]]``).
        document: the parsed file (to rebuild fresh task objects: :meth:`fresh`).
    """

    name: str
    path: Path | None
    robot: Robot
    stack: Stack
    constraints: list[Constraint]
    solver: str
    dt: float
    duration: float
    integrator: str
    q0: np.ndarray
    v0: np.ndarray
    events: list[TargetEvent] = field(default_factory=list)
    contacts: list[RigidContact] = field(default_factory=list)
    substeps: int = 1
    ground: list[Contact] = field(default_factory=list)
    pushes: list[Push] = field(default_factory=list)
    document: dict[str, Any] = field(default_factory=dict)
    regularization: float | None = None

    def fresh(self) -> StackFile:
        """The same file built again: new task and contact objects (targets not latched)."""
        return _build(self.document, self.path, "")

    def controller(self, law: str = "cascade", *, solver: str | None = None) -> Controller:
        """A controller for this stack: ``"cascade"`` (with the constraints and the contacts;
        ``solver`` overrides the file's) or a closed-form law (the closed forms take no
        constraints and no contacts; they need two Cartesian levels and an optional posture
        level)."""
        if law not in CONTROLLERS:
            raise TaskFileError(
                f"unknown law {law!r}; choose one of {', '.join(CONTROLLERS)}", path=self.path
            )
        if law == "cascade":
            return CascadeQP(
                self.robot,
                self.stack,
                self.constraints,
                solver=self.solver if solver is None else solver,
                contacts=list(self.contacts),
                regularization=self.regularization,
            )
        if self.contacts:
            raise TaskFileError(
                f"law {law!r}: the closed-form laws take no contacts, and this file has "
                f"{len(self.contacts)} ([[contacts]]); use law 'cascade'",
                path=self.path,
            )
        return ClosedForm(self.robot, self.stack, law)  # type: ignore[arg-type]

    def task(self, name: str) -> Task:
        """The task of that name."""
        for t in self.stack.tasks:
            if t.name == name:
                return t
        names = ", ".join(repr(t.name) for t in self.stack.tasks)
        raise TaskFileError(f"no task named {name!r}; tasks: {names}", path=self.path)

    def run(
        self,
        law: str = "cascade",
        *,
        duration: float | None = None,
        progress: bool | None = None,
        observer: Callable[..., Any] | None = None,
        realtime: bool = False,
        log_frames: Sequence[str] | None = None,
    ) -> SimLog:
        """Simulate the file with a controller (fresh tasks each call, so runs are independent).

        Raises:
            TaskFileError: an unknown ``law``.
            InvalidTaskError: a bad ``duration`` or ``log_frames``.
            UnknownFrameError: a logged frame that the robot does not have.
        """
        if duration is not None:
            duration = number_param(duration, "duration (s)", low=0.0)
        sf = self.fresh()
        ctrl = sf.controller(law)
        frames = log_frames if log_frames is not None else sf.frames()
        events = [(e.t, _setter(sf.task(e.task), e.target, e.ramp_ticks)) for e in sf.events]
        log = Simulator(
            sf.robot,
            ctrl,
            dt=sf.dt,
            integrator=sf.integrator,  # type: ignore[arg-type]
            contacts=sf.ground,
            log_frames=frames,
            substeps=sf.substeps,
            disturbance=_Pushes(sf.pushes) if sf.pushes else None,
        ).run(
            sf.duration if duration is None else duration,
            q0=sf.q0,
            v0=sf.v0,
            events=events,
            progress=progress,
            observer=observer,
            realtime=realtime,
        )
        log.meta.update({"stack": sf.name, "law": law})
        return log

    def frames(self) -> list[str]:
        """The frames the tasks and the contacts act on (logged by :meth:`run`)."""
        out: list[str] = []
        for t in self.stack.tasks:
            for f in t.frames:
                if f not in out:
                    out.append(f)
        for c in self.contacts:
            if c.frame not in out:
                out.append(c.frame)
        return out

    def dump(self, path: str | Path | None = None) -> str:
        """This file's TOML text, written by :func:`dump_stack` (and to ``path`` when given):
        everything it holds, with the initial state written out explicitly."""
        q0 = None if np.array_equal(self.q0, self.robot.q0) else self.q0
        v0 = None if not np.any(self.v0) else self.v0
        return dump_stack(
            self.robot,
            self.stack,
            self.constraints,
            path=path,
            name=self.name,
            settings={
                "dt": self.dt,
                "duration": self.duration,
                "solver": self.solver,
                "integrator": self.integrator,
                "substeps": self.substeps,
                "regularization": self.regularization,
            },
            q0=q0,
            v0=v0,
            events=self.events,
            contacts=self.contacts,
            ground=self.ground,
            pushes=self.pushes,
        )


def _setter(task: Task, target: Any, ramp_ticks: int = 0) -> Callable[[], None]:
    def apply() -> None:
        task.set_target(target, ramp_ticks=ramp_ticks)  # type: ignore[attr-defined]

    return apply


# ------------------------------------------------------------------------------- loading
def load_stack(path: str | Path) -> StackFile:
    """Load a task-stack file (see the module docstring for the format).

    ``path`` is a file, or the name of a shipped stack (``"regrasp"``, see :func:`available`).

    Raises:
        TaskFileError: the file is missing, is not valid TOML, or describes something wrong
            (unknown task type, unknown frame, wrong gain size, non-SPD matrix, an empty
            level, a missing robot file, ...); the message names the file, the key and,
            when known, the line.
    """
    if not isinstance(path, (str, os.PathLike)):
        raise TaskFileError(
            "load_stack: path must be a file path (str or os.PathLike) or the name of a shipped "
            f"stack ({', '.join(available())}); got {path!r}"
        )
    p = _resolve(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise TaskFileError(
            f"{p}: cannot read the file ({exc.strerror or exc}); path must be a task-stack file "
            "or the name of a shipped stack",
            path=p,
        ) from None
    except UnicodeDecodeError:
        raise TaskFileError(
            f"{p}: not a text file (a task-stack file is TOML text)", path=p
        ) from None
    return loads_stack(text, p)


def loads_stack(text: str, path: str | Path | None = None) -> StackFile:
    """Load a task-stack document from a string (``path`` is where relative files are).

    Raises:
        TaskFileError: ``text`` is not a string, ``path`` is not a path, or the document is
            not valid (see :func:`load_stack`).
    """
    if not isinstance(text, str):
        hint = (
            " (decode bytes first: data.decode())" if isinstance(text, (bytes, bytearray)) else ""
        )
        raise TaskFileError(
            f"loads_stack: text must be a str holding the TOML document; got "
            f"{type(text).__name__}{hint} (for a file: load_stack(path))"
        )
    if path is not None and not isinstance(path, (str, os.PathLike)):
        raise TaskFileError(
            f"loads_stack: path must be None or a file path (str or os.PathLike); got {path!r}"
        )
    p = None if path is None else Path(path)
    where = str(p) if p is not None else "<text>"
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        m = re.search(r"line (\d+)", str(exc))
        raise TaskFileError(
            f"{where}: not valid TOML: {exc}", path=p, line=int(m.group(1)) if m else None
        ) from None
    return _build(doc, p, text)


def available() -> list[str]:
    """Names of the shipped task-stack files (``tasks/*.toml``)."""
    return sorted(f.stem for root in _task_roots() for f in root.glob("*.toml"))


def _task_roots() -> list[Path]:
    here = Path(__file__).resolve().parent
    return [p for p in (here / "_tasks", here.parent / "tasks") if p.is_dir()]


def _resolve(path: str | Path) -> Path:
    p = Path(path)
    if p.is_file() or p.suffix or len(p.parts) > 1:
        return p
    for root in _task_roots():
        if (root / f"{p}.toml").is_file():
            return root / f"{p}.toml"
    return p


class _Ctx:
    """Where we are in the file, for messages: the path, the text, and the key path."""

    def __init__(self, path: Path | None, text: str) -> None:
        self.path = path
        self.text = text

    def fail(self, key: str, message: str) -> TaskFileError:
        line = _locate(self.text, key) if self.text else None
        parent = key
        while line is None and self.text and "." in parent:
            # a missing key: the line of the table it belongs in
            parent = parent.rsplit(".", 1)[0]
            line = _locate(self.text, parent)
        where = str(self.path) if self.path is not None else "<text>"
        at = f", line {line}" if line else ""
        return TaskFileError(
            f"{where}{at}: {key}: {message}" if key else f"{where}: {message}",
            path=self.path,
            key=key,
            line=line,
        )


def _locate(text: str, key: str) -> int | None:
    """The line of a key path such as ``levels[1].tasks[0].K`` (1-based indices in messages
    are 1-based here too), found by walking the array-of-tables headers in the text."""
    parts = re.findall(r"([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d+)\])?", key)
    lines = text.splitlines()
    start = 0
    header = ""
    for i, (name, idx) in enumerate(parts):
        header = f"{header}.{name}" if header else name
        last = i == len(parts) - 1
        if idx:
            pat = re.compile(rf"^\s*\[\[\s*{re.escape(header)}\s*\]\]")
            count = 0
            for n in range(start, len(lines)):
                if pat.match(lines[n]):
                    count += 1
                    if count == int(idx):
                        start = n
                        break
            else:
                return None
            if last:
                return start + 1
        elif last:
            pat = re.compile(rf"^\s*{re.escape(name)}\s*=")
            for n in range(start, len(lines)):
                if pat.match(lines[n]):
                    return n + 1
                if n > start and lines[n].lstrip().startswith("[") and i > 0:
                    break
            return None
        else:
            pat = re.compile(rf"^\s*\[\s*{re.escape(header)}\s*\]")
            for n in range(start, len(lines)):
                if pat.match(lines[n]):
                    start = n
                    break
    return None


def _table(ctx: _Ctx, value: Any, key: str, allowed: Sequence[str]) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise ctx.fail(key, f"expected a table; got {type(value).__name__}")
    unknown = [k for k in value if k not in allowed]
    if unknown:
        raise ctx.fail(
            f"{key}.{unknown[0]}" if key else unknown[0],
            f"unknown key; allowed here: {', '.join(allowed)}",
        )
    return value


def _number(ctx: _Ctx, value: Any, key: str, *, positive: bool = False, zero: bool = True) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ctx.fail(key, f"expected a finite number; got {value!r}")
    if positive and (value < 0 or (value == 0 and not zero)):
        raise ctx.fail(key, f"expected a {'positive' if not zero else 'non-negative'} number")
    return float(value)


def _array(ctx: _Ctx, value: Any, key: str) -> Any:
    """A number, a list of numbers or a list of rows (checked numeric; sizes are the task's)."""
    if isinstance(value, bool):
        raise ctx.fail(key, f"expected a number, a list or a matrix (list of rows); got {value!r}")
    if isinstance(value, (int, float)):
        return float(value)
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ctx.fail(
            key, f"expected a number, a list of numbers or a list of rows; got {value!r}"
        ) from None
    if arr.dtype == object or arr.ndim > 2:
        raise ctx.fail(key, "expected a number, a list of numbers or a list of equal rows")
    return arr


def _build(doc: dict[str, Any], path: Path | None, text: str) -> StackFile:
    ctx = _Ctx(path, text)
    _table(ctx, doc, "", _TOP_KEYS)
    name = doc.get("name", path.stem if path is not None else "stack")
    if not isinstance(name, str):
        raise ctx.fail("name", "expected a string")
    robot = _robot(ctx, doc.get("robot"), path)
    settings = _table(ctx, doc.get("settings", {}), "settings", _SETTINGS)
    dt = _number(ctx, settings.get("dt", 1e-3), "settings.dt", positive=True, zero=False)
    duration = _number(ctx, settings.get("duration", 10.0), "settings.duration", positive=True)
    solver = settings.get("solver", "proxqp")
    if not isinstance(solver, str):
        raise ctx.fail("settings.solver", "expected a solver name (a string)")
    known = available_solvers()
    if solver not in known:
        raise ctx.fail(
            "settings.solver", f"unknown solver {solver!r}; installed: {', '.join(known)}"
        )
    integrator = settings.get("integrator", "semi-implicit")
    if integrator not in INTEGRATORS:
        raise ctx.fail("settings.integrator", f"expected one of {', '.join(INTEGRATORS)}")
    substeps = _integer(ctx, settings.get("substeps", 1), "settings.substeps", low=1)
    regularization = None
    if "regularization" in settings:
        regularization = _number(
            ctx, settings["regularization"], "settings.regularization", positive=True, zero=False
        )
        if regularization > 1.0:
            raise ctx.fail("settings.regularization", "expected a number in (0, 1]")
    initial = _table(ctx, doc.get("initial", {}), "initial", ("q", "v", "base_offset"))
    q0 = robot.q0.copy()
    v0 = np.zeros(robot.nv)
    for key, size, dst in (("q", robot.nq, q0), ("v", robot.nv, v0)):
        if key in initial:
            arr = _array(ctx, initial[key], f"initial.{key}")
            if np.shape(arr) != (size,) or not np.all(np.isfinite(arr)):
                raise ctx.fail(f"initial.{key}", f"expected {size} finite numbers")
            dst[:] = arr
    if "q" in initial:
        _check_quaternion(ctx, robot, q0, "initial.q")
    if "base_offset" in initial:
        if not robot.floating_base:
            raise ctx.fail(
                "initial.base_offset",
                "the robot has a fixed base; base_offset moves a floating base (give "
                "initial.q instead)",
            )
        q0[:3] += _vec3(ctx, initial["base_offset"], "initial.base_offset")
    contacts = _contacts(ctx, doc.get("contacts", []), robot)
    by_name = {c.name: c for c in contacts}
    levels_doc = doc.get("levels")
    if not isinstance(levels_doc, list) or not levels_doc:
        raise ctx.fail("levels", "expected at least one [[levels]] table (the priority levels)")
    levels: list[Level] = []
    for i, lvl in enumerate(levels_doc, start=1):
        key = f"levels[{i}]"
        lvl = _table(ctx, lvl, key, ("name", "tasks"))
        tasks_doc = lvl.get("tasks")
        if not isinstance(tasks_doc, list) or not tasks_doc:
            raise ctx.fail(key, "a level with no task: add a [[levels.tasks]] table under it")
        tasks = [
            _task(ctx, t, f"{key}.tasks[{j}]", robot, by_name) for j, t in enumerate(tasks_doc, 1)
        ]
        lname = lvl.get("name")
        if lname is not None and not isinstance(lname, str):
            raise ctx.fail(f"{key}.name", "expected a string")
        levels.append(_wrap(ctx, key, partial(Level, tasks, lname)))
    stack = _wrap(ctx, "levels", lambda: Stack(*levels))
    names = [t.name for t in stack.tasks]
    dup = next((n for n in names if names.count(n) > 1), None)
    if dup is not None:
        raise ctx.fail("levels", f"two tasks are named {dup!r}: give them distinct names")
    constraints = [
        _constraint(ctx, c, f"constraints[{i}]", robot, dt)
        for i, c in enumerate(_list(ctx, doc.get("constraints", []), "constraints"), 1)
    ]
    events: list[TargetEvent] = []
    for i, e in enumerate(_list(ctx, doc.get("events", []), "events"), 1):
        key = f"events[{i}]"
        e = _table(ctx, e, key, ("t", "task", "target", "ramp_ticks"))
        for req in ("t", "task", "target"):
            if req not in e:
                raise ctx.fail(f"{key}.{req}", "missing (an event needs t, task and target)")
        t_ev = _number(ctx, e["t"], f"{key}.t", positive=True)
        task = next((t for t in stack.tasks if t.name == e["task"]), None)
        if task is None:
            raise ctx.fail(
                f"{key}.task", f"no task named {e['task']!r}; tasks: {', '.join(map(repr, names))}"
            )
        if isinstance(task, ContactForces):
            raise ctx.fail(
                f"{key}.task",
                f"{task.name!r} is a contact_forces task: its target is set in the task "
                "table, events change the targets of cartesian, joint, com and "
                "base_orientation tasks",
            )
        target = _target(ctx, e["target"], f"{key}.target", task)
        _wrap(ctx, f"{key}.target", partial(_check_target, task, target))
        ramp = _integer(ctx, e.get("ramp_ticks", 0), f"{key}.ramp_ticks", low=0)
        events.append(TargetEvent(t_ev, task.name, target, ramp))
    ground, pushes = _sim(ctx, doc.get("sim", {}), robot)
    return StackFile(
        name=name,
        path=path,
        robot=robot,
        stack=stack,
        constraints=constraints,
        solver=solver,
        dt=dt,
        duration=duration,
        integrator=integrator,
        q0=q0,
        v0=v0,
        events=sorted(events, key=lambda ev: ev.t),
        contacts=contacts,
        substeps=substeps,
        ground=ground,
        pushes=pushes,
        document=doc,
        regularization=regularization,
    )


def _list(ctx: _Ctx, value: Any, key: str) -> list[Any]:
    if not isinstance(value, list):
        raise ctx.fail(key, f"expected an array of tables ([[{key}]]); got {type(value).__name__}")
    return value


def _wrap(ctx: _Ctx, key: str, make: Callable[[], Any]) -> Any:
    """Run a constructor; its WBQPError becomes a TaskFileError at ``key``."""
    try:
        return make()
    except TaskFileError:
        raise
    except WBQPError as exc:
        raise ctx.fail(key, str(exc)) from None


def _integer(ctx: _Ctx, value: Any, key: str, *, low: int) -> int:
    """A TOML integer >= ``low``."""
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise ctx.fail(key, f"expected an integer >= {low}; got {value!r}")
    return int(value)


def _vec3(ctx: _Ctx, value: Any, key: str, *, nonzero: bool = False) -> np.ndarray:
    """Three finite numbers (a point, a direction, a force)."""
    arr = _array(ctx, value, key)
    if np.shape(arr) != (3,) or not np.all(np.isfinite(arr)):
        raise ctx.fail(key, f"expected 3 finite numbers [x, y, z]; got {value!r}")
    if nonzero and not np.any(arr):
        raise ctx.fail(key, "expected a non-zero direction [x, y, z]; got [0, 0, 0]")
    return np.asarray(arr, dtype=float)


def _frame(ctx: _Ctx, value: Any, key: str, robot: Robot) -> str:
    """A frame name of the robot (the message lists the frames it has)."""
    if not isinstance(value, str):
        raise ctx.fail(key, f"expected a frame name (a string); got {value!r}")
    _wrap(ctx, key, partial(robot.frame_id, value))
    return value


def _check_quaternion(ctx: _Ctx, robot: Robot, q: np.ndarray, key: str) -> None:
    if robot.floating_base:
        norm = float(np.linalg.norm(q[3:7]))
        if abs(norm - 1.0) > 1e-6:
            raise ctx.fail(
                key,
                "entries 4-7 are the floating base's quaternion (qx, qy, qz, qw) and must have "
                f"unit norm; got norm {norm:.6g}",
            )


def _robot(ctx: _Ctx, value: Any, path: Path | None) -> Robot:
    if value is None:
        raise ctx.fail("robot", "missing: add a [robot] table with name = ... or urdf = ...")
    r = _table(ctx, value, "robot", ("name", "urdf", "floating_base", "q0"))
    if ("name" in r) == ("urdf" in r):
        raise ctx.fail(
            "robot",
            f"give exactly one of name (a shipped model: {', '.join(shipped_robots.available())}) "
            "or urdf (a path relative to the file)",
        )
    floating = r.get("floating_base")
    if floating is not None and not isinstance(floating, bool):
        raise ctx.fail(
            "robot.floating_base",
            f"expected true (a free-flyer root joint) or false (a fixed base); got {floating!r}",
        )
    if "name" in r:
        robot = _wrap(ctx, "robot.name", lambda: shipped_robots.load(str(r["name"])))
        if floating is not None and floating != robot.floating_base:
            raise ctx.fail(
                "robot.floating_base",
                f"the shipped robot {robot.name!r} has floating_base = "
                f"{str(robot.floating_base).lower()} (its robot.toml); leave the key out",
            )
    else:
        if not isinstance(r["urdf"], str):
            raise ctx.fail("robot.urdf", "expected a path (a string)")
        base = path.parent if path is not None else Path.cwd()
        urdf = (base / r["urdf"]).resolve()
        if not urdf.is_file():
            raise ctx.fail("robot.urdf", f"no such file: {urdf}")
        robot = _wrap(
            ctx, "robot.urdf", lambda: Robot.from_urdf(urdf, floating_base=bool(floating))
        )
    if "q0" in r:
        q0 = _array(ctx, r["q0"], "robot.q0")
        if np.shape(q0) != (robot.nq,):
            raise ctx.fail("robot.q0", f"expected {robot.nq} numbers")
        q0 = _wrap(ctx, "robot.q0", lambda: robot.check_state(q0, np.zeros(robot.nv))[0])
        _check_quaternion(ctx, robot, q0, "robot.q0")
        robot.q0 = q0
    return robot


_CONTACT_KEYS = {
    "surface": ("type", "name", "frame", "half_length", "half_width", "mu", "f_min", "f_max", "kd"),
    "point": ("type", "name", "frame", "normal", "mu", "f_min", "f_max", "kd"),
}


def _contacts(ctx: _Ctx, value: Any, robot: Robot) -> list[RigidContact]:
    """The ``[[contacts]]`` tables: rigid contacts of the cascade, with distinct names."""
    out: list[RigidContact] = []
    for i, c in enumerate(_list(ctx, value, "contacts"), 1):
        key = f"contacts[{i}]"
        if not isinstance(c, dict):
            raise ctx.fail(key, "expected a table ([[contacts]])")
        kind = c.get("type")
        if kind not in CONTACT_TYPES:
            raise ctx.fail(
                f"{key}.type",
                f"unknown contact type {kind!r}; known: {', '.join(CONTACT_TYPES)}",
            )
        _table(ctx, c, key, _CONTACT_KEYS[kind])
        required = ("frame", "half_length", "half_width") if kind == "surface" else ("frame",)
        for req in required:
            if req not in c:
                raise ctx.fail(
                    f"{key}.{req}", f"missing (a {kind} contact needs {', '.join(required)})"
                )
        frame = _frame(ctx, c["frame"], f"{key}.frame", robot)
        kw: dict[str, Any] = {}
        if "name" in c:
            if not isinstance(c["name"], str) or not c["name"]:
                raise ctx.fail(f"{key}.name", f"expected a non-empty string; got {c['name']!r}")
            kw["name"] = c["name"]
        if "mu" in c:
            kw["mu"] = _number(ctx, c["mu"], f"{key}.mu", positive=True, zero=False)
        if "f_min" in c:
            kw["f_min"] = _number(ctx, c["f_min"], f"{key}.f_min", positive=True)
        if "f_max" in c:
            kw["f_max"] = _number(ctx, c["f_max"], f"{key}.f_max", positive=True, zero=False)
            if kw["f_max"] <= kw.get("f_min", 0.0):
                raise ctx.fail(
                    f"{key}.f_max", f"expected f_max > f_min ({kw.get('f_min', 0.0):g} N)"
                )
        if "kd" in c:
            kw["kd"] = _number(ctx, c["kd"], f"{key}.kd", positive=True)
        contact: RigidContact
        if kind == "surface":
            hl = _number(ctx, c["half_length"], f"{key}.half_length", positive=True, zero=False)
            hw = _number(ctx, c["half_width"], f"{key}.half_width", positive=True, zero=False)
            contact = _wrap(ctx, key, partial(SurfaceContact, frame, hl, hw, **kw))
        else:
            if "normal" in c:
                kw["normal"] = _vec3(ctx, c["normal"], f"{key}.normal", nonzero=True)
            contact = _wrap(ctx, key, partial(PointContact, frame, **kw))
        if any(o.name == contact.name for o in out):
            where = f"{key}.name" if "name" in c else f"{key}.frame"
            raise ctx.fail(
                where,
                f"two contacts are named {contact.name!r} (a contact's name defaults to its "
                "frame): give them distinct names",
            )
        out.append(contact)
    return out


_GROUND_KEYS = (
    "frame",
    "frames",
    "point",
    "normal",
    "stiffness",
    "damping",
    "friction",
    "slip_speed",
)


def _sim(ctx: _Ctx, value: Any, robot: Robot) -> tuple[list[Contact], list[Push]]:
    """The ``[sim]`` table: ``[[sim.ground]]`` (compliant planes) and ``[[sim.push]]``."""
    sim = _table(ctx, value, "sim", ("ground", "push"))
    ground: list[Contact] = []
    for i, g in enumerate(_list(ctx, sim.get("ground", []), "sim.ground"), 1):
        key = f"sim.ground[{i}]"
        g = _table(ctx, g, key, _GROUND_KEYS)
        if ("frame" in g) == ("frames" in g):
            raise ctx.fail(
                key, "give exactly one of frame (a frame name) or frames (a list of frame names)"
            )
        if "frame" in g:
            fkey, frames = f"{key}.frame", [g["frame"]]
        else:
            fkey, frames = f"{key}.frames", g["frames"]
            if not isinstance(frames, list) or not frames:
                raise ctx.fail(fkey, f"expected a non-empty list of frame names; got {frames!r}")
        frames = [_frame(ctx, f, fkey, robot) for f in frames]
        point = _vec3(ctx, g.get("point", [0.0, 0.0, 0.0]), f"{key}.point")
        normal = _vec3(ctx, g.get("normal", [0.0, 0.0, 1.0]), f"{key}.normal", nonzero=True)
        kw = {
            k: _number(ctx, g[k], f"{key}.{k}", positive=True, zero=k != "slip_speed")
            for k in ("stiffness", "damping", "friction", "slip_speed")
            if k in g
        }
        ground += [
            _wrap(ctx, key, partial(PlaneContact, f, point.tolist(), normal.tolist(), **kw))
            for f in frames
        ]
    pushes: list[Push] = []
    for i, p in enumerate(_list(ctx, sim.get("push", []), "sim.push"), 1):
        key = f"sim.push[{i}]"
        p = _table(ctx, p, key, ("frame", "force", "t_start", "t_end"))
        for req in ("frame", "force"):
            if req not in p:
                raise ctx.fail(f"{key}.{req}", "missing (a push needs frame and force)")
        frame = _frame(ctx, p["frame"], f"{key}.frame", robot)
        force = _vec3(ctx, p["force"], f"{key}.force")
        t0 = _number(ctx, p.get("t_start", 0.0), f"{key}.t_start", positive=True)
        t1 = math.inf
        if "t_end" in p:
            t1 = _number(ctx, p["t_end"], f"{key}.t_end", positive=True)
            if t1 <= t0:
                raise ctx.fail(
                    f"{key}.t_end",
                    f"expected t_end > t_start ({t0:g} s); got {t1:g} s (the push acts while "
                    "t_start <= t < t_end)",
                )
        pushes.append(Push(frame, force, t0, t1))
    return ground, pushes


_CART_KEYS = ("type", "name", "frame", "axes", "K", "B", "zeta", "inertia", "W", "target")
_JOINT_KEYS = ("type", "name", "K", "B", "zeta", "inertia", "W", "target")
_COM_KEYS = ("type", "name", "K", "B", "zeta", "inertia", "W", "target")
_BASE_KEYS = ("type", "name", "frame", "K", "B", "zeta", "inertia", "W", "target")
_FORCE_KEYS = ("type", "name", "contacts", "W", "target")


def _impedance_args(ctx: _Ctx, t: dict[str, Any], key: str, kind: str) -> dict[str, Any]:
    """K and B (required; or ``zeta`` for B), inertia, W and name of a Cartesian-type task
    table."""
    needs = "frame, K and B (or zeta)" if kind == "cartesian" else "K and B (or zeta)"
    _check_zeta(ctx, t, key)
    for req in ("K", "B"):
        if req not in t and not (req == "B" and "zeta" in t):
            raise ctx.fail(f"{key}.{req}", f"missing (a {kind} task needs {needs})")
    kwargs: dict[str, Any] = {k: _array(ctx, t[k], f"{key}.{k}") for k in ("K", "B") if k in t}
    if "zeta" in t:
        kwargs["B"] = 0.0  # (set from zeta once the task exists)
    for k in ("inertia", "W"):
        if k in t:
            kwargs[k] = t[k] if isinstance(t[k], str) else _array(ctx, t[k], f"{key}.{k}")
    if "name" in t:
        kwargs["name"] = str(t["name"])
    return kwargs


def _task(
    ctx: _Ctx, value: Any, key: str, robot: Robot, contacts: Mapping[str, RigidContact]
) -> Task:
    if not isinstance(value, dict):
        raise ctx.fail(key, "expected a table ([[levels.tasks]])")
    kind = value.get("type")
    if kind not in TASK_TYPES:
        raise ctx.fail(f"{key}.type", f"unknown task type {kind!r}; known: {', '.join(TASK_TYPES)}")
    if kind in ("cartesian", "com", "base_orientation"):
        allowed = {"cartesian": _CART_KEYS, "com": _COM_KEYS, "base_orientation": _BASE_KEYS}
        t = _table(ctx, value, key, allowed[kind])
        if kind == "cartesian" and "frame" not in t:
            raise ctx.fail(f"{key}.frame", "missing (a cartesian task needs frame, K and B)")
        kwargs = _impedance_args(ctx, t, key, kind)
        frame = _frame(ctx, t["frame"], f"{key}.frame", robot) if "frame" in t else None
        task: CartesianImpedance
        if kind == "cartesian":
            kwargs["axes"] = t.get("axes", "pose")
            task = _wrap(
                ctx,
                key,
                lambda: CartesianImpedance(str(frame), kwargs.pop("K"), kwargs.pop("B"), **kwargs),
            )
        elif kind == "com":
            task = _wrap(ctx, key, lambda: CenterOfMass(kwargs.pop("K"), kwargs.pop("B"), **kwargs))
        else:
            task = _wrap(
                ctx,
                key,
                lambda: BaseOrientation(kwargs.pop("K"), kwargs.pop("B"), frame=frame, **kwargs),
            )
            _wrap(ctx, key, lambda: task.bind(robot))  # the root body, or a fixed base: refused
        _apply_zeta(ctx, t, key, task, robot)
        if "target" in t:
            target = _target(ctx, t["target"], f"{key}.target", task)
            _wrap(ctx, f"{key}.target", lambda: task.set_target(target))
        return task
    if kind == "contact_forces":
        t = _table(ctx, value, key, _FORCE_KEYS)
        return _contact_forces(ctx, t, key, contacts)
    t = _table(ctx, value, key, _JOINT_KEYS)
    _check_zeta(ctx, t, key)
    jkw: dict[str, Any] = {}
    for k in ("K", "B"):
        if k in t:
            jkw[k] = _array(ctx, t[k], f"{key}.{k}")
    if "inertia" in t:
        jkw["inertia"] = (
            t["inertia"]
            if isinstance(t["inertia"], str)
            else _array(ctx, t["inertia"], f"{key}.inertia")
        )
    if "W" in t:
        jkw["W"] = _array(ctx, t["W"], f"{key}.W")
    if "name" in t:
        jkw["name"] = str(t["name"])
    jt = _wrap(ctx, key, lambda: JointImpedance(**jkw))
    _wrap(ctx, key, lambda: jt.bind(robot))  # sizes are the robot's: check them now
    _apply_zeta(ctx, t, key, jt, robot)
    if "target" in t:
        target = _target(ctx, t["target"], f"{key}.target", jt)
        _wrap(ctx, f"{key}.target", lambda: jt.set_target(target))
    return jt


def _check_zeta(ctx: _Ctx, t: dict[str, Any], key: str) -> None:
    """``zeta`` (a damping ratio, > 0) replaces ``B``; both at once are refused."""
    if "zeta" not in t:
        return
    if "B" in t:
        raise ctx.fail(f"{key}.zeta", "give B or zeta (a damping ratio), not both")
    _number(ctx, t["zeta"], f"{key}.zeta", positive=True, zero=False)


def _apply_zeta(ctx: _Ctx, t: dict[str, Any], key: str, task: Any, robot: Robot) -> None:
    """``B`` from ``zeta``: :func:`wbqp.critical_damping` at the robot's ``q0``."""
    if "zeta" in t:
        zeta = float(t["zeta"])
        task.B = _wrap(ctx, f"{key}.zeta", lambda: critical_damping(robot, task, zeta=zeta))


def _contact_forces(
    ctx: _Ctx, t: dict[str, Any], key: str, contacts: Mapping[str, RigidContact]
) -> ContactForces:
    """A ``contact_forces`` task: the forces of the named ``[[contacts]]``."""
    known = ", ".join(map(repr, contacts)) or "none (add [[contacts]] tables)"
    if "contacts" not in t:
        raise ctx.fail(
            f"{key}.contacts", f"missing (the names of the contacts it regularises; known: {known})"
        )
    names = t["contacts"]
    if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
        raise ctx.fail(
            f"{key}.contacts", f"expected a non-empty list of contact names; got {names!r}"
        )
    for n in names:
        if n not in contacts:
            raise ctx.fail(f"{key}.contacts", f"no contact named {n!r}; contacts: {known}")
    dup = next((n for n in names if names.count(n) > 1), None)
    if dup is not None:
        raise ctx.fail(f"{key}.contacts", f"contact {dup!r} is named twice")
    kw: dict[str, Any] = {}
    if "W" in t:
        kw["W"] = _array(ctx, t["W"], f"{key}.W")
    if "target" in t:
        kw["target"] = _array(ctx, t["target"], f"{key}.target")
    if "name" in t:
        if not isinstance(t["name"], str) or not t["name"]:
            raise ctx.fail(f"{key}.name", f"expected a non-empty string; got {t['name']!r}")
        kw["name"] = t["name"]
    return _wrap(ctx, key, lambda: ContactForces([contacts[n] for n in names], **kw))


def _target(ctx: _Ctx, value: Any, key: str, task: Task) -> Any:
    """A target in file form: a table {position, rotation}, a vector or a matrix."""
    if isinstance(value, dict):
        _table(ctx, value, key, ("position", "rotation"))
        if not isinstance(task, CartesianImpedance):
            raise ctx.fail(key, "a {position, rotation} target needs a cartesian task")
        p = value.get("position")
        R = value.get("rotation")
        cur = task.target
        pos = (
            _array(ctx, p, f"{key}.position")
            if p is not None
            else (cur.translation if cur is not None else np.zeros(3))
        )
        rot = (
            _array(ctx, R, f"{key}.rotation")
            if R is not None
            else (cur.rotation if cur is not None else np.eye(3))
        )
        if np.shape(pos) != (3,) or np.shape(rot) != (3, 3):
            raise ctx.fail(key, "expected position = [x, y, z] and rotation = a 3x3 matrix")
        H = np.eye(4)
        H[:3, :3], H[:3, 3] = rot, pos
        return H
    return _array(ctx, value, key)


def _check_target(task: Task, target: Any) -> None:
    """Check a target on a copy of the task (events are applied later; the task itself is
    not changed)."""
    task.replace().set_target(target)  # type: ignore[attr-defined]


def _constraint(ctx: _Ctx, value: Any, key: str, robot: Robot, dt: float) -> Constraint:
    if not isinstance(value, dict):
        raise ctx.fail(key, "expected a table ([[constraints]])")
    kind = value.get("type")
    allowed = {
        "torque": ("type", "tau_max", "tau_min"),
        "joint_position": ("type", "dt", "max_deceleration", "margin"),
        "joint_velocity": ("type", "dt", "v_max"),
        "joint_acceleration": ("type", "a_max"),
    }
    if kind not in allowed:
        raise ctx.fail(
            f"{key}.type", f"unknown constraint type {kind!r}; known: {', '.join(CONSTRAINT_TYPES)}"
        )
    c = _table(ctx, value, key, allowed[kind])
    arg = {k: (_array(ctx, v, f"{key}.{k}") if k != "type" else v) for k, v in c.items()}
    arg.pop("type")
    if kind == "torque":
        return _wrap(ctx, key, lambda: TorqueLimits(robot, **arg))
    if kind == "joint_position":
        arg.setdefault("dt", dt)
        return _wrap(ctx, key, lambda: JointPositionLimits(robot, **arg))
    if kind == "joint_velocity":
        arg.setdefault("dt", dt)
        return _wrap(ctx, key, lambda: JointVelocityLimits(robot, **arg))
    if "a_max" not in arg:
        raise ctx.fail(f"{key}.a_max", "missing (joint_acceleration needs a_max)")
    return _wrap(ctx, key, lambda: JointAccelerationLimits(robot, **arg))


# ------------------------------------------------------------------------------- writing
def dump_stack(
    robot: Robot,
    stack: Stack,
    constraints: Sequence[Constraint] = (),
    *,
    path: str | Path | None = None,
    name: str | None = None,
    settings: Mapping[str, Any] | None = None,
    q0: Any = None,
    v0: Any = None,
    events: Sequence[TargetEvent] = (),
    contacts: Sequence[RigidContact] = (),
    ground: Sequence[Contact] = (),
    pushes: Sequence[Push] = (),
) -> str:
    """The TOML text of a stack (and write it to ``path`` when given).

    The robot is written as a shipped name when it is one, else as its URDF path relative to
    ``path`` (with ``floating_base = true`` for a floating base).  Gains and weights are
    written as vectors when diagonal, else as matrices; targets that are set are written out
    (a task whose target is not set yet latches it).  ``contacts`` are the cascade's rigid
    contacts (every contact a :class:`wbqp.ContactForces` task names must be one of them),
    ``ground`` the simulated compliant planes (:class:`wbqp.sim.PlaneContact`), ``pushes``
    the simulated unmeasured forces (:class:`Push`).  The text is read back with the
    loader's rules before anything is written: a file that would not load is never written.

    Raises:
        ModelError: ``robot`` is not a :class:`wbqp.Robot`.
        InvalidStackError: ``stack`` is not a :class:`wbqp.Stack`.
        InvalidStateError: ``q0`` or ``v0`` is not a finite vector of the robot's size.
        TaskFileError: the robot has no URDF file, a task, constraint, contact or ground
            contact has no file form, a constraint was built for another robot, a
            contact_forces task names a contact not in ``contacts``, ``settings``, ``name``,
            ``path``, ``events`` or ``pushes`` are not valid, the document would not load
            back, or ``path`` cannot be written.
    """
    if not isinstance(robot, Robot):
        raise ModelError(f"dump_stack: robot must be a wbqp.Robot; got {type(robot).__name__}")
    if not isinstance(stack, Stack):
        hint = " (wrap the tasks: Stack(*tasks))" if isinstance(stack, (list, tuple)) else ""
        raise InvalidStackError(
            f"dump_stack: stack must be a wbqp.Stack; got {type(stack).__name__}{hint}"
        )
    if path is not None and not isinstance(path, (str, os.PathLike)):
        raise TaskFileError(
            f"dump_stack: path must be None or a file path (str or os.PathLike); got {path!r}"
        )
    if name is not None and not isinstance(name, str):
        raise TaskFileError(f"dump_stack: name must be None or a string; got {name!r}")
    if robot.urdf_path is None:
        raise TaskFileError(
            f"robot {robot.name!r} was not loaded from a URDF file: a stack file needs one"
        )
    cons = _dump_constraints(constraints, robot)
    s = _dump_settings(settings)
    q0 = None if q0 is None else vector_state(q0, robot.nq, "q0")
    v0 = None if v0 is None else vector_state(v0, robot.nv, "v0")
    evs = _dump_events(events, stack)
    rigid = _dump_contacts(contacts)
    planes = _dump_ground(ground)
    pushed = _dump_pushes(pushes)
    contact_names = {id(c): c.name for c in rigid}
    for t in stack.tasks:
        if isinstance(t, ContactForces):
            for c in t.contacts:
                if id(c) not in contact_names:
                    raise TaskFileError(
                        f"dump_stack: task {t.name!r} regularises contact {c.name!r}, which is "
                        "not in contacts (pass contacts=[...] with the controller's contacts)"
                    )
    stack.bind(robot)  # joint tasks are sized by the robot
    out = _Writer()
    out.kv("name", name or (Path(path).stem if path is not None else "stack"))
    out.header("robot")
    base = Path(path).resolve().parent if path is not None else Path.cwd()
    if _shipped(robot):
        out.kv("name", robot.name)
    else:
        out.kv("urdf", _relpath(robot.urdf_path.resolve(), base))
        if robot.floating_base:
            out.kv("floating_base", True)
    out.kv("q0", robot.q0)
    out.header("settings")
    for k in _SETTINGS:
        if s[k] is not None:
            out.kv(k, s[k])
    if q0 is not None or v0 is not None:
        out.header("initial")
        if q0 is not None:
            out.kv("q", q0)
        if v0 is not None:
            out.kv("v", v0)
    for c in rigid:
        out.header("contacts", array=True)
        _dump_contact(out, c)
    for lvl in stack:
        out.header("levels", array=True)
        out.kv("name", lvl.name)
        for t in lvl.tasks:
            out.header("levels.tasks", array=True)
            _dump_task(out, t, contact_names)
    for i, c in enumerate(cons):
        out.header("constraints", array=True)
        _dump_constraint(out, c, f"constraints[{i}]")
    for t_ev, task, target, ramp in evs:
        out.header("events", array=True)
        out.kv("t", t_ev)
        out.kv("task", task)
        out.kv("target", target)
        if ramp:
            out.kv("ramp_ticks", ramp)
    for frames, plane in _ground_groups(planes):
        out.header("sim.ground", array=True)
        if len(frames) == 1:
            out.kv("frame", frames[0])
        else:
            out.kv("frames", frames)
        out.kv("point", plane.point)
        out.kv("normal", plane.normal)
        for k in ("stiffness", "damping", "friction", "slip_speed"):
            out.kv(k, getattr(plane, k))
    for p in pushed:
        out.header("sim.push", array=True)
        out.kv("frame", p.frame)
        out.kv("force", p.force)
        out.kv("t_start", p.t_start)
        if math.isfinite(p.t_end):
            out.kv("t_end", p.t_end)
    text = out.text()
    _check_loads(text, Path(path) if path is not None else None)
    if path is not None:
        try:
            Path(path).write_text(text)
        except OSError as exc:
            raise TaskFileError(
                f"{path}: cannot write the file ({exc.strerror or exc})", path=Path(path)
            ) from None
    return text


_SETTINGS = ("dt", "duration", "solver", "integrator", "substeps", "regularization")
_CONSTRAINT_FORMS = (
    TorqueLimits,
    JointPositionLimits,
    JointVelocityLimits,
    JointAccelerationLimits,
)


def _dump_settings(settings: Any) -> dict[str, Any]:
    """``dump_stack``'s settings, checked with the loader's rules (defaults filled in)."""
    s: dict[str, Any] = {"dt": 1e-3, "duration": 10.0, "solver": "proxqp"}
    s["integrator"] = "semi-implicit"
    s["substeps"] = 1
    s["regularization"] = None
    if settings is None:
        return s
    if not isinstance(settings, Mapping):
        raise TaskFileError(
            f"dump_stack: settings must be None or a dict with keys {', '.join(_SETTINGS)}; "
            f"got {settings!r}"
        )
    for k in settings:
        if k not in _SETTINGS:
            raise TaskFileError(
                f"dump_stack: settings has an unknown key {k!r}; allowed: {', '.join(_SETTINGS)}"
            )
    s.update(settings)
    s["dt"] = number_param(
        s["dt"], "dump_stack: settings['dt'] (s)", low=0.0, low_open=True, error=TaskFileError
    )
    s["duration"] = number_param(
        s["duration"], "dump_stack: settings['duration'] (s)", low=0.0, error=TaskFileError
    )
    known = available_solvers()
    if not isinstance(s["solver"], str) or s["solver"] not in known:
        raise TaskFileError(
            f"dump_stack: settings['solver']: unknown solver {s['solver']!r}; "
            f"installed: {', '.join(known)}"
        )
    if not isinstance(s["integrator"], str) or s["integrator"] not in INTEGRATORS:
        raise TaskFileError(
            f"dump_stack: settings['integrator'] must be one of {', '.join(INTEGRATORS)}; "
            f"got {s['integrator']!r}"
        )
    s["substeps"] = int(
        number_param(
            s["substeps"],
            "dump_stack: settings['substeps']",
            low=1,
            integer=True,
            error=TaskFileError,
        )
    )
    if s["regularization"] is not None:
        s["regularization"] = number_param(
            s["regularization"],
            "dump_stack: settings['regularization']",
            low=0.0,
            high=1.0,
            low_open=True,
            error=TaskFileError,
        )
    return s


def _dump_list(items: Any, name: str, allowed: str, single: tuple[type, ...]) -> list[Any]:
    """A ``dump_stack`` argument that must be a list: not ``None``, a string, a mapping or a
    single item of ``single`` (a common slip), and iterable."""
    if items is None or isinstance(items, (str, bytes, Mapping, *single)):
        raise TaskFileError(f"dump_stack: {name} must be {allowed}; got {items!r:.80}")
    try:
        return list(items)
    except TypeError:
        raise TaskFileError(
            f"dump_stack: {name} must be {allowed}; got {type(items).__name__}"
        ) from None


def _dump_ground(ground: Any) -> list[PlaneContact]:
    """``dump_stack``'s ground: PlaneContact objects (the file's compliant planes)."""
    out = _dump_list(ground, "ground", "a list of wbqp.sim.PlaneContact objects", (Contact,))
    for i, c in enumerate(out):
        if type(c) is not PlaneContact:
            raise TaskFileError(
                f"dump_stack: ground[{i}] is {type(c).__name__} {c!r:.60}, which has no "
                "task-file form; allowed: PlaneContact"
            )
    return out


def _dump_contacts(contacts: Any) -> list[RigidContact]:
    """``dump_stack``'s rigid contacts: SurfaceContact and PointContact objects."""
    forms = "SurfaceContact, PointContact"
    out = _dump_list(contacts, "contacts", f"a list of contacts ({forms})", (RigidContact,))
    for i, c in enumerate(out):
        if type(c) not in (SurfaceContact, PointContact):
            raise TaskFileError(
                f"dump_stack: contacts[{i}] is {type(c).__name__} {c!r:.60}, which has no "
                f"task-file form; allowed: {forms}"
            )
    return out


def _dump_pushes(pushes: Any) -> list[Push]:
    """``dump_stack``'s pushes, checked (frame names are checked when the text is read back)."""
    items = _dump_list(pushes, "pushes", "a list of Push(frame, force, t_start, t_end)", (Push,))
    out: list[Push] = []
    for i, p in enumerate(items):
        if not isinstance(p, Push):
            raise TaskFileError(f"dump_stack: pushes[{i}] must be a Push; got {p!r:.80}")
        if not isinstance(p.frame, str):
            raise TaskFileError(
                f"dump_stack: pushes[{i}].frame must be a frame name; got {p.frame!r}"
            )
        where = f"dump_stack: pushes[{i}]"
        try:
            force = vector_state(p.force, 3, f"{where}.force (N)")
        except WBQPError as exc:
            raise TaskFileError(str(exc)) from None
        t0 = number_param(p.t_start, f"{where}.t_start (s)", low=0.0, error=TaskFileError)
        t1 = (
            math.inf
            if p.t_end == math.inf
            else number_param(
                p.t_end, f"{where}.t_end (s)", low=t0, low_open=True, error=TaskFileError
            )
        )
        out.append(Push(p.frame, force, t0, t1))
    return out


def _ground_groups(planes: list[PlaneContact]) -> list[tuple[list[str], PlaneContact]]:
    """Consecutive planes that differ only in their frame, as one table each."""
    groups: list[tuple[list[str], PlaneContact]] = []
    for c in planes:
        if groups:
            last = groups[-1][1]
            same = (
                np.array_equal(c.point, last.point)
                and np.array_equal(c.normal, last.normal)
                and all(
                    getattr(c, k) == getattr(last, k)
                    for k in ("stiffness", "damping", "friction", "slip_speed")
                )
            )
            if same:
                groups[-1][0].append(c.frame)
                continue
        groups.append(([c.frame], c))
    return groups


def _dump_contact(out: _Writer, c: RigidContact) -> None:
    out.kv("type", "surface" if isinstance(c, SurfaceContact) else "point")
    out.kv("frame", c.frame)
    if c.name != c.frame:
        out.kv("name", c.name)
    if isinstance(c, SurfaceContact):
        out.kv("half_length", c.half_length)
        out.kv("half_width", c.half_width)
    elif isinstance(c, PointContact):
        out.kv("normal", c.normal)
    out.kv("mu", c.mu)
    out.kv("f_min", c.f_min)
    if c.f_max is not None:
        out.kv("f_max", c.f_max)
    out.kv("kd", c.kd)


def _dump_constraints(constraints: Any, robot: Robot) -> list[Constraint]:
    """``dump_stack``'s constraints: a list of constraint objects with a file form, for
    ``robot``'s size."""
    forms = ", ".join(c.__name__ for c in _CONSTRAINT_FORMS)
    if constraints is None or isinstance(constraints, (str, bytes, Mapping, Constraint)):
        raise TaskFileError(
            f"dump_stack: constraints must be a list of constraint objects ({forms}); "
            f"got {constraints!r}"
        )
    try:
        cons = list(constraints)
    except TypeError:
        raise TaskFileError(
            f"dump_stack: constraints must be a list of constraint objects ({forms}); "
            f"got {type(constraints).__name__}"
        ) from None
    for i, c in enumerate(cons):
        if type(c) not in _CONSTRAINT_FORMS:
            raise TaskFileError(
                f"dump_stack: constraints[{i}] is {type(c).__name__} {c!r:.60}, which has no "
                f"task-file form; allowed: {forms}"
            )
        other = c.robot
        if (other.nq, other.nv) != (robot.nq, robot.nv):
            raise TaskFileError(
                f"dump_stack: constraints[{i}] ({type(c).__name__}) was built for robot "
                f"{other.name!r} (nq={other.nq}, nv={other.nv}), but the stack's robot "
                f"{robot.name!r} has nq={robot.nq}, nv={robot.nv}"
            )
    return cons


def _dump_events(events: Any, stack: Stack) -> list[tuple[float, str, Any, int]]:
    """``dump_stack``'s events as ``(t, task name, target, ramp_ticks)``; the targets
    themselves are checked when the text is read back."""
    if events is None or isinstance(events, (str, bytes, Mapping, TargetEvent)):
        raise TaskFileError(
            f"dump_stack: events must be a list of TargetEvent(t, task, target); got {events!r}"
        )
    try:
        items = list(events)
    except TypeError:
        raise TaskFileError(
            "dump_stack: events must be a list of TargetEvent(t, task, target); "
            f"got {type(events).__name__}"
        ) from None
    names = [t.name for t in stack.tasks]
    out: list[tuple[float, str, Any, int]] = []
    for i, e in enumerate(items):
        if not isinstance(e, TargetEvent):
            raise TaskFileError(
                f"dump_stack: events[{i}] must be a TargetEvent(t, task, target); got {e!r:.80}"
            )
        t_ev = number_param(e.t, f"dump_stack: events[{i}].t (s)", low=0.0, error=TaskFileError)
        if e.task not in names:
            raise TaskFileError(
                f"dump_stack: events[{i}].task: no task named {e.task!r}; tasks: "
                f"{', '.join(map(repr, names))}"
            )
        target = e.target
        if not isinstance(target, pin.SE3):
            try:
                target = np.array(target, dtype=float)
            except (TypeError, ValueError):
                target = None
            if target is None or target.ndim > 2 or target.size == 0:
                raise TaskFileError(
                    f"dump_stack: events[{i}].target must be a vector, a matrix or a pin.SE3; "
                    f"got {e.target!r:.80}"
                )
        ramp = int(
            number_param(
                e.ramp_ticks,
                f"dump_stack: events[{i}].ramp_ticks",
                low=0,
                integer=True,
                error=TaskFileError,
            )
        )
        out.append((t_ev, e.task, target, ramp))
    return out


def _check_loads(text: str, path: Path | None) -> None:
    """Read a written document back with the loader's rules (nothing is kept)."""
    try:
        doc = tomllib.loads(text)
        _build(doc, path, text)
    except tomllib.TOMLDecodeError as exc:  # pragma: no cover - the writer's own bug
        raise TaskFileError(f"dump_stack: the written text is not valid TOML: {exc}") from None
    except TaskFileError as exc:
        raise TaskFileError(
            f"dump_stack: not written, the file would not load back: {exc}",
            path=exc.path,
            key=exc.key,
            line=exc.line,
        ) from None


def _shipped(robot: Robot) -> bool:
    """Whether ``robot`` is the model ``wbqp.robots.load(robot.name)`` gives (the same URDF
    and the same base): then the file names it instead of pointing at its URDF."""
    if robot.urdf_path is None or robot.name not in shipped_robots.available():
        return False
    try:
        ref = shipped_robots.load(robot.name)
    except WBQPError:
        return False
    return (
        ref.urdf_path is not None
        and ref.urdf_path.resolve() == robot.urdf_path.resolve()
        and ref.floating_base == robot.floating_base
    )


def _relpath(p: Path, base: Path) -> str:
    try:
        return str(p.relative_to(base))
    except ValueError:
        import os

        return os.path.relpath(p, base)


def _mat(M: np.ndarray) -> Any:
    """A matrix parameter in its shortest exact form: scalar, diagonal vector or matrix."""
    M = np.asarray(M, dtype=float)
    if np.count_nonzero(M - np.diag(np.diag(M))) == 0:
        d = np.diag(M)
        return float(d[0]) if np.all(d == d[0]) else d
    return M


def _dump_impedance(out: _Writer, t: CartesianImpedance) -> None:
    """K, B, inertia and W of a Cartesian-type task."""
    out.kv("K", _mat(t.K))
    out.kv("B", _mat(t.B))
    out.kv("inertia", "passive" if t.passive else _mat(np.asarray(t.inertia)))
    W = t.W
    if isinstance(W, str):
        out.kv("W", W)
    elif not np.array_equal(W, np.eye(t.dim)):
        out.kv("W", _mat(W))


def _dump_task(out: _Writer, t: Task, contact_names: Mapping[int, str]) -> None:
    if type(t) is CenterOfMass:
        out.kv("type", "com")
        out.kv("name", t.name)
        _dump_impedance(out, t)
        if t.target is not None:
            out.kv("target", t.target.translation)
        return
    if type(t) is BaseOrientation:
        out.kv("type", "base_orientation")
        out.kv("name", t.name)
        if t.frame_given:
            out.kv("frame", t.frame)
        _dump_impedance(out, t)
        if t.target is not None:
            out.kv("target", t.target.rotation)
        return
    if type(t) is ContactForces:
        out.kv("type", "contact_forces")
        out.kv("name", t.name)
        out.kv("contacts", [contact_names[id(c)] for c in t.contacts])
        if not np.array_equal(t.W, np.eye(t.dim)):
            out.kv("W", _mat(t.W))
        if np.any(t.target):
            out.kv("target", t.target)
        return
    if type(t) is CartesianImpedance:
        out.kv("type", "cartesian")
        out.kv("name", t.name)
        out.kv("frame", t.frame)
        out.kv("axes", t.axes)
        _dump_impedance(out, t)
        target = t.target
        if target is not None:
            out.kv(
                "target",
                {"position": target.translation, "rotation": target.rotation},
            )
        return
    if type(t) is JointImpedance:
        out.kv("type", "joint")
        out.kv("name", t.name)
        out.kv("K", _mat(t.K))
        out.kv("B", _mat(t.B))
        inertia = t.inertia
        if isinstance(inertia, str):
            out.kv("inertia", inertia)
        elif inertia is not None:
            out.kv("inertia", _mat(inertia))
        if not np.array_equal(t.W, np.eye(t.dim)):
            out.kv("W", _mat(t.W))
        if t.target is not None:
            out.kv("target", t.target)
        return
    raise TaskFileError(f"task {t.name!r} ({type(t).__name__}) has no task-file form")


def _dump_constraint(out: _Writer, c: Constraint, key: str = "constraint") -> None:
    if type(c) is TorqueLimits:
        out.kv("type", "torque")
        out.kv("tau_max", c.tau_max)
        out.kv("tau_min", c.tau_min)
    elif type(c) is JointPositionLimits:
        out.kv("type", "joint_position")
        out.kv("dt", c.dt)
        out.kv("max_deceleration", _vec(c.max_deceleration))
        out.kv("margin", c.margin)
    elif type(c) is JointVelocityLimits:
        out.kv("type", "joint_velocity")
        out.kv("dt", c.dt)
        out.kv("v_max", _vec(c.v_max))
    elif type(c) is JointAccelerationLimits:
        out.kv("type", "joint_acceleration")
        out.kv("a_max", _vec(c.a_max))
    else:
        forms = ", ".join(k.__name__ for k in _CONSTRAINT_FORMS)
        raise TaskFileError(
            f"{key}: {type(c).__name__} {c!r:.60} has no task-file form; allowed: {forms}"
        )


def _vec(v: np.ndarray) -> Any:
    v = np.asarray(v, dtype=float)
    return float(v[0]) if np.all(v == v[0]) else v


_TOML_ESCAPES = {"\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f", "\r": "\\r"}


class _Writer:
    """A small TOML writer for the stack format (strings, numbers, arrays, inline tables)."""

    def __init__(self) -> None:
        self.lines: list[str] = []

    def header(self, name: str, array: bool = False) -> None:
        self.lines += ["", f"[[{name}]]" if array else f"[{name}]"]

    def kv(self, key: str, value: Any) -> None:
        try:
            text = self._value(value)
        except (TypeError, ValueError):
            raise TaskFileError(
                f"dump_stack: {key} = {value!r:.80} cannot be written to a task file "
                "(expected a string, a number, a vector or a matrix)"
            ) from None
        self.lines.append(f"{key} = {text}")

    @staticmethod
    def _string(v: str) -> str:
        """A TOML basic string (quotes, backslashes and control characters escaped)."""
        out = []
        for ch in v:
            if ch in ('"', "\\"):
                out.append("\\" + ch)
            elif ch in _TOML_ESCAPES:
                out.append(_TOML_ESCAPES[ch])
            elif ord(ch) < 0x20 or ord(ch) == 0x7F:
                out.append(f"\\u{ord(ch):04x}")
            else:
                out.append(ch)
        return '"' + "".join(out) + '"'

    def _value(self, v: Any) -> str:
        if isinstance(v, str):
            return self._string(v)
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, (int, np.integer)):
            return str(int(v))
        if isinstance(v, (float, np.floating)):
            return repr(float(v))
        if isinstance(v, (list, tuple)) and v and all(isinstance(x, str) for x in v):
            return "[" + ", ".join(self._string(x) for x in v) + "]"
        if isinstance(v, Mapping):
            return "{ " + ", ".join(f"{k} = {self._value(x)}" for k, x in v.items()) + " }"
        if isinstance(v, pin.SE3):
            return self._value({"position": v.translation, "rotation": v.rotation})
        arr = np.asarray(v, dtype=float)
        if arr.ndim == 0:
            return repr(float(arr))
        if arr.ndim == 1:
            return "[" + ", ".join(repr(float(x)) for x in arr) + "]"
        if arr.ndim > 2:
            raise ValueError(f"an array of {arr.ndim} dimensions")
        return "[" + ", ".join(self._value(row) for row in arr) + "]"

    def text(self) -> str:
        return "\n".join(self.lines).lstrip("\n") + "\n"


__all__ = [
    "CONTROLLERS",
    "Push",
    "StackFile",
    "TargetEvent",
    "available",
    "dump_stack",
    "load_stack",
    "loads_stack",
]
