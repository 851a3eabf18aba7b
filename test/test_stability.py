"""Absolute-stability analysis (teleop_analysis.hybrid / llewellyn / stability_cli / timedomain).

Hand-computed two-ports for η and the conditions, eq. (36) term by term, the derived hybrid
matrix against closed forms and against the time-domain sinusoid response of the linear
loop, the pole count against polynomial roots and time-domain growth, the analytic
maximum delays, and the CLI.  No ROS needed.
"""
from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from teleop_analysis.hybrid import (LoopModel, characteristic, hybrid_derived, hybrid_ideal,
                                    hybrid_printed)
from teleop_analysis.llewellyn import (apply_key, check, eta, frequency_conditions,
                                       max_round_trip_delay, one_plus_cos_angle, pole_check,
                                       stability_map)
from teleop_analysis.llewellyn_poles import count_rhp_zeros
from teleop_analysis.stability_cli import ScenarioSource, main
from teleop_analysis.timedomain import simulate_two_port, sinusoid_response


@pytest.fixture(scope="module")
def paper():
    """Table 1 with config/paper.yaml (smc, nominal, T1 = T2 = 0.05 s, dt = 1 ms)."""
    return ScenarioSource().model()


def two_port(h11, h12, h21, h22):
    h11, h12, h21, h22 = np.broadcast_arrays(*(np.asarray(x, complex)
                                                for x in (h11, h12, h21, h22)))
    H = np.empty(h11.shape + (2, 2), complex)
    H[..., 0, 0], H[..., 0, 1], H[..., 1, 0], H[..., 1, 1] = h11, h12, h21, h22
    return H


# ---- η and the conditions on hand-computed two-ports -----------------------------------------
def test_lossless_line_is_marginal():
    """Lossless line (Z0, T): h11 = Z0 tanh sT, h12 = -h21 = sech sT, h22 = tanh(sT)/Z0.

    At s = jω: Re h11 = Re h22 = 0 and h12 h21 = -1/cos²(ωT) < 0, so η = 1 exactly."""
    Z0, T = 3.0, 0.2
    w = np.linspace(0.1, 20.0, 301)
    w = w[np.abs(np.cos(w * T)) > 1e-3]
    s = 1j * w
    H = two_port(Z0 * np.tanh(s * T), 1 / np.cosh(s * T), -1 / np.cosh(s * T),
                 np.tanh(s * T) / Z0)
    np.testing.assert_allclose(eta(H), 1.0, atol=1e-12)
    cond = frequency_conditions(H)
    assert cond["re_h11"].all() and cond["re_h22"].all() and cond["eta"].all()


def test_resistive_two_port_eta_closed_form():
    """h11 = R, h22 = G, h12 = b, h21 = c real: η = -sign(bc) + 2RG/|bc|."""
    R, G = 2.0, 0.5
    H = two_port([R] * 4, [1.0, 1.0, 1.0, 2.0], [-1.0, 1.0, 2.0, 1.0], [G] * 4)
    np.testing.assert_allclose(eta(H), [1 + 2.0, -1 + 2.0, -1 + 1.0, -1 + 1.0])
    ok = frequency_conditions(H)["eta"]
    assert ok.tolist() == [True, True, False, False]


def test_delayed_resistive_two_port():
    """h12 = b e^{-jωT}, h21 = -b e^{-jωT}: ∠p = π - 2ωT, η = cos 2ωT + 2RG/b²."""
    R, G, b, T = 1.0, 0.25, 1.0, 0.1
    w = np.linspace(0.0, 60.0, 201)
    z = np.exp(-1j * w * T)
    H = two_port(R * np.ones_like(w), b * z, -b * z, G * np.ones_like(w))
    np.testing.assert_allclose(eta(H), np.cos(2 * w * T) + 2 * R * G / b**2, atol=1e-12)
    ok = frequency_conditions(H)
    assert not ok["eta"].all() and ok["eta"][0]
    # negative resistance fails (b)
    Hn = two_port(-R * np.ones(3), b, -b, G)
    assert not frequency_conditions(Hn)["re_h11"].any()


