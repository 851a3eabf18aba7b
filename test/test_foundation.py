"""The control math against analytic answers (issue 2's must-show list)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from teleop_scenario.config import load_scenario
from teleop_runs.sim import run_reference
from teleop_channel.delay import DelayLine, Inbox
from teleop_plants.layouts import MasterSample, SlaveSample, rest_slave_sample
from teleop_master.station import MasterStation, master_params
from teleop_plants.observer import (MASTER_SIGN, SLAVE_SIGN, ObserverParams, observer_estimate,
                                    observer_init, observer_update)
from teleop_plants.plant import PlantParams, PlantState, rk4_step
from teleop_control.paper import slave_impedance_torque, slave_impedance_torque_expanded
from teleop_slave.station import SlaveStation, slave_params
from dataclasses import replace


def second_order_response(m, c, k, x0, v0, forced, t):
    """x(t) of m x'' + c x' + k x = forced (constant) from (x0, v0): eigen-decomposition."""
    a = np.array([[0.0, 1.0], [-k / m, -c / m]])
    xf = np.array([forced / k, 0.0])
    lam, vec = np.linalg.eig(a)
    coef = np.linalg.solve(vec, np.array([x0, v0]) - xf)
    return np.real((vec[0] * coef) @ np.exp(np.outer(lam, t))) + xf[0]


# ---- controllers against their target impedances -----------------------------------------
def test_master_force_step_follows_target_impedance():
    sc = load_scenario(controller="impedance")
    p = master_params(sc)
    # exact model, fast observer: once f̂_h has converged the closed loop must be the target
    p = replace(p, observer=replace(p.observer, gain=200.0))
    force, t0 = 1.0, 0.5
    station = MasterStation(p, hand=lambda t, x, v: force if t >= t0 else 0.0)
    rest = rest_slave_sample()
    xs, ts = [], []
    for k in range(20000):
        sample, _ = station.step(k, rest)
        ts.append(sample.t)
        xs.append(sample.x_m)
    t, x = np.array(ts), np.array(xs)
    imp = station.law.impedance
    after = t >= t0 + 5.0 / p.observer.gain + 0.01
    expected = second_order_response(imp.m_bar, imp.c_bar, imp.k_bar, 0.0, 0.0, force,
                                     t[after] - t0)
    # final value F / k̄m = 5 rad; 1 % of it
    assert np.max(np.abs(x[after] - expected)) < 0.01 * force / imp.k_bar
    assert abs(x[-1] - force / imp.k_bar) < 0.01 * force / imp.k_bar


def test_slave_tracks_delayed_master_with_target_impedance():
    sc = load_scenario(controller="impedance")
    p = slave_params(sc)
    law = SlaveStation(p).law
    mi, kp, kf = law.master_impedance, law.kp, law.kf
    amp, w = 0.5, 2.0
    d1, dt = sc.d1, sc.dt

    def master_at(t):
        """A master trajectory with f̂_h^T consistent with the master's target (f_e = 0)."""
        if t <= 0.0:
            return 0.0, 0.0, 0.0
        x, v, a = amp * (1 - math.cos(w * t)), amp * w * math.sin(w * t), amp * w * w * math.cos(w * t)
        return x, v, mi.m_bar * a + mi.c_bar * v + mi.k_bar * x

    x0 = 0.2
    station = SlaveStation(p, initial=PlantState(x0, 0.0))
    errs, ts = [], []
    for k in range(4000):
        t_T = (k - d1) * dt
        x_m, v_m, f_h = master_at(t_T)
        remote = MasterSample(k=float(k - d1), t=t_T, x_m=x_m, v_m=v_m, f_h_hat=f_h, f_e_hat_T=0.0)
        _, tel = station.step(k, remote)
        errs.append(tel.x_tilde)
        ts.append(tel.t)
    t, e = np.array(ts), np.array(errs)
    imp = station.law.impedance
    expected = second_order_response(imp.m_bar, imp.c_bar, imp.k_bar, x0, 0.0, 0.0, t)
    assert np.max(np.abs(e - expected)) < 0.01 * x0
    assert kf == 1.0 and kp == 1.0


def test_slave_law_equals_expanded_eq23():
    sc = load_scenario(case="over")
    p = SlaveStation(slave_params(sc)).law
    rng = np.random.default_rng(1)
    for _ in range(20):
        x_s, v_s, x_m, v_m, fh, fe, fett = rng.normal(size=7)
        from teleop_plants.laws import target_acceleration
        a_m = target_acceleration(p.master_impedance, p.kf, x_m, v_m, fh, fett)
        direct = slave_impedance_torque(p.nominal, p.impedance, p.kp, v_s, x_s - p.kp * x_m,
                                        v_s - p.kp * v_m, a_m, fe)
        expanded = slave_impedance_torque_expanded(p.nominal, p.impedance, p.master_impedance,
                                                   p.kp, p.kf, x_s, v_s, x_m, v_m, fh, fe, fett)
        assert direct == pytest.approx(expanded, rel=1e-12, abs=1e-12)


