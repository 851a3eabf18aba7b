"""The phase windows and the 1-DOF metrics against analytic answers (teleop_runs.phases,
teleop_runs.criteria, teleop_runs.metrics.one_dof): synthetic columns with a known path, a
known force and a known tracking error; the windows and the numbers are asserted exactly."""
from __future__ import annotations

import math

import numpy as np
import pytest

import teleop_runs.metrics.one_dof as one_dof
from teleop_runs.criteria import CRITERIA, describe
from teleop_runs.kinds import compute_metrics, metrics_accumulator
from teleop_runs.phases import PathTimes, phase_windows, release_margin
from teleop_scenario.config import load_scenario

DT = 1e-3
PATH = PathTimes(t_rise=10.0, plateau=22.0, t_fall=34.0)
T = np.arange(50000) * DT


def synthetic_contact():
    """Contact from 17.8 s with two impact bounces (gaps 17.85-17.86, 17.90-17.905), a decaying
    oscillation until it stays within ±5 % of 7 N·m from 20.0 s, held to 34 s, a ramp down to
    38.0 s, a re-contact at release (38.1-38.15), then free."""
    f = np.zeros_like(T)
    f[(T >= 17.8) & (T < 34.0)] = 7.0
    osc = (T >= 17.8) & (T < 20.0)
    f[osc] = 7.0 + 3.0 * np.cos(2 * np.pi * 5 * (T[osc] - 17.8))
    f[(T >= 19.999) & (T < 20.0)] = 7.5          # the last sample out of the band
    f[((T >= 17.85) & (T < 17.86)) | ((T >= 17.90) & (T < 17.905))] = 0.0
    ramp = (T >= 34.0) & (T < 38.0)
    f[ramp] = 7.0 * (38.0 - T[ramp]) / 4.0
    f[(T >= 38.1) & (T < 38.15)] = 0.5
    return f


def test_windows_of_a_contact_with_bounces():
    w = phase_windows(T, synthetic_contact(), PATH)
    assert w.first_contact == pytest.approx(17.8)
    assert w.settled_at == pytest.approx(20.0) and w.settling_time == pytest.approx(2.2)
    assert w.held_force == pytest.approx(7.0)
    assert w.hold.bounces == 2                      # counted on their own
    assert w.hold.margin == pytest.approx(CRITERIA.margin_factor * 2.2)
    assert w.last_release == pytest.approx(38.15)
    end = 38.15 + CRITERIA.margin_factor * 2.2
    (a, b), (c, d) = w.free_motion
    assert (a, b, c, d) == (10.0, pytest.approx(17.8), pytest.approx(end), 50.0)
    # the held window starts at the path's plateau, not when the force first settles
    assert w.contact_onset == ((pytest.approx(17.8), 22.0),)
    assert w.held_contact == ((22.0, 34.0),)
    assert w.release == ((34.0, pytest.approx(end)),)
    assert w.mask("held_contact", T).sum() == 12000


def test_windows_when_the_force_never_settles():
    f = synthetic_contact()
    osc = (T >= 17.8) & (T < 34.0)
    f[osc] = 7.0 + 3.0 * np.cos(2 * np.pi * 5 * (T[osc] - 17.8))     # a limit cycle
    w = phase_windows(T, f, PATH)
    assert math.isnan(w.settled_at) and w.hold.margin == math.inf
    assert w.held_contact == ((28.0, 34.0),)        # judged on the second half of the plateau
    assert w.contact_onset == ((pytest.approx(17.8), 28.0),)
    assert w.free_motion == ((10.0, pytest.approx(17.8)),)   # none after an unsettled release


def test_windows_without_contact():
    w = phase_windows(T, np.zeros_like(T), PATH)
    assert w.free_motion == ((10.0, 50.0),) and w.contact_onset == w.held_contact == ()
    assert not w.contact and math.isnan(w.first_contact)


def test_release_margin_scales_with_the_settling():
    assert release_margin(3.0) == 3.0 * CRITERIA.margin_factor
    assert release_margin(0.0) == CRITERIA.min_margin
    assert release_margin(float("nan")) == math.inf
    assert f"±{CRITERIA.settling_band:.0%}" in describe()


