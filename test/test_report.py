"""teleop-report: the pure parts on synthetic data (phase windows, contact events, impedance
residuals, the H1 estimator against known transfer functions, the verdicts), and one short
end-to-end run (every file written, every figure an image, every claim judged)."""
from __future__ import annotations

import csv
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from teleop_analysis import h1
from teleop_analysis.report import claims, metrics, plan, stability, transparency
from teleop_analysis.report.cli import main as report_main
from teleop_analysis.report.metrics import RunMetrics, Setting
from teleop_runs.phases import Windows
from teleop_runs.metrics.residuals import delayed, impedance_residuals
from teleop_analysis.report.results import ReportRuns, RunOutcome
from teleop_analysis.report.tables import markdown_table, MD_SHORT, csv_row
from teleop_analysis.report.verdicts import (THRESHOLDS, check_contact, check_estimation,
                                             check_tracking, describe_delays,
                                             describe_phis, phi_text)
from teleop_plants.operator import OperatorParams, multisine, operator_force
from teleop_plants.path import PathParams
from teleop_plants.plant import PlantParams, PlantState, rk4_step
from teleop_control.paper import CONTROLLER_NAMES as CONTROLLERS
from teleop_scenario.config import ConfigError, load_scenario

CASES = tuple(load_scenario().values["cases"])     # the scenario file's, the single source
DT = 1e-3


# ---- the phase windows themselves: test_phases.py --------------------------------------------
def _setting(**kw) -> Setting:
    base = dict(dt=DT, d1=50, d2=50, kp=1.0, kf=1.0, x_w=1.5, t_rise=10.0, t_fall=34.0,
                master=(0.1, 0.5, 0.2), slave=(0.0125, 0.7, 20.0), plateau=22.0)
    return Setting(**{**base, **kw})


def test_impedance_residuals_vanish_on_trajectories_that_meet_the_targets():
    """x_m, f_h, f_e and x_s built to satisfy (17) and (22) exactly: the residuals are the
    O(dt²) of the central difference."""
    st = _setting()
    sc = load_scenario(case="nominal", controller="impedance")     # T1 = T2 = 50 ms, dt 1 ms
    assert (sc.d1, sc.d2, sc.dt) == (st.d1, st.d2, st.dt)
    assert tuple(sc.values["master"]["impedance"].values()) == st.master
    assert tuple(sc.values["slave"]["impedance"].values()) == st.slave
    t = np.arange(20000) * DT
    w = 2.0
    x_m, v_m, a_m = np.sin(w * t), w * np.cos(w * t), -w * w * np.sin(w * t)
    f_e = 1.0 + 0.5 * np.cos(3.0 * t)
    mb, cb, kb = st.master
    f_e_T = delayed(f_e, st.d2)
    f_h = mb * a_m + cb * v_m + kb * x_m + st.kf * f_e_T           # (17) holds
    xt = 0.01 * np.sin(4.0 * t)                                      # x̃, chosen
    mbs, cbs, kbs = st.slave
    f_e2 = -(mbs * (-16.0 * xt) + cbs * 0.04 * np.cos(4.0 * t) + kbs * xt)   # (22) holds
    x_s = st.kp * delayed(x_m, st.d1) + xt
    v_s = st.kp * delayed(v_m, st.d1) + 0.04 * np.cos(4.0 * t)
    cols = {"x_m": x_m, "v_m": v_m, "f_h": f_h, "x_s": x_s, "v_s": v_s, "f_e": f_e}
    i_m, _ = impedance_residuals(cols, sc)
    cols["f_e"] = f_e2
    cols["f_h"] = mb * a_m + cb * v_m + kb * x_m + st.kf * delayed(f_e2, st.d2)
    _, i_s = impedance_residuals(cols, sc)
    inner = slice(200, -200)
    assert np.isnan(i_m[:50]).all()                                  # f_e(t − T2) unknown
    assert np.nanmax(np.abs(i_m[inner])) < 1e-5
    assert np.nanmax(np.abs(i_s[inner])) < 1e-5
    # and they see a violation: 0.1 N·m more operator force than the target asks for
    cols["f_h"] = cols["f_h"] + 0.1
    i_m, _ = impedance_residuals(cols, sc)
    assert np.nanmean(i_m[inner]) == pytest.approx(-0.1, abs=1e-5)


