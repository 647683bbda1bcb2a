"""The priority stack: an ordered list of levels, each one task or several weighted together."""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from .errors import InvalidStackError
from .model_state import ModelState
from .robot_model import Robot
from .tasks.base import Task, TaskRows, check_task_rows


@dataclass
class LevelRows:
    """A level's stacked rows: minimise ``|| W^(1/2) (J qdd - a) ||^2``; ``W`` is block-diagonal."""

    J: np.ndarray
    a: np.ndarray
    W: np.ndarray
    tasks: list[TaskRows]


class Level:
    """One priority level: tasks whose rows are stacked and weighted together."""

    def __init__(self, tasks: Sequence[Task], name: str | None = None) -> None:
        if isinstance(tasks, Task) or not isinstance(tasks, (list, tuple)):
            raise InvalidStackError(
                f"Level takes a list or tuple of Task objects; got {type(tasks).__name__} "
                "(a single task: Level([task]))"
            )
        tasks = list(tasks)
        if not tasks:
            raise InvalidStackError("a level needs at least one task; got an empty level")
        for t in tasks:
            if not isinstance(t, Task):
                raise InvalidStackError(
                    f"a level holds Task objects (CartesianImpedance, JointImpedance, ...); "
                    f"got {type(t).__name__}"
                )
        self.tasks = tasks
        self.name = name or "+".join(t.name for t in tasks)

    @property
    def dim(self) -> int:
        return sum(t.dim for t in self.tasks)

    def rows(self, state: ModelState, wrenches: Mapping[str, np.ndarray]) -> LevelRows:
        parts = [t.rows(state, wrenches) for t in self.tasks]
        nv = state.robot.nv
        for t, p in zip(self.tasks, parts, strict=True):
            check_task_rows(p, t.name, t.dim, nv)
        if len(parts) == 1:
            p = parts[0]
            return LevelRows(J=p.J, a=p.a, W=p.W, tasks=parts)
        m = sum(p.a.shape[0] for p in parts)
        W = np.zeros((m, m))
        i = 0
        for p in parts:
            k = p.a.shape[0]
            W[i : i + k, i : i + k] = p.W
            i += k
        return LevelRows(
            J=np.vstack([p.J for p in parts]),
            a=np.concatenate([p.a for p in parts]),
            W=W,
            tasks=parts,
        )

    def __repr__(self) -> str:
        return f"Level({self.name!r}, tasks={len(self.tasks)})"


class Stack:
    """Priority levels, highest first.

    Each argument is a level: a single :class:`~wbqp.Task`, or a list/tuple of tasks
    whose rows are stacked and weighted together (block-diagonal ``W``).

    Example::

        stack = wbqp.Stack(t1, t2, posture)
        stack = wbqp.Stack([hand_left, hand_right], posture)
    """

    def __init__(self, *levels: Task | Sequence[Task] | Level) -> None:
        if not levels:
            raise InvalidStackError("a Stack needs at least one level")
        built: list[Level] = []
        for i, lvl in enumerate(levels, start=1):
            if isinstance(lvl, Level):
                built.append(lvl)
            elif isinstance(lvl, Task):
                built.append(Level([lvl]))
            elif isinstance(lvl, (list, tuple)):
                if not lvl:
                    raise InvalidStackError(f"level {i} is empty: a level needs at least one task")
                built.append(Level(lvl))
            else:
                raise InvalidStackError(
                    f"level {i}: expected a Task or a list of tasks; got {type(lvl).__name__}"
                )
        seen: set[int] = set()
        for lvl in built:
            for t in lvl.tasks:
                if id(t) in seen:
                    raise InvalidStackError(f"task {t.name!r} appears twice in the stack")
                seen.add(id(t))
        self.levels = built

    def __len__(self) -> int:
        return len(self.levels)

    def __iter__(self) -> Iterator[Level]:
        return iter(self.levels)

    def __getitem__(self, i: int) -> Level:
        return self.levels[i]

    @property
    def tasks(self) -> list[Task]:
        """All tasks, in priority order."""
        return [t for lvl in self.levels for t in lvl.tasks]

    def bind(self, robot: Robot) -> None:
        """Check every task against the robot (frames exist, sizes fit)."""
        for t in self.tasks:
            t.bind(robot)

    def __repr__(self) -> str:
        return f"Stack({', '.join(lvl.name for lvl in self.levels)})"
