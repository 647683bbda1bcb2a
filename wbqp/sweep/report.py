"""A study's rows as a summary table and as a plot.

:func:`summary` prints one line per run for a small study, and for a larger one a line
per grid point (the list and grid parameters; the random draws pooled): how many runs,
how many failed, the success rate, and the worst (largest) value of each summary metric.
:func:`plot` draws a metric against a parameter, one line per value of another (the law by
default), a panel per combination of the other list and grid parameters; where several
runs share a point (random draws), the worst (largest) value is drawn.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import StudyError
from .study import LAW, Study

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

#: Studies of at most this many runs are summarised run by run.
PER_RUN = 40


def _fmt(value: Any) -> str:
    if isinstance(value, (bool, np.bool_)):
        return "yes" if value else "no"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        return "-" if math.isnan(float(value)) else f"{float(value):.4g}"
    return str(value)


def _table(header: list[str], lines: list[list[str]]) -> str:
    widths = [
        max(len(h), *(len(r[i]) for r in lines)) if lines else len(h) for i, h in enumerate(header)
    ]
    out = ["  ".join(h.rjust(w) for h, w in zip(header, widths, strict=True))]
    out += ["  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)) for r in lines]
    return "\n".join(out)


def summary(df: pd.DataFrame, study: Study) -> str:
    """The summary table of a study's rows (text)."""
    metrics = [m for m in study.summary if m in df]
    grid = [p.path for p in study.parameters if p.kind != "random"]
    n = len(df)
    failed = int(df["failed"].sum()) if n else 0
    head = f"{study.name}: {n} runs, {failed} failed"
    if study.success:
        head += f", success {100.0 * float(df['success'].mean()) if n else 0.0:.1f} %"
    if n <= PER_RUN:
        cols = [*study.varied, *metrics, "failed"] + (["success"] if study.success else [])
        lines = [[_fmt(r[c]) for c in cols] for _, r in df.iterrows()]
        text = _table(cols, lines)
    else:
        groups = df.groupby(grid, sort=False, dropna=False) if grid else [((), df)]
        lines = []
        for key, g in groups:
            key = key if isinstance(key, tuple) else (key,)
            line = [_fmt(k) for k in key] + [str(len(g)), str(int(g["failed"].sum()))]
            if study.success:
                line.append(f"{100.0 * float(g['success'].mean()):.1f} %")
            line += [_fmt(g[m].max()) if g[m].dtype.kind in "fiu" else "" for m in metrics]
            lines.append(line)
        cols = [*grid, "runs", "failed"] + (["success"] if study.success else [])
        cols += [f"worst {m}" for m in metrics]
        text = _table(cols, lines)
    errors = df.loc[df["failed"], "error"].value_counts() if n else []
    tail = [f"  {count} x {msg[:160]}" for msg, count in list(getattr(errors, "items", list)())[:5]]
    return "\n".join([head, text, *(["failures:", *tail] if tail else [])])


def plot(
    df: pd.DataFrame,
    study: Study,
    path: str | Path,
    *,
    x: str | None = None,
    y: str | None = None,
    lines: str | None = None,
    log_y: bool | None = None,
) -> Path:
    """Draw ``y`` (a metric) against ``x`` (a parameter), one line per value of ``lines``
    (default: the law, when the study varies it), one panel per combination of the other
    list and grid parameters; write a PNG and return its path.  The defaults come from the
    study's ``[plot]`` table.

    Raises:
        StudyError: ``x`` is not a numeric parameter of the study, ``y`` not a numeric
            metric of the rows, or ``lines`` not a parameter.
    """
    from ..plots import _pyplot, save_figure

    plt = _pyplot()
    cfg = study.plot
    params = study.varied
    x = (
        x
        or cfg.get("x")
        or next((p.path for p in study.parameters if p.kind != "random" and p.path != LAW), None)
    )
    y = y or cfg.get("y") or (study.summary[0] if study.summary else None)
    lines = lines or cfg.get("lines") or (LAW if LAW in params and x != LAW else None)
    log_y = bool(cfg.get("log_y", False)) if log_y is None else log_y
    if x is None or x not in params:
        raise StudyError(
            f"plot: x must be one of the study's parameters ({', '.join(params)}); got {x!r}"
        )
    if y is None or y not in df or df[y].dtype.kind not in "fiub":
        numeric = [c for c in df if df[c].dtype.kind in "fi" and c not in params]
        raise StudyError(
            f"plot: y must be a numeric metric of the rows ({', '.join(numeric)}); got {y!r}"
        )
    if lines is not None and lines not in params:
        raise StudyError(f"plot: lines must be one of the study's parameters; got {lines!r}")
    xs = np.asarray(df[x])
    if xs.dtype.kind not in "fiu":
        raise StudyError(
            f"plot: x = {x!r} is not a number in every run (it is {xs.dtype}); pick a "
            "numeric parameter"
        )
    facets = [p.path for p in study.parameters if p.kind != "random" and p.path not in (x, lines)]
    panels = list(df.groupby(facets, sort=False)) if facets else [((), df)]
    fig, axes = plt.subplots(
        1, len(panels), figsize=(5.0 * len(panels), 3.8), squeeze=False, sharey=True
    )
    for ax, (key, g) in zip(axes[0], panels, strict=True):
        key = key if isinstance(key, tuple) else (key,)
        for i, (name, gl) in enumerate(g.groupby(lines, sort=False) if lines else [("", g)]):
            worst = gl.groupby(x, sort=True)[y].max()
            # (markers shrinking and dashes varying: lines that coincide stay visible)
            ax.plot(
                worst.index,
                worst.to_numpy(),
                marker="osD^v<>"[i % 7],
                markersize=max(3.0, 10.0 - 1.5 * i),
                linestyle=("-", "--", ":", "-.")[i % 4],
                label=str(name),
            )
        ax.set_xlabel(x)
        if facets:
            ax.set_title(
                ", ".join(f"{f} = {k}" for f, k in zip(facets, key, strict=True)), fontsize=9
            )
        if log_y:
            ax.set_yscale("log")
        ax.grid(True, alpha=0.3)
    axes[0][0].set_ylabel(y)
    if lines:
        axes[0][-1].legend(title=lines, fontsize=8)
    fig.suptitle(f"{study.name}: {y} against {x}")
    return save_figure(fig, path, dpi=110)


__all__ = ["plot", "summary"]