# ---- the H1 estimator against known transfer functions -------------------------------------
def test_h1_recovers_a_discrete_filter_exactly_and_coherence_flags_noise():
    ex = multisine("force", 1.0, 2.0, 200.0, 25, 0.5, 5, DT)
    t = np.arange(int(round(ex.t_end / DT))) * DT
    u = np.array([ex.value(x)[0] for x in t])
    a, b = 0.95, 0.05                                  # y[k] = a y[k-1] + b u[k-1]
    y = np.zeros_like(u)
    for k in range(1, len(u)):
        y[k] = a * y[k - 1] + b * u[k - 1]
    fr = h1.h1_estimate(u, y, DT, ex.t_start, ex.base, ex.harmonics)
    z = np.exp(-1j * fr.omega * DT)
    exact = b * z / (1 - a * z)
    assert fr.segments == 4 and fr.samples_per_segment == round(2 * np.pi / (ex.base * DT))
    np.testing.assert_allclose(fr.H, exact, rtol=1e-9)
    assert fr.coherence.min() > 1 - 1e-9
    noisy = y + np.random.default_rng(1).normal(0.0, 0.2 * y.std(), y.shape)
    fn = h1.h1_estimate(u, noisy, DT, ex.t_start, ex.base, ex.harmonics)
    assert fn.coherence.min() < 0.999
    assert np.max(np.abs(fn.H - exact) / np.abs(exact)) < 0.3


def test_h1_measures_the_impedance_of_a_mass_damper_driven_through_the_operator():
    """The master plant alone (τ = 0) held by the excited operator: F_h/V = m s + c."""
    plant = PlantParams(m=0.2, c=0.5)
    ex = multisine("position", 0.01, 0.5, 30.0, 12, 0.0, 3, DT)
    op = OperatorParams(k_h=50.0, b_h=5.0, excitation=ex)
    path = PathParams(t_rise=1e9, rise_time=1.0, level=0.0, t_fall=2e9, fall_time=1.0)
    n = int(round(ex.t_end / DT))
    v, f = np.empty(n), np.empty(n)
    st = PlantState()
    hand = lambda t, x, vel: operator_force(op, path, t, x, vel)    # noqa: E731
    for k in range(n):
        v[k], f[k] = st.v, hand(k * DT, st.x, st.v)
        st = rk4_step(plant, st, k * DT, DT, 0.0, hand)
    fr = h1.h1_estimate(v, f, DT, ex.t_start, ex.base, ex.harmonics)
    np.testing.assert_allclose(fr.H, plant.m * 1j * fr.omega + plant.c, rtol=2e-3)


def test_transmitted_impedance_formula():
    """Z_t = (h11 + Δh Z_e)/(1 + h22 Z_e): h11 in free space, the wall through an ideal
    lossless link (h11 = h22 = 0, h12 h21 = −1) exactly."""
    H = np.zeros((3, 2, 2), complex)
    H[:, 0, 0], H[:, 0, 1], H[:, 1, 0], H[:, 1, 1] = 2.0, 1.0, -1.0, 0.0
    assert np.allclose(transparency.transmitted_impedance(H, 0.0), 2.0)
    H[:, 0, 0] = 0.0
    ze = np.array([1 + 1j, 5.0, 0.3j])
    assert np.allclose(transparency.transmitted_impedance(H, ze), ze)


def test_excitation_is_off_by_default_and_validated():
    sc = load_scenario()
    assert sc.excitation is None and sc.operator.excitation is None
    on = load_scenario(overrides=["excitation.enabled=true"])
    ex = on.excitation
    assert ex.base == pytest.approx(0.1, rel=1e-5)
    assert round(ex.period / on.dt) * on.dt == pytest.approx(ex.period, abs=1e-12)
    assert ex.omegas[0] == ex.base and ex.omegas[-1] == pytest.approx(30.0, rel=0.01)
    with pytest.raises(ConfigError, match="excitation.omega_max"):
        load_scenario(overrides=["excitation.omega_max=0.05"])
    with pytest.raises(ConfigError, match="Nyquist"):
        load_scenario(overrides=["excitation.omega_max=5000"])
    with pytest.raises(ConfigError, match="excitation.quantity"):
        load_scenario(overrides=["excitation.quantity=velocity"])


