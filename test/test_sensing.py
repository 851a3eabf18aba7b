"""Measurement noise, quantisation and an active operator (teleop_plants.sensing,
teleop_plants.operator.ActiveForce): off by default (every run as before: test_bit_identity),
the statistics they were given, reproducible from the seed, bad values refused in one line,
and a lock-step launch of the nodes with all of them on equal to the reference simulator."""
from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from teleop_master.arm_station import make_master_station
from teleop_plants.operator import ActiveForce, active_force
from teleop_plants.sensing import SensingParams, Sensor, make_sensor, quantise, stream_seed
from teleop_runs.bag.reader import read_trajectory
from teleop_runs.sim import run_reference
from teleop_runs.trajectory import max_column_difference
from teleop_scenario.config import ConfigError, load_scenario

PY = sys.executable
N = 40_000          # samples for the statistics: the std's standard error is 0.35 %


def _noise(params: SensingParams, x=None, v=None, dt=1e-3):
    """(x̃ − x, ṽ − v) over N steps of a sensor on the given true signals."""
    s = Sensor(params, "master", dt)
    x = np.zeros(N) if x is None else x
    v = np.zeros(N) if v is None else v
    m = np.array([s.measure(a, b) for a, b in zip(x, v)])
    return m[:, 0] - x, m[:, 1] - v


# ---- defaults ------------------------------------------------------------------------------
def test_the_defaults_measure_the_truth_and_the_hand_is_passive():
    sc = load_scenario()
    for side in ("master", "slave"):
        assert sc.sensing(side) == SensingParams() and sc.sensing(side).ideal
        assert make_sensor(sc.sensing(side), side, sc.dt) is None   # no generator at all
    assert sc.operator.active is None
    st = make_master_station(sc)
    assert st.sensor is None


# ---- statistics against the analytic answer ----------------------------------------------
def test_noise_has_the_standard_deviations_set_and_is_white_and_independent():
    sx, sv = 2e-3, 0.05
    ex, ev = _noise(SensingParams(x_std=sx, v_std=sv, seed=3))
    for e, s in ((ex, sx), (ev, sv)):
        assert abs(e.mean()) < 4 * s / math.sqrt(N)
        assert e.std() == pytest.approx(s, rel=0.02)          # 0.02 = 6 standard errors
        assert abs(np.corrcoef(e[1:], e[:-1])[0, 1]) < 0.02    # white: no lag-1 correlation
        # Gaussian: the fraction beyond 2 σ is 4.55 %
        assert np.mean(np.abs(e) > 2 * s) == pytest.approx(0.0455, abs=0.005)
    assert abs(np.corrcoef(ex, ev)[0, 1]) < 0.02               # the two are independent


def test_quantised_values_are_exact_multiples_of_the_quantum_and_the_nearest():
    q, qv = 1e-3, 0.01
    rng = np.random.default_rng(0)
    x, v = rng.uniform(-2, 2, 5000), rng.uniform(-5, 5, 5000)
    s = Sensor(SensingParams(x_quantum=q, v_quantum=qv), "slave", 1e-3)
    for a, b in zip(x, v):
        xm, vm = s.measure(a, b)
        assert round(xm / q) * q == xm and round(vm / qv) * qv == vm   # exact multiples
        assert abs(xm - a) <= q / 2 + 1e-15 and abs(vm - b) <= qv / 2 + 1e-15
    assert quantise(0.25, 0.5) == 0.0 and quantise(0.75, 0.5) == 1.0   # ties to even
    assert quantise(0.123, 0.0) == 0.123


def test_quantising_noise_adds_the_quantum_squared_over_twelve():
    """Sheppard: a quantum q of a signal with noise σ ≳ q adds q²/12 to the variance."""
    sx, q = 1e-3, 1e-3
    x = np.linspace(0.0, 1.0, N)             # a ramp: the quantisation error is uniform
    ex, _ = _noise(SensingParams(x_std=sx, x_quantum=q, seed=1), x=x)
    assert ex.var() == pytest.approx(sx ** 2 + q ** 2 / 12, rel=0.03)
    assert ex.var() > 1.05 * sx ** 2         # a wrong implementation without q fails


