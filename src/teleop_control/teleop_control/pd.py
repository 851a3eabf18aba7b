"""``pd``: position-position PD coupling with damping injection (P+d).

Each side is pulled toward the other's delayed position by a spring and damped on its own
velocity (the "P+d" controller of Nuño, Ortega, Barabanov, Basañez 2008 and of the
tutorial Nuño, Basañez, Ortega 2011; the damping-injection idea of Lee & Spong 2006),

    tau_m = -K_m (x_m - x_s^T / kp) - B_m x_m',
    tau_s =  K_s (kp x_m^T - x_s) - B_s x_s',

with the gains of the scenario's ``pd`` section (N·m/rad, N·m·s/rad). No force estimate is
used: the operator feels the coupling spring. It is also the example of how to add a
controller (docs/controllers.md).

Damping condition (docs/derivation.md §12, a Lyapunov-Krasovskii functional): the loop with
a passive operator and environment is stable for every round-trip delay up to T̄ if

    4 B_m B_s >= K_m K_s T̄²,   T̄ = T1 + T2 + 2 J dt   (J: the channel's jitter bound).

``damping_check`` says what the load does when it fails: ``warn`` (one line on stderr, the
run goes ahead: the condition is sufficient, not necessary) or ``refuse`` (ConfigError).
With kp != 1 the condition is the same (the slave's equations in x_s / kp have the same
gains). On n-joint arms (``check_arm``) it is checked per joint with the arm's gains,
4 B_m,i B_s,i >= K_m,i K_s,i T̄², and needs K_s = κ K_m (docs/derivation.md §14.3).
Safe states: the master drops the coupling (pure damping), the slave holds its position
x_hold with its spring. Telemetry adds the coupling torque of each side (``coupling``;
CSV columns coupling_m, coupling_s).
"""
from __future__ import annotations

import sys
from typing import Any
from collections.abc import Mapping

from teleop_plants.schema import ConfigError, nonnegative, one_of

from .base import ControllerSpec
from .joint_lift import PerJoint, bias

SCHEMA = {"pd": {"k_m": nonnegative, "b_m": nonnegative, "k_s": nonnegative,
                 "b_s": nonnegative, "damping_check": one_of("warn", "refuse")}}
# equal springs (the operator feels the slave's spring force); met up to a 141 ms round trip
DEFAULTS = {"pd": {"k_m": 20.0, "b_m": 2.0, "k_s": 20.0, "b_s": 1.0, "damping_check": "warn"}}


def delay_bound(values: Mapping[str, Any]) -> float:
    """T̄ = T1 + T2 + 2 J dt (s): the largest round trip a sample can take (loss aside)."""
    ch = values["channel"]
    return ch["T1"] + ch["T2"] + 2 * ch["impairments"]["jitter_steps"] * values["dt"]


def damping_margin(values: Mapping[str, Any]) -> tuple[float, float]:
    """(4 B_m B_s, K_m K_s T̄²) in (N·m·s/rad)²: the condition holds if the first >= the second."""
    g = values["pd"]
    return 4.0 * g["b_m"] * g["b_s"], g["k_m"] * g["k_s"] * delay_bound(values) ** 2


def max_round_trip(values: Mapping[str, Any]) -> float:
    """The largest T̄ (s) the gains meet the condition for: 2 sqrt(B_m B_s / (K_m K_s))."""
    g = values["pd"]
    kk = g["k_m"] * g["k_s"]
    return float("inf") if kk == 0.0 else 2.0 * (g["b_m"] * g["b_s"] / kk) ** 0.5


def check(values: Mapping[str, Any]) -> None:
    """The damping condition at load time: warn or refuse (``pd.damping_check``)."""
    lhs, rhs = damping_margin(values)
    if lhs >= rhs:
        return
    g = values["pd"]
    msg = (f"pd: damping condition fails: 4 b_m b_s = {lhs:.4g} < k_m k_s T² = {rhs:.4g} "
           f"at the round trip T = {delay_bound(values):.4g} s (the gains meet it up to "
           f"{max_round_trip(values):.4g} s; need b_m b_s >= {rhs / 4:.4g}; "
           f"docs/derivation.md §12)")
    if g["damping_check"] == "refuse":
        raise ConfigError(msg)
    print(f"warning: {msg}", file=sys.stderr)


# ---- the condition on n-joint arms (docs/derivation.md §14.3) --------------------------------
ROUNDING = 1e-12     # relative: a condition met with equality is met (4·0.2·0.5 vs 2·20·0.1²)