# ---- stability: the delays to run ----------------------------------------------------------
def test_runnable_delay_is_whole_samples_within_the_certified_round_trip():
    assert stability.runnable_delay_ms(0.1166, 1e-3) == pytest.approx(58.0)
    assert stability.runnable_delay_ms(0.004, 1e-3) == pytest.approx(2.0)
    assert stability.runnable_delay_ms(0.0019, 1e-3) is None
    assert stability.runnable_delay_ms(9.6e-7, 1e-3) is None


# ---- the verdicts on synthetic numbers -----------------------------------------------------
GOOD = {"tracking_rms_free_motion_rad": 1e-4, "contact_onsets": 1.0, "settling_time_s": 2.8,
        "impact_bounces": 0.0, "held_contact_fraction": 1.0,
        "loss_of_contact_s": 0.0, "held_force_Nm": 6.9, "held_force_mean_Nm": 6.9,
        "held_force_std_Nm": 1e-3, "peak_force_onset_Nm": 6.6,
        "peak_penetration_onset_rad": 0.0066, "f_h_rel_error": 0.02, "f_e_rel_error": 0.02,
        "f_h_rms_error_Nm": 0.08, "f_e_rms_error_Nm": 0.08,
        "f_e_error_onset_Nm": 0.2, "f_e_error_held_Nm": 2e-5,
        "peak_alpha_m_Nm": 0.5, "peak_alpha_s_Nm": 1.2,
        **{f"x_s_deviation_{w}_rad": 0.0 for w in metrics.WINDOWS},
        **{f"impedance_residual_slave_rms_{w}_Nm": 1e-3 for w in metrics.WINDOWS}}
LIMIT_CYCLE = {"contact_onsets": 8.0, "settling_time_s": float("nan"), "held_contact_fraction": 0.8,
               "f_h_rel_error": 0.3, "f_e_rel_error": 0.3, "f_e_error_held_Nm": 2.0}


def _outcome(case, controller, delay, *, diverged_at=None, phi=None, **values):
    extra = [] if phi is None else [f"master.sliding.phi={phi}", f"slave.sliding.phi={phi}"]
    sc = load_scenario(case=case, controller=controller,
                       overrides=[f"channel.T1={delay / 1e3}", f"channel.T2={delay / 1e3}"]
                       + extra)
    spec = plan.RunSpec(case, controller, delay, phi)
    return RunOutcome(spec, spec.name((delay, delay)), sc, Path(f"{case}_{controller}.mcap"),
                      status=0, diverged_at=diverged_at,
                      metrics=RunMetrics(Windows((), (), (), ()), {**GOOD, **values}))


def _runs(**proposed) -> ReportRuns:
    runs = ReportRuns()
    for c in CASES:
        for k in CONTROLLERS:
            runs.matrix[(c, k)] = _outcome(c, k, 50, **(proposed if k == "smc" else {}))
    for k in CONTROLLERS:
        runs.sweep[(k, 50.0)] = runs.matrix[("nominal", k)]
    return runs


def _claim(cl, title):
    return next(c for c in cl if c.title.startswith(title))


def test_describe_delays_and_phis():
    assert describe_delays({1: True, 10: True, 50: False}) == "T1 = T2 ≤ 10 ms"
    assert describe_delays({1: False, 10: True, 50: True}) == "T1 = T2 ≥ 10 ms"
    assert describe_delays({1: True, 10: False, 50: True}) == "T1 = T2 ∈ {1, 50} ms"
    assert describe_delays({1: False, 10: None}) == ""
    assert describe_phis({0.05: False, 0.1: False, 0.5: True, 1: True}) == "φ ≥ 0.5 rad/s"
    assert phi_text(0.05, 0.1) == "φ_m = 0.05 rad/s, φ_s = 0.1 rad/s"
    assert plan.RunSpec("nominal", "smc", None, 0.5).name((50, 50)) == \
        "nominal_smc_T50ms_phi0.5"


