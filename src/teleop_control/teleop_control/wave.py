"""``wave``: wave-variable teleoperation (Niemeyer & Slotine 1991, 2004).

The channel carries waves, not powers. With the wave impedance b (N·m·s/rad) a port with
velocity ẋ and force F has the waves u = (b ẋ + F)/√(2b) and v = (b ẋ - F)/√(2b), and its
power is ẋ F = (u² - v²)/2. The master sends u_m and receives v_m = v_s^T; the slave receives
u_s = u_m^T and sends v_s. Whatever the constant delays, the energy stored in the channel is
½∫(u_m² + v_s²) over the last T1 resp. T2 seconds, never negative: the channel is passive.
Derivation, choices and sources: docs/derivation.md §10.

Master (impedance side: velocity in, force out), at step k with the received wave v:
    F_m = b ẋ_m - √(2b) v,   u_m = √(2b) ẋ_m - v,   tau_m = -F_m.
Slave (admittance side: wave in, velocity command out), with its local PD controller
F_s = k_s (x_sd - x_s) + b_s (ẋ_sd - ẋ_s) and the transform ẋ_sd = (√(2b) u - F_s)/b,
solved together (one linear equation in F_s):
    F_s = b (k_s (x_sd - x_s) + b_s (√(2/b) u - ẋ_s)) / (b + b_s),
    v_s = u - √(2/b) F_s,   tau_s = F_s.
Options (scenario section ``wave``):
* ``matching``: impedance matching at the slave, b_s := b, so the slave absorbs the incoming
  wave (v_s holds no reflection of u when k_s = 0); then, without delay, the two ports are
  a direct coupling F_m = F_s = k_s (x_m - x_s) + b (ẋ_m - ẋ_s);
* ``filter_hz``: a first-order low-pass y[k] = a y[k-1] + (1 - a) x[k], a = exp(-2π f dt),
  on each received wave (0: off); its gain never exceeds 1, so it only removes wave energy;
* ``integrals``: position drift compensation by wave integrals: the master also sends
  U_m[k] = Σ_{j<k} u_m[j] dt, and the slave's position command is x_sd = x_sd(0) +
  (√(2b) U - P_s)/b with P_s[k] = Σ_{j<k} F_s[j] dt (the integral of its own transform),
  instead of the sum of ẋ_sd. Equal at a constant delay; after lost or late samples the
  integral restores the position information that the held wave lost.
The scheme is derived for kp = kf = 1 (a scaled wave transform is not implemented):
any other scale is refused at load time.

Safe states: the master drops the wave force (F_m = b ẋ_m, damping only); the slave holds
the position where it entered the safe state with its local PD, ẋ_sd = 0, and freezes its
wave integral and P_s (with ``integrals`` the command re-joins the master's when samples
come back).
"""
from __future__ import annotations

import math
from typing import Any
from collections.abc import Mapping

from teleop_plants.schema import ConfigError, boolean, nonnegative, positive

from .base import ControllerSpec
from .joint_lift import PerJoint, gravity
from .wave_core import WaveFilter, master_transform, slave_force, slave_transform, wave_params

SCHEMA = {"wave": {"b": positive, "k_s": nonnegative, "b_s": nonnegative,
                   "matching": boolean, "filter_hz": nonnegative, "integrals": boolean}}
DEFAULTS = {"wave": {"b": 5.0, "k_s": 20.0, "b_s": 1.0, "matching": True, "filter_hz": 10.0,
                     "integrals": True}}


# ---- the laws --------------------------------------------------------------------------------
class MasterWave:
    """Master side. State: the wave filter, the wave integral U_m, the wave energies."""

    def __init__(self, values: Mapping[str, Any], dt: float):
        self.p = wave_params(values)
        self.dt = dt
        self.filter = WaveFilter(self.p["filter_hz"], dt)
        self.u_int = 0.0            # Σ_{j<k} u_m[j] dt
        self.e_sent = 0.0           # Σ ½ u_m² dt
        self.e_recv = 0.0           # Σ ½ v² dt (the wave as used, after the filter)

    def step(self, k, x, v, f_h_hat, remote, safe):
        v_in = self.filter(0.0 if safe else remote.v_w)
        f_m, u_m = master_transform(self.p["b"], v, v_in)
        u_int = self.u_int
        self.u_int += u_m * self.dt
        self.e_sent += 0.5 * u_m * u_m * self.dt
        self.e_recv += 0.5 * v_in * v_in * self.dt
        f_e_hat_T = 0.0 if safe else remote.f_e_hat
        return (-f_m, f_e_hat_T, (u_m, u_int),
                (u_m, v_in, f_m, self.e_sent, self.e_recv))


