"""Transparency (Lawrence 1993): the impedance the operator feels, measured and analytic.

Measured: the H1 estimate of a frequency response from a periodic multisine run
(:class:`teleop_plants.operator.Excitation`). The record after ``t_start`` is cut into
segments of exactly one period P (a whole number of samples); the first (the half-period
fade-in and the settling after it) is discarded; each remaining segment gets a rectangular
window (no taper is needed: every signal of a linear system in periodic steady state is
periodic in P, so the excited lines fall on DFT bins without leakage) and no overlap. At
each excited line k·ω_0, over the M segments,

    H1 = Σ conj(U_m) Y_m / Σ |U_m|²,    γ² = |Σ conj(U_m) Y_m|² / (Σ |U_m|² Σ |Y_m|²).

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

from ..hybrid import LoopModel, hybrid_derived

COHERENCE_MIN = 0.99      # lines with γ² at least this are compared with the analytic Z_t
AGREEMENT = 0.05          # |Z_meas − Z_analytic| / |Z_analytic| stated as agreement


@dataclass
class FrequencyResponse:
    """An H1 estimate at the excited lines."""

    omega: np.ndarray          # rad/s
    H: np.ndarray              # complex, units of y/u
    coherence: np.ndarray      # γ² in [0, 1]
    segments: int              # M, the averaged periods
    samples_per_segment: int

    @property
    def magnitude(self) -> np.ndarray:
        return np.abs(self.H)

    @property
    def phase_deg(self) -> np.ndarray:
        return np.degrees(np.angle(self.H))


def h1_estimate(u: np.ndarray, y: np.ndarray, dt: float, t0: float, base: float,
                harmonics, skip: int = 1) -> FrequencyResponse:
    """H1 from u to y at the lines k·base (rad/s), one-period rectangular segments from time
    t0 (s, the excitation's start, sample 0 at t = 0), the first ``skip`` discarded."""
    u, y = np.asarray(u, float), np.asarray(y, float)
    n = int(round(2.0 * np.pi / (base * dt)))
    start = int(round(t0 / dt)) + skip * n
    m = (min(len(u), len(y)) - start) // n
    if m < 2:
        raise ValueError(f"need at least 2 whole periods after the first {skip}, got {m}")
    k = np.asarray(harmonics, int)
    U = np.fft.rfft(u[start:start + m * n].reshape(m, n), axis=1)[:, k]
    Y = np.fft.rfft(y[start:start + m * n].reshape(m, n), axis=1)[:, k]
    s_uy = np.sum(np.conj(U) * Y, axis=0)
    s_uu = np.sum(np.abs(U) ** 2, axis=0)
    s_yy = np.sum(np.abs(Y) ** 2, axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        H = s_uy / s_uu
        coh = np.abs(s_uy) ** 2 / (s_uu * s_yy)
    return FrequencyResponse(k * base, H, np.nan_to_num(coh, nan=0.0), m, n)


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
    zt = h1_estimate(cols["v_m"], cols["f_h"], dt, ex.t_start, ex.base, ex.harmonics)
    start = int(round(ex.t_start / dt)) + zt.samples_per_segment
    sel = slice(start, start + zt.segments * zt.samples_per_segment)
    f_e = np.asarray(cols["f_e"])[sel]
    contact = float(np.mean(f_e > 0.0)) if f_e.size else 0.0
    ze = (h1_estimate(cols["v_s"], cols["f_e"], dt, ex.t_start, ex.base, ex.harmonics)
          if contact > 0.0 else None)
    s_m = float(np.max(np.abs(np.asarray(cols["s_m"])[sel])))
    s_s = float(np.max(np.abs(np.asarray(cols["s_s"])[sel])))
    v_m = float(np.sqrt(np.mean(np.square(np.asarray(cols["v_m"])[sel]))))
    return Measured(zt, ze, contact, (s_m, s_s), v_m)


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
