"""A one-line progress bar on stderr, shared by the simulator and the sweep runner."""

from __future__ import annotations

import sys
import time


class ProgressLine:
    """Redrawn at most every 0.2 s (and when forced), only when ``enabled``."""

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled
        self.t0 = time.perf_counter()
        self._last = 0.0

    def due(self, force: bool = False) -> float | None:
        """The wall time since the start when a redraw is due now, else ``None`` (so that
        a caller builds its text only then)."""
        if not self.enabled:
            return None
        now = time.perf_counter()
        if not force and now - self._last < 0.2:
            return None
        self._last = now
        return now - self.t0

    def draw(self, frac: float, text: str) -> None:
        """``[####    ] text``, the bar filled to ``frac``."""
        sys.stderr.write(f"\r[{'#' * int(30 * frac):<30}] {text}")
        sys.stderr.flush()

    def end(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")
