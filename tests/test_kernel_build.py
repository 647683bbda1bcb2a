"""The kernels' first run (``wbqp._kernel_build``, ``wbqp.warmup``): a fresh environment
answers its first ``compute`` on the general path while the kernels compile in the
background, and switches to them."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

import wbqp
from wbqp import _kernel_build as build_mod
from wbqp import warmup

ROOT = Path(__file__).resolve().parents[1]


class _Done:
    """A background process that has already ended (``subprocess.Popen``'s interface)."""

    def __init__(self, *args, **kwargs):
        self.args = args

    def poll(self):
        return 0


def _fresh_build(monkeypatch, warm):
    """A new build state, the kernels missing from the cache, a process that ends at once, and
    ``warm`` in place of the in-process load."""
    build = build_mod._Build()
    build.POLL_S = 0.0
    build.loader = warm
    monkeypatch.setattr(build_mod, "_BUILD", build)
    monkeypatch.setattr(build_mod, "kernels_cached", lambda: False)
    monkeypatch.setattr(build_mod.subprocess, "Popen", _Done)
    return build


def _ask_until(build, states, limit=2000):
    """``kernels_ready()`` asked until the build reaches one of ``states``; the answers."""
    answers = []
    for _ in range(limit):
        answers.append(build_mod.kernels_ready())
        if build.state in states:
            return answers
        time.sleep(0.001)
    raise AssertionError(f"the build stayed {build.state!r}")


def test_missing_kernels_warn_once_build_in_the_background_and_then_run(monkeypatch):
    loaded = []
    build = _fresh_build(monkeypatch, lambda: loaded.append(True))
    with pytest.warns(wbqp.WBQPWarning, match="background") as caught:
        assert build_mod.kernels_ready() is False  # (found missing)
    assert len(caught) == 1 and build.state == "cold"
    assert build_mod.kernels_ready() is False  # the second ask starts the process
    assert build.state in ("compiling", "loading") and isinstance(build.proc, _Done)
    answers = _ask_until(build, ("ready",))
    assert not any(answers[:-1])  # (the general path until the load is done)
    assert loaded == [True]  # loaded once, in this process (a thread)
    assert build_mod.kernels_ready() is True


def test_a_failed_build_warns_and_leaves_the_general_path(monkeypatch):
    def broken():
        raise RuntimeError("no compiler")

    build = _fresh_build(monkeypatch, broken)
    with pytest.warns(wbqp.WBQPWarning):
        build_mod.kernels_ready()
    build_mod.kernels_ready()
    with pytest.warns(wbqp.WBQPWarning, match="no compiler"):
        _ask_until(build, ("failed",))
    assert build_mod.kernels_ready() is False and build.state == "failed"


def test_warm_up_makes_the_kernels_ready_at_once(monkeypatch):
    build = _fresh_build(monkeypatch, lambda: None)
    monkeypatch.setattr(warmup, "_BUILD", build)
    monkeypatch.setattr(warmup, "_warm_up", lambda: None)
    warmup.warm_up()
    assert build.state == "ready" and build_mod.kernels_ready() is True
    assert build.proc is None  # no background process was needed


def test_controllers_attach_their_kernels_when_the_build_is_done(monkeypatch, arm):
    """Until the kernels are ready a controller computes on the general path; on the tick
    after they are, it runs the fused kernel, with the same torques as a controller that ran
    it from the start (every tick compared)."""
    from conftest import paper_stack

    ready = {"now": False}
    monkeypatch.setattr(wbqp.cascade.controller, "kernels_ready", lambda: ready["now"])
    monkeypatch.setattr(wbqp.closed_form, "kernels_ready", lambda: ready["now"])
    late = wbqp.CascadeQP(arm, paper_stack(), [wbqp.TorqueLimits(arm)])
    late_cf = wbqp.ClosedForm(arm, paper_stack())
    ready["now"] = True
    early = wbqp.CascadeQP(arm, paper_stack(), [wbqp.TorqueLimits(arm)])
    early_cf = wbqp.ClosedForm(arm, paper_stack())
    ready["now"] = False
    rng = np.random.default_rng(7)
    paths = []
    for tick in range(6):
        if tick == 3:
            ready["now"] = True
        q = arm.q0 + 0.1 * rng.standard_normal(arm.nq)
        v = 0.2 * rng.standard_normal(arm.nv)
        tau = late.compute(q, v)
        np.testing.assert_allclose(tau, early.compute(q, v), rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(late_cf.compute(q, v), early_cf.compute(q, v), atol=1e-9)
        np.testing.assert_allclose(late.state.M, early.state.M, rtol=1e-12, atol=1e-12)
        paths.append(late.last.path)
    # ticks 0-3 on the general path (tick 3's end attaches the kernels), then the fused tick
    assert paths[:4] == ["numpy"] * 4 and paths[4:] == ["compiled kernel"] * 2, paths
    assert late._fused is not None and late_cf._fused is not None


def test_the_loader_is_warm_up():
    assert build_mod._BUILD.loader is warmup.warm_up


def test_the_cache_check_falls_back_on_the_index_files(tmp_path, monkeypatch):
    """Where numba's cache internals are not the ones it reads, the check looks for the index
    files numba writes, under ``NUMBA_CACHE_DIR`` when set."""
    monkeypatch.setattr(build_mod, "_fresh_in_cache", lambda dispatcher: None)
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    assert not build_mod.kernels_cached()
    (tmp_path / "wbqp").mkdir()
    for name in build_mod.TICK_KERNELS[:-1]:
        (tmp_path / "wbqp" / f"_kernels.{name}-700.py311.nbi").write_bytes(b"")
    assert not build_mod.kernels_cached()  # the last kernel is not there yet
    (tmp_path / "wbqp" / f"_kernels.{build_mod.TICK_KERNELS[-1]}-1400.py311.nbi").write_bytes(b"")
    assert build_mod.kernels_cached()


def test_every_tick_kernel_is_checked():
    from wbqp import _kernels

    ticks = {n for n in dir(_kernels) if n.startswith("tick_") and callable(getattr(_kernels, n))}
    # (tick_rows runs inside each; the exact active set and the fused ticks' rows and finish
    # after one)
    extra = {"hier_active_set", "finish_tick", "wholebody_hard_rows", "wholebody_finish"}
    assert ticks - {"tick_rows"} | extra == set(build_mod.TICK_KERNELS)


COLD_RUN = textwrap.dedent(
    """
    import json, sys, time, warnings
    t0 = time.perf_counter()
    import numpy as np
    import wbqp
    from wbqp import _kernel_build
    out = {"cached_before": _kernel_build.kernels_cached()}
    arm = wbqp.robots.load("bifurcated")
    def stack():
        return wbqp.Stack(
            wbqp.CartesianImpedance("por1", K=45, B=25),
            wbqp.CartesianImpedance("por2", K=20, B=25, axes="position", target=[0.96, 1.016, 0]),
            wbqp.JointImpedance(K=1.0, B=2.0),
        )
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        c = wbqp.CascadeQP(arm, stack(), [wbqp.TorqueLimits(arm)])
    out["warnings"] = [str(w.message) for w in caught if issubclass(w.category, wbqp.WBQPWarning)]
    ref = wbqp.CascadeQP(arm, stack(), [wbqp.TorqueLimits(arm)], compiled=False)
    t1 = time.perf_counter()
    tau = c.compute(arm.q0, np.zeros(arm.nv))
    out["first_compute_s"] = time.perf_counter() - t1
    out["import_and_build_s"] = t1 - t0
    paths, worst = [c.last.path], float(np.abs(tau - ref.compute(arm.q0, np.zeros(arm.nv))).max())
    rng = np.random.default_rng(3)
    deadline = time.perf_counter() + float(sys.argv[1])
    while time.perf_counter() < deadline and paths.count("compiled kernel") < 20:
        q = arm.q0 + 0.05 * rng.standard_normal(arm.nq)
        v = 0.1 * rng.standard_normal(arm.nv)
        worst = max(worst, float(np.abs(c.compute(q, v) - ref.compute(q, v)).max()))
        paths.append(c.last.path)
        time.sleep(0.002)
    out["until_compiled_s"] = time.perf_counter() - t1
    out["paths"] = {p: paths.count(p) for p in set(paths)}
    out["first_path"] = paths[0]
    out["worst_difference"] = worst
    out["cached_after"] = _kernel_build.kernels_cached()
    print(json.dumps(out))
    """
)


@pytest.mark.slow
def test_a_fresh_environment_answers_at_once_and_compiles_in_the_background(tmp_path):
    """With an empty numba cache (a fresh install): one warning, the first torque from the
    general path, the same torques on every tick, and the fused kernel from the tick after
    the background build is done; the cache then holds every tick kernel."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"), OPENBLAS_NUM_THREADS="1")
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT), env.get("PYTHONPATH")) if p)
    run = subprocess.run(
        [sys.executable, "-c", COLD_RUN, "400"],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert run.returncode == 0, run.stderr[-3000:]
    out = json.loads(run.stdout.strip().splitlines()[-1])
    print(out)
    assert not out["cached_before"] and out["cached_after"]
    assert len(out["warnings"]) == 1 and "warm_up" in out["warnings"][0]
    assert out["first_path"] == "numpy"
    assert out["paths"].get("compiled kernel", 0) >= 20, out["paths"]
    assert out["worst_difference"] < 1e-8
