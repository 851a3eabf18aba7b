r"""``tdpa`` in joint space for n-joint arms: a time-delay power network per joint.

The architecture is the 1-DOF one (teleop_control.tdpa, docs/derivation.md §11) in every
joint: the master sends q_m' (and q_m); the slave integrates its command q_sd (through its
admittance PC) and tracks it with a per-joint PD, F_s = K_s (q_sd - q_s) + B_s (q_sd'[k-1]
- q_s'), whose torque goes back and is displayed through the master's impedance PC:

    tau_s = F_s + ĝ_s(q_s),      tau_m = -F_md - B_m q_m' + ĝ_m(q_m),

K_s, B_s, B_m diagonal (the ``tdpa`` lists), ĝ the controller's gravity model only
(teleop_plants.joint_laws.PlanarGravity; why not C q' too: docs/derivation.md §14).

Passivity observers: per joint. The network's passivity statement is on the total port
power q'ᵀF = Σ_i q_i' F_i (W_total = Σ_i W_i >= 0); this network has no path between joints
(joint i's channel carries only joint i's velocity and force: the joints couple in the
robots, M(q), which are outside the network and passive), so it is n one-joint networks in
parallel, and W_i >= 0 for every i is the stricter statement that implies the total one.
Per joint the PC is the 1-DOF one with its unique α_i, β_i (a total observer would have to
choose how to split one deficit among the joints) and the energies travel per joint
(sample fields e_in__<joint>, e_out__<joint>). For n = 1, a constant mass and no gravity
the laws are the 1-DOF laws number for number (test/test_njoint_passive.py).
"""
from __future__ import annotations

from typing import Any
from collections.abc import Mapping

from .tdpa_core import PortEnergy, admittance_pc, impedance_pc
from .wave_arm import gravity_model


def _floats(p: Mapping[str, Any], key: str) -> list[float]:
    return [float(x) for x in p[key]]


def _energies(ports: list[PortEnergy]) -> tuple[list[float], list[float], list[float]]:
    return ([e.e_in for e in ports], [e.e_out for e in ports], [e.e_pc for e in ports])


class MasterArmTDPA:
    """Master ports: display F_s^T through the per-joint impedance PC; book the energies."""

    def __init__(self, values: Mapping[str, Any], dt: float):
        p = values["tdpa"]
        self.b_m, self.pc, self.dt = _floats(p, "b_m"), bool(p["pc"]), float(dt)
        self.ports = [PortEnergy() for _ in self.b_m]
        self.zero = [0.0] * len(self.b_m)
        self.gravity = gravity_model(values, "master")

    def step(self, k, q, v, f_h_hat, model, remote, safe):
        dt = self.dt
        f_c = self.zero if safe else remote.f_c
        g = self.gravity.torque(q)
        tau, f_disp, w_obs, alphas = [], [], [], []
        for i, (x_v, en) in enumerate(zip(v, self.ports)):
            w_pre = remote.e_in[i] - en.e_out
            f, alpha = impedance_pc(f_c[i], x_v, w_pre, dt) if self.pc else (f_c[i], 0.0)
            en.e_pc += alpha * x_v * x_v * dt
            en.add(f * x_v * dt)
            w_obs.append(remote.e_in[i] - en.e_out)
            tau.append((-f - self.b_m[i] * x_v) + g[i])
            f_disp.append(f)
            alphas.append(alpha)
        e_in, e_out, e_pc = _energies(self.ports)
        f_e_hat_T = self.zero if safe else remote.f_e_hat
        return tau, f_e_hat_T, (e_in, e_out), (f_disp, e_in, e_out, w_obs, alphas, e_pc)


class SlaveArmTDPA:
    """Slave ports: integrate the velocity commands through the per-joint admittance PC."""

    def __init__(self, values: Mapping[str, Any], dt: float):
        p = values["tdpa"]
        self.k_s, self.b_s = _floats(p, "k_s"), _floats(p, "b_s")
        self.drift, self.drift_gain = bool(p["drift"]), _floats(p, "drift_gain")
        self.pc, self.dt = bool(p["pc"]), float(dt)
        n = len(self.k_s)
        self.ports = [PortEnergy() for _ in range(n)]
        self.zero = [0.0] * n
        self.x_sd: list[float] | None = None
        self.v_sd = [0.0] * n                 # the previous step's command velocities
        self.hold: list[float] | None = None
        self.gravity = gravity_model(values, "slave")

    def _command(self, i: int, x_sd: float, remote, safe: bool) -> tuple[float, float]:
        """(the velocity command before the PC, the drift term) of joint i."""
        if safe:
            return 0.0, 0.0
        drift = self.drift_gain[i] * (remote.x_m[i] - x_sd) if self.drift else 0.0
        return remote.v_m[i] + drift, drift

    def step(self, k, q, v, f_e_hat, model, remote, safe):
        dt = self.dt
        if self.x_sd is None:
            self.x_sd = list(q)
        if safe:
            if self.hold is None:
                self.hold = list(self.x_sd)
            held = (list(self.hold), self.zero, self.zero, self.zero)
        else:
            self.hold = None
            held = (remote.x_m, remote.v_m, remote.f_h_hat, remote.f_e_hat_T)
        g = self.gravity.torque(q)
        x_sd_k = list(self.x_sd)
        f_c, v_cmds, drifts, w_obs, betas = [], [], [], [], []
        for i, (x, x_v, en) in enumerate(zip(q, v, self.ports)):
            x_sd = x_sd_k[i]
            f_s = self.k_s[i] * (x_sd - x) + self.b_s[i] * (self.v_sd[i] - x_v)
            v_cmd, drift = self._command(i, x_sd, remote, safe)
            w_pre = remote.e_in[i] - en.e_out
            v_sd, beta = admittance_pc(f_s, v_cmd, w_pre, dt) if self.pc else (v_cmd, 0.0)
            en.e_pc += beta * f_s * f_s * dt
            en.add(-f_s * v_sd * dt)
            w_obs.append(remote.e_in[i] - en.e_out)
            self.x_sd[i], self.v_sd[i] = x_sd + v_sd * dt, v_sd
            f_c.append(f_s)
            v_cmds.append(v_sd)
            drifts.append(drift)
            betas.append(beta)
        e_in, e_out, e_pc = _energies(self.ports)
        tau = [f + gg for f, gg in zip(f_c, g)]
        return (tau, held, (f_c, e_in, e_out),
                (f_c, x_sd_k, v_cmds, drifts, e_in, e_out, w_obs, betas, e_pc))
