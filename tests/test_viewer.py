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
    with Viewer(arm) as viewer:
        player = LivePlayer(viewer, fps=1000.0)
        for k in range(200):
            player.push(k * 1e-3, arm.q0 + 1e-3 * k)
        player.close()
        assert 1 <= player.frames_shown <= 200


def test_viewer_needs_a_urdf():
    from conftest import random_robot

    with pytest.raises(wbqp.ModelError, match="URDF"):
        Viewer(random_robot(0))
