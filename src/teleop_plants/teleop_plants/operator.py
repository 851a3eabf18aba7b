"""The operator: a spring-damper pulling the master handle along the desired path.

``f_h = K_h (x_d - x_m) + B_h (x_d' - x_m')`` (N·m), a passive termination for the
stability analysis and the simplest model of a hand holding a haptic device.
"""
from __future__ import annotations

from dataclasses import dataclass

from .path import PathParams, desired


@dataclass(frozen=True)
class OperatorParams:
    """Hand stiffness K_h (N·m/rad) and damping B_h (N·m·s/rad)."""

    k_h: float = 50.0
    b_h: float = 5.0


def operator_force(op: OperatorParams, path: PathParams, t: float, x: float, v: float) -> float:
    """The operator's force f_h on the master at time t, position x and velocity v."""
    x_d, v_d = desired(path, t)
    return op.k_h * (x_d - x) + op.b_h * (v_d - v)
