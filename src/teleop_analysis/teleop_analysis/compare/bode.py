"""The transparency Bode, measured: Z_t(jω) = F_h/V_m at the operator against the wall's
Z_e(jω) = b_w + k_w/(jω), with the slave held against the wall.

The paper scenario runs to its hold phase; from one second into the hold a multisine force
(Schroeder phases, equal amplitudes) is added to the operator's hand, and Z_t at each of
its frequencies is the ratio of the least-squares phasors of the hand's total force f_h and
of the master's velocity over the whole periods that fit between two seconds into the hold
and the end of the hold. The frequencies are rounded to multiples of 1/window so that each
is a whole number of periods. The reference simulator's loop runs it
(:func:`teleop_runs.sim.run_stations`: its cores, channel and divergence criterion), with
the hand replaced (MasterStation's ``hand``); the scenario's delays are constant.
A perfectly transparent teleoperator has Z_t/Z_e = 1 (0 dB, 0°); a nonlinear controller
(smc, the TDPA's switching) gives a describing-function-like value.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from teleop_master.station import MasterStation, master_params
from teleop_plants.operator import operator_force
from teleop_slave.station import SlaveStation, slave_params
from teleop_runs.sim import run_stations

NOMINAL_HZ = (0.3, 0.6, 1.2, 2.4, 4.8, 9.6)
AMPLITUDE = 0.15          # N·m per sine


@dataclass
class Bode:
    controller: str
    round_trip: float             # s
    hz: np.ndarray                # excitation frequencies (Hz)
    z_t: np.ndarray               # complex, N·m·s/rad (force over velocity)
    z_e: np.ndarray               # complex
    in_contact: bool              # the slave stayed on the wall during the fit window

    @property
    def ratio(self) -> np.ndarray:
        return self.z_t / self.z_e


def _frequencies(window: float) -> np.ndarray:
    base = 1.0 / window
    return np.unique(np.maximum(1, np.round(np.asarray(NOMINAL_HZ) / base)) * base)


def _phasors(t: np.ndarray, y: np.ndarray, hz: np.ndarray) -> np.ndarray:
    """Y_i with y ≈ Σ Re(Y_i e^{jω_i t}) + c (joint least squares)."""
    w = 2 * math.pi * hz
    cols = [np.ones_like(t)] + [f(wi * t) for wi in w for f in (np.cos, np.sin)]
    coef, *_ = np.linalg.lstsq(np.column_stack(cols), y, rcond=None)
    return coef[1::2] - 1j * coef[2::2]


def measure_bode(scenario) -> Bode:
    """Z_t and Z_e for ``scenario`` (its controller, constant delays, no impairments)."""
    p, dt = scenario.path, scenario.dt
    h0, h1 = p.t_rise + p.rise_time, p.t_fall
    t_on, t_fit = h0 + 1.0, h0 + 2.0
    hz = _frequencies(h1 - t_fit)
    n_sines = len(hz)
    phases = np.pi * np.arange(1, n_sines + 1) * np.arange(n_sines) / n_sines  # Schroeder
    mp = master_params(scenario)
    w_hz = 2 * math.pi * hz
    sines = [(float(w), float(ph)) for w, ph in zip(w_hz, phases)]

    def hand(t: float, x: float, v: float) -> float:
        f = operator_force(mp.operator, mp.path, t, x, v)
        if t >= t_on:
            f += AMPLITUDE * sum(math.sin(w * (t - t_on) + ph) for w, ph in sines)
        return f

    n = int(round(h1 / dt))
    k0 = int(round(t_fit / dt))
    f_h, v_m, f_e = [], [], []

    def fit_window(chunk) -> None:       # the fit window's samples, chunk by chunk
        m, s = chunk.master, chunk.slave
        keep = slice(max(0, k0 - int(round(m["t"][0] / dt))), None)
        f_h.append(m["f_h"][keep])
        v_m.append(m["v_m"][keep])
        f_e.append(s["f_e"][keep])

    # the reference simulator's loop (its cores, its divergence criterion), with this hand
    run = run_stations(MasterStation(mp, hand=hand), SlaveStation(slave_params(scenario)),
                       scenario, n, sinks=[fit_window], keep=False)
    if run.diverged:
        nan = np.full(n_sines, np.nan + 0j)
        return Bode(scenario.controller, scenario.d1 * dt + scenario.d2 * dt, hz, nan,
                    nan, False)
    f_h, v_m, f_e = np.concatenate(f_h), np.concatenate(v_m), np.concatenate(f_e)
    t = np.arange(k0, n) * dt
    z_t = _phasors(t, f_h, hz) / _phasors(t, v_m, hz)
    wall = scenario.wall
    z_e = wall.b_w + wall.k_w / (1j * w_hz)
    return Bode(scenario.controller, (scenario.d1 + scenario.d2) * dt, hz, z_t, z_e,
                bool(np.all(f_e > 0.0)))
