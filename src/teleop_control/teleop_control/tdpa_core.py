"""The port energies and passivity controllers of ``tdpa`` (teleop_control.tdpa):
pure functions of one port, shared by the 1-DOF and the n-joint laws (docs/derivation.md §11,
§14). Units: forces N·m, velocities rad/s, energies J, dt s.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass
class PortEnergy:
    """One port's cumulative energies (J = N·m·rad): into and out of the network, and
    what its passivity controller dissipated."""

    e_in: float = 0.0
    e_out: float = 0.0
    e_pc: float = 0.0

    def add(self, q: float) -> None:
        """Book the step's energy increment q (> 0: into the network)."""
        if q >= 0.0:
            self.e_in += q
        else:
            self.e_out -= q


def impedance_pc(f: float, v: float, w_pre: float, dt: float) -> tuple[float, float]:
    """(F', α): the master's force after its impedance-type PC, F' = F + α v, α >= 0 the
    smallest damping that keeps the step's output energy -F' v dt within ``w_pre`` (J)."""
    out = -f * v * dt
    if out <= w_pre or v == 0.0:
        return f, 0.0
    alpha = (out - w_pre) / (v * v * dt)
    return f + alpha * v, alpha


def admittance_pc(f: float, v: float, w_pre: float, dt: float) -> tuple[float, float]:
    """(v', β): the slave's velocity command after its admittance-type PC, v' = v - β F,
    β >= 0 the smallest that keeps the step's output energy F v' dt within ``w_pre`` (J)."""
    out = f * v * dt
    if out <= w_pre or f == 0.0:
        return v, 0.0
    beta = (out - w_pre) / (f * f * dt)
    return v - beta * f, beta
