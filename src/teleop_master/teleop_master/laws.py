"""Control laws of the master robot, derived from its target impedance (eq. 17).

Target (eq. 17):  m̄m x'' + c̄m x' + k̄m x = f_h - kf f_e^T.
Plant (eq. 1):    mm x'' + cm x' = tau + f_h.

Solving the target for x'', substituting into the plant with the nominal model (m̂, ĉ) and
the estimates f̂_h, f̂_e^T in place of the true forces gives the impedance law (eq. 18,
with the sign of k̄m x as the derivation gives it, see docs/derivation.md):

    tau_m1 = (ĉ - m̂ c̄/m̄) x' + (m̂/m̄ - 1) f̂_h - (m̂/m̄)(kf f̂_e^T + k̄ x).

Sliding-mode impedance law (eqs. 19-21): the sliding variable is the integral of the
impedance error, which needs no acceleration because ∫ m̄ x'' dt = m̄ (x' - x'(0)):

    s = (x' - x'(0)) + (1/m̄) ∫ (c̄ x' + k̄ x - f̂_h + kf f̂_e^T) dt,
    tau_m2 = tau_m1 - K_g sat(s / φ).

The integral is a forward-Euler sum: J[k+1] = J[k] + dt * g[k], s[k] uses J[k].
Units: rad, rad/s, N·m, kg·m², N·m·s/rad, N·m/rad.
"""
from __future__ import annotations

from dataclasses import dataclass

CONTROLLERS = ("impedance", "smc")


@dataclass(frozen=True)
class ImpedanceParams:
    """Desired (target) inertia m̄, damping c̄ and stiffness k̄ of one side (Table 1)."""

    m_bar: float
    c_bar: float
    k_bar: float


@dataclass(frozen=True)
class NominalModel:
    """The controller's estimate of the plant: m̂ (kg·m²) and ĉ (N·m·s/rad)."""

    m_hat: float
    c_hat: float


@dataclass(frozen=True)
class SlidingParams:
    """Discontinuous gain K_g (N·m) and boundary-layer thickness φ (rad/s, the units of s)."""

    k_g: float
    phi: float


def sat(y: float) -> float:
    """Saturation: y clipped to [-1, 1]."""
    if y > 1.0:
        return 1.0
    if y < -1.0:
        return -1.0
    return y


def sliding_term(p: SlidingParams, s: float) -> float:
    """K_g sat(s / φ): the switching part subtracted from the equivalent control."""
    return p.k_g * sat(s / p.phi)


def target_acceleration(imp: ImpedanceParams, kf: float, x: float, v: float, f_h: float,
                        f_e_T: float) -> float:
    """x'' demanded by the master's target impedance (eq. 17) for the given forces."""
    return (f_h - kf * f_e_T - imp.c_bar * v - imp.k_bar * x) / imp.m_bar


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
