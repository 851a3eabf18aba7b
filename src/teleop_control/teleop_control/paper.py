"""The paper's controllers: ``impedance`` (eqs. 18, 23/26) and ``smc`` (eqs. 19-21, 24-27).

Master target (eq. 17):  m̄m x'' + c̄m x' + k̄m x = f_h - kf f_e^T;  plant (eq. 1)
mm x'' + cm x' = tau + f_h. Solving the target for x'', substituting into the plant with
the nominal model (m̂, ĉ) and the estimates f̂_h, f̂_e^T gives the impedance law (eq. 18,
sign of k̄m x as derived, docs/derivation.md):

    tau_m1 = (ĉ - m̂ c̄/m̄) x' + (m̂/m̄ - 1) f̂_h - (m̂/m̄)(kf f̂_e^T + k̄ x).

Slave target (eq. 22): m̄s x̃'' + c̄s x̃' + k̄s x̃ = -f_e, x̃ = x_s - kp x_m^T; the master's
delayed acceleration comes from its target dynamics on delayed data,
a_m^T = (f̂_h^T - kf f̂_e^TT - c̄m x_m^T' - k̄m x_m^T)/m̄m, and (eq. 26)

    tau_s1 = m̂ (kp a_m^T - (f̂_e + c̄s x̃' + k̄s x̃)/m̄s) + ĉ x_s' + f̂_e.

Sliding mode (both sides): s = (x' - x'(0)) + (1/m̄) ∫ g dt with g the acceleration-free
part of the impedance error, tau_2 = tau_1 - K_g sat(s/φ); the integral is a forward-Euler
sum J[k+1] = J[k] + dt g[k], s[k] uses J[k].

Safe states (docs/faults.md): the master drops force feedback (f̂_e^T := 0); the slave
holds x_hold = x_s at its first safe step, drops every master-driven term and the switching
term and freezes its integral.
"""
from __future__ import annotations

from typing import Any
from collections.abc import Mapping

from teleop_plants.laws import (ImpedanceParams, NominalModel, SlidingParams, sliding_term,
                                target_acceleration)
from teleop_plants.schema import nonnegative, positive

from .base import BASE_CSV, ControllerSpec
from .paper_arm import MasterArmImpedanceLaw, SlaveArmImpedanceLaw

IMPEDANCE = {"m_bar": positive, "c_bar": nonnegative, "k_bar": nonnegative}
SLIDING = {"k_g": nonnegative, "phi": positive}
SCHEMA = {"master.impedance": IMPEDANCE, "master.sliding": SLIDING,
          "slave.impedance": IMPEDANCE, "slave.sliding": SLIDING}
# Table 1's target impedances; K_g, φ assumed (README, "Assumptions")
DEFAULTS = {"master.impedance": {"m_bar": 0.1, "c_bar": 0.5, "k_bar": 0.2},
            "master.sliding": {"k_g": 2.0, "phi": 0.5},
            "slave.impedance": {"m_bar": 0.0125, "c_bar": 0.7, "k_bar": 20.0},
            "slave.sliding": {"k_g": 2.0, "phi": 0.5}}


# ---- master (eqs. 17-21) -------------------------------------------------------------------
def master_impedance_torque(nom: NominalModel, imp: ImpedanceParams, kf: float, x: float,
                            v: float, f_h_hat: float, f_e_hat_T: float) -> float:
    """tau_m1 of eq. (18), derived form: m̂ x''_target + ĉ x' - f̂_h."""
    r = nom.m_hat / imp.m_bar
    return ((nom.c_hat - r * imp.c_bar) * v + (r - 1.0) * f_h_hat
            - r * (kf * f_e_hat_T + imp.k_bar * x))


def master_sliding_rate(imp: ImpedanceParams, kf: float, x: float, v: float, f_h_hat: float,
                        f_e_hat_T: float) -> float:
    """g = c̄ x' + k̄ x - f̂_h + kf f̂_e^T, the acceleration-free part of I_m (eq. 20)."""
    return imp.c_bar * v + imp.k_bar * x - f_h_hat + kf * f_e_hat_T