def test_one_plus_cos_is_accurate_near_pi():
    d = np.array([1e-3, 1e-5, 1e-7])
    p = 5.0 * np.exp(1j * (np.pi - d))
    np.testing.assert_allclose(one_plus_cos_angle(p), 2 * np.sin(d / 2) ** 2, rtol=1e-9)
    assert one_plus_cos_angle(np.array([0j]))[0] == 0.0


def test_unilateral_two_port_eta_infinite():
    H = two_port([1.0], [0.0], [-1.0], [1.0])
    assert np.isinf(eta(H)).all() and frequency_conditions(H)["eta"].all()


# ---- printed: eq. (36) term by term ------------------------------------------------------------
def test_printed_is_eq36_term_by_term(paper):
    w = 7.3
    s = 1j * w
    H = hybrid_printed(paper, [w])[0]
    # Table 1: m̄m = 0.1, c̄m = 0.5, k̄m = 0.2, m̄s = 0.0125, c̄s = 0.7, k̄s = 20, L = 10;
    # paper.yaml: kp = kf = 1, T1 = T2 = 0.05 s
    assert H[0, 0] == pytest.approx(0.1 * s + 0.5 + 0.2 / s, rel=1e-14)
    assert H[0, 1] == pytest.approx(10.0 * 1.0 * np.exp(-0.05 * s), rel=1e-14)
    assert H[1, 0] == pytest.approx(-10.0 * 1.0 * np.exp(-0.05 * s), rel=1e-14)
    assert H[1, 1] == pytest.approx(s / (0.0125 * s**2 + 0.7 * s + 20.0), rel=1e-14)


def test_printed_pole_conditions(paper):
    pc = pole_check(paper, "printed")
    assert pc.holds and pc.rhp_poles == 0
    assert "residue 0.2" in pc.detail                   # h11's pole at 0: residue k̄m
    bad = replace(paper, slave=replace(paper.slave, c_bar=-0.1))
    assert not pole_check(bad, "printed").holds
    assert pole_check(bad, "printed").rhp_poles == 2
    lossless = replace(paper, slave=replace(paper.slave, c_bar=0.0))
    pc = pole_check(lossless, "printed")     # ±j40: simple, residue 1/(2 m̄s) = 40 > 0
    assert pc.holds and "residue 40" in pc.detail


# ---- derived: closed forms, ideal limit ---------------------------------------------------------
def exact_impedance_closed_form(m: LoopModel, w):
    """Derived by hand for an exact model (m̂ = m, observer model = m), impedance law:

    κ = (s + L_h)/(L_h + ρm s), ρ = m̄/m, λ = L/(s + L), Z_m = m̄m s + c̄m + k̄m/s,
    D_s = m̄s s² + c̄s s + k̄s:
        h11 = κ Z_m
        h12 = κ kf z2 λe
        h21 = -kp z1 [1 - (m̄s/mm) s² Z_m / ((L_h + ρm s) D_s)]
        h22 = (s/D_s) [λe + ρs (1 - λe) + (m̄s kp kf/mm) z1 z2 s λe / (L_h + ρm s)]
    """
    s = 1j * np.asarray(w, float)
    M, S = m.master, m.slave
    z1, z2 = np.exp(-m.T1 * s), np.exp(-m.T2 * s)
    rho_m, rho_s = M.m_bar / M.m, S.m_bar / S.m
    kappa = (s + M.L) / (M.L + rho_m * s)
    lam_e = S.L / (s + S.L)
    Zm = M.m_bar * s + M.c_bar + M.k_bar / s
    Ds = S.m_bar * s**2 + S.c_bar * s + S.k_bar
    return two_port(kappa * Zm, kappa * m.kf * z2 * lam_e,
                    -m.kp * z1 * (1 - S.m_bar / M.m * s**2 * Zm / ((M.L + rho_m * s) * Ds)),
                    s / Ds * (lam_e + rho_s * (1 - lam_e)
                              + S.m_bar * m.kp * m.kf / M.m * z1 * z2 * s * lam_e
                              / (M.L + rho_m * s)))


def test_derived_matches_hand_closed_form_exact_model():
    m = ScenarioSource(controller="impedance").model({"scale.kp": 1.5, "scale.kf": 0.7,
                                                      "channel.T1": 0.03, "channel.T2": 0.07})
    w = np.array([0.01, 0.7, 5.0, 40.0, 300.0, 3000.0])
    np.testing.assert_allclose(hybrid_derived(m, w), exact_impedance_closed_form(m, w),
                               rtol=1e-9, atol=1e-12)