def test_tracking_and_contact_follow_the_windows_and_the_sweeps():
    runs = _runs()
    runs.sweep[("smc", 10.0)] = _outcome("nominal", "smc", 10)
    runs.sweep[("smc", 200.0)] = _outcome("nominal", "smc", 200, diverged_at=12.5,
                                          tracking_rms_free_motion_rad=0.5)
    cl = claims.judge(runs, 1.5, "T1 = T2 = 50 ms")
    assert len(cl) == 10
    v1 = _claim(cl, "Free-motion tracking").verdict
    assert v1.startswith("**holds only when T1 = T2 ≤ 50 ms**") and "fails at 200" in v1
    assert any("diverged at 12.50 s" in ln for ln in _claim(cl, "Free-motion").numbers)
    assert _claim(cl, "Stable contact").verdict.startswith("**holds only when T1 = T2 ≤ 50")
    table = markdown_table(sorted(runs.sweep.values(), key=lambda r: r.name), MD_SHORT)
    assert "**yes** (t = 12.50 s)" in table             # a diverged run is kept, marked
    row = csv_row(runs.sweep[("smc", 200.0)])
    assert row["status"] == "diverged" and row["diverged_at_s"] == 12.5


def test_contact_claims_limit_cycle_and_a_bounce_of_the_impedance_law():
    runs = _runs(**LIMIT_CYCLE)
    runs.matrix[("over", "impedance")] = _outcome("over", "impedance", 50, contact_onsets=2.0,
                                                  held_contact_fraction=0.95)
    phis = {0.05: runs.matrix[("nominal", "smc")],
            0.5: _outcome("nominal", "smc", 50, phi=0.5)}
    runs.phis = phis
    cl = claims.judge(runs, 1.5, "T1 = T2 = 50 ms")
    v3 = _claim(cl, "Stable contact").verdict
    assert v3.startswith("**does not hold** with the assumed φ = 0.5 rad/s")
    assert v3.endswith("**holds only when φ ≥ 0.5 rad/s** (φ sweep: nominal case, smc, "
                       "T1 = T2 = 50 ms; fails at φ = 0.05 rad/s)")
    assert any("never settled" in ln for ln in _claim(cl, "Stable contact").numbers)
    v4 = _claim(cl, "Unstable contact of the impedance law").verdict
    assert v4.startswith("**holds**: ") and "in over and passes it in the nominal" in v4
    runs.matrix[("over", "impedance")] = _outcome("over", "impedance", 50)
    v4 = _claim(claims.judge(runs, 1.5, "x"), "Unstable contact of the impedance").verdict
    assert v4.startswith("**does not hold**")
    r = _outcome("nominal", "smc", 50, contact_onsets=0.0)
    assert check_contact(r).passed is None                 # no contact: not measurable


def test_each_threshold_rejects_a_counter_example_and_accepts_a_good_run():
    """Claim 1: the nominal runs' free-motion tracking passes, a run that lets the release
    transient in (the old window, 1.07 mrad) fails; claims 3 and 4: an impact bounce at the
    onset passes, a loss of contact in the held window fails, so does a force that never
    settles; claim 5: 2 % estimation error passes, 30 % of f_h fails, and so does an f_e
    estimate 20 % of the held force off at the contact onset (the whole-run RMS would not
    show it)."""
    lim = THRESHOLDS["tracking"] * 1.5
    for v, ok in ((1.86e-7, True), (1.28e-5, True), (1.07e-3, False)):
        r = _outcome("nominal", "smc", 50, tracking_rms_free_motion_rad=v)
        assert check_tracking(r, lim).passed is ok
    bounce = _outcome("nominal", "smc", 50, contact_onsets=3.0, impact_bounces=2.0)
    assert check_contact(bounce).passed is True
    lost = _outcome("nominal", "smc", 50, contact_onsets=2.0, held_contact_fraction=0.95)
    assert check_contact(lost).passed is False
    assert check_contact(_outcome("nominal", "smc", 50, **LIMIT_CYCLE)).passed is False
    assert check_estimation(_outcome("nominal", "smc", 50)).passed is True
    assert check_estimation(_outcome("nominal", "smc", 50, f_h_rel_error=0.3)).passed is False
    late = _outcome("nominal", "smc", 50, f_e_error_onset_Nm=0.2 * 6.9, f_e_rel_error=0.02)
    assert check_estimation(late).passed is False


