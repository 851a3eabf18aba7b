"""Transparency (Lawrence 1993): the impedance the operator feels, measured and analytic.

Measured: the H1 estimate with coherence γ² of :mod:`teleop_analysis.h1` (the one the
comparison's Bode uses) from a periodic multisine run
(:class:`teleop_plants.operator.Excitation`): one-period rectangular segments from
``t_start`` (chosen in the scenario file after the slave settled on the wall), the first
(the half-period fade-in and the settling after it) discarded. The document states whether
that period is at least the round trip plus :data:`teleop_analysis.h1.SETTLE_S`
(:func:`discard_covers_settling`); γ² shows what is left either way.
Z_t = F_h / V_m uses u = v_m, y = f_h; Z_e = F_e / V_s uses u = v_s, y = f_e.

Analytic: with the hybrid matrix of the loop as implemented (:func:`hybrid_derived`,
[F_h; −V_s] = H [V_m; F_e]) and the environment F_e = Z_e V_s,

    Z_t = (h11 + Δh Z_e) / (1 + h22 Z_e),   Δh = h11 h22 − h12 h21,

so Z_t = h11 in free space (Z_e = 0); against the wall Z_e = b_w + k_w/(jω) while contact
holds. Pure numpy; no ROS, no matplotlib.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..h1 import COHERENCE_MIN, SETTLE_S, FrequencyResponse, h1_estimate, periods_to_discard
from ..hybrid import LoopModel, hybrid_derived

AGREEMENT = 0.05          # |Z_meas − Z_analytic| / |Z_analytic| stated as agreement


def wall_impedance(k_w: float, b_w: float, omega: np.ndarray) -> np.ndarray:
    """Z_e(jω) = b_w + k_w/(jω) of the wall while in contact (N·m·s/rad)."""
    return b_w + k_w / (1j * np.asarray(omega, float))


def transmitted_impedance(H: np.ndarray, z_e: np.ndarray | float) -> np.ndarray:
    """Z_t = (h11 + Δh Z_e)/(1 + h22 Z_e) from hybrid matrices H (n, 2, 2)."""
    h11, h12, h21, h22 = H[:, 0, 0], H[:, 0, 1], H[:, 1, 0], H[:, 1, 1]
    dh = h11 * h22 - h12 * h21
    z_e = np.broadcast_to(np.asarray(z_e, complex), h11.shape)
    return (h11 + dh * z_e) / (1.0 + h22 * z_e)


def analytic_zt(model: LoopModel, omega: np.ndarray, z_e: np.ndarray | float) -> np.ndarray:
    """The analytic Z_t(jω) of the derived linear loop terminated by Z_e."""
    return transmitted_impedance(hybrid_derived(model, omega), z_e)


@dataclass
class Comparison:
    """Measured against analytic at the lines where coherence is high."""

    omega: np.ndarray
    measured: np.ndarray
    analytic: np.ndarray
    coherence: np.ndarray

    @property
    def rel_error(self) -> np.ndarray:
        return np.abs(self.measured - self.analytic) / np.abs(self.analytic)

    @property
    def good(self) -> np.ndarray:
        return self.coherence >= COHERENCE_MIN

    def worst(self) -> tuple[float, float]:
        """(largest relative error, its ω) over the high-coherence lines; NaN if none."""
        if not self.good.any():
            return float("nan"), float("nan")
        e = np.where(self.good, self.rel_error, -np.inf)
        i = int(np.argmax(e))
        return float(e[i]), float(self.omega[i])

    def disagreeing(self, tol: float = AGREEMENT) -> np.ndarray:
        """The high-coherence lines (rad/s) where the relative error exceeds tol."""
        return self.omega[self.good & (self.rel_error > tol)]


def compare(fr: FrequencyResponse, analytic: np.ndarray) -> Comparison:
    return Comparison(fr.omega, fr.H, np.asarray(analytic), fr.coherence)


@dataclass
class Measured:
    """What one excitation run measured, over its averaged periods."""

    zt: FrequencyResponse                  # F_h / V_m
    ze: FrequencyResponse | None           # F_e / V_s (None without contact)
    contact_fraction: float                # of the measured samples, f_e > 0
    max_abs_s: tuple[float, float]         # max |s_m|, |s_s| (rad/s): linear while < φ
    rms_v_m: float                         # rad/s, the master's velocity


def measure(cols, scenario) -> Measured:
    """The H1 estimates of an excitation run's recorded table (its scenario's multisine)."""
    ex = scenario.excitation
    if ex is None:
        raise ValueError("the run has no excitation (excitation.enabled is false)")
    dt = scenario.dt
    skip = 1           # the scenario's design: t_start after the wall settled, one period out
    zt = h1_estimate(cols["v_m"], cols["f_h"], dt, ex.t_start, ex.base, ex.harmonics, skip)
    start = int(round(zt.t_first / dt))
    sel = slice(start, start + zt.segments * zt.samples_per_segment)
    f_e = np.asarray(cols["f_e"])[sel]
    contact = float(np.mean(f_e > 0.0)) if f_e.size else 0.0
    ze = (h1_estimate(cols["v_s"], cols["f_e"], dt, ex.t_start, ex.base, ex.harmonics, skip)
          if contact > 0.0 else None)
    s_m = float(np.max(np.abs(np.asarray(cols["s_m"])[sel])))
    s_s = float(np.max(np.abs(np.asarray(cols["s_s"])[sel])))
    v_m = float(np.sqrt(np.mean(np.square(np.asarray(cols["v_m"])[sel]))))
    return Measured(zt, ze, contact, (s_m, s_s), v_m)


def discard_covers_settling(scenario) -> bool:
    """Whether the one discarded period covers the round trip plus SETTLE_S (the rule of the
    comparison's Bode, :func:`teleop_analysis.h1.periods_to_discard`)."""
    ex = scenario.excitation
    return periods_to_discard(ex.period, (scenario.d1 + scenario.d2) * scenario.dt,
                              SETTLE_S) <= 1


def environment(scenario, condition: str, omega: np.ndarray) -> np.ndarray:
    """Z_e of the condition: 0 in free space, the wall's spring-damper against it."""
    if condition == "free_space":
        return np.zeros(np.shape(omega), complex)
    w = scenario.wall
    return wall_impedance(w.k_w, w.b_w, omega)


def analytic_for(scenario, condition: str, omega: np.ndarray) -> np.ndarray:
    """The analytic Z_t of the run's own linear loop in the condition."""
    return analytic_zt(LoopModel.from_scenario(scenario), omega,
                       environment(scenario, condition, omega))


def comparisons(excitation_runs: dict) -> dict:
    """(controller, condition) -> :class:`Comparison` for every run with an estimate."""
    out = {}
    for (ctrl, cond), r in excitation_runs.items():
        m = r.transparency
        if m is not None:
            out[(ctrl, cond)] = compare(m.zt, analytic_for(r.scenario, cond, m.zt.omega))
    return out
