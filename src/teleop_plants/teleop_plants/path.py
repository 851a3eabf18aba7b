"""The desired path x_d(t) the operator follows in the paper's experiment.

At rest until ``t_rise``, a minimum-jerk rise to ``level`` ending at ``t_rise + rise_time``,
held, a minimum-jerk fall back to 0 starting at ``t_fall`` and lasting ``fall_time``, then
at rest. Minimum jerk keeps x_d, x_d' and x_d'' continuous, so the operator never kicks the
master. Units: rad, rad/s, s.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PathParams:
    t_rise: float = 10.0
    rise_time: float = 12.0
    level: float = 2.0
    t_fall: float = 34.0
    fall_time: float = 12.0


def _min_jerk(u: float) -> tuple[float, float]:
    """s(u) = 10u³ - 15u⁴ + 6u⁵ on [0, 1] and its derivative ds/du, clamped outside."""
    if u <= 0.0:
        return 0.0, 0.0
    if u >= 1.0:
        return 1.0, 0.0
    u2 = u * u
    return u2 * u * (10.0 - 15.0 * u + 6.0 * u2), 30.0 * u2 * (1.0 - 2.0 * u + u2)


def desired(params: PathParams, t: float) -> tuple[float, float]:
    """Desired position (rad) and velocity (rad/s) at time t (s)."""
    # _min_jerk of each segment, its clamped ends without the call (twice a step or more)
    u = (t - params.t_rise) / params.rise_time
    s_up, ds_up = (0.0, 0.0) if u <= 0.0 else (1.0, 0.0) if u >= 1.0 else _min_jerk(u)
    u = (t - params.t_fall) / params.fall_time
    s_dn, ds_dn = (0.0, 0.0) if u <= 0.0 else (1.0, 0.0) if u >= 1.0 else _min_jerk(u)
    x = params.level * (s_up - s_dn)
    v = params.level * (ds_up / params.rise_time - ds_dn / params.fall_time)
    return x, v