def test_fig4_claim_needs_a_large_growth_that_fails_the_tracking_criterion():
    """Claim 8 accepts off-nominal tracking 139× and 36× the nominal run's (both failing
    claim 1's 0.15 mrad) and rejects a case that grows only 5× (within the criterion)."""
    runs = _runs()
    nominal = dict(tracking_rms_free_motion_rad=1.28e-5)
    runs.matrix[("nominal", "impedance")] = _outcome("nominal", "impedance", 50, **nominal)
    runs.matrix[("over", "impedance")] = _outcome("over", "impedance", 50,
                                                  tracking_rms_free_motion_rad=1.77e-3)
    runs.matrix[("under", "impedance")] = _outcome("under", "impedance", 50,
                                                   tracking_rms_free_motion_rad=4.55e-4)
    v = _claim(claims.judge(runs, 1.5, "x"), "Fig. 4").verdict
    assert v.startswith("**holds**") and "138× (over)" in v and "35.5× (under)" in v
    runs.matrix[("under", "impedance")] = _outcome("under", "impedance", 50,
                                                   tracking_rms_free_motion_rad=6.4e-5)
    v = _claim(claims.judge(runs, 1.5, "x"), "Fig. 4").verdict
    assert v.startswith("**does not hold**: under")


def test_sliding_impedance_claim_compares_the_target_residuals():
    """Claim 9 holds when smc's slave residual is at most the impedance law's everywhere and
    fails when it is larger in one case-window."""
    runs = _runs(**{f"impedance_residual_slave_rms_{w}_Nm": 5e-4 for w in metrics.WINDOWS})
    assert _claim(claims.judge(runs, 1.5, "x"), "The desired impedance").verdict.startswith(
        "**holds**")
    runs.matrix[("over", "smc")] = _outcome("over", "smc", 50, **{
        "impedance_residual_slave_rms_held_contact_Nm": 2e-3})
    cl = _claim(claims.judge(runs, 1.5, "x"), "The desired impedance")
    assert cl.verdict.startswith("**does not hold**") and "in 1 of 6 case-windows" in cl.verdict


def test_gain_condition_claim_checks_the_measured_alpha_against_k_g():
    """Claim 10 passes with max |α| 1.2 N·m < K_g = 2 N·m and fails at 2.5 N·m."""
    runs = _runs()
    cl = _claim(claims.judge(runs, 1.5, "x"), "The switching gains")
    assert cl.verdict.startswith("**holds**") and "largest 1.2 N·m" in cl.verdict
    runs.matrix[("under", "smc")] = _outcome("under", "smc", 50, peak_alpha_s_Nm=2.5)
    v = _claim(claims.judge(runs, 1.5, "x"), "The switching gains").verdict
    assert v.startswith("**does not hold**") and "1 of 6 side-runs" in v


def test_sliding_disturbance_of_a_known_surface():
    """α = −(m ṡ + K_g sat(s/φ)): for s(t) = a t on a smc run the peak |α| after the
    reaching time is m a + K_g min(1, a t_end / φ)."""
    sc = load_scenario(case="nominal", controller="smc")
    t = np.arange(0, 3.0, sc.dt)
    a = 0.1
    cols = {"t": t, "s_m": a * t, "s_s": a * t}
    am, as_ = metrics.sliding_disturbance(cols, sc)
    v = sc.values
    for got, side in ((am, "master"), (as_, "slave")):
        m, k_g, phi = v[side]["plant"]["m"], v[side]["sliding"]["k_g"], v[side]["sliding"]["phi"]
        assert got == pytest.approx(m * a + k_g * min(1.0, a * t[-1] / phi), rel=1e-9)
    imp = load_scenario(case="nominal", controller="impedance")
    assert metrics.sliding_disturbance(cols, imp)[1] == pytest.approx(v["slave"]["plant"]["m"] * a)
    assert all(math.isnan(x) for x in metrics.sliding_disturbance({"t": t}, sc))


