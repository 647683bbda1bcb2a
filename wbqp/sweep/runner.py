"""Running a study: serially in this process, or each run as a Dask task.

:func:`sweep` expands a study into its runs (:meth:`wbqp.sweep.study.Study.runs`), skips
those already in the output file (by run key), runs the rest (:func:`wbqp.sweep.metrics.run_one`)
in this process or on a ``dask.distributed.Client``, saves the rows as they come (the whole
file rewritten atomically every few seconds, so an interrupted study loses at most the
runs in flight) and returns the study's rows in the study's order.

Dask is imported only when a client is given (``pip install 'wbqp[sweep]'``); pandas
whenever a study runs.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
import warnings
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .._progress import ProgressLine
from ..errors import StudyError, WBQPWarning
from .metrics import RunTask, run_one
from .study import Run, Study, load_study

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

#: The output formats, by file suffix.
OUTPUT_SUFFIXES = (".parquet", ".csv")
#: Seconds between two saves of the output while runs complete.
SAVE_EVERY_S = 2.0


def _pandas() -> Any:
    try:
        import pandas as pd
    except ImportError:  # pragma: no cover - the extra installs it
        raise StudyError(
            "wbqp.sweep needs pandas (and pyarrow for Parquet): pip install 'wbqp[sweep]'"
        ) from None
    return pd


def _check_out(out: str | Path | None) -> Path | None:
    if out is None:
        return None
    if not isinstance(out, (str, os.PathLike)):
        raise StudyError(f"out must be a file path (.parquet or .csv); got {out!r:.60}")
    p = Path(out)
    if p.suffix not in OUTPUT_SUFFIXES:
        raise StudyError(
            f"out: {p} has suffix {p.suffix or '(none)'!r}; the output is Parquet (.parquet) or "
            "CSV (.csv)"
        )
    return p


def _cell(value: Any) -> Any:
    """A parameter's value as one cell: numbers and strings as they are, lists as JSON."""
    if isinstance(value, (list, tuple, dict)):
        return json.dumps(value)
    return value


def frame(rows: Iterable[dict[str, Any]], study: Study) -> pd.DataFrame:
    """The rows as a DataFrame in run order, with ``success`` and the study's name and
    fingerprint added; parameter columns holding lists are JSON text."""
    pd = _pandas()
    rows = sorted(rows, key=lambda r: int(r["run_index"]))
    columns: dict[str, None] = {}
    for r in rows:
        columns.update(dict.fromkeys(r))
    records = []
    for r in rows:
        rec = {c: r.get(c, np.nan) for c in columns}
        for p in study.varied:
            rec[p] = _cell(rec.get(p))
        rec["error"] = "" if not isinstance(rec.get("error"), str) else rec["error"]
        rec["warnings"] = "" if not isinstance(rec.get("warnings"), str) else rec["warnings"]
        rec["failed"] = bool(rec.get("failed"))
        rec["success"] = _success(rec, study)
        rec["study"] = study.name
        rec["study_fingerprint"] = study.fingerprint
        records.append(rec)
    for p in study.varied:  # (a column of numbers and strings: all text, for Parquet)
        cells = [rec[p] for rec in records]
        numbers = all(isinstance(c, (int, float)) and not isinstance(c, bool) for c in cells)
        if not numbers and not all(isinstance(c, str) for c in cells):
            for rec in records:
                rec[p] = rec[p] if isinstance(rec[p], str) else json.dumps(rec[p])
    df = pd.DataFrame.from_records(records)
    if "sample" in df:
        df["sample"] = df["sample"].astype("Int64")
    return df.reset_index(drop=True)


def _success(rec: dict[str, Any], study: Study) -> bool:
    """Not failed, and every ``[success]`` metric at most its bound (NaN passes: the
    metric does not apply to that controller)."""
    if rec.get("failed"):
        return False
    for col, bound in study.success.items():
        v = rec.get(col)
        if isinstance(v, (int, float)) and not math.isnan(float(v)) and float(v) > bound:
            return False
    return True


def _read(path: Path) -> pd.DataFrame | None:
    pd = _pandas()
    if not path.is_file():
        return None
    try:
        if path.suffix == ".parquet":
            return pd.read_parquet(path)
        # (the keys are hex digits: read as text, never as numbers)
        return pd.read_csv(path, dtype={"run_key": str, "study_fingerprint": str})
    except Exception as exc:
        raise StudyError(
            f"{path}: cannot read the study's output to resume it ({type(exc).__name__}: {exc}); "
            "move it away to start afresh"
        ) from None


