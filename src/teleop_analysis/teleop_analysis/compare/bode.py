"""The transparency Bode, measured: Z_t(jω) = F_h/V_m at the operator against the wall's
Z_e(jω) = b_w + k_w/(jω), with the slave held against the wall.

The paper scenario runs to its hold phase, whose end is moved out so that the hold lasts
the whole experiment; from :data:`ONSET` s into the hold a periodic multisine force
(:class:`teleop_plants.operator.Excitation`: :data:`HARMONICS` of ω_0 = 2π/:data:`PERIOD`,
:data:`AMPLITUDE` N·m each, Schroeder phases, faded in over half a period) is added to the
operator's hand. Z_t is the H1 estimate of :mod:`teleop_analysis.h1` (the report's) with
u = v_m, y = f_h over :data:`PERIODS` one-period segments, with coherence γ² per tone; the
periods that start within the round trip plus :data:`teleop_analysis.h1.SETTLE_S` of the
excitation's start are discarded (:func:`teleop_analysis.h1.periods_to_discard`). The
reference simulator's loop runs it (:func:`teleop_runs.sim.run_stations`: its cores, channel
and divergence criterion), with the hand replaced (MasterStation's ``hand``); the
scenario's delays are constant. A perfectly transparent teleoperator has Z_t/Z_e = 1
(0 dB, 0°). A tone is read only where γ² ≥ :data:`teleop_analysis.h1.COHERENCE_MIN`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from teleop_master.station import MasterStation, master_params
from teleop_plants.operator import Excitation, operator_force
from teleop_slave.station import SlaveStation, slave_params
from teleop_runs.sim import run_stations

from ..h1 import COHERENCE_MIN, h1_estimate, periods_to_discard

PERIOD = 4.0              # s, the multisine's period (a whole number of samples)
PERIODS = 8               # periods averaged
HARMONICS = (1, 2, 5, 10, 19, 38)     # tones k/PERIOD: 0.25-9.5 Hz
AMPLITUDE = 0.15          # N·m per tone
ONSET = 1.0               # s into the hold: the excitation's start


@dataclass(frozen=True)
class BodePlan:
    """When the experiment excites and what it averages (s from the run's start)."""

    excitation: Excitation
    skip: int                     # periods discarded after the excitation's start
    round_trip: float             # s

    @property
    def t_fit(self) -> float:
        """Start of the first averaged period (s)."""
        return self.excitation.t_start + self.skip * self.excitation.period

    @property
    def t_end(self) -> float:
        return self.excitation.t_end


def plan(scenario) -> BodePlan:
    """The experiment's timing for ``scenario`` (its path, dt and delays)."""
    p, dt = scenario.path, scenario.dt
    n = int(round(PERIOD / dt))
    base = 2.0 * math.pi / (n * dt)
    rt = (scenario.d1 + scenario.d2) * dt
    skip = periods_to_discard(n * dt, rt)
    ex = Excitation("force", AMPLITUDE, base, HARMONICS, p.t_rise + p.rise_time + ONSET,
                    skip + PERIODS)
    return BodePlan(ex, skip, rt)


@dataclass
class Bode:
    """Z_t/Z_e of one controller at one round trip, with coherence per tone."""

    controller: str
    round_trip: float             # s
    hz: np.ndarray                # excitation frequencies (Hz)
    z_t: np.ndarray               # complex, N·m·s/rad (force over velocity)
    z_e: np.ndarray               # complex
    coherence: np.ndarray         # γ² of (v_m, f_h) per tone
    in_contact: bool              # the slave stayed on the wall through the averaged periods
    t_fit: float = math.nan       # s, start of the first averaged period
    t_excite: float = math.nan    # s, the excitation's start
    segments: int = 0             # periods averaged

    @property
    def ratio(self) -> np.ndarray:
        return self.z_t / self.z_e

    @property
    def coherent(self) -> np.ndarray:
        """Tones with γ² ≥ COHERENCE_MIN (bool)."""
        return np.asarray(self.coherence) >= COHERENCE_MIN

    def coherent_db(self) -> np.ndarray:
        """20 log10 |Z_t/Z_e| (dB) at the coherent tones (empty: none)."""
        r = self.ratio[self.coherent]
        return 20.0 * np.log10(np.abs(r[np.isfinite(r)]))

    def coherent_deg(self) -> np.ndarray:
        """∠ Z_t/Z_e (°) at the coherent tones."""
        r = self.ratio[self.coherent]
        return np.degrees(np.angle(r[np.isfinite(r)]))


def measure_bode(scenario) -> Bode:
    """Z_t, Z_e and γ² for ``scenario`` (its controller, constant delays, no impairments)."""
    pl = plan(scenario)
    ex, dt = pl.excitation, scenario.dt
    mp = master_params(scenario)
    path = replace(mp.path, t_fall=max(mp.path.t_fall, pl.t_end + 1.0))  # hold throughout
    mp = replace(mp, path=path)

    def hand(t: float, x: float, v: float) -> float:
        return operator_force(mp.operator, path, t, x, v) + ex.value(t)[0]

    n = int(round(pl.t_end / dt))
    k0 = int(round(ex.t_start / dt))
    f_h, v_m, f_e = [], [], []

    def from_excitation(chunk) -> None:       # the samples from the excitation's start
        m, s = chunk.master, chunk.slave
        keep = slice(max(0, k0 - int(round(m["t"][0] / dt))), None)
        f_h.append(m["f_h"][keep])
        v_m.append(m["v_m"][keep])
        f_e.append(s["f_e"][keep])

    run = run_stations(MasterStation(mp, hand=hand), SlaveStation(slave_params(scenario)),
                       scenario, n, sinks=[from_excitation], keep=False)
    w_hz = np.asarray(ex.omegas)
    hz = w_hz / (2.0 * math.pi)
    wall = scenario.wall
    z_e = wall.b_w + wall.k_w / (1j * w_hz)
    if run.diverged:
        nan = np.full(len(hz), np.nan + 0j)
        return Bode(scenario.controller, pl.round_trip, hz, nan, z_e, np.zeros(len(hz)),
                    False, pl.t_fit, ex.t_start, 0)
    f_h, v_m, f_e = np.concatenate(f_h), np.concatenate(v_m), np.concatenate(f_e)
    fr = h1_estimate(v_m, f_h, dt, 0.0, ex.base, ex.harmonics, pl.skip, PERIODS)
    fit = f_e[int(round(fr.t_first / dt)):]
    return Bode(scenario.controller, pl.round_trip, hz, fr.H, z_e, fr.coherence,
                bool(fit.size) and bool(np.all(fit > 0.0)), ex.t_start + fr.t_first,
                ex.t_start, fr.segments)
