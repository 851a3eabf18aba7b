"""The operator's target driven by a person: a rate command integrated with limits (pure).

With ``teleop-launch --operator foxglove`` the simulated hand no longer follows the scripted
path: its desired position is this target, which a person moves from Foxglove's Teleop
panel (docs/view.md): x_d of the 1-DOF hand (rad), or an arm's task-space target p_d (x, y
in m). The panel sends a rate command u per axis (rad/s or m/s); the target integrates it,
sampled at the station's period dt:

    r_k     = clip(u, -rate_limit, rate_limit)      while DRIVING, else 0
    x_{k+1} = clip(x_k + r_k dt, low, high)
    v_k     = (x_{k+1} - x_k) / dt

and, within the step, ``x_d(t) = x_k + v_k (t - t_k)``, ``x_d'(t) = v_k`` (so the hand's
target never leaves [low, high], and its velocity is what it actually moves at).

States (:class:`TargetState`):

* ``WAITING``: no command yet; the target stays where it started.
* ``DRIVING``: the newest command is at most ``hold_after`` s old (step time); the target
  moves at its rate.
* ``HOLDING``: the command went stale (the client stopped publishing for more than
  ``hold_after`` s); rate 0, the target stays where it is until a new command comes. A
  client that leaves stops the target at once by a last, zero command (the live view's
  server sends it, teleop_bringup.view.operator_inlet).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum


class TargetState(Enum):
    WAITING = "waiting"
    DRIVING = "driving"
    HOLDING = "holding"


@dataclass(frozen=True)
class TargetLimits:
    """The target's limits: the rate's for every axis, the range per axis or for all.

    Attributes
    ----------
    rate_limit : float
        |r| at most this (rad/s for a joint, m/s for a task-space axis).
    low, high : float or tuple of float
        The target stays in [low, high] (rad or m), one value for every axis or one per
        axis.
    hold_after : float
        A command older than this holds the target (s).
    """

    rate_limit: float = 1.0
    low: float | tuple[float, ...] = -0.5
    high: float | tuple[float, ...] = 2.5
    hold_after: float = 0.5

    def __post_init__(self):
        n = max(len(self._axes(self.low)), len(self._axes(self.high)))
        if 1 < len(self._axes(self.low)) != len(self._axes(self.high)) > 1:
            raise ValueError("low and high: one value, or one per axis each")
        if not (self.rate_limit > 0 and self.hold_after > 0
                and all(lo < hi for lo, hi in map(self.bounds, range(n)))):
            raise ValueError("rate_limit > 0, hold_after > 0 and low < high")

    @staticmethod
    def _axes(v) -> tuple[float, ...]:
        return tuple(v) if isinstance(v, (tuple, list)) else (v,)

    def bounds(self, i: int) -> tuple[float, float]:
        """(low, high) of axis i."""
        lows, highs = self._axes(self.low), self._axes(self.high)
        return lows[i if len(lows) > 1 else 0], highs[i if len(highs) > 1 else 0]


class OperatorTarget:
    """The target of n joints (module doc).

    Parameters
    ----------
    start : tuple of float
        The target at step 0 (rad), clipped into [low, high].
    dt : float
        The station's period (s).
    limits : TargetLimits
        Rate and range limits and the hold time.
    """

    def __init__(self, start: tuple[float, ...], dt: float,
                 limits: TargetLimits = TargetLimits()):
        self.limits, self.dt = limits, dt
        self.position = tuple(self._clip(x, i) for i, x in enumerate(start))   # x_k
        self.velocity = (0.0,) * len(start)                     # v_k (rad/s)
        self.state = TargetState.WAITING
        self.t = 0.0                                             # t_k (s)
        self._x_k = self.position
        self._command = (0.0,) * len(start)
        self._commanded_at = -math.inf
        self.commands = 0               # commands taken
        self.refused = 0                # non-finite or of the wrong width
        self.clipped = 0                # steps at which a limit cut the motion

    def _clip(self, x: float, i: int) -> float:
        low, high = self.limits.bounds(i)
        return min(high, max(low, x))

    def command(self, u: tuple[float, ...], t: float) -> bool:
        """A rate command u (rad/s per joint) taken at step time ``t`` (s); False (and
        counted) if refused: not one finite value per joint."""
        if len(u) != len(self.position) or not all(map(math.isfinite, u)):
            self.refused += 1
            return False
        self._command, self._commanded_at = tuple(u), t
        self.commands += 1
        self.state = TargetState.DRIVING
        return True

    def step(self, t: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """Step k at time ``t`` = t_k (s): (x_k, v_k), and the target advances to x_{k+1}."""
        lim = self.limits
        if self.state is TargetState.DRIVING and t - self._commanded_at > lim.hold_after:
            self.state = TargetState.HOLDING
        x = self.position
        if self.state is TargetState.DRIVING:
            rate = tuple(min(lim.rate_limit, max(-lim.rate_limit, u)) for u in self._command)
            ahead = tuple(xi + ri * self.dt for xi, ri in zip(x, rate))
            nxt = tuple(self._clip(a, i) for i, a in enumerate(ahead))
            if nxt != ahead or rate != self._command:
                self.clipped += 1
            v = tuple((n - xi) / self.dt for n, xi in zip(nxt, x))
        else:
            nxt, v = x, (0.0,) * len(x)
        self.t, self._x_k, self.velocity, self.position = t, x, v, nxt
        return x, v

    def at(self, t: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """x_d(t), x_d'(t) within the last step taken (t in [t_k, t_k + dt], s)."""
        v = self.velocity
        return tuple(xi + vi * (t - self.t) for xi, vi in zip(self._x_k, v)), v
