r"""``wave`` in joint space for n-joint arms: one wave channel per joint, gravity compensated.

The port of each side is (q', F) over the joints, its power q'ᵀF = Σ_i q_i' F_i. With a
diagonal wave impedance B = diag(b_i) (N·m·s/rad, the ``wave.b`` list) the waves of joint i
are the 1-DOF ones (teleop_control.wave, docs/derivation.md §10),

    u_i = (b_i q_i' + F_i)/√(2 b_i),   v_i = (b_i q_i' - F_i)/√(2 b_i),
    q'ᵀF = Σ_i ½ (u_i² - v_i²),

so the channel is n independent 1-DOF wave channels: each stores ½∫u² + ½∫v² over its
delays, never negative, and so does their sum. Per joint and per side the transforms,
the slave's local PD on its command q_sd (k_s, b_s per joint), the impedance matching
(b_s,i := b_i), the first-order wave filter (``filter_hz`` per joint) and the wave
integrals are the 1-DOF ones, computed by the same functions (teleop_control.wave).

With M(q) nothing in the transforms changes (they act at the ports); the robots behind the
ports get gravity compensation only (teleop_plants.joint_laws.PlanarGravity, the
controller's model ĝ = m_scale g):

    tau_m = -F_m + ĝ_m(q_m),        tau_s = F_s + ĝ_s(q_s),

so each robot, M q'' + C q' + D q' = ±F + sigma f, is passive from its port (q'ᵀ(M' - 2C)q'
= 0); cancelling C q' too would leave ½ q'ᵀ M' q', of either sign (docs/derivation.md §14).
For n = 1, a constant mass and no gravity the laws are the 1-DOF laws number for number
(test/test_njoint_passive.py). Safe states as the 1-DOF wave, per joint.
"""
from __future__ import annotations

import math
from typing import Any
from collections.abc import Mapping

from teleop_plants.joint_laws import PlanarGravity

from .wave_core import (WaveFilter, master_transform, slave_force, slave_transform,
                        wave_params)


def gravity_model(values: Mapping[str, Any], side: str) -> PlanarGravity:
    """ĝ of ``side``'s arm with its nominal scale (the controller's model)."""
    arm = values[side]["arm"]
    return PlanarGravity(arm["length"], arm["mass"], arm["com"],
                         float(values["robots"]["gravity"]),
                         float(values[side]["nominal"]["m_scale"]))


def _floats(p: Mapping[str, Any], key: str) -> list[float]:
    return [float(x) for x in p[key]]


class MasterArmWave:
    """Master side, per joint. State: the wave filters, U_m and the wave energies."""

    def __init__(self, values: Mapping[str, Any], dt: float):
        p = wave_params(values)
        self.b = _floats(p, "b")
        self.dt = float(dt)
        self.filters = [WaveFilter(float(hz), dt) for hz in p["filter_hz"]]
        n = len(self.b)
        self.zero = [0.0] * n
        self.u_int, self.e_sent, self.e_recv = [0.0] * n, [0.0] * n, [0.0] * n
        self.gravity = gravity_model(values, "master")

    def step(self, k, q, v, f_h_hat, model, remote, safe):
        dt = self.dt
        v_w = self.zero if safe else remote.v_w
        g = self.gravity.torque(q)
        tau, f_disp, u_out, u_int_out, v_used = [], [], [], [], []
        for i, (b, x_v, flt) in enumerate(zip(self.b, v, self.filters)):
            v_in = flt(v_w[i])
            f_m, u_m = master_transform(b, x_v, v_in)
            u_int_out.append(self.u_int[i])
            self.u_int[i] += u_m * dt
            self.e_sent[i] += 0.5 * u_m * u_m * dt
            self.e_recv[i] += 0.5 * v_in * v_in * dt
            tau.append(-f_m + g[i])
            f_disp.append(f_m)
            u_out.append(u_m)
            v_used.append(v_in)
        f_e_hat_T = self.zero if safe else remote.f_e_hat
        return (tau, f_e_hat_T, (u_out, u_int_out),
                (u_out, v_used, f_disp, list(self.e_sent), list(self.e_recv)))


