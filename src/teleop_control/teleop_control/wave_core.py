"""The wave transforms of ``wave`` (teleop_control.wave): pure functions of one
port, shared by the 1-DOF and the n-joint laws (docs/derivation.md §10, §14).

Units: b in N·m·s/rad, velocities rad/s, forces N·m, waves √(N·m·rad/s).
"""
from __future__ import annotations

import math
from typing import Any
from collections.abc import Mapping


# ---- the transforms (pure) -----------------------------------------------------------------
def master_transform(b: float, v_m: float, v_in: float) -> tuple[float, float]:
    """(F_m, u_m): the master's force toward the channel (N·m) and the wave it sends,
    from its velocity ẋ_m (rad/s) and the received wave v_in (√(N·m·rad/s))."""
    r = math.sqrt(2.0 * b)
    return b * v_m - r * v_in, r * v_m - v_in


def slave_force(b: float, k_s: float, b_s: float, u_in: float, x_sd: float, x_s: float,
                v_s: float) -> float:
    """F_s (N·m) of the slave's PD on the command (x_sd, ẋ_sd) that the transform gives
    for the received wave u_in: the solution of F = k_s e + b_s (ẋ_sd - ẋ_s),
    ẋ_sd = (√(2b) u_in - F)/b."""
    return b * (k_s * (x_sd - x_s) + b_s * (math.sqrt(2.0 / b) * u_in - v_s)) / (b + b_s)


def slave_transform(b: float, u_in: float, f_s: float) -> tuple[float, float]:
    """(ẋ_sd, v_s): the velocity command (rad/s) and the returned wave for the received wave
    u_in and the slave's force F_s."""
    return (math.sqrt(2.0 * b) * u_in - f_s) / b, u_in - math.sqrt(2.0 / b) * f_s


def wave_power(u: float, v: float) -> float:
    """Power through a wave port, (u² - v²)/2 = ẋ F (W = N·m·rad/s)."""
    return 0.5 * (u * u - v * v)


class WaveFilter:
    """First-order low-pass on a received wave, unity DC gain; ``hz`` = 0: pass-through."""

    def __init__(self, hz: float, dt: float):
        self.a = math.exp(-2.0 * math.pi * hz * dt) if hz > 0.0 else 0.0
        self.on = hz > 0.0
        self.y = 0.0

    def __call__(self, x: float) -> float:
        if not self.on:
            return x
        self.y = self.a * self.y + (1.0 - self.a) * x
        return self.y


def wave_params(values: Mapping[str, Any]) -> dict[str, Any]:
    """The ``wave`` section with b_s := b when ``matching`` (values of any shape)."""
    w = dict(values["wave"])
    if w["matching"]:
        w["b_s"] = w["b"]
    return w