class SlaveWave:
    """Slave side. State: the position command x_sd, the filters, P_s, the wave energies."""

    def __init__(self, values: Mapping[str, Any], dt: float):
        self.p = wave_params(values)
        self.dt = dt
        self.filter = WaveFilter(self.p["filter_hz"], dt)
        self.int_filter = WaveFilter(self.p["filter_hz"], dt)
        self.x0: float | None = None     # x_sd(0): the slave's initial position
        self.x_sd = 0.0
        self.p_s = 0.0                   # Σ_{j<k} F_s[j] dt
        self.hold: float | None = None
        self.e_sent = 0.0                # Σ ½ v_s² dt
        self.e_recv = 0.0                # Σ ½ u² dt (as used, after the filter)

    def step(self, k, x, v, f_e_hat, remote, safe):
        p, dt = self.p, self.dt
        if self.x0 is None:
            self.x0 = self.x_sd = x
        if safe:
            if self.hold is None:
                self.hold = x
            u_in = self.filter(0.0)     # the wave is dropped; U and P_s are frozen
            f_s = p["k_s"] * (self.hold - x) - p["b_s"] * v
            v_sd = 0.0
            v_s = -math.sqrt(2.0 / p["b"]) * f_s
            x_sd = self.hold
            held = (self.hold, 0.0, 0.0, 0.0)
        else:
            self.hold = None
            u_in = self.filter(remote.u_w)
            u_int = self.int_filter(remote.u_int)
            if p["integrals"]:
                self.x_sd = self.x0 + (math.sqrt(2.0 * p["b"]) * u_int - self.p_s) / p["b"]
            x_sd = self.x_sd
            f_s = slave_force(p["b"], p["k_s"], p["b_s"], u_in, x_sd, x, v)
            v_sd, v_s = slave_transform(p["b"], u_in, f_s)
            held = (remote.x_m, remote.v_m, remote.f_h_hat, remote.f_e_hat_T)
            if not p["integrals"]:
                self.x_sd += v_sd * dt
            self.p_s += f_s * dt
        self.e_sent += 0.5 * v_s * v_s * dt
        self.e_recv += 0.5 * u_in * u_in * dt
        return (f_s, held, (v_s,),
                (u_in, v_s, f_s, x_sd, v_sd, self.e_sent, self.e_recv))


def check(values: Mapping[str, Any]) -> None:
    """Load-time check: the wave scheme is derived for kp = kf = 1."""
    require_unit_scale(values, "wave")


def require_unit_scale(values: Mapping[str, Any], name: str) -> None:
    """ConfigError unless scale.kp = scale.kf = 1 (the passive schemes' derivations)."""
    for key in ("kp", "kf"):
        if values["scale"][key] != 1.0:
            raise ConfigError(f"scale.{key} = {values['scale'][key]!r}: the {name} controller "
                              f"is derived for kp = kf = 1 (docs/derivation.md §10-11); "
                              f"set scale.{key}=1")


# n-joint arms: one wave channel per joint, gravity compensated (teleop_control.joint_lift):
#   tau_m = -F_m + ĝ_m(q_m),   tau_s = F_s + ĝ_s(q_s)   (docs/derivation.md §14)
master_arm = PerJoint(MasterWave, tuple(SCHEMA), "master", gravity)
slave_arm = PerJoint(SlaveWave, tuple(SCHEMA), "slave", gravity)

CONTROLLERS = (
    ControllerSpec(
        name="wave", summary="wave variables (Niemeyer & Slotine 1991, 2004): matching, "
        "filtering, wave integrals", schema=SCHEMA, defaults=DEFAULTS,
        make_master=MasterWave, make_slave=SlaveWave, check=check,
        master_sample_fields=("u_w", "u_int"), slave_sample_fields=("v_w",),
        master_telemetry_fields=("u_w", "v_w", "f_disp", "e_sent", "e_recv"),
        slave_telemetry_fields=("u_w", "v_w", "f_w", "x_sd", "v_sd", "e_sent", "e_recv"),
        make_master_arm=master_arm, make_slave_arm=slave_arm, check_arm=check),
)