# ---- observer ------------------------------------------------------------------------------
def run_observer(sign, force, n, dt=1e-3, gain=10.0, tau_fn=lambda t: 0.0):
    plant = PlantParams(m=0.2, c=0.5)
    op = ObserverParams(gain=gain, m_hat=plant.m, c_hat=plant.c, sign=sign)
    state, obs = PlantState(), observer_init(op, 0.0)
    est, true = [], []
    for k in range(n):
        t = k * dt
        tau = tau_fn(t)
        est.append(observer_estimate(op, obs, state.v))
        true.append(force(t))
        obs = observer_update(op, obs, dt, state.v, tau)
        state = rk4_step(plant, state, t, dt, tau, lambda tt, x, v: sign * force(tt))
    return np.arange(n) * dt, np.array(true), np.array(est)


@pytest.mark.parametrize("sign", [MASTER_SIGN, SLAVE_SIGN])
def test_observer_constant_force_within_one_percent_after_5_over_L(sign):
    gain = 10.0
    t, f, fh = run_observer(sign, lambda t: 2.0, int(5.0 / gain / 1e-3) + 1, gain=gain,
                            tau_fn=lambda t: 0.3 * math.sin(3 * t))
    assert abs(fh[-1] - 2.0) < 0.01 * 2.0


@pytest.mark.parametrize("sign", [MASTER_SIGN, SLAVE_SIGN])
@pytest.mark.parametrize("w", [2.0, 10.0, 40.0])
def test_observer_sinusoid_matches_first_order_lowpass(sign, w):
    gain, dt = 10.0, 1e-3
    periods = max(6, int(w * 2))
    n = int((3.0 + periods * 2 * math.pi / w) / dt)
    t, f, fh = run_observer(sign, lambda t: math.sin(w * t), n, dt=dt, gain=gain)
    keep = t > 3.0
    basis = np.column_stack([np.sin(w * t[keep]), np.cos(w * t[keep])])
    (a, b), *_ = np.linalg.lstsq(basis, fh[keep], rcond=None)
    measured = complex(a, b)      # fh ≈ Im(H e^{jwt}) → a = Re H, b = Im H
    expected = gain / (1j * w + gain)
    assert abs(measured) == pytest.approx(abs(expected), rel=0.03)
    assert math.atan2(b, a) == pytest.approx(np.angle(expected), abs=0.03)


# ---- held contact ------------------------------------------------------------------------
def test_held_contact_equilibrium_matches_static_impedances():
    sc = load_scenario(controller="impedance", duration=32.0)
    cols = run_reference(sc).trajectory.table()
    i = int(round(31.0 / sc.dt))
    x_s, x_m, f_e, f_h = (cols[c][i] for c in ("x_s", "x_m", "f_e", "f_h"))
    ks = sc.values["slave"]["impedance"]["k_bar"]
    km = sc.values["master"]["impedance"]["k_bar"]
    kp, kf = sc.values["scale"]["kp"], sc.values["scale"]["kf"]
    assert f_e > 1.0
    assert ks * (x_s - kp * x_m) == pytest.approx(-f_e, rel=1e-3)
    assert km * x_m == pytest.approx(f_h - kf * f_e, rel=1e-3, abs=1e-4)
    # and the closed form with the operator's and the wall's springs (x_d at its level)
    wall, op, level = sc.wall, sc.operator, sc.path.level
    # unknowns x_m, x_s: ks(x_s - kp x_m) = -kw(x_s - xw); km x_m = kh(level - x_m) - kf kw(x_s - xw)
    a = np.array([[-ks * kp, ks + wall.k_w], [km + op.k_h, kf * wall.k_w]])
    b = np.array([wall.k_w * wall.x_w, op.k_h * level + kf * wall.k_w * wall.x_w])
    xm_cf, xs_cf = np.linalg.solve(a, b)
    assert x_m == pytest.approx(xm_cf, rel=1e-4)
    assert x_s == pytest.approx(xs_cf, rel=1e-5)


# ---- delay line --------------------------------------------------------------------------
def test_delay_line_delivers_sample_k_at_k_plus_D():
    line = DelayLine(7)
    inbox = Inbox(rest_slave_sample())
    inbox.add(line.opening(rest_slave_sample()))
    for k in range(40):
        assert inbox.ready(k)
        held = inbox.take(k)
        assert held.k == (k - 7 if k >= 7 else -1)
        inbox.add(line.send(SlaveSample(k=float(k), t=k * 1e-3, x_s=k, v_s=0, f_e_hat=0)))
        assert not inbox.ready(k + 8)
    assert inbox.stale == 0


def test_reference_run_with_unequal_delays():
    sc = load_scenario(duration=0.2, overrides=["channel.T1=0.003", "channel.T2=0.011"])
    traj = run_reference(sc).trajectory
    k = traj.master["k"]
    assert sc.d1 == 3 and sc.d2 == 11
    np.testing.assert_array_equal(traj.slave["remote_k"], np.where(k >= 3, k - 3, -1))
    np.testing.assert_array_equal(traj.master["remote_k"], np.where(k >= 11, k - 11, -1))
    # the slave's f̂_e^TT is its own f̂_e of T1 + T2 earlier (the master's echo)
    fe = traj.slave["f_e_hat"]
    np.testing.assert_array_equal(traj.slave["f_e_hat_TT"][14:], fe[:-14])


def test_inbox_ignores_stale_and_duplicate_samples():
    inbox = Inbox(rest_slave_sample())
    s = lambda k: SlaveSample(k=float(k), t=0.0, x_s=float(k), v_s=0.0, f_e_hat=0.0)
    for k in (3, 3, 1, 5):
        inbox.offer(s(k))
    assert inbox.held.k == 5 and inbox.accepted == 2 and inbox.stale == 2