def springs_proportional(values: Mapping[str, Any]) -> bool:
    """Whether K_s = κ K_m with one κ for every joint (k_s,i k_m,j = k_s,j k_m,i): the
    storage function of the arm derivation needs it (one weight per robot's kinetic energy
    ½ q'ᵀ M(q) q', which couples the joints)."""
    g = values["pd"]
    ks, km = g["k_s"], g["k_m"]
    return all(abs(ks[i] * km[j] - ks[j] * km[i])
               <= ROUNDING * max(ks[i] * km[j], ks[j] * km[i])
               for i in range(len(ks)) for j in range(i + 1, len(ks)))


def arm_damping_margins(values: Mapping[str, Any]) -> list[tuple[float, float]]:
    """Per joint (4 B_m,i B_s,i, K_m,i K_s,i T̄²) in (N·m·s/rad)²: the arm condition holds
    if the first >= the second at every joint and the springs are proportional."""
    g, t2 = values["pd"], delay_bound(values) ** 2
    return [(4.0 * bm * bs, km * ks * t2)
            for bm, bs, km, ks in zip(g["b_m"], g["b_s"], g["k_m"], g["k_s"])]


def check_arm(values: Mapping[str, Any]) -> None:
    """The damping condition of an n-joint arm scenario at load time (lists per joint):
    per joint 4 B_m,i B_s,i >= K_m,i K_s,i T̄², with K_s = κ K_m; warn or refuse."""
    g = values["pd"]
    joints = values["robots"]["joints"]
    if not springs_proportional(values):
        msg = (f"pd: damping condition not established: k_s / k_m differs between joints "
               f"(k_m = {list(g['k_m'])}, k_s = {list(g['k_s'])}); the arm condition needs "
               f"k_s = κ k_m with one κ (docs/derivation.md §14.3)")
    else:
        T = delay_bound(values)
        bad = [(j, lhs, rhs, bm, bs, km, ks) for j, (lhs, rhs), bm, bs, km, ks in zip(
            joints, arm_damping_margins(values), g["b_m"], g["b_s"], g["k_m"], g["k_s"])
            if lhs < rhs * (1.0 - ROUNDING)]
        if not bad:
            return
        parts = []
        for j, lhs, rhs, bm, bs, km, ks in bad:
            t_max = float("inf") if km * ks == 0.0 else 2.0 * (bm * bs / (km * ks)) ** 0.5
            parts.append(f"joint {j}: 4 b_m b_s = {lhs:.4g} < k_m k_s T² = {rhs:.4g} "
                         f"(met up to {t_max:.4g} s)")
        msg = (f"pd: damping condition fails at the round trip T = {T:.4g} s, "
               f"{'; '.join(parts)} (docs/derivation.md §14.3)")
    if g["damping_check"] == "refuse":
        raise ConfigError(msg)
    print(f"warning: {msg}", file=sys.stderr)


class MasterPD:
    def __init__(self, values: Mapping[str, Any], dt: float):
        g = values["pd"]
        self.k, self.b, self.kp = g["k_m"], g["b_m"], values["scale"]["kp"]

    def step(self, k, x, v, f_h_hat, remote, safe):
        coupling = 0.0 if safe else -self.k * (x - remote.x_s / self.kp)
        f_e_hat_T = 0.0 if safe else remote.f_e_hat
        return coupling - self.b * v, f_e_hat_T, (), (coupling,)


class SlavePD:
    def __init__(self, values: Mapping[str, Any], dt: float):
        g = values["pd"]
        self.k, self.b, self.kp = g["k_s"], g["b_s"], values["scale"]["kp"]
        self.hold: float | None = None

    def step(self, k, x, v, f_e_hat, remote, safe):
        if safe:
            if self.hold is None:
                self.hold = x
            held = (self.hold / self.kp, 0.0, 0.0, 0.0)
        else:
            self.hold = None
            held = (remote.x_m, remote.v_m, remote.f_h_hat, remote.f_e_hat_T)
        coupling = self.k * (self.kp * held[0] - x)
        return coupling - self.b * v, held, (), (coupling,)


# n-joint arms: the coupling per joint plus the model's bias torques n̂ = Ĉ q' + ĝ, so the
# arms do not sag (teleop_control.joint_lift):
#   tau_m = -K_m (q_m - q_s^T / kp) - B_m q_m' + n̂_m,   tau_s = K_s (kp q_m^T - q_s) - B_s q_s' + n̂_s
master_arm = PerJoint(MasterPD, tuple(SCHEMA), "master", bias)
slave_arm = PerJoint(SlavePD, tuple(SCHEMA), "slave", bias)

CONTROLLERS = (
    ControllerSpec(name="pd", summary="position-position PD coupling with damping injection "
                   "(Nuño et al. 2011; Lee & Spong 2006)",
                   schema=SCHEMA, defaults=DEFAULTS, make_master=MasterPD,
                   make_slave=SlavePD, check=check,
                   master_telemetry_fields=("coupling",),
                   slave_telemetry_fields=("coupling",),
                   make_master_arm=master_arm, make_slave_arm=slave_arm,
                   check_arm=check_arm),
)