def _write(df: pd.DataFrame, path: Path) -> None:
    """Write atomically (a temporary file, then renamed over the output)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    if path.suffix == ".parquet":
        df.to_parquet(tmp, index=False)
    else:
        df.to_csv(tmp, index=False)
    os.replace(tmp, path)


def _previous(path: Path | None, study: Study, retry_failed: bool) -> dict[str, dict[str, Any]]:
    """The rows already in the output, by run key (refused if another study wrote them)."""
    if path is None:
        return {}
    old = _read(path)
    if old is None or old.empty:
        return {}
    for col in ("run_key", "study_fingerprint"):
        if col not in old:
            raise StudyError(
                f"{path}: not the output of a study (no column {col!r}); choose another output file"
            )
    prints = set(old["study_fingerprint"].astype(str))
    if prints != {study.fingerprint}:
        raise StudyError(
            f"{path} holds rows of another study (fingerprint {', '.join(sorted(prints))}; this "
            f"study's is {study.fingerprint}: its base task file, [set], metrics or rest point "
            "differ); move the file away or choose another output"
        )
    rows: dict[str, dict[str, Any]] = {}
    for rec in old.to_dict(orient="records"):
        if retry_failed and bool(rec.get("failed")):
            continue
        rows[str(rec["run_key"])] = rec
    return rows


def _restore(rec: dict[str, Any], run: Run) -> dict[str, Any]:
    """A row read back from the output, with this study's index and parameter values."""
    out = dict(rec)
    out["run_index"] = run.index
    out.update(run.columns)
    for drop in ("success", "study", "study_fingerprint"):
        out.pop(drop, None)
    out["sample"] = run.sample
    return out


class _Bar(ProgressLine):
    """A one-line progress bar of runs on stderr."""

    def __init__(self, total: int, skipped: int, enabled: bool) -> None:
        super().__init__(enabled)
        self.total, self.skipped = total, skipped
        self.done = self.failed = 0
        if enabled and skipped:
            sys.stderr.write(f"resuming: {skipped} of {total + skipped} runs already done\n")

    def update(self, failed: bool, force: bool = False) -> None:
        self.done += 1
        self.failed += failed
        self.show(force or self.done == self.total)

    def show(self, force: bool = False) -> None:
        wall = self.due(force)
        if wall is None:
            return
        frac = self.done / self.total if self.total else 1.0
        left = wall / self.done * (self.total - self.done) if self.done else math.nan
        eta = f"~{left:5.0f} s left" if math.isfinite(left) else ""
        self.draw(
            frac,
            f"{self.done}/{self.total} runs, {self.failed} failed, {wall:5.0f} s {eta}   ",
        )

    def close(self) -> None:
        if self.enabled:
            self.show(force=True)
        self.end()


def tasks_of(study: Study, runs: Sequence[Run]) -> list[RunTask]:
    """The worker's input for each run (its task-file document built here)."""
    return [
        RunTask(
            index=r.index,
            key=r.key,
            seed=r.seed,
            sample=r.sample,
            columns=dict(r.columns),
            law=r.law,
            document=study.document_of(r),
            base_path=study.base.path,
            metrics=study.metrics,
            rest=study.rest,
        )
        for r in runs
    ]


def worker_versions(client: Any) -> dict[str, str]:
    """``{worker address: wbqp version}`` of a Dask client's workers.

    Raises:
        StudyError: a worker cannot import wbqp (install ``wbqp[sweep]`` on every worker).
    """
    try:
        return dict(client.run(_wbqp_version))
    except Exception as exc:
        raise StudyError(
            f"the Dask workers cannot run wbqp ({type(exc).__name__}: {exc}); install the same "
            "wbqp with its sweep extra on every worker (pip install 'wbqp[sweep]'), see "
            "docs/sweep.md"
        ) from None


def _wbqp_version() -> str:
    from .._version import __version__

    return __version__


