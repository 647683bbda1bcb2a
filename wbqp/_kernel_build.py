"""Whether the compiled kernels are ready, and their build in the background.

A fresh environment has no compiled kernels: compiling them all takes tens of seconds (once
per install; numba caches them on disk).  So that a first ``compute`` does not wait for that,
a controller asks :func:`kernels_ready` after each tick until it says yes, and meanwhile
computes on the general path (the same torques, from the numpy steps of
:mod:`wbqp.cascade`, slower per tick).  The first time the kernels are found missing, a
background process (``python -m wbqp.warmup``) compiles them into numba's cache; when it
ends, a thread of this process loads them (compiling any the cache could not keep) with the
loader :mod:`wbqp.warmup` registers (:func:`wbqp.warm_up`), and from the next tick on the
controllers run their fused kernels.  A real-time loop calls :func:`wbqp.warm_up` before it
starts, so that every tick runs compiled.

Kept apart from :mod:`wbqp.warmup`, which builds whole controllers to compile the kernels:
the controllers ask this module, which imports none of them.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import threading
import time
import warnings
from collections.abc import Callable
from pathlib import Path

from . import _kernels
from .errors import WBQPWarning

#: The kernels a controller calls per tick (the general path's few small kernels compile in
#: the foreground on first use: about 5 s).
TICK_KERNELS = (
    "tick_cascade",
    "tick_cascade_tree",
    "tick_active_set",
    "tick_platt",
    "tick_platt_tree",
    "tick_wholebody",
    "hier_active_set",
    "finish_tick",
    "wholebody_hard_rows",
    "wholebody_finish",
)


def _fresh_in_cache(dispatcher: object) -> bool | None:
    """Whether numba's cache holds an up-to-date compiled version of ``dispatcher`` for this
    machine (its index matches the source file's stamp, this numba and this CPU); ``None``
    when numba's cache internals are not the ones this reads (then the index files' names
    decide)."""
    try:
        from numba.core.registry import cpu_target

        cache_file = dispatcher._cache._cache_file  # type: ignore[attr-defined]
        load_index = cache_file._load_index
        magic = cpu_target.target_context.codegen().magic_tuple()
    except (ImportError, AttributeError):
        return None
    try:
        overloads = load_index()
    except Exception:  # (an unreadable index: numba recompiles)
        return False
    return any(isinstance(key, tuple) and len(key) > 1 and key[1] == magic for key in overloads)


def kernels_cached() -> bool:
    """Whether numba's on-disk cache already holds the tick kernels (so no compile is due).

    Reads each kernel's cache index (fresh for the source and for this CPU); where numba's
    internals differ, looks for the index files numba writes
    (``_kernels.tick_cascade-<line>.py*.nbi``) next to the module, or under
    ``NUMBA_CACHE_DIR`` when set.
    """
    user = os.environ.get("NUMBA_CACHE_DIR")  # numba then caches only there
    roots = [Path(user)] if user else [Path(_kernels.__file__).parent / "__pycache__"]
    for name in TICK_KERNELS:
        fresh = _fresh_in_cache(getattr(_kernels, name))
        if fresh is None:
            fresh = any(any(r.rglob(f"_kernels.{name}-*.nbi")) for r in roots if r.is_dir())
        if not fresh:
            return False
    return True


class _Build:
    """The kernels' build in this process: unknown, cold (missing; the background process
    starts at the next ask), compiling (the process runs), loading (a thread of this process
    loads them), ready, or failed (the controllers stay on the general path)."""

    #: seconds between two looks at the background process
    POLL_S = 0.05

    def __init__(self) -> None:
        self.state = "unknown"
        self.proc: subprocess.Popen[bytes] | None = None
        self.log: str | None = None  # the background process's output
        self.thread: threading.Thread | None = None
        self.error: BaseException | None = None
        self.next_poll = 0.0
        self.local = threading.local()  # .foreground: warm_up runs in this thread
        #: loads every kernel into this process (wbqp.warm_up, registered by wbqp.warmup)
        self.loader: Callable[[], None] | None = None

    def ready(self) -> bool:
        if self.state == "ready" or getattr(self.local, "foreground", False):
            return True
        return self._advance()

    def _advance(self) -> bool:
        state = self.state
        if state == "unknown":
            from numba import config

            if getattr(config, "DISABLE_JIT", False) or kernels_cached():
                self.state = "ready"
                return True
            self.state = "cold"
            warnings.warn(
                "wbqp: the compiled control kernels are not in numba's cache yet (the first run "
                "after installing); they compile in the background (about 30-60 s, once), and "
                "until then the controllers take the general path: the same torques, slower "
                "ticks. Call wbqp.warm_up() first to wait for them (a real-time loop should)",
                WBQPWarning,
                stacklevel=6,  # (the controller's constructor's caller)
            )
            return False
        if state == "cold":  # (from the second tick on: the first one compiled its own)
            self._start()
            return False
        now = time.perf_counter()
        if state == "compiling" and now >= self.next_poll:
            self.next_poll = now + self.POLL_S
            if self.proc is not None and self.proc.poll() is not None:
                self.thread = threading.Thread(target=self._load, name="wbqp-kernels", daemon=True)
                self.state = "loading"
                self.thread.start()
        elif state == "loading" and self.thread is not None and not self.thread.is_alive():
            if self.error is None:
                self.state = "ready"
                return True
            self.state = "failed"
            warnings.warn(
                f"wbqp: the compiled kernels could not be built ({self.error!r}); the "
                "controllers stay on the general path",
                WBQPWarning,
                stacklevel=4,
            )
        return False

    def _start(self) -> None:
        """The background process that compiles every kernel into numba's cache."""
        package_parent = str(Path(__file__).resolve().parent.parent)
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join(p for p in (package_parent, env.get("PYTHONPATH")) if p)
        env.setdefault("OPENBLAS_NUM_THREADS", "1")
        fd, self.log = tempfile.mkstemp(prefix="wbqp-kernels-", suffix=".log")
        try:
            with os.fdopen(fd, "wb") as log:
                self.proc = subprocess.Popen(
                    [sys.executable, "-m", "wbqp.warmup"],
                    stdin=subprocess.DEVNULL,
                    stdout=log,
                    stderr=log,
                    env=env,
                )
        except OSError:  # (no process to spawn: this process compiles them in a thread)
            self.proc = None
        self.state = "compiling"
        self.next_poll = 0.0
        if self.proc is None:
            self.thread = threading.Thread(target=self._load, name="wbqp-kernels", daemon=True)
            self.state = "loading"
            self.thread.start()

    def _load(self) -> None:
        """Load the kernels into this process (compiling those the cache did not keep)."""
        try:
            if self.loader is None:
                raise RuntimeError("no kernel loader registered (wbqp.warmup is not imported)")
            self.loader()
        except BaseException as exc:  # (reported by the next ready(), on the caller's thread)
            self.error = exc


_BUILD = _Build()


def kernels_ready() -> bool:
    """Whether the controllers may run their compiled kernels now without compiling them on
    this thread.  Cheap once true.

    When numba's cache lacks them, the first call says so (a :class:`wbqp.WBQPWarning`), the
    second starts their compilation in a background process, and once it has ended and a
    thread has loaded them here, calls return ``True``.  Inside :func:`wbqp.warm_up` it is ``True``.
    """
    return _BUILD.ready()
