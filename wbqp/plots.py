"""Comparison plots of the laws on a scenario, in the spirit of the paper's Fig. 3 and Fig. 4.

Needs matplotlib (``pip install 'wbqp[plot]'``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ModelError
from .sim import SimLog

_COLORS = ("black", "tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple")


def _pyplot() -> Any:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as exc:
        raise ModelError("plots need matplotlib: pip install 'wbqp[plot]'") from exc
    return plt


def save_figure(fig: Any, path: str | Path, dpi: int = 100) -> Path:
    """Lay out ``fig``, write it to ``path`` (its folder made if missing), close it; returns
    the path."""
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=dpi)
    _pyplot().close(fig)
    return out


def compare(
    logs: Mapping[str, SimLog],
    out: str | Path,
    *,
    por1: str = "por1",
    por2: str = "por2",
    target2: Sequence[float] | np.ndarray | None = None,
    nearest2: Sequence[float] | np.ndarray | None = None,
    title: str = "",
) -> Path:
    """Write a PNG: POR 1's position and orientation errors and POR 2's position against time.

    Args:
        logs: label -> log, one line (colour) per law.
        out: the PNG path.
        por1, por2: the frames to plot (POR 1's task error is read from ``log.errors``).
        target2: POR 2's reference, drawn dashed.
        nearest2: the allowed point nearest POR 2's reference, drawn dotted.
    """
    plt = _pyplot()
    fig, axes = plt.subplots(2, 3, figsize=(15, 7.5))
    (a, b, c), row2 = axes
    for k, (label, log) in enumerate(logs.items()):
        color = _COLORS[k % len(_COLORS)]
        err1 = next((e for name, e in log.errors.items() if name.startswith(por1)), None)
        if err1 is not None and err1.shape[1] == 6:
            a.plot(log.t, 1e3 * np.linalg.norm(err1[:, :3], axis=1), color=color, label=label)
            b.plot(log.t, np.linalg.norm(err1[:, 3:], axis=1), color=color, label=label)
        p2 = log.positions[por2]
        if nearest2 is not None:
            dist = 1e3 * np.linalg.norm(p2 - np.asarray(nearest2), axis=1)
            c.semilogy(log.t, np.maximum(dist, 1e-4), color=color, label=label)
        for i, ax in enumerate(row2):
            ax.plot(log.t, p2[:, i], color=color, label=label)
    for i, ax in enumerate(row2):
        axis = "xyz"[i]
        if target2 is not None:
            ax.axhline(target2[i], color="gray", ls="--", lw=1, label="reference")
        if nearest2 is not None:
            ax.axhline(nearest2[i], color="tab:red", ls=":", lw=1, label="nearest allowed")
        ax.set(title=f"({'def'[i]}) POR 2 {axis}", xlabel="t (s)", ylabel=f"{axis} (m)")
    a.set(title="(a) POR 1 position error", xlabel="t (s)", ylabel="|p1 - p1*| (mm)")
    b.set(title="(b) POR 1 orientation error", xlabel="t (s)", ylabel="|log(R1 R1*^T)| (rad)")
    c.set(title="(c) POR 2 distance to the nearest allowed point", xlabel="t (s)", ylabel="mm")
    for ax in axes.flat:
        ax.grid(alpha=0.3)
    a.legend(fontsize=8)
    row2[0].legend(fontsize=8)
    if title:
        fig.suptitle(title)
    return save_figure(fig, out, dpi=110)


def task_errors(
    logs: Mapping[str, SimLog],
    out: str | Path,
    *,
    axes_of: Mapping[str, str] | None = None,
    title: str = "",
) -> Path:
    """Write a PNG of every Cartesian task's error against time, one line (colour) per law.

    One column per task (from ``log.errors``): the position error norm (mm) on top and the
    orientation error norm (rad) below, where the task has those rows.  ``axes_of`` maps a
    task name to its ``axes`` (``"pose"``, ``"position"``, ``"orientation"``); by default a
    6-row error is a pose, a 3-row error is a position.
    """
    plt = _pyplot()
    names: list[str] = []
    for log in logs.values():
        names += [n for n in log.errors if n not in names]
    if not names:
        raise ModelError("task_errors: the logs hold no task errors (no Cartesian task)")
    fig, axes = plt.subplots(2, len(names), figsize=(5 * len(names), 6.5), squeeze=False)
    for j, name in enumerate(names):
        top, bottom = axes[0, j], axes[1, j]
        for k, (label, log) in enumerate(logs.items()):
            err = log.errors.get(name)
            if err is None:
                continue
            color = _COLORS[k % len(_COLORS)]
            kind = (axes_of or {}).get(name, "pose" if err.shape[1] == 6 else "position")
            if kind in ("pose", "position"):
                top.plot(log.t, 1e3 * np.linalg.norm(err[:, :3], axis=1), color=color, label=label)
            if kind in ("pose", "orientation"):
                rot = err[:, 3:] if kind == "pose" else err
                bottom.plot(log.t, np.linalg.norm(rot, axis=1), color=color, label=label)
        top.set(title=f"{name}: position error", xlabel="t (s)", ylabel="mm")
        bottom.set(title=f"{name}: orientation error", xlabel="t (s)", ylabel="rad")
        top.legend(fontsize=8)
    for ax in axes.flat:
        ax.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    return save_figure(fig, out, dpi=100)


def compare_limits(
    logs: Mapping[str, SimLog],
    out: str | Path,
    *,
    tau_max: Sequence[float] | np.ndarray,
    v_max: Sequence[float] | np.ndarray,
    first: str,
    second: str,
    obstacles: Sequence[Any] | None = None,
    title: str = "",
) -> Path:
    """Write a PNG: a pose task held first, a position task second, and the limits, per law.

    The panels, one line (colour) per law against time:

    - (a), (b): the first task's position error ``|p - p*|`` (mm) and orientation error
      ``|log(R R*^T)|`` (rad), on a log scale (from ``log.errors``);
    - (c): the second task frame's distance (m) to the obstacle point standing at each time
      (``obstacles``: items with ``t`` (s) and ``point`` (m), e.g.
      :class:`wbqp.scenarios.Obstacle`); without obstacles, the second task's error (mm);
    - (d): the second task's error ``|p - p*|`` (mm);
    - (e): ``max_j |tau_j| / tau_max_j``, the torque against its limits (1 = on a limit);
    - (f): ``max_j |v_j| / v_max_j``, the joint speeds against their limits.

    Args:
        logs: label -> log.
        out: the PNG path.
        tau_max: the torque limits (N m), one per joint of ``log.tau``.
        v_max: the joint velocity limits (rad/s), one per joint of ``log.v``.
        first: the first task's name (a key of ``log.errors``, a 6-row pose error).
        second: the second task's frame (a key of ``log.positions``); its error is the
            ``log.errors`` entry whose name starts with it.
        obstacles: the obstacle points, in the order they appear.
        title: the figure's title.

    Raises:
        ModelError: matplotlib is missing; a log without ``first``'s pose error or
            ``second``'s positions; limits not one positive number per joint.
    """
    plt = _pyplot()
    tau_lim = np.asarray(tau_max, dtype=float)
    v_lim = np.asarray(v_max, dtype=float)
    for label, log in logs.items():
        err = log.errors.get(first)
        if err is None or err.shape[1] != 6 or second not in log.positions:
            raise ModelError(
                f"compare_limits: log {label!r} needs the pose error of {first!r} and the "
                f"positions of {second!r}; it has errors {sorted(log.errors)} and positions "
                f"{sorted(log.positions)}"
            )
        for name, lim, arr in (("tau_max", tau_lim, log.tau), ("v_max", v_lim, log.v)):
            if lim.shape != (arr.shape[1],) or not np.all(lim > 0):
                raise ModelError(
                    f"compare_limits: {name} must be {arr.shape[1]} positive numbers; got "
                    f"{lim.tolist()}"
                )
    fig, axes = plt.subplots(2, 3, figsize=(15, 7.5))
    (a, b, c), (d, e, f) = axes
    for k, (label, log) in enumerate(logs.items()):
        color = _COLORS[k % len(_COLORS)]
        err1 = log.errors[first]
        a.semilogy(
            log.t,
            np.maximum(1e3 * np.linalg.norm(err1[:, :3], axis=1), 1e-6),
            color=color,
            label=label,
        )
        b.semilogy(
            log.t, np.maximum(np.linalg.norm(err1[:, 3:], axis=1), 1e-9), color=color, label=label
        )
        p2 = log.positions[second]
        err2 = next((x for n, x in log.errors.items() if n.startswith(second)), None)
        if err2 is not None:
            d.plot(log.t, 1e3 * np.linalg.norm(err2[:, :3], axis=1), color=color, label=label)
        if obstacles:
            times = np.array([float(ob.t) for ob in obstacles])
            which = np.maximum(np.searchsorted(times, log.t + 1e-12, side="right") - 1, 0)
            points = np.array([np.asarray(ob.point, dtype=float) for ob in obstacles])
            c.plot(log.t, np.linalg.norm(p2 - points[which], axis=1), color=color, label=label)
        elif err2 is not None:
            c.plot(log.t, 1e3 * np.linalg.norm(err2[:, :3], axis=1), color=color, label=label)
        e.plot(log.t, (np.abs(log.tau) / tau_lim).max(axis=1), color=color, label=label)
        f.plot(log.t, (np.abs(log.v) / v_lim).max(axis=1), color=color, label=label)
    for ax in (e, f):
        ax.axhline(1.0, color="tab:red", ls="--", lw=1, label="limit")
    if obstacles:
        for ax in axes.flat:
            for ob in obstacles[1:]:
                ax.axvline(float(ob.t), color="gray", ls=":", lw=1)
    a.set(title=f"(a) {first}: position error", xlabel="t (s)", ylabel="|p - p*| (mm)")
    b.set(title=f"(b) {first}: orientation error", xlabel="t (s)", ylabel="|log(R R*^T)| (rad)")
    if obstacles:
        c.set(title=f"(c) {second}: distance to the obstacle point", xlabel="t (s)", ylabel="m")
    else:
        c.set(title=f"(c) {second}: position error", xlabel="t (s)", ylabel="mm")
    d.set(title=f"(d) {second}: distance to its reference", xlabel="t (s)", ylabel="mm")
    e.set(title="(e) torque against its limits", xlabel="t (s)", ylabel="max_j |tau_j| / tau_max_j")
    f.set(
        title="(f) joint speed against its limits", xlabel="t (s)", ylabel="max_j |v_j| / v_max_j"
    )
    for ax in axes.flat:
        ax.grid(alpha=0.3)
    a.legend(fontsize=8)
    e.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    return save_figure(fig, out, dpi=100)


__all__ = ["compare", "compare_limits", "task_errors"]
