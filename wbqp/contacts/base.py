"""The rigid-contact contract, and ramped activation."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from .._params import number_param
from ..errors import InvalidTaskError
from ..model_state import ModelState
from ..robot_model import Robot


@dataclass
class ContactRows:
    """One contact at one tick (world-aligned, at the contact frame's origin).

    Attributes:
        J: dim x nv contact Jacobian (``[linear; angular]`` rows for a surface contact, the
            linear rows for a point contact), LOCAL_WORLD_ALIGNED.
        drift: ``dJ v`` (dim,).
        velocity: ``J v`` (dim,).
        F, lo, hi: force rows ``lo <= F f <= hi`` on the contact's force ``f`` (dim,) in the
            same world-aligned coordinates (friction, normal force bounds).
        labels: one label per force row.
    """

    J: np.ndarray
    drift: np.ndarray
    velocity: np.ndarray
    F: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    labels: list[str]


class RigidContact(ABC):
    """Base class: a frame held still (``J_c qdd + dJ_c v = -kd J_c v``) by a force ``f``.

    Args:
        frame: the contact frame.
        mu: friction coefficient (> 0) of the linearised (pyramid) friction cone.
        f_min: smallest normal force (N, >= 0): the contact may not pull.
        f_max: largest normal force (N); ``None``: no bound.
        kd: velocity feedback (1/s) of the contact condition: a contact that slides (a
            compliant ground, a start in motion) is brought to rest at this rate.
        name: the contact's name in reports.
    """

    dim: int
    name: str

    def __init__(
        self,
        frame: str,
        mu: float,
        f_min: float = 0.0,
        f_max: float | None = None,
        kd: float = 0.0,
        name: str | None = None,
    ) -> None:
        if not isinstance(frame, str) or not frame:
            raise InvalidTaskError(f"frame must be a non-empty frame name; got {frame!r}")
        if name is not None and (not isinstance(name, str) or not name):
            raise InvalidTaskError(f"name must be a non-empty string or None; got {name!r}")
        self.frame = frame
        self.name = name or frame
        self._mu = number_param(mu, f"{self.name}: mu (friction coefficient)", low=0, low_open=True)
        self.f_min = number_param(f_min, f"{self.name}: f_min (N)", low=0.0)
        self.f_max = (
            None
            if f_max is None
            else number_param(f_max, f"{self.name}: f_max (N)", low=self.f_min, low_open=True)
        )
        self.kd = number_param(kd, f"{self.name}: kd (1/s)", low=0.0)
        # activation: 1 = in contact; a ramp moves the normal force's upper bound
        self._active = True
        self._level = 1.0  # the bound's fraction of its full value
        self._ramp: tuple[float, float, int, int] | None = None  # (start, end, ticks, done)
        self._scale = np.inf  # the bound's full value during a ramp (N)
        self._ramp_token: object | None = None  # (shared by two controllers in a Switch)

    # ----------------------------------------------------------------------------- state
    @property
    def mu(self) -> float:
        """The friction coefficient (read-only: the force rows are built from it once;
        ``f_min``, ``f_max`` and ``kd`` may change between ticks)."""
        return self._mu

    @property
    def active(self) -> bool:
        """Whether the contact holds its frame (and may carry force) at the next tick."""
        return self._active

    @property
    def ramping(self) -> bool:
        return self._ramp is not None

    def activate(self, ramp_ticks: int = 0, force_scale: float | None = None) -> None:
        """Make the contact rigid again; its normal force's upper bound rises from 0 to its
        full value (``f_max``, or ``force_scale``, default the robot's weight) over
        ``ramp_ticks`` control ticks, so the load moves onto it without a torque jump."""
        n = int(number_param(ramp_ticks, "ramp_ticks", low=0, integer=True))
        scale = (
            None
            if force_scale is None
            else number_param(force_scale, "force_scale (N)", low=0.0, low_open=True)
        )
        if self._active and self._ramp is None:
            return  # already in contact: nothing to ramp
        start = 0.0 if not self._active else self._level  # (from mid-release: where it is)
        self._active = True
        if n:
            self._scale = scale if scale is not None else (self.f_max or np.inf)
            self._ramp = (start, 1.0, n, 0)
            self._level = start
        else:
            self._ramp, self._level = None, 1.0

    def deactivate(self, ramp_ticks: int = 0, force_scale: float | None = None) -> None:
        """Release the contact: its normal force's upper bound falls to 0 over ``ramp_ticks``
        ticks (from ``force_scale`` N, default the force it carries now), then the frame is
        free (no contact rows)."""
        n = int(number_param(ramp_ticks, "ramp_ticks", low=0, integer=True))
        scale = (
            None
            if force_scale is None
            else number_param(force_scale, "force_scale (N)", low=0.0, low_open=True)
        )
        if not n:
            self._active, self._ramp, self._level = False, None, 1.0
            return
        self._scale = scale if scale is not None else np.nan  # nan: the present force
        self._ramp = (1.0, 0.0, n, 0)
        self._level = 1.0

    def advance(self, normal_force: float, weight: float, share: float | None = None) -> None:
        """One tick of a ramp (the controller calls this): ``normal_force`` is the last one,
        ``weight`` the robot's weight (the full bound of a contact without ``f_max``), and
        ``share`` the force to assume for a release when none is known yet (default the
        weight)."""
        ramp = self._ramp
        if ramp is None:
            return
        start, end, total, done = ramp
        if np.isnan(self._scale):  # releasing: from the force it carries
            known = float(normal_force) > 0.0
            fallback = float(weight if share is None else share)
            self._scale = float(normal_force) if known else fallback
        if not np.isfinite(self._scale):
            self._scale = float(weight)
        done += 1
        s = done / total
        self._level = start + s * (end - start)
        if done >= total:
            self._ramp = None
            if end == 0.0:
                self._active, self._level = False, 1.0
            else:
                self._level = 1.0
        else:
            self._ramp = (start, end, total, done)

    def normal_upper(self) -> float:
        """The normal force's upper bound at this tick (N; ``inf`` when none)."""
        full = self.f_max if self.f_max is not None else np.inf
        if self._ramp is None:
            return full
        return min(full, self._level * self._scale)

    # ----------------------------------------------------------------------------- rows
    def bind(self, robot: Robot) -> None:
        """Check the contact against a robot (the frame exists)."""
        robot.frame_id(self.frame)

    @abstractmethod
    def rows(self, state: ModelState) -> ContactRows:
        """The contact's Jacobian, drift and force rows at the current tick."""

    @abstractmethod
    def normal_force(self, f: np.ndarray, state: ModelState) -> float:
        """The normal component of a contact force ``f`` (N)."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.frame!r}, mu={self.mu:g}, active={self._active})"