def sweep(
    study: Study | str | Path,
    client: Any = None,
    *,
    out: str | Path | None = None,
    progress: bool = False,
    retry_failed: bool = False,
    on_row: Callable[[dict[str, Any]], None] | None = None,
) -> pd.DataFrame:
    """Run every run of a study and return one row per run (a ``pandas.DataFrame``).

    Args:
        study: a :class:`wbqp.sweep.study.Study`, a study file or a shipped study's name.
        client: ``None``: the runs one after another in this process; a
            ``dask.distributed.Client``: each run a task on its cluster (a ``LocalCluster``
            or any scheduler, see ``docs/sweep.md``).
        out: the output file (``.parquet`` or ``.csv``), saved as runs complete.  When it
            exists, the runs whose keys it holds are not run again (their rows are kept):
            an interrupted study resumes.  It must have been written by this study (same
            fingerprint: base file, ``[set]``, metrics, rest point).
        progress: a progress bar on stderr.
        retry_failed: run again the runs the output holds as failed.
        on_row: called with each new row once it is saved.

    Returns:
        The study's rows in run order: ``run_index``, ``run_key``, one column per parameter
        (its path; lists as JSON text), ``seed``, ``sample``, ``failed``, ``error``, the
        metrics (:mod:`wbqp.sweep.metrics`), ``ticks``, ``warnings``, ``wall_time_s``,
        ``success``, ``study``, ``study_fingerprint``.  The same study gives the same rows
        serially, on a LocalCluster or on any number of workers, except the measured
        columns (:data:`wbqp.sweep.metrics.MEASURED_COLUMNS`).

    Raises:
        StudyError: a bad study, a bad ``out`` (suffix, written by another study), or
            workers that cannot import wbqp.
    """
    study = load_study(study)
    path = _check_out(out)
    if progress not in (True, False):
        raise StudyError(f"progress must be True or False; got {progress!r:.60}")
    if on_row is not None and not callable(on_row):
        raise StudyError(f"on_row must be None or callable as on_row(row); got {on_row!r:.60}")
    _pandas()
    runs = study.runs()
    old = _previous(path, study, retry_failed)
    rows: dict[str, dict[str, Any]] = {r.key: _restore(old[r.key], r) for r in runs if r.key in old}
    extra = [rec for key, rec in old.items() if key not in {r.key for r in runs}]
    todo = [r for r in runs if r.key not in rows]
    bar = _Bar(len(todo), len(rows), progress)
    last_save = time.perf_counter()

    def save(force: bool) -> None:
        nonlocal last_save
        if path is None or not (force or time.perf_counter() - last_save >= SAVE_EVERY_S):
            return
        df = frame(rows.values(), study)
        if extra:
            pd = _pandas()
            df = pd.concat([df, pd.DataFrame.from_records(extra)], ignore_index=True)
        _write(df, path)
        last_save = time.perf_counter()

    def done(row: dict[str, Any]) -> None:
        rows[row["run_key"]] = row
        bar.update(bool(row["failed"]))
        save(force=False)
        if on_row is not None:
            on_row(row)

    try:
        if client is None:
            for task in tasks_of(study, todo):
                done(run_one(task))
        else:
            _on_dask(client, tasks_of(study, todo), study, done)
    finally:
        bar.close()
        if todo or not (path is not None and path.is_file()):
            save(force=True)
    return frame([rows[r.key] for r in runs], study)


def _on_dask(
    client: Any, tasks: list[RunTask], study: Study, done: Callable[[dict[str, Any]], None]
) -> None:
    """Each run a task on the client's cluster; rows as they complete (a task the cluster
    lost, e.g. a worker that died, becomes a failed row)."""
    try:
        from distributed import as_completed
    except ImportError:  # pragma: no cover - the extra installs it
        raise StudyError(
            "a Dask client needs dask.distributed: pip install 'wbqp[sweep]'"
        ) from None
    if not tasks:
        return
    versions = worker_versions(client)
    from .._version import __version__

    other = {w: v for w, v in versions.items() if v != __version__}
    if other:
        warnings.warn(
            f"wbqp.sweep: workers run other wbqp versions than this one ({__version__}): "
            f"{other}; their rows may differ",
            WBQPWarning,
            stacklevel=3,
        )
    futures = {
        client.submit(run_one, t, key=f"wbqp-run-{study.fingerprint}-{t.key}", pure=False): t
        for t in tasks
    }
    try:
        for fut in as_completed(list(futures)):
            task = futures[fut]
            try:
                row = fut.result()
            except Exception as exc:  # (the task itself catches the run's errors)
                row = {
                    "run_index": task.index,
                    "run_key": task.key,
                    **task.columns,
                    "seed": task.seed,
                    "sample": task.sample,
                    "failed": True,
                    "error": f"{type(exc).__name__}: {exc} (the task was lost on the cluster)",
                    "ticks": 0,
                    "warnings": "",
                    "wall_time_s": np.nan,
                }
            done(row)
            fut.release()
    finally:
        client.cancel([f for f in futures if not f.done()])


def local_client(n_workers: int | None = None) -> Any:
    """A ``dask.distributed.Client`` on a new ``LocalCluster`` of ``n_workers`` processes
    (default: the machine's cores), one thread each (a run is CPU-bound); the workers
    inherit this process's environment (``PYTHONPATH``, ``OPENBLAS_NUM_THREADS``).

    Raises:
        StudyError: ``n_workers`` not a positive integer, or dask.distributed is missing.
    """
    if n_workers is None:
        n_workers = os.cpu_count() or 1
    if isinstance(n_workers, bool) or not isinstance(n_workers, int) or n_workers < 1:
        raise StudyError(f"n_workers must be a positive integer; got {n_workers!r:.60}")
    try:
        from distributed import Client, LocalCluster
    except ImportError:  # pragma: no cover - the extra installs it
        raise StudyError(
            "a LocalCluster needs dask.distributed: pip install 'wbqp[sweep]'"
        ) from None
    cluster = LocalCluster(
        n_workers=n_workers, threads_per_worker=1, processes=True, dashboard_address=":0"
    )
    return Client(cluster)


__all__ = ["OUTPUT_SUFFIXES", "frame", "local_client", "sweep", "tasks_of", "worker_versions"]
