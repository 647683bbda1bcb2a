"""Compliant contacts of the simulated world: spring-damper obstacles under robot frames.

Each contact pushes a robot frame's origin out of a fixed obstacle with a unilateral
spring-damper along the obstacle's normal and a regularised Coulomb friction in the tangent
plane.  :class:`wbqp.sim.Simulator` applies them (``wbqp.sim`` re-exports every class here);
task files describe planes of this kind (``[[sim.ground]]``) without importing the simulator.
The controller does not see them: they are the world, not the model (for the cascade's rigid
contacts see :mod:`wbqp.contacts`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import Any

import numpy as np

from ._params import number_param
from .errors import InvalidTaskError


class Contact(ABC):
    """A compliant contact between a robot frame's origin and a fixed obstacle.

    The force is a unilateral spring-damper along the obstacle's normal, with a
    regularised Coulomb friction force in the tangent plane.

    Args:
        frame: the robot frame whose origin touches the obstacle.
        stiffness: normal stiffness (N/m).
        damping: normal damping (N s/m); the normal force never pulls.
        friction: Coulomb coefficient (0 for none).
        slip_speed: tangential speed (m/s) below which friction grows linearly.
    """

    def __init__(
        self,
        frame: str,
        *,
        stiffness: float = 2000.0,
        damping: float = 20.0,
        friction: float = 0.0,
        slip_speed: float = 1e-3,
    ) -> None:
        kind = type(self).__name__
        if not isinstance(frame, str):
            raise InvalidTaskError(f"{kind}: frame must be a frame name (a string); got {frame!r}")
        where = f"({kind} at {frame!r})"
        gains = {
            name: number_param(value, f"{name} {where}", low=0.0)
            for name, value in (
                ("stiffness", stiffness),
                ("damping", damping),
                ("friction", friction),
            )
        }
        slip = number_param(slip_speed, f"slip_speed {where}", low=0.0, low_open=True)
        self.frame = frame
        self.stiffness = gains["stiffness"]
        self.damping = gains["damping"]
        self.friction = gains["friction"]
        self.slip_speed = slip

    @abstractmethod
    def penetration(self, p: np.ndarray) -> tuple[float, np.ndarray]:
        """Penetration depth (m, > 0 in contact) and the outward unit normal at ``p``."""

    def wrench(self, p: np.ndarray, p_dot: np.ndarray) -> np.ndarray:
        """World-aligned ``[force; moment]`` at the frame origin (the moment is zero)."""
        depth, n = self.penetration(p)
        out = np.zeros(6)
        if depth <= 0.0:
            return out
        vn = float(n @ p_dot)
        fn = max(0.0, self.stiffness * depth - self.damping * vn)
        force = fn * n
        if self.friction > 0.0 and fn > 0.0:
            vt = p_dot - vn * n
            speed = float(np.linalg.norm(vt))
            if speed > 0.0:
                force -= self.friction * fn * min(1.0, speed / self.slip_speed) * vt / speed
        out[:3] = force
        return out


def _point3(value: Any, name: str, owner: str) -> np.ndarray:
    """A 3-vector of finite numbers (a point or a direction of a contact obstacle)."""
    allowed = f"{owner}: {name} must be 3 finite numbers [x, y, z]"
    if isinstance(value, (str, bytes)):
        raise InvalidTaskError(f"{allowed}; got {value!r}")
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidTaskError(f"{allowed}; got {value!r}") from None
    if arr.shape != (3,):
        shape = f" (shape {arr.shape})" if arr.ndim else ""
        raise InvalidTaskError(f"{allowed}; got {value!r}{shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidTaskError(f"{allowed}; got {value!r} (not finite)")
    return arr


class PlaneContact(Contact):
    """A half-space obstacle: the plane through ``point`` with outward ``normal``."""

    def __init__(self, frame: str, point: Sequence[float], normal: Sequence[float], **kw: float):
        super().__init__(frame, **kw)
        pt = _point3(point, "point", "PlaneContact")
        n = _point3(normal, "normal", "PlaneContact")
        norm = float(np.linalg.norm(n))
        if not (np.isfinite(norm) and norm > 0):
            raise InvalidTaskError(
                f"PlaneContact: normal must be a non-zero 3-vector; got {normal!r}"
            )
        self.point = pt
        self.normal = n / norm

    def penetration(self, p: np.ndarray) -> tuple[float, np.ndarray]:
        return float(-(p - self.point) @ self.normal), self.normal


class SphereContact(Contact):
    """A fixed spherical object (``center``, ``radius``) that the frame can press on."""

    def __init__(self, frame: str, center: Sequence[float], radius: float, **kw: float):
        super().__init__(frame, **kw)
        self.center = _point3(center, "center", "SphereContact")
        self.radius = number_param(radius, "SphereContact: radius", low=0.0, low_open=True)

    def penetration(self, p: np.ndarray) -> tuple[float, np.ndarray]:
        d = p - self.center
        dist = float(np.linalg.norm(d))
        n = d / dist if dist > 0 else np.array([0.0, 0.0, 1.0])
        return self.radius - dist, n


__all__ = ["Contact", "PlaneContact", "SphereContact"]