def test_a_differenced_velocity_is_the_difference_of_the_measured_position():
    dt, sx = 1e-3, 1e-5
    s = Sensor(SensingParams(x_std=sx, velocity="differenced", seed=2), "master", dt)
    m = np.array([s.measure(0.5, 7.0) for _ in range(N)])   # v is not looked at
    assert m[0, 1] == 0.0
    assert np.array_equal(m[1:, 1], (m[1:, 0] - m[:-1, 0]) / dt)
    assert m[1:, 1].std() == pytest.approx(math.sqrt(2) * sx / dt, rel=0.02)
    q = 1e-4                                  # an encoder: the velocity's resolution is q/dt
    s = Sensor(SensingParams(x_quantum=q, velocity="differenced"), "master", dt)
    x = 0.3 * np.arange(2000) * dt            # 0.3 rad/s
    vm = np.array([s.measure(a, 0.3)[1] for a in x])[1:]
    assert set(np.round(vm * dt / q).astype(int)) <= {0, 1, 2, 3, 4}
    assert vm.mean() == pytest.approx(0.3, rel=0.01)


# ---- through the stations: the wire measured, the record true ------------------------------
def _noisy(*items, duration=1.0):
    return load_scenario(duration=duration, overrides=[
        "path.t_rise=0", "path.rise_time=1", "wall.x_w=0.3", *items])


def test_the_slave_receives_the_measured_master_and_the_record_keeps_the_truth():
    sx = 1e-4
    sc = _noisy(f"master.sensing.x_std={sx}", "master.sensing.v_std=0.01",
                "master.sensing.seed=5", duration=5.0)
    tr = run_reference(sc).trajectory
    d1 = sc.d1
    m, s = tr.master, tr.slave
    e_x = s["x_m_T"][d1:] - m["x_m"][:-d1]      # the slave holds x̃_m[k − D1]
    e_v = s["v_m_T"][d1:] - m["v_m"][:-d1]
    assert e_x.std() == pytest.approx(sx, rel=0.05)
    assert e_v.std() == pytest.approx(0.01, rel=0.05)
    assert abs(np.corrcoef(e_x[1:], e_x[:-1])[0, 1]) < 0.05
    # the recorded x_m is the true state: smooth (the noise's second difference has the
    # std √6 σ; the record's is below 5 % of that, the wall's impact included)
    assert np.diff(m["x_m"], 2).std() < 0.05 * math.sqrt(6) * sx


def test_the_active_hand_adds_its_force_to_the_passive_one():
    sc = _noisy("operator.active.push=0.3", "operator.active.amplitude=0.5",
                "operator.active.frequency=9", "operator.active.t_start=0.2")
    tr = run_reference(sc).trajectory
    m = tr.master
    op = sc.operator
    passive = op.k_h * (m["x_d"] - m["x_m"]) + op.b_h * (m["v_d"] - m["v_m"])
    t = m["t"]
    f_a = np.where(t >= 0.2, 0.3 + 0.5 * np.sin(2 * np.pi * 9 * (t - 0.2)), 0.0)
    assert np.abs(m["f_h"] - passive - f_a).max() < 1e-9
    assert np.abs(f_a).max() > 0.7
    a = ActiveForce(push=1.0, amplitude=2.0, frequency=4.0, t_start=1.0)
    assert a.force(0.99) == 0.0 and a.force(1.0) == 1.0
    assert a.force(1.0 + 1 / 16) == pytest.approx(3.0)
    assert active_force(0.0, 0.0, 8.0, 0.0) is None


def test_same_seed_same_run_other_seed_another():
    items = ["slave.sensing.x_std=1e-4", "slave.sensing.x_quantum=1e-4"]
    a = run_reference(_noisy(*items, "slave.sensing.seed=1")).trajectory
    b = run_reference(_noisy(*items, "slave.sensing.seed=1")).trajectory
    c = run_reference(_noisy(*items, "slave.sensing.seed=2")).trajectory
    assert max_column_difference(a.slave, b.slave) == 0.0
    assert max_column_difference(a.master, b.master) == 0.0
    assert max_column_difference(a.slave, c.slave) > 0.0
    assert stream_seed(0, "master") != stream_seed(0, "slave")   # sides never share noise