@pytest.fixture(scope="module")
def scenario():
    return load_scenario(controller="smc")        # the paper's path: 10, 22, 34 s; T1 = T2


def step_columns(sc):
    """x_s = kp x_m(t - T1) + e with e = 1 mrad wherever the run is in free motion; a force
    step of 7 N·m on [17.8, 38) s; f_h = 2 kf f_e(t - T2); f̂_e off by 0.3 N·m before the
    plateau and 0.1 N·m after."""
    n, d1, d2 = len(T), sc.d1, sc.d2
    x_m = np.sin(T)
    f_e = np.zeros(n)
    f_e[17800:38000] = 7.0
    e = np.full(n, 0.5)
    e[(T >= 10.0) & (f_e == 0.0)] = 1e-3
    e[38000:38050] = 0.5                          # inside the release margin
    x_s = sc.kp * np.concatenate([np.zeros(d1), x_m[:-d1]]) + e
    f_h = 2.0 * sc.kf * np.concatenate([np.zeros(d2), f_e[:-d2]])
    f_e_hat = f_e - np.where(T < 22.0, 0.3, 0.1) * (f_e > 0)
    return {"t": T, "x_m": x_m, "x_s": x_s, "f_e": f_e, "f_h": f_h, "f_h_hat": f_h,
            "f_e_hat": f_e_hat}


def test_metrics_of_a_force_step(scenario, monkeypatch):
    cols = step_columns(scenario)
    m = compute_metrics(cols, scenario)
    assert m.first_contact == pytest.approx(17.8) and m.settling_time == 0.0
    assert m.bounces == 0 and m.contact and m.sustained_contact and not m.contact_oscillation
    assert m.tracking_rms == pytest.approx(1e-3, rel=1e-12)
    assert (m.hold_force_mean, m.hold_force_std, m.hold_contact_fraction) == (7.0, 0.0, 1.0)
    assert m.force_ratio == pytest.approx(2.0) and m.force_rms == pytest.approx(7.0)
    assert m.f_e_error_onset == pytest.approx(0.3) and m.f_e_error_held == pytest.approx(0.1)
    assert "no contact" not in m.summary()
    monkeypatch.setattr(one_dof, "BLOCK", 1000)
    whole = compute_metrics(cols, scenario).as_dict()
    acc = metrics_accumulator(scenario)
    for a in range(0, len(T), 777):
        acc.add({k: v[a:a + 777] for k, v in cols.items()})
    assert acc.result().as_dict() == whole


def test_a_run_without_contact_says_so(scenario):
    cols = step_columns(scenario)
    cols["f_e"] = cols["f_e_hat"] = np.zeros(len(T))
    m = compute_metrics(cols, scenario)
    assert not m.contact and "no contact" in m.summary() and "nan" not in m.summary()


@pytest.mark.parametrize("first, share, mean, std, word", [
    (math.nan, math.nan, math.nan, math.nan, "no contact"),   # never touched the wall
    (1.0, math.nan, math.nan, math.nan, "no contact"),        # no held-contact window
    (1.0, 0.0, 0.0, 0.0, "contact lost"),                     # touched, then none held
    (1.0, 0.98, 7.0, 0.1, "contact lost"),                    # just under contact_kept
    (1.0, 1.0, 7.0, 0.71, "contact oscillation"),             # std > 10 % of the mean
    (1.0, 1.0, 7.0, 0.69, ""),
])
def test_held_contact_failure_words(first, share, mean, std, word):
    from teleop_runs.criteria import HeldContactWords

    class Held(HeldContactWords):
        first_contact, hold_contact_fraction = first, share
        hold_force_mean, hold_force_std = mean, std
    assert Held().held_contact_failure == word


@pytest.mark.parametrize("error, held, expected", [
    (0.5, 2.0, 0.25), (0.0, 7.0, 0.0), (0.7, 0.0, math.nan), (0.7, -1.0, math.nan),
    (0.7, math.nan, math.nan), (math.nan, 7.0, math.nan)])
def test_force_error_relative_to_the_held_force(error, held, expected):
    from teleop_runs.criteria import relative_to_held
    got = relative_to_held(error, held)
    assert (math.isnan(got) and math.isnan(expected)) or got == expected
