r"""The paper's laws in joint space for n-joint arms, M(q) as the nominal model.

Robots: M(q) q'' + n(q, q') + D q' = tau + f_h (master), = tau - f_e (slave), with
n = C q' + g; the controllers' model M̂, n̂, D̂ (teleop_plants.joint_laws.ArmModel).
Targets, diagonal per joint (M̄ = diag(m̄), C̄ = diag(c̄), K̄ = diag(k̄)):

    master (17):  M̄m q_m'' + C̄m q_m' + K̄m (q_m - q_0) = f_h - kf f_e^T
    slave  (22):  M̄s x̃''  + C̄s x̃'  + K̄s x̃  = -f_e,      x̃ = q_s - kp q_m^T

Solving each target for the acceleration and substituting into the robot with the model
and the estimates (docs/derivation.md, "n joints") gives the impedance laws

    tau_m1 = M̂(q_m) a_m + n̂_m + D̂_m q_m' - f̂_h,
        a_m = M̄m^-1 (f̂_h - kf f̂_e^T - C̄m q_m' - K̄m q_m)                       (18)
    tau_s1 = M̂(q_s) a_s + n̂_s + D̂_s q_s' + f̂_e,
        a_s = kp a_m^T - M̄s^-1 (f̂_e + C̄s x̃' + K̄s x̃),
        a_m^T = M̄m^-1 (f̂_h^T - kf f̂_e^TT - C̄m q_m^T' - K̄m q_m^T)               (26)

(the master's spring is about its start q_0 = robots.q0: the paper's x_m is measured from
its start, 0, and an arm does not start at q = 0; K̄m q_m below stands for K̄m (q_m - q_0)),
which for n = 1, M̂ = m̂ constant, n̂ = 0 and q_0 = 0 are eqs. (18) and (26) term by term
(test/test_momentum.py checks it against teleop_control.paper). With an exact model the
closed loop is q'' = a + M^-1 (f - f̂): the target holds up to the estimation error, seen
through M(q)^-1 (which couples the joints).

Sliding mode per joint (19)-(21), (24)-(27): s = (x' - x'(0)) + M̄^-1 ∫ g dt with g the
acceleration-free part of the target error (g_m = C̄m q' + K̄m q - f̂_h + kf f̂_e^T,
g_s = C̄s x̃' + K̄s x̃ + f̂_e), tau_2 = tau_1 - K_g sat(s/φ) element by element; forward-Euler
integral. Safe states as the 1-DOF laws (teleop_control.paper).
"""
from __future__ import annotations

from typing import Any
from collections.abc import Mapping

from teleop_plants.joint_laws import mat_vec


def _lists(section: Mapping[str, Any], *keys: str) -> tuple[list[float], ...]:
    return tuple([float(x) for x in section[k]] for k in keys)


def _switching(k_g, phi, s) -> list[float]:
    """K_g sat(s/φ) per joint."""
    out = []
    for kg, p, x in zip(k_g, phi, s):
        y = x / p
        out.append(kg * (1.0 if y > 1.0 else -1.0 if y < -1.0 else y))
    return out


class MasterArmImpedanceLaw:
    """Eq. (18) in joint space, with ``smc`` eqs. (19)-(21) per joint (vectors: lists)."""

    def __init__(self, values: Mapping[str, Any], dt: float, smc: bool):
        side = values["master"]
        self.m_bar, self.c_bar, self.k_bar = _lists(side["impedance"], "m_bar", "c_bar",
                                                    "k_bar")
        self.k_g, self.phi = _lists(side["sliding"], "k_g", "phi")
        self.kf, self.dt, self.smc = float(values["scale"]["kf"]), float(dt), smc
        self.q0 = [float(x) for x in values["robots"]["q0"]]
        self.zero = [0.0] * len(self.m_bar)
        self.integral = list(self.zero)
        self.v0: list[float] | None = None

    def step(self, k, q, v, f_h_hat, model, remote, safe):
        if self.v0 is None:
            self.v0 = list(v)
        kf = self.kf
        f_e_hat_T = self.zero if safe else remote.f_e_hat
        g = [c * x_v + kk * (x - x0) - fh + kf * fe for c, x_v, kk, x, x0, fh, fe in zip(
            self.c_bar, v, self.k_bar, q, self.q0, f_h_hat, f_e_hat_T)]
        acc = [-gg / m for gg, m in zip(g, self.m_bar)]
        s = [(x_v - x0) + J / m for x_v, x0, J, m in zip(v, self.v0, self.integral, self.m_bar)]
        switching = _switching(self.k_g, self.phi, s) if self.smc else self.zero
        tau = [(((a + b) + d * x_v) - fh) - w for a, b, d, x_v, fh, w in zip(
            mat_vec(model.M, acc), model.bias, model.damping, v, f_h_hat, switching)]
        dt = self.dt
        self.integral = [J + dt * gg for J, gg in zip(self.integral, g)]
        return tau, f_e_hat_T, (), (s, switching)