def test_derived_smc_master_closed_form():
    """Sliding term g = K_g/φ inside the boundary layer, exact model: m s S = F_h - F̂_h - g S
    gives h11 = Z_m (s + L)(mm s + g)/(m̄m s² + L mm s + L g) — the lightly damped pair
    (ω ≈ 63 rad/s, ζ ≈ 0.16 for Table 1 + paper.yaml with φ = 0.05 rad/s, the boundary layer
    assumed before issue 11) that drives Re h11 negative."""
    paper = ScenarioSource(overrides=("master.sliding.phi=0.05",
                                      "slave.sliding.phi=0.05")).model()
    w = np.array([1.0, 10.0, 55.7, 63.0, 100.0, 1000.0])
    s = 1j * w
    M = paper.master
    g = M.k_g / M.phi
    Zm = M.m_bar * s + M.c_bar + M.k_bar / s
    h11 = Zm * (s + M.L) * (M.m * s + g) / (M.m_bar * s**2 + M.L * M.m * s + M.L * g)
    np.testing.assert_allclose(hybrid_derived(paper, w)[:, 0, 0], h11, rtol=1e-12)
    assert h11[2].real < -50


@pytest.mark.parametrize("T1,T2", [(0.0, 0.0), (0.05, 0.02)])
def test_derived_reduces_to_ideal(paper, T1, T2):
    """Exact model, sliding off, L → ∞: h11 = m̄m s + c̄m + k̄m/s, h12 = kf e^{-sT2},
    h21 = -kp e^{-sT1}, h22 = s/(m̄s s² + c̄s s + k̄s) (eq. 36 with L_e, L_h → 1)."""
    big = 1e8
    m = replace(paper, controller="impedance", T1=T1, T2=T2,
                master=replace(paper.master, L=big), slave=replace(paper.slave, L=big))
    w = np.geomspace(1e-2, 1e3, 40)
    Hd, Hi = hybrid_derived(m, w), hybrid_ideal(m, w)
    scale = np.abs(Hi).max(axis=(1, 2))[:, None, None]
    assert np.max(np.abs(Hd - Hi) / scale) < 1e-4
    s = 1j * w
    np.testing.assert_allclose(Hi[:, 0, 0], 0.1 * s + 0.5 + 0.2 / s)
    np.testing.assert_allclose(Hi[:, 1, 0], -np.exp(-T1 * s))


def test_derived_agrees_with_time_domain_sinusoids():
    """V_m then F_e imposed as sinusoids on the linear loop stepped with the project's laws,
    observers and integrator (fine step h, channel buffers); gain and phase of the fitted
    response within 3 % at h = 0.1 ms, and the error is the O(h) of the sampling: a
    Richardson extrapolation from h = 0.2 ms and 0.1 ms agrees within 0.3 %."""
    w = [5.0, 20.0, 60.0]
    for controller, case in (("smc", "nominal"), ("impedance", "over")):
        m = ScenarioSource(controller=controller, case=case).model()
        Hf = hybrid_derived(m, w)
        H2 = sinusoid_response(m, w, h=2e-4, settle=1.2, periods=1)
        H1 = sinusoid_response(m, w, h=1e-4, settle=1.2, periods=1)
        rel = np.abs(H1 - Hf) / np.abs(Hf)
        assert rel.max() < 0.03, (controller, case, rel)
        assert np.abs(np.angle(H1 / Hf)).max() < 0.03           # phase, rad
        assert np.abs(np.abs(H1) / np.abs(Hf) - 1).max() < 0.03  # gain
        rich = 2 * H1 - H2
        assert (np.abs(rich - Hf) / np.abs(Hf)).max() < 3e-3, (controller, case)


# ---- pole conditions of the derived form ------------------------------------------------------
def _poly_rhp_roots(m: LoopModel) -> int:
    """Delay-free det A is a polynomial: its coefficients from samples on a circle."""
    N, rho = 64, 50.0
    s = rho * np.exp(2j * np.pi * np.arange(N) / N)
    c = np.fft.fft(characteristic(m, s)) / N
    mag = np.abs(c)
    deg = int(np.max(np.nonzero(mag > 1e-10 * mag.max())[0]))
    coeffs = c[:deg + 1] / rho ** np.arange(deg + 1)
    return int(np.sum(np.roots(coeffs[::-1]).real > 0))


