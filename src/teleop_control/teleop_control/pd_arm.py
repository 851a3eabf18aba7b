"""``pd`` in joint space for n-joint arms: per-joint PD coupling plus the model's bias.

    tau_m = -K_m (q_m - q_s^T / kp) - B_m q_m' + n̂_m(q_m, q_m'),
    tau_s =  K_s (kp q_m^T - q_s) - B_s q_s' + n̂_s(q_s, q_s'),

K, B diagonal (the ``pd`` section's lists, one gain per joint); n̂ = Ĉ q' + ĝ, the
controller's bias torques (teleop_plants.joint_laws.ArmModel), compensated so that the arms
do not sag under gravity (a plain PD with gravity and Coriolis compensation). Safe states
as the 1-DOF pd (teleop_control.pd). Telemetry: the coupling torque per joint.
"""
from __future__ import annotations

from typing import Any
from collections.abc import Mapping


class MasterArmPD:
    def __init__(self, values: Mapping[str, Any], dt: float):
        g = values["pd"]
        self.k, self.b = [float(x) for x in g["k_m"]], [float(x) for x in g["b_m"]]
        self.kp = float(values["scale"]["kp"])
        self.zero = [0.0] * len(self.k)

    def step(self, k, q, v, f_h_hat, model, remote, safe):
        kp = self.kp
        coupling = self.zero if safe else [
            -kk * (x - xs / kp) for kk, x, xs in zip(self.k, q, remote.x_s)]
        f_e_hat_T = self.zero if safe else remote.f_e_hat
        tau = [(c - b * x_v) + n for c, b, x_v, n in zip(coupling, self.b, v, model.bias)]
        return tau, f_e_hat_T, (), (coupling,)


class SlaveArmPD:
    def __init__(self, values: Mapping[str, Any], dt: float):
        g = values["pd"]
        self.k, self.b = [float(x) for x in g["k_s"]], [float(x) for x in g["b_s"]]
        self.kp = float(values["scale"]["kp"])
        self.zero = [0.0] * len(self.k)
        self.hold: list[float] | None = None

    def step(self, k, q, v, f_e_hat, model, remote, safe):
        kp = self.kp
        if safe:
            if self.hold is None:
                self.hold = list(q)
            held = ([h / kp for h in self.hold], self.zero, self.zero, self.zero)
        else:
            self.hold = None
            held = (remote.x_m, remote.v_m, remote.f_h_hat, remote.f_e_hat_T)
        coupling = [kk * (kp * xm - x) for kk, xm, x in zip(self.k, held[0], q)]
        tau = [(c - b * x_v) + n for c, b, x_v, n in zip(coupling, self.b, v, model.bias)]
        return tau, held, (), (coupling,)