class SlaveArmImpedanceLaw:
    """Eq. (26) in joint space, with ``smc`` eqs. (24)-(27) per joint (vectors: lists)."""

    def __init__(self, values: Mapping[str, Any], dt: float, smc: bool):
        side, master = values["slave"], values["master"]["impedance"]
        self.m_bar, self.c_bar, self.k_bar = _lists(side["impedance"], "m_bar", "c_bar",
                                                    "k_bar")
        self.mm_bar, self.mc_bar, self.mk_bar = _lists(master, "m_bar", "c_bar", "k_bar")
        self.k_g, self.phi = _lists(side["sliding"], "k_g", "phi")
        self.kp, self.kf = float(values["scale"]["kp"]), float(values["scale"]["kf"])
        self.dt, self.smc = float(dt), smc
        self.q0_m = [float(x) for x in values["robots"]["q0"]]   # the master's start
        self.zero = [0.0] * len(self.m_bar)
        self.integral = list(self.zero)
        self.v_tilde0: list[float] | None = None
        self.hold: list[float] | None = None

    def step(self, k, q, v, f_e_hat, model, remote, safe):
        if self.v_tilde0 is None:
            self.v_tilde0 = list(v)          # the master is at rest before its first sample
        kp, kf, zero = self.kp, self.kf, self.zero
        if safe:
            if self.hold is None:
                self.hold = list(q)
            x_m_T, v_m_T, f_h_hat_T, f_e_hat_TT = [h / kp for h in self.hold], zero, zero, zero
            x_tilde = [x - h for x, h in zip(q, self.hold)]
            v_tilde, a_m_T = list(v), zero
        else:
            self.hold = None
            x_m_T, v_m_T = remote.x_m, remote.v_m
            f_h_hat_T, f_e_hat_TT = remote.f_h_hat, remote.f_e_hat_T
            x_tilde = [x - kp * xm for x, xm in zip(q, x_m_T)]
            v_tilde = [x_v - kp * vm for x_v, vm in zip(v, v_m_T)]
            a_m_T = [(fh - kf * fe - c * vm - kk * (xm - x0)) / m
                     for fh, fe, c, vm, kk, xm, x0, m in zip(
                         f_h_hat_T, f_e_hat_TT, self.mc_bar, v_m_T, self.mk_bar, x_m_T,
                         self.q0_m, self.mm_bar)]
        g = [c * vt + kk * xt + fe for c, vt, kk, xt, fe in zip(
            self.c_bar, v_tilde, self.k_bar, x_tilde, f_e_hat)]
        acc = [kp * am - gg / m for am, gg, m in zip(a_m_T, g, self.m_bar)]
        s = [(vt - v0) + J / m for vt, v0, J, m in zip(v_tilde, self.v_tilde0, self.integral,
                                                      self.m_bar)]
        switching = (_switching(self.k_g, self.phi, s) if self.smc and not safe else zero)
        tau = [(((a + b) + d * x_v) + fe) - w for a, b, d, x_v, fe, w in zip(
            mat_vec(model.M, acc), model.bias, model.damping, v, f_e_hat, switching)]
        if not safe:
            dt = self.dt
            self.integral = [J + dt * gg for J, gg in zip(self.integral, g)]
        return tau, (x_m_T, v_m_T, f_h_hat_T, f_e_hat_TT), (), (a_m_T, x_tilde, s, switching)