def master_sliding_variable(imp: ImpedanceParams, v: float, v0: float, integral: float) -> float:
    """s_m = (x' - x'(0)) + J / m̄ (eq. 19 integrated by parts)."""
    return (v - v0) + integral / imp.m_bar


# ---- slave (eqs. 22-27) --------------------------------------------------------------------
def tracking_error(kp: float, x_s: float, v_s: float, x_m_T: float,
                   v_m_T: float) -> tuple[float, float]:
    """x̃ = x_s - kp x_m^T and its rate x̃' = x_s' - kp x_m^T'."""
    return x_s - kp * x_m_T, v_s - kp * v_m_T


def slave_impedance_torque(nom: NominalModel, imp: ImpedanceParams, kp: float, v_s: float,
                           x_tilde: float, v_tilde: float, a_m_T: float,
                           f_e_hat: float) -> float:
    """tau_s1 of eq. (26): m̂ x_s''_target + ĉ x_s' + f̂_e."""
    a_target = kp * a_m_T - (f_e_hat + imp.c_bar * v_tilde + imp.k_bar * x_tilde) / imp.m_bar
    return nom.m_hat * a_target + nom.c_hat * v_s + f_e_hat


def slave_impedance_torque_expanded(nom: NominalModel, imp: ImpedanceParams,
                                    master: ImpedanceParams, kp: float, kf: float, x_s: float,
                                    v_s: float, x_m_T: float, v_m_T: float, f_h_hat_T: float,
                                    f_e_hat: float, f_e_hat_TT: float) -> float:
    """Eq. (23) term by term, in the corrected form of docs/derivation.md (for checking)."""
    m, ms, mm = nom.m_hat, imp.m_bar, master.m_bar
    return ((nom.c_hat - m / ms * imp.c_bar) * v_s - m / ms * imp.k_bar * x_s
            + m * kp * (imp.c_bar / ms - master.c_bar / mm) * v_m_T
            + m * kp * (imp.k_bar / ms - master.k_bar / mm) * x_m_T
            + m / mm * kp * f_h_hat_T + (ms - m) / ms * f_e_hat
            - m / mm * kp * kf * f_e_hat_TT)


def slave_sliding_rate(imp: ImpedanceParams, x_tilde: float, v_tilde: float,
                       f_e_hat: float) -> float:
    """g = c̄s x̃' + k̄s x̃ + f̂_e, the acceleration-free part of I_s (eq. 25)."""
    return imp.c_bar * v_tilde + imp.k_bar * x_tilde + f_e_hat


def slave_sliding_variable(imp: ImpedanceParams, v_tilde: float, v_tilde0: float,
                           integral: float) -> float:
    """s_s = (x̃' - x̃'(0)) + J / m̄s (eq. 24 integrated by parts)."""
    return (v_tilde - v_tilde0) + integral / imp.m_bar


# ---- the laws with their state ---------------------------------------------------------------
def _side(values: Mapping[str, Any], side: str):
    sec = values[side]
    return (NominalModel(**sec["nominal"]), ImpedanceParams(**sec["impedance"]),
            SlidingParams(**sec["sliding"]))


class MasterImpedanceLaw:
    """Eq. (18), and with ``smc`` eqs. (19)-(21). State: the sliding integral J and x'(0)."""

    def __init__(self, values: Mapping[str, Any], dt: float, smc: bool):
        self.nominal, self.impedance, self.sliding = _side(values, "master")
        self.kf, self.dt, self.smc = values["scale"]["kf"], dt, smc
        self.integral = 0.0
        self.v0: float | None = None

    def step(self, k, x, v, f_h_hat, remote, safe):
        if self.v0 is None:
            self.v0 = v
        imp, kf = self.impedance, self.kf
        f_e_hat_T = 0.0 if safe else remote.f_e_hat
        s = master_sliding_variable(imp, v, self.v0, self.integral)
        tau = master_impedance_torque(self.nominal, imp, kf, x, v, f_h_hat, f_e_hat_T)
        switching = sliding_term(self.sliding, s) if self.smc else 0.0
        tau -= switching
        self.integral += self.dt * master_sliding_rate(imp, kf, x, v, f_h_hat, f_e_hat_T)
        return tau, f_e_hat_T, (), (s, switching)