def test_robustness_is_judged_comparatively_with_the_ratio():
    runs = _runs(x_s_deviation_free_motion_rad=0.002)
    for c in CASES:
        if c != "nominal":
            runs.matrix[(c, "impedance")] = _outcome(c, "impedance", 50,
                                                     x_s_deviation_free_motion_rad=0.002)
    v = _claim(claims.judge(runs, 1.5, "x"), "Robustness").verdict
    assert v.startswith("**does not hold**") and "over 1" in v and "under 1" in v
    runs.matrix[("over", "smc")] = _outcome("over", "smc", 50,
                                            x_s_deviation_free_motion_rad=0.0005)
    cl = _claim(claims.judge(runs, 1.5, "x"), "Robustness")
    assert cl.verdict.startswith("**holds only for the over case(s)**")
    assert any(ln.startswith("over: free motion 0.0005 rad (smc) vs 0.002 rad (impedance), "
                             "ratio 0.25") for ln in cl.numbers)
    assert THRESHOLDS["robust_ratio"] == 0.5


def test_stability_claim_names_both_forms_and_the_runs():
    def finding(form, ctrl, band, ok, mx, run):
        return stability.FormFinding(form, ctrl, band, (1e-3, 3141.6), 0.1, ok, -1.0, 10.0,
                                     -1.0, 15.0, 0.0, 1.0, ["η < 1"], mx, mx > 0, "η < 1", run)
    runs = _runs()
    runs.sweep[("smc", 1.0)] = _outcome("nominal", "smc", 1)
    runs.stability[58.0] = _outcome("nominal", "smc", 58)
    runs.order = list(runs.matrix.values())
    f = [finding("printed", "", "full", False, 9.6e-7, None),
         finding("derived", "smc", "full", False, 0.0, None),
         finding("derived", "smc", "low", True, 0.1166, 58.0)]
    cl = _claim(claims.judge(runs, 1.5, "T1 = T2 = 50 ms", f), "Absolute stability")
    assert cl.verdict.startswith("**does not hold**: neither eq. (36) as printed nor the loop")
    assert "0.96 µs (printed), none (derived)" in cl.verdict
    text = "\n".join(cl.numbers)
    assert "T1 = T2 = 58 ms: nominal_smc_T58ms: bounded" in text
    assert "T1 = T2 = 1 ms: nominal_smc_T1ms: bounded" in text
    assert "0 of 6 diverged" in text


