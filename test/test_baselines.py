"""The delay-robust baselines (issue 12): wave variables, TDPA and PD with damping injection.

Short runs on a compressed path (rise over 3 s from t = 0, the wall reached near 2 s) keep
the suite quick; the full paper scenario runs in `teleop-compare`.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from teleop_runs.bag.reader import read_trajectory
from teleop_bringup.launch.inprocess import run_inprocess
from teleop_runs.sim import run_reference
from teleop_runs.sim_cli import main as sim_main
from teleop_runs.trajectory import max_column_difference
from teleop_control import pd, tdpa, wave
from teleop_scenario.config import ConfigError, load_scenario

SHORT = ["path.t_rise=0", "path.rise_time=3", "path.t_fall=5", "path.fall_time=2",
         "duration=8"]


def short(controller: str, *extra: str):
    return load_scenario(controller=controller, overrides=[*SHORT, *extra])


# ---- wave variables --------------------------------------------------------------------------
@pytest.mark.parametrize("b,k_s", [(5.0, 0.0), (5.0, 20.0), (0.3, 3.0), (40.0, 1.0)])
def test_wave_at_zero_delay_with_matching_is_a_direct_coupling_with_damping_b(b, k_s):
    """Connect the two transforms without delay (u_s = u_m, v_m = v_s) and solve the
    algebraic loop: with b_s = b, F_m = F_s = k_s (x_sd - x_s) + b (ẋ_m - ẋ_s), ẋ_sd = ẋ_m."""
    rng = np.random.default_rng(12)
    for v_m, v_s, x_sd, x_s in rng.normal(size=(50, 4)):
        def returned(u):                 # the slave's wave v_s for an incoming u
            f_s = wave.slave_force(b, k_s, b, u, x_sd, x_s, v_s)
            return wave.slave_transform(b, u, f_s)[1]
        g0, g1 = returned(0.0), returned(1.0) - returned(0.0)   # v_s = g0 + g1 u (affine)
        # master: u = √(2b) ẋ_m - v, with v = g0 + g1 u
        u = (math.sqrt(2 * b) * v_m - g0) / (1.0 + g1)
        v = g0 + g1 * u
        f_m, u_m = wave.master_transform(b, v_m, v)
        assert u_m == pytest.approx(u, rel=1e-12, abs=1e-12)
        f_s = wave.slave_force(b, k_s, b, u, x_sd, x_s, v_s)
        v_sd, _ = wave.slave_transform(b, u, f_s)
        direct = k_s * (x_sd - x_s) + b * (v_m - v_s)
        assert f_m == pytest.approx(direct, rel=1e-10, abs=1e-10)
        assert f_s == pytest.approx(direct, rel=1e-10, abs=1e-10)
        assert v_sd == pytest.approx(v_m, rel=1e-10, abs=1e-10)


@pytest.mark.parametrize("b_s", [0.0, 1.0, 5.0, 25.0])
def test_wave_reflection_at_a_held_slave_is_zero_only_when_matched(b_s):
    """Slave held (ẋ_s = 0, k_s = 0): v_s = r u with r = (b - b_s)/(b + b_s)."""
    b, u = 5.0, 0.7
    f_s = wave.slave_force(b, 0.0, b_s, u, 0.0, 0.0, 0.0)
    _, v_s = wave.slave_transform(b, u, f_s)
    assert v_s == pytest.approx((b - b_s) / (b + b_s) * u, abs=1e-14)


@pytest.mark.parametrize("t1,t2", [(0.001, 0.001), (0.037, 0.074), (0.25, 0.5)])
@pytest.mark.parametrize("filter_hz", [0.0, 10.0])
def test_wave_channel_energy_balance_at_constant_delay(t1, t2, filter_hz):
    """Over a run with contact, the waves leaving the channel never carry more energy than
    the waves that entered (to rounding), and each port's power is (u² - v²)/2."""
    sc = short("wave", f"channel.T1={t1}", f"channel.T2={t2}", f"wave.filter_hz={filter_hz}")
    tr = run_reference(sc).trajectory
    m, s = tr.master, tr.slave
    assert s["f_e"].max() > 1.0, "the run should reach the wall"
    e_in = m["e_sent"] + s["e_sent"]
    e_out = m["e_recv"] + s["e_recv"]
    assert np.all(e_out <= e_in + 1e-12 * (1.0 + e_in))
    dt = sc.dt
    p_m = np.cumsum(m["f_disp"] * m["v_m"]) * dt          # into the channel at the master
    p_s = np.cumsum(s["f_w"] * s["v_sd"]) * dt            # out of it at the slave
    np.testing.assert_allclose(p_m, m["e_sent"] - m["e_recv"], atol=1e-11)
    np.testing.assert_allclose(p_s, s["e_recv"] - s["e_sent"], atol=1e-11)
    assert np.all(p_m - p_s >= -1e-11)                    # the channel stores, never creates


