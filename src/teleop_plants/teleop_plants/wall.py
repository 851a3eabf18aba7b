"""The remote environment: a unilateral spring-damper wall at x_w (rad).

``f_e = max(0, K_w (x - x_w) + B_w x')`` while ``x > x_w``, else 0: it pushes back when
penetrated and never pulls (the damping term is clipped so a fast release gives no
suction). f_e is the force the slave exerts on the wall, so it enters eq. (2) as ``-f_e``.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class WallParams:
    """Wall position x_w (rad), stiffness K_w (N·m/rad) and damping B_w (N·m·s/rad)."""

    x_w: float = 1.5
    k_w: float = 1000.0
    b_w: float = 1.0


def wall_force(wall: WallParams, x: float, v: float) -> float:
    """Contact force f_e >= 0 (N·m) at position x and velocity v."""
    penetration = x - wall.x_w
    if penetration <= 0.0:
        return 0.0
    f = wall.k_w * penetration + wall.b_w * v
    return f if f > 0.0 else 0.0