def test_metrics_and_verdicts_import_neither_ros_nor_matplotlib():
    """The pure parts of the report load in a fresh interpreter without ROS or matplotlib."""
    code = ("import sys\n"
            "import teleop_analysis.report.metrics, teleop_analysis.report.claims\n"
            "import teleop_analysis.report.transparency, teleop_analysis.report.stability\n"
            "bad = sorted(m for m in sys.modules if m.split('.')[0] in "
            "('rclpy', 'matplotlib', 'std_msgs', 'rosidl_runtime_py', 'mcap'))\n"
            "assert not bad, bad\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr


def test_bad_configuration_is_refused_before_any_run(tmp_path, capsys):
    assert report_main(["--out", str(tmp_path / "r"), "--delays", "2.5"]) == 2
    err = capsys.readouterr().err
    assert "channel.T1" in err and "not a whole number of samples" in err
    assert report_main(["--out", str(tmp_path / "r"), "--phis", "0.1", "0"]) == 2
    assert "sliding.phi = 0.0: must be > 0" in capsys.readouterr().err
    assert report_main(["--out", str(tmp_path / "r"), "--set", "excitation.periods=1"]) == 2
    assert "excitation.periods" in capsys.readouterr().err
    assert report_main(["--out", str(tmp_path / "r"), "--njoint-duration", "0"]) == 2
    assert "--njoint-duration 0.0: must be > 0 s" in capsys.readouterr().err
    assert report_main(["--out", str(tmp_path / "r"), "--njoint-set",
                        "robots.joints=[a, a]"]) == 2
    assert "robots.joints" in capsys.readouterr().err
    assert not (tmp_path / "r" / "bags").exists()


# ---- one short end-to-end run ---------------------------------------------------------------
# 2 s runs that reach a wall at 0.3 rad and hold against it (path at its level 0.8-1.3 s); the
# excitation shrunk to 6 lines over 5-60 rad/s, 3 periods of 1.257 s from t = 1 s
SHORT = ["--duration", "2", "--delays", "10", "50", "--phis", "0.05", "0.5",
         "--set", "path.t_rise=0.2", "--set", "path.rise_time=0.6", "--set", "path.level=0.4",
         "--set", "path.t_fall=1.3", "--set", "path.fall_time=0.5", "--set", "wall.x_w=0.3",
         "--set", "excitation.t_start=1.0", "--set", "excitation.omega_min=5",
         "--set", "excitation.omega_max=60", "--set", "excitation.lines=6",
         "--set", "excitation.periods=3"]
# the 2-DOF experiment on 4 s arm runs that reach the wall, push, hold and let go (m, s), no
# max-delay bisection
NJOINT = ["--njoint-duration", "4", "--no-njoint-max-delay", "--njoint-set",
          "path.times=[0.0, 0.3, 1.3, 2.3, 2.8, 3.5]", "path.x=[0.25, 0.25, 0.46, 0.46, 0.30, 0.25]",
          "path.y=[0.15, 0.15, 0.20, 0.20, 0.20, 0.15]",
          "path.phases=[start, contact, hold, release, return]"]
FIGURES = ["fig3.png", "fig4.png", "fig5.png", "fig6.png", "contact.png", "sweep.png",
           "phi_sweep.png", "transparency.png"]
TABLES = ["REPORT.md"] + [f"{n}.{x}" for n in ("metrics", "windows", "contact", "impedance",
                                                "sweep", "phi_sweep", "stability",
                                                "transparency") for x in ("md", "csv")] \
    + ["robustness.csv", "ablation.csv"]


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    return report_main(["--out", str(out)] + SHORT + NJOINT), out


@pytest.mark.slow
def test_report_writes_every_file_and_every_figure_is_an_image(generated):
    import matplotlib.image
    rc, out = generated
    assert rc == 0
    for name in TABLES + FIGURES:
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    bags = sorted(p.name for p in (out / "bags").glob("*.mcap")
                  if not p.name.startswith("planar2_"))       # the 2-DOF ones: below
    # 6 Table 2, 2 sweep (10 ms), 1 φ (0.05), 2 stability (2 and 58 ms), 4 transparency,
    # 4 observer ablation
    assert len(bags) == 19, bags
    assert sum("_true_observer" in b for b in bags) == 4, bags
    assert "nominal_smc_T50ms_exc_wall.mcap" in bags and "nominal_smc_T58ms.mcap" in bags
    for name in FIGURES:
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) < 250_000, name
        img = matplotlib.image.imread(out / name)
        assert img.ndim == 3 and img.shape[0] >= 300 and img.shape[1] >= 500, name
        assert img.std() > 0.01, f"{name} is blank"


@pytest.mark.slow
def test_report_tables_name_the_windows_and_judge_every_claim(generated):
    _, out = generated
    rows = list(csv.DictReader(open(out / "metrics.csv")))
    assert {(r["case"], r["controller"]) for r in rows} == {(c, k) for c in CASES
                                                             for k in CONTROLLERS}
    for r in rows:
        for col in ("tracking_rms_free_motion_rad", "contact_onsets", "settling_time_s",
                    "impedance_residual_master_rms_free_motion_Nm",
                    "impedance_residual_slave_rms_contact_onset_Nm",
                    "x_s_deviation_free_motion_rad", "f_e_rel_error"):
            assert col in r, col
        assert float(r["contact_onsets"]) >= 1 and r["status"] == "ok"
        assert math.isfinite(float(r["tracking_rms_free_motion_rad"]))
    tr = list(csv.DictReader(open(out / "transparency.csv")))
    assert {(r["controller"], r["condition"]) for r in tr} == {
        (k, c) for k in CONTROLLERS for c in plan.EXCITATION_CONDITIONS}
    wall = [r for r in tr if r["condition"] == "wall"]
    assert all(float(r["coherence"]) > 0.9 and float(r["Ze_mag"]) > 0 for r in wall)
    text = (out / "REPORT.md").read_text()
    for name in FIGURES:
        assert f"]({name})" in text, name
    section = text.split("## Claims of the paper", 1)[1].split("## Robustness under", 1)[0]
    for title in ("Free-motion tracking", "Robustness of the sliding-mode controller",
                  "Stable contact with the hard wall", "Unstable contact of the impedance law",
                  "Force-estimation accuracy", "Absolute stability", "Transparency"):
        line = next(ln for ln in section.splitlines() if f"**{title}" in ln)
        assert any(v in line for v in ("**holds", "**does not hold", "**measured",
                                       "cannot be judged")), line
    assert "ratio" in section and "T1 = T2 = 58 ms" in section
    assert "## Absolute stability (Llewellyn)" in text and "## Transparency" in text


