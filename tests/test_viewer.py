"""The meshcat viewer and its HTML replay, seen by a real (headless) browser."""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest

import wbqp
from wbqp.scenarios import regrasp
from wbqp.viewer import LivePlayer, Viewer

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def screenshot(html: Path, out: Path) -> np.ndarray:
    """Render a page in headless Chromium (SwiftShader WebGL) and return its pixels."""
    if CHROMIUM is None:
        pytest.fail("this test needs Debian's chromium: apt-get install chromium (.ci/run does)")
    with tempfile.TemporaryDirectory() as profile:
        subprocess.run(
            [
                CHROMIUM,
                "--headless",
                "--no-sandbox",
                "--use-angle=swiftshader",
                "--enable-unsafe-swiftshader",
                "--disable-background-networking",
                "--disable-component-update",
                "--no-first-run",
                f"--user-data-dir={profile}",
                "--window-size=800,600",
                "--virtual-time-budget=8000",
                f"--screenshot={out}",
                html.resolve().as_uri(),
            ],
            check=True,
            capture_output=True,
            timeout=120,
        )
    import matplotlib.image

    return np.asarray(matplotlib.image.imread(out))[..., :3]


@pytest.fixture(scope="module")
def replay(tmp_path_factory):
    sc = regrasp("platt", duration=0.3)
    log = sc.run()
    d = tmp_path_factory.mktemp("viewer")
    with Viewer(sc.robot) as viewer:
        assert viewer.url.startswith("http://127.0.0.1:")
        viewer.draw_targets(sc.stack.tasks)
        viewer.draw_trails(log, ["por1", "por2"])
        html = viewer.export_html(log, d / "replay.html")
    # the same page without the robot: an empty scene, same camera
    import meshcat

    empty = meshcat.Visualizer()
    try:
        (d / "empty.html").write_text(empty.static_html())
    finally:
        empty.window.server_proc.terminate()
    return d, html


def test_html_replay_is_standalone(replay):
    _, html = replay
    text = html.read_text()
    assert "<script" in text and len(text) > 100_000
    assert "http://" not in text.split("<script", 1)[0]  # nothing fetched before the viewer
    assert 'src="http' not in text  # the viewer's code is inlined: it opens offline


def test_browser_draws_the_robot(replay):
    d, html = replay
    robot = screenshot(html, d / "robot.png")
    empty = screenshot(d / "empty.html", d / "empty.png")
    assert robot.shape == empty.shape
    differ = np.any(np.abs(robot - empty) > 0.1, axis=-1)
    assert differ.mean() > 0.02, f"only {differ.mean():.4f} of the pixels show the robot"
    # the arm's orange finger (URDF material) is on screen
    orange = (
        (robot[..., 0] > 0.7)
        & (robot[..., 1] > 0.3)
        & (robot[..., 1] < 0.7)
        & (robot[..., 2] < 0.3)
    )
    assert orange.sum() > 50


def test_live_player_keeps_only_the_newest_frame(arm):
    """The player never makes the control loop wait and never queues: while a frame is being
    drawn, the frames pushed meanwhile replace one another, and only the newest is shown
    next.  (The viewer's ``show`` is held on its first frame until the loop has pushed all
    200: a player that queued every frame would then show 200, one that blocked ``push``
    would stall the loop.)"""
    import threading

    with Viewer(arm) as viewer:
        drawing, release = threading.Event(), threading.Event()
        shown: list[np.ndarray] = []
        real_show = viewer.show

        def slow_show(q):
            drawing.set()
            release.wait()
            real_show(q)
            shown.append(np.array(q))

        viewer.show = slow_show  # type: ignore[method-assign]
        player = LivePlayer(viewer, fps=1000.0)
        frames = [arm.q0 + 1e-3 * k for k in range(200)]
        player.push(0.0, frames[0])
        assert drawing.wait(timeout=10)  # the first frame is being drawn
        safety = threading.Timer(5.0, release.set)  # (a push that blocks is let go after 5 s)
        safety.start()
        for k in range(1, 200):
            player.push(k * 1e-3, frames[k])
        loop_waited = release.is_set()  # the drawing still held: no push waited for it
        release.set()
        safety.cancel()
        player.close()
        assert not loop_waited
        assert player.frames_shown == len(shown) == 2, len(shown)
        np.testing.assert_array_equal(shown[0], frames[0])
        np.testing.assert_array_equal(shown[-1], frames[-1])  # the newest, not the next one


def test_live_player_shows_at_most_fps_frames_a_second(arm):
    """Pushed at 1 kHz for 0.3 s, a 20 fps player shows about 6 frames (at most one per
    period, plus the last), and the last one it shows is the newest."""
    import time

    with Viewer(arm) as viewer:
        shown: list[np.ndarray] = []
        real_show = viewer.show

        def show(q):
            real_show(q)
            shown.append(np.array(q))

        viewer.show = show  # type: ignore[method-assign]
        player = LivePlayer(viewer, fps=20.0)
        start, k = time.perf_counter(), 0
        while time.perf_counter() - start < 0.3:
            player.push(k * 1e-3, arm.q0 + 1e-4 * k)
            k += 1
            time.sleep(1e-3)
        elapsed = time.perf_counter() - start
        last = arm.q0 + 1e-4 * (k - 1)
        player.close()
        assert k >= 30  # (the loop did push, at up to 1 kHz)
        assert 2 <= len(shown) <= int(elapsed * 20.0) + 2, (len(shown), elapsed)
        np.testing.assert_array_equal(shown[-1], last)


def test_viewer_needs_a_urdf():
    from conftest import random_robot

    with pytest.raises(wbqp.ModelError, match="URDF"):
        Viewer(random_robot(0))
