"""Control laws of the slave robot, derived from its target impedance (eq. 22).

Target (eq. 22):  m̄s x̃'' + c̄s x̃' + k̄s x̃ = -f_e,   x̃ = x_s - kp x_m^T.
Plant (eq. 2):    ms x_s'' + cs x_s' = tau - f_e.

The demanded acceleration is x_s'' = kp x_m^T'' - (f_e + c̄s x̃' + k̄s x̃)/m̄s. The master's
delayed acceleration is not measured: it comes from the master's target dynamics (eq. 17)
evaluated on delayed data, a_m^T = (f̂_h^T - kf f̂_e^TT - c̄m x_m^T' - k̄m x_m^T)/m̄m, with
f̂_e^TT the master's echo of the f̂_e^T it received. With the nominal model and estimates,
the equivalent control (eq. 26) is

    tau_s1 = m̂ (kp a_m^T - (f̂_e + c̄s x̃' + k̄s x̃)/m̄s) + ĉ x_s' + f̂_e,

which expands to eq. (23) with the slave's own c̄s, k̄s and (m̄s - m̂s)/m̄s on f̂_e (see
docs/derivation.md). Sliding-mode law (eqs. 24-27), acceleration-free as on the master:

    s = (x̃' - x̃'(0)) + (1/m̄s) ∫ (c̄s x̃' + k̄s x̃ + f̂_e) dt,   tau_s2 = tau_s1 - K_g sat(s/φ).

The integral is a forward-Euler sum, J[k+1] = J[k] + dt * g[k].
"""
from __future__ import annotations

from teleop_master.laws import ImpedanceParams, NominalModel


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
