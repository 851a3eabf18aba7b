"""The operator of an arm: a task-space spring-damper pulling the tip toward a moving target.

The target p_d(t) (m, in the arm's plane) moves between waypoints (t_i, x_i, y_i) with a
minimum-jerk profile on each segment (position, velocity and acceleration continuous; at
rest at every waypoint), stays at the first waypoint before t_0 and at the last after t_N.
Each segment has a name (``phases``: reach, contact, hold, release, ...), the windows on
which the metrics are computed.

The hand (eq. of teleop_plants.operator, in task space): f = K_h (p_d - p) + B_h (p_d' - p')
(N), applied to the joints as tau_h = J(q)^T f (N·m).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .path import _min_jerk


@dataclass(frozen=True)
class TaskPath:
    """Waypoint times (s, increasing), positions x, y (m) and the name of each segment."""

    times: tuple[float, ...]
    x: tuple[float, ...]
    y: tuple[float, ...]
    phases: tuple[str, ...]

    def __post_init__(self):
        n = len(self.times)
        if not (len(self.x) == len(self.y) == n and len(self.phases) == n - 1 and n >= 2):
            raise ValueError("a task path needs >= 2 waypoints (times, x, y of one length) "
                             "and one phase name per segment")
        if any(b <= a for a, b in zip(self.times, self.times[1:])):
            raise ValueError(f"waypoint times {self.times} are not increasing")

    def target(self, t: float) -> tuple[float, float, float, float]:
        """(x_d, y_d, x_d', y_d') at time t (m, m/s)."""
        times = self.times
        if t <= times[0]:
            return self.x[0], self.y[0], 0.0, 0.0
        if t >= times[-1]:
            return self.x[-1], self.y[-1], 0.0, 0.0
        i = 0
        while t >= times[i + 1]:
            i += 1
        span = times[i + 1] - times[i]
        s, ds = _min_jerk((t - times[i]) / span)
        dx, dy = self.x[i + 1] - self.x[i], self.y[i + 1] - self.y[i]
        return self.x[i] + s * dx, self.y[i] + s * dy, ds * dx / span, ds * dy / span

    def windows(self) -> dict[str, tuple[float, float]]:
        """Phase name -> (start, end) s; a name used twice keeps its first segment."""
        out: dict[str, tuple[float, float]] = {}
        for name, a, b in zip(self.phases, self.times, self.times[1:]):
            out.setdefault(name, (a, b))
        return out


@dataclass(frozen=True)
class TaskOperator:
    """Hand stiffness K_h (N/m) and damping B_h (N·s/m) in task space."""

    k_h: float
    b_h: float

    def force(self, p_d: tuple[float, float, float, float], tip: np.ndarray,
              tip_v: np.ndarray) -> tuple[float, float]:
        """f = K_h (p_d - p) + B_h (p_d' - p') (N) at the tip position and velocity."""
        return (self.k_h * (p_d[0] - tip[0]) + self.b_h * (p_d[2] - tip_v[0]),
                self.k_h * (p_d[1] - tip[1]) + self.b_h * (p_d[3] - tip_v[1]))