class SlaveImpedanceLaw:
    """Eq. (26), and with ``smc`` eqs. (24)-(27). State: J, x̃'(0) and the safe-state hold."""

    def __init__(self, values: Mapping[str, Any], dt: float, smc: bool):
        self.nominal, self.impedance, self.sliding = _side(values, "slave")
        self.master_impedance = ImpedanceParams(**values["master"]["impedance"])
        self.kp, self.kf = values["scale"]["kp"], values["scale"]["kf"]
        self.dt, self.smc = dt, smc
        self.integral = 0.0
        self.v_tilde0: float | None = None   # the master is at rest before its first sample
        self.hold: float | None = None       # x_hold while in the safe state

    def step(self, k, x, v, f_e_hat, remote, safe):
        if self.v_tilde0 is None:
            self.v_tilde0 = v
        imp, kp = self.impedance, self.kp
        if safe:
            if self.hold is None:
                self.hold = x
            x_m_T, v_m_T, f_h_hat_T, f_e_hat_TT = self.hold / kp, 0.0, 0.0, 0.0
            x_tilde, v_tilde = x - self.hold, v
            a_m_T = 0.0
        else:
            self.hold = None
            x_m_T, v_m_T = remote.x_m, remote.v_m
            f_h_hat_T, f_e_hat_TT = remote.f_h_hat, remote.f_e_hat_T
            x_tilde, v_tilde = tracking_error(kp, x, v, x_m_T, v_m_T)
            a_m_T = target_acceleration(self.master_impedance, self.kf, x_m_T, v_m_T,
                                        f_h_hat_T, f_e_hat_TT)
        s = slave_sliding_variable(imp, v_tilde, self.v_tilde0, self.integral)
        tau = slave_impedance_torque(self.nominal, imp, kp, v, x_tilde, v_tilde, a_m_T, f_e_hat)
        switching = sliding_term(self.sliding, s) if self.smc and not safe else 0.0
        tau -= switching
        if not safe:
            self.integral += self.dt * slave_sliding_rate(imp, x_tilde, v_tilde, f_e_hat)
        return (tau, (x_m_T, v_m_T, f_h_hat_T, f_e_hat_TT), (),
                (a_m_T, x_tilde, s, switching))


# the combined CSV of the paper's runs, in the order it has always had
PAPER_CSV = BASE_CSV[:16] + (("a_m_T", "slave", "a_m_T"), ("x_tilde", "slave", "x_tilde")) \
    + BASE_CSV[16:] + (("s_m", "master", "s_m"), ("s_s", "slave", "s_s"))


def _spec(name: str, smc: bool, summary: str) -> ControllerSpec:
    return ControllerSpec(
        name=name, summary=summary, schema=SCHEMA, defaults=DEFAULTS,
        make_master=lambda values, dt: MasterImpedanceLaw(values, dt, smc),
        make_slave=lambda values, dt: SlaveImpedanceLaw(values, dt, smc),
        master_telemetry_fields=("s_m", "switching"),
        slave_telemetry_fields=("a_m_T", "x_tilde", "s_s", "switching"),
        csv_columns=PAPER_CSV, linear=True,
        make_master_arm=lambda values, dt: MasterArmImpedanceLaw(values, dt, smc),
        make_slave_arm=lambda values, dt: SlaveArmImpedanceLaw(values, dt, smc))


CONTROLLERS = (
    _spec("impedance", False, "the paper's impedance law on both sides (eqs. 18, 26)"),
    _spec("smc", True, "the paper's sliding-mode impedance law (eqs. 19-21, 24-27)"),
)

# the paper's controllers, by name (what the report reproduces and compares)
CONTROLLER_NAMES = tuple(spec.name for spec in CONTROLLERS)
