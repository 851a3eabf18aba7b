"""The H1 frequency-response estimate with coherence, from a periodic multisine run (pure numpy).

One estimator for every document: the report's transparency experiment
(:mod:`teleop_analysis.report.transparency`) and the comparison's Bode
(:mod:`teleop_analysis.compare.bode`).

The record from the excitation's start ``t0`` is cut into segments of exactly one period
P = 2π/ω_0 (a whole number of samples); the first ``skip`` are discarded (the fade-in and
the loop's settling: :func:`periods_to_discard`); each remaining segment gets a rectangular
window (no taper is needed: every signal of a linear system in periodic steady state is
periodic in P, so the excited lines fall on DFT bins without leakage) and no overlap. At
each excited line k·ω_0, over the M segments U_m, Y_m,

    H1 = Σ conj(U_m) Y_m / Σ |U_m|²,    γ² = |Σ conj(U_m) Y_m|² / (Σ |U_m|² Σ |Y_m|²).

γ² = 1 exactly when every segment has the same spectrum at the line, i.e. when the response
is periodic in P there. It falls below 1 with what is not: noise, a transient that has not
decayed, a self-sustained oscillation or switching that is not locked to the excitation.
A static nonlinearity driven periodically keeps γ² = 1, and H1 is then a describing-function
value of the nonlinear loop, not a transfer function; γ² does not detect that.

:data:`SETTLE_S` is the settling allowed after the round trip before the first averaged
period: longer than every scheme's contact settling time on the paper scenario (the
longest, TDPA's, is about 10 s; the comparison prints the check), and γ² shows whatever
transient is left.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

COHERENCE_MIN = 0.99      # γ²: a line is read (compared, stated) only at or above this
SETTLE_S = 12.0           # s: settling allowed after the round trip (see above)


@dataclass
class FrequencyResponse:
    """An H1 estimate at the excited lines.

    Attributes
    ----------
    omega : ndarray
        The excited lines k·ω_0 (rad/s).
    H : ndarray
        H1, complex, in units of y/u.
    coherence : ndarray
        γ² in [0, 1] per line.
    segments : int
        M, the averaged periods.
    samples_per_segment : int
        Samples per period.
    t_first : float
        Start of the first averaged segment (s, sample 0 at t = 0).
    """

    omega: np.ndarray
    H: np.ndarray
    coherence: np.ndarray
    segments: int
    samples_per_segment: int
    t_first: float = math.nan

    @property
    def magnitude(self) -> np.ndarray:
        return np.abs(self.H)

    @property
    def phase_deg(self) -> np.ndarray:
        return np.degrees(np.angle(self.H))

    @property
    def coherent(self) -> np.ndarray:
        """The lines with γ² ≥ :data:`COHERENCE_MIN` (bool)."""
        return self.coherence >= COHERENCE_MIN


def periods_to_discard(period: float, round_trip: float, settle: float = SETTLE_S,
                       minimum: int = 1) -> int:
    """The number of whole periods (s each) to discard after the excitation's start so that
    the first averaged one starts no earlier than ``round_trip + settle`` (s) after it; at
    least ``minimum`` (the fade-in period)."""
    if period <= 0.0:
        raise ValueError(f"period = {period!r}: must be > 0")
    need = math.ceil((round_trip + settle) / period - 1e-9)
    return max(int(minimum), need)


def h1_estimate(u: np.ndarray, y: np.ndarray, dt: float, t0: float, base: float,
                harmonics, skip: int = 1, segments: int | None = None) -> FrequencyResponse:
    """H1 from u to y at the lines k·base.

    Parameters
    ----------
    u, y : array_like
        The input and output, sampled every ``dt`` s from t = 0.
    dt : float
        Sample time (s).
    t0 : float
        The excitation's start (s).
    base : float
        ω_0 (rad/s); the period 2π/ω_0 must be a whole number of samples.
    harmonics : sequence of int
        The excited lines' multiples k of ω_0.
    skip : int
        Periods after ``t0`` discarded.
    segments : int, optional
        Periods averaged (default: every whole one after the skipped ones).

    Returns
    -------
    FrequencyResponse
    """
    u, y = np.asarray(u, float), np.asarray(y, float)
    n = int(round(2.0 * np.pi / (base * dt)))
    start = int(round(t0 / dt)) + skip * n
    m = (min(len(u), len(y)) - start) // n
    if segments is not None:
        m = min(m, int(segments))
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
    return FrequencyResponse(k * base, H, np.nan_to_num(coh, nan=0.0), m, n, start * dt)