@pytest.mark.slow
def test_report_includes_the_2dof_experiment_with_measured_numbers(generated):
    rc, out = generated
    assert rc == 0
    arm_bags = sorted(p.name for p in (out / "bags").glob("planar2_*.mcap"))
    from teleop_analysis import njoint_report
    expected = {f"{r.name}.mcap" for r in njoint_report.plan_runs()}
    assert len(expected) == 9 and set(arm_bags) == expected, arm_bags   # 5 nominal, 2 x 2 cases
    for name in ("njoint_paths.png", "njoint_forces.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    text = (out / "REPORT.md").read_text()
    section = text.split("## The 2-DOF experiment", 1)[1].split("## Definitions", 1)[0]
    assert "](njoint_paths.png)" in section and "](njoint_forces.png)" in section
    rows = {line.split("|")[1].strip(): [c.strip() for c in line.split("|")[2:-1]]
            for line in section.splitlines() if line.startswith("| ") and ", " in line[:30]}
    for ctrl in ("impedance", "smc", "pd", "wave", "tdpa"):
        cells = rows[f"{ctrl}, nominal"]
        assert cells[0] == "yes", cells                     # bit-exact against teleop-sim
        assert 0.0 < float(cells[1]) < 0.1, cells            # tracking RMS (rad), measured
        mean = float(cells[4].split("±")[0])                 # hold force (N): it pushed
        assert mean > 1.0, cells
    for ctrl in ("impedance", "smc"):                        # Table 2's over case diverges
        assert "DIVERGED at 0." in rows[f"{ctrl}, over"][1], rows[f"{ctrl}, over"]
    assert "### Stability for n joints" in section and "### Verdict" in section
    assert "The paper's n-DOF statement" in section and "(not run: --no-max-delay)" in section
    # NJOINT.md and its CSVs are written from the same runs as this section
    njoint = (out / "NJOINT.md").read_text()
    assert njoint.startswith("# The 2-DOF experiment")
    assert njoint.split("\n", 1)[1].strip() in text
    with open(out / "njoint_metrics.csv") as fh:
        names = [row["name"] for row in csv.DictReader(fh)]
    assert set(names) == {n[:-len(".mcap")] for n in expected}
    with open(out / "njoint_phi_sweep.csv") as fh:
        from teleop_analysis.report.plan import DEFAULT_PHIS
        assert [float(r["phi_radps"]) for r in csv.DictReader(fh)] == list(DEFAULT_PHIS)
    import json
    record = json.loads((out / "provenance.json").read_text())
    assert {"NJOINT.md", "njoint_metrics.csv", "njoint_phi_sweep.csv"} <= set(record)


def test_the_observer_ablation_states_the_share_of_the_deviation():
    """Claim 2's mechanism: a case deviating 2.5 mrad that deviates 0.3 mrad with the slave
    observer's model at the true plant owes 88 % of its deviation to the observer."""
    runs = _runs(x_s_deviation_free_motion_rad=0.0025)
    for c in CASES:
        if c != "nominal":
            runs.matrix[(c, "impedance")] = _outcome(c, "impedance", 50,
                                                     x_s_deviation_free_motion_rad=0.0025)
            for k in CONTROLLERS[:2]:
                runs.ablation[(c, k)] = _outcome(c, k, 50, x_s_deviation_free_motion_rad=3e-4)
    assert claims.observer_share(runs.matrix[("over", "smc")],
                                 runs.ablation[("over", "smc")]) == pytest.approx(0.88)
    cl = _claim(claims.judge(runs, 1.5, "x"), "Robustness")
    assert cl.verdict.startswith("**does not hold**")
    assert "accounts for 88.0 % (over), 88.0 % (under) of the smc run's deviation" in cl.verdict
    assert any(ln.startswith("over: impedance: free-motion deviation 0.0025 rad → 0.0003 rad")
               for ln in cl.numbers)
    runs.ablation.clear()
    assert "ablation" not in _claim(claims.judge(runs, 1.5, "x"), "Robustness").verdict