def test_wave_integrals_reduce_position_drift_under_jitter_and_loss():
    """At a constant delay the wave-integral command equals the summed velocity command (to
    rounding). With late and lost samples (seeded) the held wave is summed again and
    skipped ones are missed; the integral restores the command: the master-slave offset
    left at rest is smaller with it."""
    impaired = ["channel.impairments.jitter_steps=20",
                "channel.impairments.loss.model=bernoulli", "channel.impairments.loss.p=0.1"]
    runs = {}
    for integrals in ("true", "false"):
        for name, extra in (("plain", []), ("impaired", impaired)):
            runs[name, integrals] = run_reference(short(
                "wave", "channel.T1=0.05", "channel.T2=0.05", f"wave.integrals={integrals}",
                *extra)).trajectory
    np.testing.assert_allclose(runs["plain", "true"].slave["x_sd"],
                               runs["plain", "false"].slave["x_sd"], atol=1e-9)
    drift = {i: abs(runs["impaired", i].master["x_m"][-1] - runs["impaired", i].slave["x_s"][-1])
             for i in ("true", "false")}
    assert drift["true"] < 0.5 * drift["false"]


# ---- TDPA --------------------------------------------------------------------------------------
def test_passivity_controllers_dissipate_exactly_the_deficit():
    rng = np.random.default_rng(3)
    dt = 1e-3
    for f, v, w in rng.normal(size=(400, 3)):
        w = abs(w) * 1e-3
        f2, alpha = tdpa.impedance_pc(f, v, w, dt)
        out0, out = -f * v * dt, -f2 * v * dt
        assert alpha >= 0.0
        assert alpha * v * v * dt == pytest.approx(max(0.0, out0 - w), abs=1e-15)
        assert out <= w + 1e-15
        if out0 > w:
            assert out == pytest.approx(w, abs=1e-15)
        v2, beta = tdpa.admittance_pc(f, v, w, dt)
        out0, out = f * v * dt, f * v2 * dt
        assert beta >= 0.0
        assert beta * f * f * dt == pytest.approx(max(0.0, out0 - w), abs=1e-15)
        assert out <= w + 1e-15


def test_tdpa_observers_stay_nonnegative_with_the_pc_and_go_negative_without():
    on = run_reference(short("tdpa", "channel.T1=0.25", "channel.T2=0.25")).trajectory
    off = run_reference(short("tdpa", "channel.T1=0.25", "channel.T2=0.25",
                              "tdpa.pc=false")).trajectory
    for side in ("master", "slave"):
        w_on = getattr(on, side)["e_obs"]
        assert w_on.min() >= -1e-12
        assert getattr(on, side)["e_pc"][-1] > 1e-3          # the PC did dissipate
        assert getattr(off, side)["e_obs"].min() < -0.1      # J: without it, a deficit
        assert getattr(off, side)["e_pc"][-1] == 0.0
    # step by step, the dissipated energy is the deficit the step would have left
    s = on.slave
    d_pc = np.diff(s["e_pc"], prepend=0.0)
    acted = d_pc > 0.0
    assert acted.sum() > 100
    np.testing.assert_allclose(s["e_obs"][acted], 0.0, atol=1e-12)


def test_tdpa_in_contact_and_free_motion_at_a_short_delay():
    tr = run_reference(short("tdpa", "channel.T1=0.01", "channel.T2=0.01")).trajectory
    assert tr.slave["f_e"].max() > 1.0
    assert abs(tr.slave["x_s"][-1] - tr.master["x_m"][-1]) < 0.05


# ---- PD with damping injection -----------------------------------------------------------------
UNDAMPED = ["channel.T1=0.5", "channel.T2=0.5", "master.plant.c=0", "slave.plant.c=0",
            "operator.b_h=0", "wall.b_w=0", "path.t_rise=1", "path.rise_time=4",
            "path.t_fall=9", "path.fall_time=4", "duration=20"]


