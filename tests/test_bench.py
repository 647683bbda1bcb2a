"""The benchmark harness runs and writes its table (a smoke test: it asserts no speed)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

import wbqp

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow  # (a subprocess that records the trajectories: 14 s)
def test_bench_quick_writes_every_row(tmp_path):
    out = tmp_path / "results.md"
    proc = subprocess.run(
        [
            sys.executable,
            str(ROOT / "bench" / "run.py"),
            "--quick",
            "--ticks",
            "20",
            "--warmup",
            "5",
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    assert proc.returncode == 0, proc.stderr
    text = out.read_text()
    for solver in wbqp.solvers.native_solvers():
        assert f"CascadeQP 3 levels + limits [{solver}]" in text
    for label in ("ClosedForm platt", "naive cascade", "floor (computeAllTerms"):
        assert label in text
    assert "Machine:" in text and "naive / wbqp" in text
    for robot in ("panda", "talos"):  # the real robots' closed loops
        assert f"| {robot} | CascadeQP" in text and f"{robot}, closed loop: a row binds" in text
        assert any(
            ln.startswith(f"| {robot} | CascadeQP") and "binding ticks only" in ln
            for ln in text.splitlines()
        ), f"{robot}: no binding-tick rows"
    assert "Where the time goes" in text