# ---- bad values: one line naming the key ---------------------------------------------------
@pytest.mark.parametrize("item,message", [
    ("master.sensing.x_std=-1", "master.sensing.x_std = -1: must be >= 0"),
    ("slave.sensing.v_std=nan", "slave.sensing.v_std = nan: must be finite (NaN and Inf are refused)"),
    ("slave.sensing.x_quantum=-1e-4", "slave.sensing.x_quantum = -0.0001: must be >= 0"),
    ("master.sensing.v_quantum=fine", "master.sensing.v_quantum = 'fine': expected a number"),
    ("master.sensing.seed=1.5", "master.sensing.seed = 1.5: expected an integer"),
    ("master.sensing.seed=-1", "master.sensing.seed = -1: must be >= 0"),
    ("master.sensing.velocity=estimated",
     "master.sensing.velocity = 'estimated': must be one of measured, differenced"),
    ("operator.active.amplitude=-0.5", "operator.active.amplitude = -0.5: must be >= 0"),
    ("operator.active.frequency=0", "operator.active.frequency = 0: must be > 0"),
    ("operator.active.frequency=600", "operator.active.frequency = 600.0: must be below the "
                                      "Nyquist frequency 1/(2 dt) = 500 Hz"),
    ("operator.active.push=true", "operator.active.push = True: expected a number"),
])
def test_bad_values_are_refused_in_one_line_naming_the_key(item, message):
    with pytest.raises(ConfigError) as err:
        load_scenario(overrides=[item])
    assert str(err.value) == message


def test_a_differenced_velocity_refuses_a_velocity_noise_and_unknown_keys_are_named():
    with pytest.raises(ConfigError, match=r"^slave\.sensing\.v_std = 0\.1: must be 0 with "
                                          r"slave\.sensing\.velocity = differenced"):
        load_scenario(overrides=["slave.sensing.velocity=differenced",
                                 "slave.sensing.v_std=0.1"])
    with pytest.raises(ConfigError, match=r"^--set master\.sensing\.noise: unknown key$"):
        load_scenario(overrides=["master.sensing.noise=1"])


def test_teleop_sim_refuses_a_bad_sensing_value_with_exit_2():
    r = subprocess.run([PY, "-m", "teleop_runs.sim_cli", "--duration", "0.1", "--set",
                        "slave.sensing.x_quantum=-1"], capture_output=True, text=True)
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == [
        "teleop-sim: error: slave.sensing.x_quantum = -1: must be >= 0"]


# ---- one lock-step launch of the nodes with everything on ----------------------------------
@pytest.mark.slow
def test_lockstep_launch_with_noise_quantisation_and_an_active_hand_is_bit_exact(tmp_path):
    items = ["channel.T1=0.004", "channel.T2=0.007", "path.t_rise=0", "path.rise_time=1",
             "wall.x_w=0.3",
             "master.sensing.x_std=1e-4", "master.sensing.v_std=0.01",
             "master.sensing.x_quantum=1e-4", "master.sensing.seed=7",
             "slave.sensing.x_std=5e-5", "slave.sensing.x_quantum=2e-5",
             "slave.sensing.velocity=differenced", "slave.sensing.seed=8",
             "operator.active.push=0.2", "operator.active.amplitude=0.3",
             "operator.active.frequency=8"]
    args = ["--duration", "2", "--controller", "smc"]
    for item in items:
        args += ["--set", item]
    bag = tmp_path / "run.mcap"
    proc = subprocess.run([PY, "-m", "teleop_bringup.launch.cli", "--quiet", *args, "--bag",
                           str(bag)], capture_output=True, text=True, timeout=180,
                          start_new_session=True)
    assert proc.returncode == 0, proc.stderr
    sc = load_scenario(controller="smc", duration=2.0, overrides=items)
    got, ref = read_trajectory(bag), run_reference(sc).trajectory
    assert len(got) == len(ref) == sc.steps
    assert ref.slave["f_e"].max() > 1.0                       # it reached the wall
    # the noise is on: the slave received a measured, not the true, master position
    d1 = sc.d1
    assert np.abs(ref.slave["x_m_T"][d1:] - ref.master["x_m"][:-d1]).max() > 1e-5
    assert max_column_difference(got.master, ref.master) == 0.0
    assert max_column_difference(got.slave, ref.slave) == 0.0
