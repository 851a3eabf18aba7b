"""The one H1 estimator (teleop_analysis.h1) against an analytic first-order system, its
coherence, the fit window after the round trip and the settling, and how the comparison's
Bode table and the report's transparency line read a response with no coherent tone."""
from __future__ import annotations

import math

import numpy as np
import pytest

from teleop_analysis import h1
from teleop_analysis.compare import bode, document, measures
from teleop_analysis.report import claims, transparency
from teleop_plants.operator import Excitation
from teleop_scenario.config import load_scenario

DT = 1e-3
K, TAU = 2.0, 0.05          # G(s) = K / (τ s + 1)


def _multisine(periods: int = 10, period: float = 2.0, t0: float = 0.0) -> Excitation:
    n = int(round(period / DT))
    return Excitation("force", 1.0, 2 * math.pi / (n * DT), (1, 3, 7, 15, 31, 63), t0, periods)


def _first_order(u: np.ndarray, tau: float = TAU, y0: float = 0.0) -> np.ndarray:
    """τ y' + y = K u with u held over each sample (exact zero-order-hold discretisation)."""
    a = math.exp(-DT / tau)
    y = np.empty_like(u)
    y[0] = y0
    for k in range(1, len(u)):
        y[k] = a * y[k - 1] + K * (1.0 - a) * u[k - 1]
    return y


def _run(ex: Excitation) -> np.ndarray:
    t = np.arange(int(round(ex.t_end / DT))) * DT
    return np.array([ex.value(x)[0] for x in t])


def test_h1_matches_the_analytic_first_order_response_with_unit_coherence():
    ex = _multisine()
    u = _run(ex)
    fr = h1.h1_estimate(u, _first_order(u), DT, ex.t_start, ex.base, ex.harmonics)
    w = fr.omega
    # the analytic G(jω), with the half-sample delay of holding u over each sample
    exact = K / (1j * w * TAU + 1.0) * np.exp(-0.5j * w * DT)
    np.testing.assert_allclose(np.abs(fr.H), np.abs(exact), rtol=5e-3)
    np.testing.assert_allclose(fr.phase_deg, np.degrees(np.angle(exact)), atol=0.2)
    # and the plain G(jω) within the hold's own effect (|ω dt / 2| rad of phase)
    assert np.all(np.abs(np.angle(fr.H / (K / (1j * w * TAU + 1.0)))) <= 0.51 * w * DT)
    assert fr.coherence.min() > 1 - 1e-9 and fr.coherent.all()
    assert fr.segments == ex.periods - 1


def test_coherence_is_low_when_the_output_is_mostly_noise():
    ex = _multisine()
    u = _run(ex)
    y = _first_order(u)
    noisy = y + np.random.default_rng(3).normal(0.0, 50.0 * y.std(), y.shape)
    fr = h1.h1_estimate(u, noisy, DT, ex.t_start, ex.base, ex.harmonics)
    assert fr.coherence.max() < 0.5 and not fr.coherent.any()


def test_a_static_nonlinearity_keeps_unit_coherence():
    """What γ² cannot see: a periodic response to a periodic input, however nonlinear, has
    γ² = 1 (H1 is then a describing-function value). The documents say so."""
    ex = _multisine()
    u = _run(ex)
    y = np.tanh(3.0 * _first_order(u))
    fr = h1.h1_estimate(u, y, DT, ex.t_start, ex.base, ex.harmonics)
    assert fr.coherence.min() > 1 - 1e-6
    exact = K / (1j * fr.omega * TAU + 1.0)
    assert np.max(np.abs(np.abs(fr.H) / np.abs(exact) - 1)) > 0.3   # not G


def test_the_fit_window_starts_after_the_round_trip_and_the_settling():
    assert h1.periods_to_discard(4.0, 0.1, settle=5.0) == 2      # 5.1 s: two 4 s periods
    assert h1.periods_to_discard(4.0, 1.0, settle=5.0) == 2      # 6 s
    assert h1.periods_to_discard(4.0, 3.0, settle=5.0) == 2      # 8 s exactly
    assert h1.periods_to_discard(4.0, 3.1, settle=5.0) == 3
    assert h1.periods_to_discard(4.0, 1.0) * 4.0 >= 1.0 + h1.SETTLE_S
    assert h1.periods_to_discard(2 * math.pi / 0.1, 0.1) == 1    # the report's 62.8 s period
    assert h1.periods_to_discard(4.0, 0.0, settle=0.0) == 1     # the fade-in, at least
    with pytest.raises(ValueError):
        h1.periods_to_discard(0.0, 1.0)
    for rt_ms in (100, 1000, 2000):
        sc = load_scenario(controller="pd", overrides=[f"channel.T1={rt_ms / 2000}",
                                                       f"channel.T2={rt_ms / 2000}"])
        pl = bode.plan(sc)
        after = pl.excitation.t_start + pl.round_trip + h1.SETTLE_S
        assert pl.t_fit >= after - 1e-9 and pl.t_fit - pl.excitation.period < after
        assert pl.excitation.periods == pl.skip + bode.PERIODS
        assert pl.excitation.t_start >= sc.path.t_rise + sc.path.rise_time     # in the hold