@pytest.mark.parametrize("controller,case,extra", [
    ("smc", "nominal", {}), ("impedance", "over", {}),
    ("smc", "over", {"master.observer.gain": 100.0, "slave.observer.gain": 100.0}),
    ("impedance", "over", {"scale.kf": 6.0})])
def test_pole_count_matches_polynomial_roots_without_delay(controller, case, extra):
    m = ScenarioSource(controller=controller, case=case).model(extra).with_delays(0.0, 0.0)
    pc = count_rhp_zeros(m)
    assert pc.reliable
    assert pc.rhp_poles == _poly_rhp_roots(m)


def test_pole_count_with_delay_matches_time_domain_growth():
    """Overestimated slave model, kf = 4.5: det A has no RHP zero at T1 + T2 = 0.05 s and two
    at 0.1 s; the linear loop driven by a small F_e sinusoid stays bounded, resp. grows."""
    base = ScenarioSource(controller="impedance", case="over").model({"scale.kf": 4.5})
    for T, zeros, grows in ((0.05, 0, False), (0.1, 2, True)):
        m = base.with_round_trip(T)
        pc = count_rhp_zeros(m)
        assert pc.reliable and pc.rhp_poles == zeros
        sim = simulate_two_port(m, np.array([10.0]), np.array([0.0]), np.array([1.0]),
                                2e-4, 6.0)
        y = np.abs(sim["minus_v_s"][:, 0])
        q = y.size // 6
        early, late = y[q:2 * q].max(), y[5 * q:].max()
        assert (late > 1.5 * early) == grows, (T, early, late)
        if not grows:
            assert late < 1.02 * early


def test_paper_derived_poles_ok_but_frequency_conditions_fail(paper):
    r = check(paper, "derived")
    assert r.poles_ok and r.poles.rhp_poles == 0
    assert not r.re_h11_nonnegative and not r.absolutely_stable


# ---- maximum delay: analytic checks ----------------------------------------------------------
def test_ideal_low_frequency_max_delay(paper):
    """Ideal form, ω → 0: η - 1 ≈ ω² (2 c̄m c̄s/(kp kf k̄s²) - T²/2), so over a low band
    T* = (2/k̄s) sqrt(c̄m c̄s/(kp kf)) = 0.1 sqrt(0.35) = 0.05916 s."""
    md = max_round_trip_delay(paper, "ideal", band=(1e-3, 0.05), points=200)
    assert md.holds_without_delay
    assert md.max_round_trip_delay == pytest.approx(0.1 * math.sqrt(0.35), rel=2e-3)


def test_printed_full_band_max_delay(paper):
    """Printed form, top of the band: Re h22 ≈ c̄s/(m̄s ω)², |h12 h21| = L_e L_h kp kf, so
    T* ≈ 2 sqrt(c̄m c̄s/(kp kf L_e L_h)) / (m̄s ω_max²) with ω_max = π/dt: about 0.96 µs."""
    md = max_round_trip_delay(paper, "printed", points=400)
    expect = 2 * math.sqrt(0.5 * 0.7 / 100.0) / (0.0125 * (math.pi / 1e-3) ** 2)
    assert md.max_round_trip_delay == pytest.approx(expect, rel=1e-2)
    r = check(paper.with_round_trip(0.0), "printed")
    assert r.absolutely_stable                         # without delay eq. (36) passes


def test_max_delay_zero_when_it_fails_without_delay(paper):
    md = max_round_trip_delay(paper, "derived", points=400)
    assert md.max_round_trip_delay == 0.0 and not md.holds_without_delay


