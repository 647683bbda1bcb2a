"""A meshcat view of the robot: live playback, task targets, fingertip trails, HTML replays.

The meshcat server is started on 127.0.0.1 only.  Viewer updates never run inside the
control loop: :class:`LivePlayer` takes configurations from a queue in its own thread
and sends at most ``fps`` frames a second, dropping the frames it could not show.
"""

from __future__ import annotations

import queue
import threading
import time
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from .errors import ModelError
from .robot_model import Robot
from .sim import SimLog
from .tasks.base import Task

_TRAIL_COLORS = (0x1F77B4, 0xFF7F0E, 0x2CA02C, 0xD62728)


def _meshcat() -> tuple[Any, Any, Any]:
    try:
        import meshcat
        import meshcat.geometry as g
        from meshcat.animation import Animation
    except ImportError as exc:  # pragma: no cover - meshcat is a dependency
        raise ModelError("the viewer needs meshcat: pip install meshcat") from exc
    return meshcat, g, Animation


class Viewer:
    """Meshcat view of a robot loaded from its URDF visuals.

    Args:
        robot: a robot loaded from a URDF (``Robot.from_urdf`` or ``wbqp.robots.load``).
        zmq_url: connect to a running meshcat server instead of starting one.

    Attributes:
        url: the address to open in a browser (on 127.0.0.1).
    """

    def __init__(self, robot: Robot, *, zmq_url: str | None = None) -> None:
        if robot.urdf_path is None:
            raise ModelError("the viewer draws the URDF's visuals: load the robot from a URDF")
        meshcat, _, _ = _meshcat()
        from pinocchio.visualize import MeshcatVisualizer

        self.robot = robot
        urdf = str(robot.urdf_path)
        kw = {"package_dirs": list(robot.package_dirs)} if robot.package_dirs else {}
        visual = pin.buildGeomFromUrdf(robot.model, urdf, pin.GeometryType.VISUAL, **kw)
        collision = pin.buildGeomFromUrdf(robot.model, urdf, pin.GeometryType.COLLISION, **kw)
        self.meshcat = meshcat.Visualizer(zmq_url=zmq_url)
        self._viz = MeshcatVisualizer(robot.model, collision, visual)
        self._viz.initViewer(viewer=self.meshcat)
        self._viz.loadViewerModel(rootNodeName=robot.name)
        self._visual = visual
        self._vdata = visual.createData()
        self._data = robot.model.createData()
        self._nodes = [
            self._viz.getViewerNodeName(obj, pin.GeometryType.VISUAL)
            for obj in visual.geometryObjects
        ]
        self.show(robot.q0)
        self._focus_on_frames()

    def _focus_on_frames(self) -> None:
        """Aim the camera at the robot's last links (its PORs), not at the world origin."""
        pin.framesForwardKinematics(self.robot.model, self._data, self.robot.q0)
        tips = [
            self._data.oMf[i].translation
            for i, f in enumerate(self.robot.model.frames)
            if f.name.startswith("por")
        ]
        if tips:
            self.focus(np.mean(tips, axis=0))

    def focus(self, target: Any, distance: float = 0.8) -> None:
        """Centre the view on ``target`` (world, m), seen from ``distance`` metres.

        meshcat 0.3 orbits about its origin and has no camera-target command, so the
        drawn content (under ``/meshcat``) is shifted by ``-target`` instead; the grid
        then sits at ``target``.
        """
        import meshcat.transformations as tf

        target = np.asarray(target, dtype=float)
        self.meshcat.set_transform(tf.translation_matrix(-target))
        d = float(distance)
        # meshcat's camera node is y-up: a world offset (x, y, z) is (x, z, -y) there.
        self.meshcat["/Cameras/default/rotated/<object>"].set_property(
            "position", [0.8 * d, 0.45 * d, 0.6 * d]
        )

    @property
    def url(self) -> str:
        return str(self.meshcat.url())

    def _transforms(self, q: np.ndarray) -> list[np.ndarray]:
        pin.forwardKinematics(self.robot.model, self._data, q)
        pin.updateGeometryPlacements(self.robot.model, self._data, self._visual, self._vdata)
        out = []
        for obj, M in zip(self._visual.geometryObjects, self._vdata.oMg, strict=True):
            T = M.homogeneous.copy()
            T[:3, :3] = T[:3, :3] @ np.diag(obj.meshScale)
            out.append(T)
        return out

    def show(self, q: Any) -> None:
        """Draw the robot at configuration ``q``."""
        q = np.asarray(q, dtype=float)
        for node, T in zip(self._nodes, self._transforms(q), strict=True):
            self.meshcat[node].set_transform(T)

    def draw_ground(self, size: float = 3.0) -> None:
        """A grey slab whose top face is the plane ``z = 0`` (the simulated ground)."""
        _, g, _ = _meshcat()
        node = self.meshcat["ground"]
        node.set_object(
            g.Box([size, size, 0.02]), g.MeshLambertMaterial(color=0x9A9A9A, opacity=0.9)
        )
        node.set_transform(pin.SE3(np.eye(3), np.array([0.0, 0.0, -0.01])).homogeneous)

    def draw_targets(self, tasks: Iterable[Task], *, scale: float = 0.05) -> None:
        """A triad at each pose or orientation target, a sphere at each position target."""
        _, g, _ = _meshcat()
        for task in tasks:
            target = getattr(task, "target", None)
            axes = getattr(task, "axes", None)
            if target is None or axes is None or not isinstance(target, pin.SE3):
                continue
            node = self.meshcat["targets"][task.name.replace(":", "_")]
            if axes == "position":
                node.set_object(g.Sphere(0.012), g.MeshLambertMaterial(color=0xFF3333, opacity=0.8))
            else:
                node.set_object(g.triad(scale))
            node.set_transform(target.homogeneous)

    def draw_trails(self, log: SimLog, frames: Sequence[str] | None = None) -> None:
        """The paths of logged frames (e.g. the PORs) as lines."""
        _, g, _ = _meshcat()
        for k, frame in enumerate(frames or sorted(log.positions)):
            pts = np.asarray(log.positions[frame], dtype=np.float32)
            if len(pts) < 2:
                continue
            step = max(1, len(pts) // 2000)
            geom = g.PointsGeometry(pts[::step].T)
            color = _TRAIL_COLORS[k % len(_TRAIL_COLORS)]
            self.meshcat["trails"][frame].set_object(g.Line(geom, g.LineBasicMaterial(color=color)))

    def play(self, log: SimLog, *, speed: float = 1.0, fps: float = 30.0) -> None:
        """Replay a log in (scaled) real time."""
        frames = _frame_indices(log.t, fps / speed)
        t0 = time.perf_counter()
        for i in frames:
            wait = log.t[i] / speed - (time.perf_counter() - t0)
            if wait > 0:
                time.sleep(wait)
            self.show(log.q[i])

    def animation(self, log: SimLog, *, fps: float = 30.0) -> Any:
        """A meshcat animation of the log (``fps`` frames per simulated second)."""
        _, _, Animation = _meshcat()
        anim = Animation(default_framerate=fps)
        for k, i in enumerate(_frame_indices(log.t, fps)):
            with anim.at_frame(self.meshcat, k) as frame:
                for node, T in zip(self._nodes, self._transforms(log.q[i]), strict=True):
                    frame[node].set_transform(T)
        return anim

    def export_html(self, log: SimLog, path: str | Path, *, fps: float = 30.0) -> Path:
        """Write a standalone HTML replay (meshcat animation, works offline) and return its path."""
        self.meshcat.set_animation(self.animation(log, fps=fps), play=True, repetitions=0)
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(self.meshcat.static_html())
        return path

    def close(self) -> None:
        """Stop the meshcat server this viewer started."""
        window = getattr(self.meshcat, "window", None)
        socket = getattr(window, "zmq_socket", None)
        if socket is not None and not socket.closed:
            socket.close(linger=0)  # (nothing left queued to hold the process at its exit)
        proc = getattr(window, "server_proc", None)
        if proc is not None:
            proc.terminate()
            try:
                proc.wait(timeout=5)
            except Exception:  # pragma: no cover - best effort
                proc.kill()

    def __enter__(self) -> Viewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _frame_indices(t: np.ndarray, fps: float) -> list[int]:
    """Indices of the log rows closest to a ``fps`` grid over the log's time span."""
    if len(t) == 0:
        return []
    grid = np.arange(t[0], t[-1] + 1e-12, 1.0 / fps)
    return sorted(set(np.searchsorted(t, grid).clip(0, len(t) - 1).tolist()))


class LivePlayer:
    """Shows configurations pushed from a control loop, in a thread of its own.

    ``push(t, q)`` only copies ``q`` into a one-slot queue (the newest frame wins), so
    the loop never waits for meshcat.  meshcat's socket is not thread-safe: call
    :meth:`close` before using the viewer from another thread again.
    """

    def __init__(self, viewer: Viewer, fps: float = 30.0) -> None:
        self.viewer = viewer
        self.period = 1.0 / fps
        self._queue: queue.Queue[np.ndarray | None] = queue.Queue(maxsize=1)
        self._thread = threading.Thread(target=self._run, name="wbqp-viewer", daemon=True)
        self.frames_shown = 0
        self._thread.start()

    def push(self, t: float, q: np.ndarray) -> None:
        item = np.array(q, dtype=float)
        try:
            self._queue.put_nowait(item)
        except queue.Full:
            try:
                self._queue.get_nowait()
            except queue.Empty:
                pass
            self._queue.put_nowait(item)

    def _run(self) -> None:
        while True:
            q = self._queue.get()
            if q is None:
                return
            start = time.perf_counter()
            self.viewer.show(q)
            self.frames_shown += 1
            rest = self.period - (time.perf_counter() - start)
            if rest > 0:
                time.sleep(rest)

    def close(self) -> None:
        """Show the newest pushed frame, then stop the thread."""
        if self._thread.is_alive():
            self._queue.put(None, timeout=5)
            self._thread.join(timeout=5)


__all__ = ["LivePlayer", "Viewer"]