def test_a_transient_within_the_discarded_periods_is_what_coherence_shows():
    """A slow system (τ = 1 s) started off its steady state: averaging from the first
    period on lets the transient in and γ² drops; starting after the settling restores it."""
    ex = _multisine(periods=12)
    u = _run(ex)
    y = _first_order(u, tau=1.0, y0=20.0)
    early = h1.h1_estimate(u, y, DT, ex.t_start, ex.base, ex.harmonics, skip=0, segments=4)
    skip = h1.periods_to_discard(ex.period, 0.0, settle=10.0)
    late = h1.h1_estimate(u, y, DT, ex.t_start, ex.base, ex.harmonics, skip=skip, segments=4)
    assert late.t_first == pytest.approx(ex.t_start + skip * ex.period)
    assert early.coherence.min() < h1.COHERENCE_MIN <= late.coherence.min()


def _bode(coherence) -> bode.Bode:
    hz = np.array([0.25, 0.5, 1.25])
    z_e = 1.0 + 1000.0 / (2j * np.pi * hz)
    return bode.Bode("tdpa", 0.1, hz, 0.02 * z_e, z_e, np.asarray(coherence, float), True,
                     31.0, 23.0, 8)


def test_the_bode_table_says_no_coherent_tone_instead_of_a_number(tmp_path):
    low, good = _bode([0.1, 0.3, 0.05]), _bode([1.0, 0.995, 0.5])
    document.write_bode_csv(tmp_path / "bode.csv", [low, good])
    text = (tmp_path / "bode.csv").read_text()
    assert "np." not in text and text.splitlines()[0].split(",")[9:11] == ["coherence",
                                                                           "coherent"]
    assert [ln.split(",")[10] for ln in text.splitlines()[4:]] == ["True", "True", "False"]
    table = document.bode_table([low, good])
    row_low, row_good = table.splitlines()[2:4]
    assert "no coherent tone" in row_low and "max γ² 0.3000" in row_low
    assert row_low.count("(-34.0 dB") == 3                      # every tone in parentheses
    assert "-34.0 to -34.0 dB over 2 of 3 tones" in row_good
    assert "at 0.25 Hz (lowest coherent tone)" in row_good
    assert document.gamma2(0.9895) == "0.989" and document.gamma2(0.99) == "0.990"
    assert document.gamma2(1 - 1e-15) == "1.000" and document.gamma2(0.5) == "0.500"
    assert "(-34.0 dB" in row_good                              # its third tone, γ² 0.5
    text = " ".join(document.dynamic_lines([low]))
    assert "no coherent tone" in text and "dB" not in text.split("tdpa")[1]


def test_the_report_line_states_no_transfer_function_without_coherence():
    ex = _multisine()
    u = _run(ex)
    fr = h1.h1_estimate(u, _first_order(u), DT, ex.t_start, ex.base, ex.harmonics)
    fr.coherence = np.full_like(fr.coherence, 0.2)
    m = transparency.Measured(fr, None, 1.0, (0.0, 0.0), 1.0)
    text, facts = claims._transparency_line(("pd", "free_space"), transparency.compare(
        fr, fr.H), m)
    assert "no line with γ²" in text and facts["good"] == 0 and "zt" not in facts
    fr.coherence[:] = 1.0
    text, facts = claims._transparency_line(("pd", "free_space"), transparency.compare(
        fr, fr.H), m)
    assert facts["good"] == len(fr.omega) and facts["zt"] == pytest.approx(abs(fr.H[0]))


def test_passivity_activity_from_the_tdpa_telemetry():
    n = 10
    window = np.zeros(n, bool)
    window[4:8] = True
    alpha = np.array([0, 0, 0, 0, 1.0, 0, 2.0, 0, 0, 0])
    v_m = np.full(n, 0.5)
    cols = {"e_pc_m": np.cumsum(alpha), "e_pc_s": np.arange(n, dtype=float),
            "alpha": alpha, "beta": np.ones(n), "v_m": v_m, "f_disp": np.full(n, 3.0)}
    a = measures.passivity_activity(cols, window)
    assert a.energy_m == pytest.approx(3.0) and a.energy_s == pytest.approx(4.0)
    assert a.active_m == pytest.approx(0.5) and a.active_s == 1.0
    assert a.force_m == pytest.approx(0.375) and a.received_m == pytest.approx(2.625)
    assert math.isnan(measures.passivity_activity({"v_m": v_m}, window).energy_m)


def test_the_report_states_whether_its_discarded_period_covers_the_settling():
    on = load_scenario(overrides=["excitation.enabled=true"])           # P = 62.8 s
    assert transparency.discard_covers_settling(on)
    short = load_scenario(overrides=["excitation.enabled=true", "excitation.omega_min=5"])
    assert not transparency.discard_covers_settling(short)              # P = 1.26 s