def test_derived_can_hold_with_delay_over_the_full_band():
    """The observers' low-pass in h12, h21 removes the high-frequency obstruction of a pure
    delay: impedance law, L = 2 /s, k̄s = 2 is certified up to T1 + T2 ≈ 0.176 s."""
    m = ScenarioSource(controller="impedance").model(
        {"master.observer.gain": 2.0, "slave.observer.gain": 2.0,
         "slave.impedance.k_bar": 2.0})
    md = max_round_trip_delay(m, "derived", points=600, rtol_delay=1e-2)
    assert 0.15 < md.max_round_trip_delay < 0.2
    assert check(m.with_round_trip(0.1), "derived").absolutely_stable
    assert not check(m.with_round_trip(0.3), "derived").absolutely_stable


# ---- the result object, maps, keys -----------------------------------------------------------
def test_check_result_fields(paper):
    r = check(paper, "printed", points=500)
    d = r.to_dict()
    for key in ("absolutely_stable", "eta_min", "worst_omega", "re_h11_nonnegative",
                "re_h22_nonnegative", "eta_at_least_one", "poles_ok", "band", "poles"):
        assert key in d
    json.dumps(d, allow_nan=False)
    assert r.band == (1e-3, pytest.approx(math.pi / 1e-3))
    assert r.omega.size == 500
    assert r.eta_min <= np.min(r.eta)                  # refined around the worst grid point
    assert r.eta_min == pytest.approx(np.min(r.eta), abs=1e-2)


def test_stability_map_small_grid(paper):
    mp = stability_map("channel.round_trip", [0.0, 1e-7, 1e-3], "scale.kf", [0.5, 1.0],
                       source=paper, form="printed", points=300)
    assert mp.stable.shape == (2, 3)
    assert mp.stable[:, 0].all() and not mp.stable[:, 2].any()
    src = ScenarioSource(controller="impedance")
    mp2 = stability_map("channel.round_trip", [0.05, 0.5], "slave.impedance.k_bar", [2.0],
                        source=src.model({"master.observer.gain": 2.0,
                                          "slave.observer.gain": 2.0}), points=300)
    assert mp2.stable.tolist() == [[True, False]]


def test_apply_key():
    m = ScenarioSource().model()
    assert apply_key(m, "master.impedance.c_bar", 2.0).master.c_bar == 2.0
    assert apply_key(m, "channel.round_trip", 0.3, split=0.25).T1 == pytest.approx(0.075)
    with pytest.raises(ValueError):
        apply_key(m, "master.nonsense", 1.0)
    with pytest.raises(ValueError):
        apply_key(m, "channel.T1", -1.0)


def test_scenario_source_resolves_like_the_loader():
    m = ScenarioSource(case="over").model({"slave.nominal.m_hat": 0.05})
    assert m.slave.m_hat == pytest.approx(0.15)          # Table 2 scale applied once
    assert m.slave.obs_m_hat == pytest.approx(0.15)      # the null observer model follows


# ---- CLI ----------------------------------------------------------------------------------
def test_cli_json(capsys):
    assert main(["--form", "printed", "--points", "300", "--json", "--max-delay"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["absolutely_stable"] is False
    assert isinstance(out["eta_min"], float) and isinstance(out["worst_omega"], float)
    assert out["max_round_trip_delay"] == pytest.approx(9.59e-7, rel=2e-2)


def test_cli_text_and_plot(tmp_path, capsys):
    png = tmp_path / "eta.png"
    assert main(["--points", "300", "--band", "1e-2:100", "--plot", str(png)]) == 0
    text = capsys.readouterr().out
    assert "verdict: NOT absolutely stable" in text and png.stat().st_size > 1000


def test_cli_map(tmp_path, capsys):
    png = tmp_path / "map.png"
    assert main(["--form", "printed", "--points", "200", "--json", "--map",
                 "channel.round_trip", "scale.kf", "--map-range", "0:1e-3:3", "0.5:1:2",
                 "--plot", str(png)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert len(out["map"]["stable"]) == 2 and len(out["map"]["stable"][0]) == 3
    assert png.stat().st_size > 1000


@pytest.mark.parametrize("argv", [
    ["--config", "/nonexistent/scenario.yaml"],
    ["--set", "master.impedance.c_bar=abc"],
    ["--set", "nosuch.key=1"],
    ["--case", "sideways"],
    ["--band", "10:1"],
    ["--map", "channel.round_trip", "nosuch.key"],
])
def test_cli_bad_input_exits_2_with_one_line(argv, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("teleop-stability: error:") and "\n" not in err


def test_cli_help():
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
