"""Per-call timing for the benchmarks (``bench/run.py`` and ``wbqp bench``)."""

from __future__ import annotations

import gc
import time
from collections.abc import Callable

import numpy as np


def time_calls(f: Callable[[int], object], n: int, warmup: int) -> np.ndarray:
    """Call ``f(i)`` ``warmup`` times, then time ``n`` calls with garbage collection off;
    returns the times in microseconds."""
    for i in range(warmup):
        f(i)
    out = np.empty(n)
    gc.collect()
    gc.disable()
    try:
        for i in range(n):
            t0 = time.perf_counter()
            f(i)
            out[i] = time.perf_counter() - t0
    finally:
        gc.enable()
    return out * 1e6