def test_pd_at_one_second_round_trip_stable_meeting_the_condition_unstable_below(capsys):
    """Plants, hand and wall without damping of their own, so only the injected damping
    acts: 4 b_m b_s = 484 >= k_m k_s T² = 400 settles; 0.16 is flagged and oscillates up."""
    good = load_scenario(controller="pd", overrides=[*UNDAMPED, "pd.b_m=11", "pd.b_s=11"])
    assert "damping condition" not in capsys.readouterr().err
    lhs, rhs = pd.damping_margin(good.values)
    assert lhs >= rhs
    bad = load_scenario(controller="pd", overrides=[*UNDAMPED, "pd.b_m=0.2", "pd.b_s=0.2"])
    err = capsys.readouterr().err
    assert "warning: pd: damping condition fails" in err and len(err.splitlines()) == 1
    late = lambda tr: np.abs(tr.slave["v_s"][tr.slave["t"] > 17.0]).max()
    r_good, r_bad = run_reference(good), run_reference(bad)
    assert not r_good.diverged and late(r_good.trajectory) < 0.1
    assert r_bad.diverged or late(r_bad.trajectory) > 10.0


def test_pd_condition_refuse_mode_and_bound():
    with pytest.raises(ConfigError, match="pd: damping condition fails"):
        load_scenario(controller="pd", overrides=["channel.T1=0.5", "channel.T2=0.5",
                                                  "pd.damping_check=refuse"])
    sc = load_scenario(controller="pd")
    g = sc.values["pd"]
    assert pd.max_round_trip(sc.values) == pytest.approx(
        2 * math.sqrt(g["b_m"] * g["b_s"] / (g["k_m"] * g["k_s"])))
    jittery = load_scenario(controller="pd", overrides=["channel.impairments.jitter_steps=5"])
    assert pd.delay_bound(jittery.values) == pytest.approx(0.1 + 0.01)


# ---- every new controller: lock-step bit-exact, bad parameters refused ------------------------
@pytest.mark.parametrize("controller", ["wave", "tdpa", "pd"])
def test_lockstep_in_process_is_bit_exact(controller, tmp_path):
    """Motion, contact and an impaired channel (jitter, loss) within 1.5 s."""
    sc = load_scenario(controller=controller, duration=1.5, overrides=[
        "channel.T1=0.004", "channel.T2=0.007", "path.t_rise=0", "path.rise_time=1",
        "wall.x_w=0.3", "channel.impairments.jitter_steps=3",
        "channel.impairments.loss.model=bernoulli", "channel.impairments.loss.p=0.05"])
    run = run_inprocess(sc, tmp_path / "run.mcap")
    assert run.received == run.sent, "the recorder lost messages"
    got, ref = read_trajectory(run.bag), run_reference(sc).trajectory
    assert got.controller == controller
    assert len(got) == len(ref) == sc.steps
    assert ref.slave["f_e"].max() > 1.0
    assert max_column_difference(got.master, ref.master) == 0.0
    assert max_column_difference(got.slave, ref.slave) == 0.0


@pytest.mark.parametrize("controller,item,message", [
    ("wave", "wave.b=-1", "wave.b = -1: must be > 0"),
    ("wave", "wave.filter_hz=nan", "wave.filter_hz = nan: must be finite"),
    ("wave", "wave.matching=3", "wave.matching = 3: expected true or false"),
    ("wave", "scale.kp=2", "scale.kp = 2.0: the wave controller is derived for kp = kf = 1"),
    ("tdpa", "tdpa.k_s=0", "tdpa.k_s = 0: must be > 0"),
    ("tdpa", "tdpa.drift_gain=-2", "tdpa.drift_gain = -2: must be >= 0"),
    ("tdpa", "scale.kf=0.5", "scale.kf = 0.5: the tdpa controller is derived"),
    ("pd", "pd.b_m=-1", "pd.b_m = -1: must be >= 0"),
    ("pd", "pd.damping_check=maybe", "pd.damping_check = 'maybe': must be one of warn, refuse"),
])
def test_bad_parameter_refused_with_one_line(controller, item, message, capsys):
    assert sim_main(["--controller", controller, "--set", item, "--duration", "0.01"]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.splitlines()) == 1
