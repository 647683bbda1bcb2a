"""Every-tick judging shared by the closed-loop scenario tests (``test_scenario_*.py``).

:class:`TickJudge` is a simulator ``observer``: on each tick it reads the controller's report
and records what a safe tick must show (no degraded or uncertified level, the returned
torque inside its limits exactly) and what the figures of the run are (binding ticks, the
worst torque margin).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np

import wbqp


@dataclass
class TickJudge:
    """Observer of a :class:`wbqp.CascadeQP` run; ``bad`` lists the ticks that failed."""

    ctrl: wbqp.CascadeQP
    bad: list[str] = field(default_factory=list)
    ticks: int = 0
    bound: int = 0  # ticks with a binding row
    torque_bound: int = 0  # ticks with a binding torque row
    margin: float = np.inf  # worst torque margin to its limits (N m), over every tick
    rows: Counter[str] = field(default_factory=Counter)  # binding row -> ticks it bound on

    def __post_init__(self) -> None:
        self.limits = next(c for c in self.ctrl.constraints if isinstance(c, wbqp.TorqueLimits))

    def __call__(self, t: float, q: np.ndarray) -> None:
        last = self.ctrl.last
        self.ticks += 1
        if last.degraded or last.uncertified:
            self.bad.append(
                f"t = {t:.3f}: degraded {last.degraded}, uncertified {last.uncertified}"
            )
        tau = last.tau[self.limits.dofs]
        margin = float(np.min(np.minimum(self.limits.tau_max - tau, tau - self.limits.tau_min)))
        self.margin = min(self.margin, margin)
        if margin < 0.0:
            self.bad.append(f"t = {t:.3f}: a torque outside its limits by {-margin:.3g} N m")
        if last.active:
            self.bound += 1
            self.torque_bound += any(a.startswith("TorqueLimits") for a in last.active)
            self.rows.update(last.active)

    def check(self) -> None:
        assert not self.bad, self.bad[:5]
