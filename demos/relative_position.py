"""A task type of your own: the position of one frame relative to another, as an impedance.

    python demos/relative_position.py [--duration 2.0]

``RelativePosition(frame_a, frame_b)`` asks for the world-aligned vector from ``frame_a``'s
origin to ``frame_b``'s, ``x = p_b - p_a``, to behave as a spring-damper around a target:
with ``J = J_b - J_a`` (the linear rows of both frames' LOCAL_WORLD_ALIGNED Jacobians) and
the drift ``dJ v = a_b - a_a`` (their classical accelerations at ``qdd = 0``), its rows are
those of any impedance task (conventions, Eq. 2/4)::

    a = -Omega^-1 (K (x - x_ref) + B xd) - dJ v,    Omega^-1 = J M^-1 J^T (passive)

It is written only against the public contract (``wbqp.Task``, ``wbqp.TaskRows``, the tick's
``wbqp.ModelState``), outside the package. ``CascadeQP`` and every ``ClosedForm`` law take
it. No kernel knows its rows: the fused tick calls its ``rows()`` and takes them as given
(``cascade.last.python_rows == ("por2-por1",)``).

The demo squeezes the bifurcated arm's two fingertips together, from their initial
distance to 2 cm less, as the first priority. POR 1 keeps its position second, and a posture
comes third. It prints the fingertip distance and POR 1's drift.
"""

from __future__ import annotations

import argparse
from collections.abc import Mapping

import numpy as np
from numpy.typing import ArrayLike

import wbqp
from wbqp.sim import Simulator


class RelativePosition(wbqp.Task):
    """Impedance on ``p_b - p_a`` (m, world-aligned), with the passive inertia.

    Args:
        frame_a, frame_b: the two frames.
        K, B: stiffness (N/m) and damping (N s/m), scalars.
        target: the desired ``p_b - p_a`` (3,); ``None``: the value at the first tick.
    """

    def __init__(
        self, frame_a: str, frame_b: str, K: float, B: float, target: ArrayLike | None = None
    ) -> None:
        self.frame_a, self.frame_b = frame_a, frame_b
        self.K, self.B = float(K), float(B)
        self.target = None if target is None else np.asarray(target, dtype=float).copy()
        self.name = f"{frame_b}-{frame_a}"

    @property
    def dim(self) -> int:
        return 3

    @property
    def frames(self) -> tuple[str, ...]:
        return (self.frame_a, self.frame_b)

    def bind(self, robot: wbqp.Robot) -> None:
        for frame in self.frames:
            if frame not in robot.frames:
                raise wbqp.UnknownFrameError(frame, robot.frames)

    def rows(self, state: wbqp.ModelState, wrenches: Mapping[str, np.ndarray]) -> wbqp.TaskRows:
        a_, b_ = state.frame(self.frame_a), state.frame(self.frame_b)
        x = b_.pose.translation - a_.pose.translation
        if self.target is None:
            self.target = x.copy()
        J = b_.J_world[:3] - a_.J_world[:3]
        drift = b_.drift_world[:3] - a_.drift_world[:3]
        error = x - self.target
        f_star = self.B * (J @ state.v) + self.K * error
        omega_inv = J @ state.M_inv @ J.T
        return wbqp.TaskRows(
            J=J,
            drift=drift,
            f_star=f_star,
            omega_inv=omega_inv,
            force=np.zeros(3),
            W=np.eye(3),
            a=-(omega_inv @ f_star) - drift,
            passive=True,
            error=error,
        )


def make_stack(robot: wbqp.Robot, squeeze: float = 0.02) -> tuple[wbqp.Stack, RelativePosition]:
    """The demo's stack: the fingertips' relative position (``squeeze`` m closer), POR 1's
    position, the posture."""
    state = wbqp.ModelState(robot)
    state.update(robot.q0, np.zeros(robot.nv))
    gap = state.frame("por2").pose.translation - state.frame("por1").pose.translation
    width = float(np.linalg.norm(gap))
    grip = RelativePosition("por1", "por2", K=60.0, B=15.0, target=gap * (width - squeeze) / width)
    hold = wbqp.CartesianImpedance("palm", K=45.0, B=25.0, axes="position")
    return wbqp.Stack(grip, hold, wbqp.JointImpedance(K=1.0, B=2.0)), grip


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=2.0, help="simulated seconds")
    args = parser.parse_args(argv)
    robot = wbqp.robots.load("bifurcated")
    stack, grip = make_stack(robot)
    cascade = wbqp.CascadeQP(robot, stack, [wbqp.TorqueLimits(robot)])
    log = Simulator(robot, cascade, log_frames=["por1", "por2", "palm"]).run(args.duration)
    assert grip.target is not None and cascade.last is not None  # (set by the first tick)
    width = np.linalg.norm(log.positions["por2"] - log.positions["por1"], axis=1)
    palm = np.linalg.norm(log.positions["palm"] - log.positions["palm"][0], axis=1)
    print(
        f"fingertip distance {1e3 * width[0]:.1f} mm -> {1e3 * width[-1]:.1f} mm "
        f"(target {1e3 * np.linalg.norm(grip.target):.1f} mm); palm moved at most "
        f"{1e3 * palm.max():.3f} mm; path {cascade.last.path!r}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