class SlaveArmWave:
    """Slave side, per joint. State: the commands q_sd, the filters, P_s, the energies."""

    def __init__(self, values: Mapping[str, Any], dt: float):
        p = wave_params(values)
        self.b, self.k_s, self.b_s = _floats(p, "b"), _floats(p, "k_s"), _floats(p, "b_s")
        self.integrals = bool(p["integrals"])
        self.dt = float(dt)
        self.filters = [WaveFilter(float(hz), dt) for hz in p["filter_hz"]]
        self.int_filters = [WaveFilter(float(hz), dt) for hz in p["filter_hz"]]
        n = len(self.b)
        self.zero = [0.0] * n
        self.x0: list[float] | None = None      # q_sd(0): the slave's initial angles
        self.x_sd = [0.0] * n
        self.p_s = [0.0] * n                   # Σ_{j<k} F_s[j] dt
        self.hold: list[float] | None = None
        self.e_sent, self.e_recv = [0.0] * n, [0.0] * n
        self.gravity = gravity_model(values, "slave")

    def _joint(self, i: int, x: float, x_v: float, u_w: float, u_int: float | None):
        """(F_s, v_s, x_sd, v_sd, u_in) of joint i (u_int None: the safe state)."""
        b, k_s, b_s, dt = self.b[i], self.k_s[i], self.b_s[i], self.dt
        if u_int is None:
            u_in = self.filters[i](0.0)     # the wave is dropped; U and P_s are frozen
            f_s = k_s * (self.hold[i] - x) - b_s * x_v
            return f_s, -math.sqrt(2.0 / b) * f_s, self.hold[i], 0.0, u_in
        u_in = self.filters[i](u_w)
        u_int = self.int_filters[i](u_int)
        if self.integrals:
            self.x_sd[i] = self.x0[i] + (math.sqrt(2.0 * b) * u_int - self.p_s[i]) / b
        x_sd = self.x_sd[i]
        f_s = slave_force(b, k_s, b_s, u_in, x_sd, x, x_v)
        v_sd, v_s = slave_transform(b, u_in, f_s)
        if not self.integrals:
            self.x_sd[i] += v_sd * dt
        self.p_s[i] += f_s * dt
        return f_s, v_s, x_sd, v_sd, u_in

    def step(self, k, q, v, f_e_hat, model, remote, safe):
        dt = self.dt
        if self.x0 is None:
            self.x0, self.x_sd = list(q), list(q)
        if safe:
            if self.hold is None:
                self.hold = list(q)
            held = (list(self.hold), self.zero, self.zero, self.zero)
        else:
            self.hold = None
            held = (remote.x_m, remote.v_m, remote.f_h_hat, remote.f_e_hat_T)
        g = self.gravity.torque(q)
        cols: list[list[float]] = [[], [], [], [], []]      # F_s, v_s, x_sd, v_sd, u_in
        for i, (x, x_v) in enumerate(zip(q, v)):
            out = (self._joint(i, x, x_v, 0.0, None) if safe else
                   self._joint(i, x, x_v, remote.u_w[i], remote.u_int[i]))
            for col, value in zip(cols, out):
                col.append(value)
            f_s, v_s, u_in = out[0], out[1], out[4]
            self.e_sent[i] += 0.5 * v_s * v_s * dt
            self.e_recv[i] += 0.5 * u_in * u_in * dt
        f_s, v_s, x_sd, v_sd, u_in = cols
        tau = [f + gg for f, gg in zip(f_s, g)]
        return (tau, held, (v_s,),
                (u_in, v_s, f_s, x_sd, v_sd, list(self.e_sent), list(self.e_recv)))
