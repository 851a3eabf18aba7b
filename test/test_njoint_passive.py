"""wave and tdpa on n-joint arms (issue 15): their reduction to the 1-DOF laws for n = 1, a
constant mass and no gravity (bit for bit); the gravity model against the analytic model and
MuJoCo; planar2 with each in teleop-sim and bit-exact in the lock-step distributed system;
the per-joint passivity statements (tdpa: observed energy >= 0 at every step; wave: the
channel never gives back more wave energy than it got); bad arm sections refused in one
line; pd's damping condition checked per joint on arms (warn, refuse)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from teleop_runs.bag.reader import read_trajectory
from teleop_bringup.launch.inprocess import run_inprocess
from teleop_runs.sim import run_reference
from teleop_control import pd
from teleop_control.tdpa import MasterTDPA, SlaveTDPA
from teleop_control.tdpa import master_arm as MasterArmTDPA, slave_arm as SlaveArmTDPA
from teleop_control.wave import MasterWave, SlaveWave
from teleop_control.wave import master_arm as MasterArmWave, slave_arm as SlaveArmWave
from teleop_plants.arm import ArmParams, gravity_torque
from teleop_plants.joint_laws import ArmModel, JointView, PlanarGravity
from teleop_plants.mujoco_arm import MujocoArm
from teleop_scenario.config import ConfigError, load_scenario

PY = sys.executable
CONFIG = str(Path(__file__).resolve().parents[1] / "config" / "planar2.yaml")
JOINTS = ("shoulder", "elbow")
SHORT = ["path.times=[0.0, 0.3, 1.3, 2.3, 2.8, 3.5]",
         "path.x=[0.25, 0.25, 0.46, 0.46, 0.30, 0.25]",
         "path.y=[0.15, 0.15, 0.20, 0.20, 0.20, 0.15]",
         "path.phases=[start, contact, hold, release, return]"]
DT = 0.001


def short(controller: str, *extra: str, duration: float = 4.0):
    return load_scenario(CONFIG, controller=controller, duration=duration,
                         overrides=SHORT + list(extra))


# ---- n = 1, constant mass, no gravity: the 1-DOF laws number for number ---------------------
def _values(section: str, params: dict) -> tuple[dict, dict]:
    """(1-DOF values, arm values for one joint) with the same parameters."""
    lists = {k: (v if isinstance(v, bool) else [v]) for k, v in params.items()}
    side = {"arm": {"length": [0.3], "mass": [1.0], "com": [0.15]}, "nominal": {"m_scale": 1.0}}
    arm = {section: lists, "robots": {"gravity": 0.0}, "master": side, "slave": side,
           "scale": {"kp": 1.0, "kf": 1.0}}
    return {section: dict(params), "scale": {"kp": 1.0, "kf": 1.0}}, arm


def _remotes(rng, names):
    """(1-DOF remote, one-joint JointView) holding the same random sample."""
    draws = {n: float(x) for n, x in zip(names, rng.normal(size=len(names)))}
    if "e_in" in draws:
        draws["e_in"] = abs(draws["e_in"]) * 1e-3
    view = JointView()
    view.k = 0.0
    for n, x in draws.items():
        setattr(view, n, (x,))
    return SimpleNamespace(**draws), view


def _lockstep_1joint(one, arm, names, rng, steps=600):
    """Feeds both laws the same random inputs (safe state for a stretch) and returns every
    output pair; the arm law's outputs are lists of one."""
    model = ArmModel([[0.05]], [0.0], [0.1])
    out = []
    for k in range(steps):
        x, v, f = (float(a) for a in rng.normal(size=3))
        safe = 300 <= k < 340
        r1, rv = _remotes(rng, names)
        a = one.step(k, x, v, f, r1, safe)
        b = arm.step(k, [x], [v], [f], model, rv, safe)
        out.append((a, b))
    return out


def _flat(result) -> list[float]:
    tau, held, sample, telemetry = result
    items = [tau, *(held if isinstance(held, tuple) else (held,)), *sample, *telemetry]
    flat = []
    for x in items:
        flat += list(x) if isinstance(x, (list, tuple)) else [x]
    return [float(x) for x in flat]


@pytest.mark.parametrize("matching, filter_hz, integrals",
                         [(True, 10.0, True), (False, 0.0, False), (True, 0.0, True)])
def test_wave_arm_is_the_1dof_wave_bit_for_bit_for_one_joint(matching, filter_hz, integrals):
    params = {"b": 5.0, "k_s": 20.0, "b_s": 1.0, "matching": matching,
              "filter_hz": filter_hz, "integrals": integrals}
    one, arm = _values("wave", params)
    rng = np.random.default_rng(11)
    names = ("v_w", "f_e_hat")
    for a, b in _lockstep_1joint(MasterWave(one, DT), MasterArmWave(arm, DT), names, rng):
        assert _flat(a) == _flat(b)
    names = ("u_w", "u_int", "x_m", "v_m", "f_h_hat", "f_e_hat_T")
    pairs = _lockstep_1joint(SlaveWave(one, DT), SlaveArmWave(arm, DT), names, rng)
    for a, b in pairs:
        assert _flat(a) == _flat(b)
    assert len(_flat(pairs[-1][0])) == 13      # tau, held (4), v_s, telemetry (7), compared


@pytest.mark.parametrize("pc, drift", [(True, True), (False, False), (True, False)])
def test_tdpa_arm_is_the_1dof_tdpa_bit_for_bit_for_one_joint(pc, drift):
    params = {"k_s": 20.0, "b_s": 1.0, "b_m": 1.0, "pc": pc, "drift": drift,
              "drift_gain": 2.0}
    one, arm = _values("tdpa", params)
    rng = np.random.default_rng(5)
    acted = 0
    for a, b in _lockstep_1joint(MasterTDPA(one, DT), MasterArmTDPA(arm, DT),
                                 ("f_c", "e_in", "f_e_hat"), rng):
        assert _flat(a) == _flat(b)
        acted += a[3][4] > 0.0                  # alpha: the PC acted
    names = ("x_m", "v_m", "f_h_hat", "f_e_hat_T", "e_in")
    for a, b in _lockstep_1joint(SlaveTDPA(one, DT), SlaveArmTDPA(arm, DT), names, rng):
        assert _flat(a) == _flat(b)
    assert (acted > 10) == pc                   # the PC's branch was exercised


# ---- the gravity model ------------------------------------------------------------------------
@pytest.mark.parametrize("q", [(0.0, 0.0), (-0.3318, 2.0376), (0.8, -0.85), (2.5, 1.0)])
def test_planar_gravity_equals_the_analytic_model_and_mujoco(q):
    arm = ArmParams(length=(0.3, 0.25), mass=(1.0, 0.6), com=(0.15, 0.125),
                    inertia=(0.0075, 0.003125), damping=(0.1, 0.05))
    g = PlanarGravity(arm.length, arm.mass, arm.com, 9.81).torque(list(q))
    np.testing.assert_allclose(g, gravity_torque(arm, np.array(q), 9.81), rtol=1e-12,
                               atol=1e-14)
    mj = MujocoArm(arm, 9.81, DT, q)          # at rest qfrc_bias is gravity alone
    mj.sense()
    np.testing.assert_allclose(g, mj.bias, rtol=1e-7, atol=1e-9)
    half = PlanarGravity(arm.length, arm.mass, arm.com, 9.81, scale=0.5).torque(list(q))
    np.testing.assert_allclose(half, 0.5 * np.array(g), rtol=1e-12, atol=1e-15)


# ---- planar2 with each: teleop-sim and the lock-step distributed system -------------------------
@pytest.mark.parametrize("controller", ["wave", "tdpa"])
def test_lockstep_in_process_is_bit_exact_with_contact(controller, tmp_path):
    sc = short(controller)
    ref = run_reference(sc)
    assert not ref.diverged
    cols = ref.trajectory.table()
    contact = np.any([cols[f"f_e__{j}"] != 0.0 for j in JOINTS], axis=0)
    assert 0.2 < contact.mean() < 0.8              # it touched the wall and let go
    free = cols["t"] < 0.3
    for j in JOINTS:                               # gravity compensated: no sag at the start
        assert np.abs(cols[f"x_s__{j}"][free] - cols[f"x_s__{j}"][0]).max() < 0.01
    run = run_inprocess(sc, tmp_path / "arm.mcap")
    assert run.received == run.sent
    got = read_trajectory(run.bag)
    assert got.joints == JOINTS
    assert list(got.table()) == list(cols)
    assert len(got) == len(ref.trajectory) == sc.steps
    for name, column in cols.items():
        assert np.array_equal(got.table()[name], column, equal_nan=True), name


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["wave", "tdpa"])
def test_launch_csv_equals_teleop_sim_bytes(controller, tmp_path):
    """As processes (teleop-launch, lock-step): the bag's CSV is teleop-sim's byte for byte."""
    args = ["--config", CONFIG, "--controller", controller, "--duration", "4"]
    args += [a for s in SHORT for a in ("--set", s)]
    bag, sim_csv, bag_csv = tmp_path / "arm.mcap", tmp_path / "sim.csv", tmp_path / "bag.csv"
    run = subprocess.run([PY, "-m", "teleop_bringup.launch.cli", *args, "--quiet", "--bag",
                          str(bag)], capture_output=True, text=True, timeout=240)
    assert run.returncode == 0, run.stdout + run.stderr
    subprocess.run([PY, "-m", "teleop_runs.sim_cli", *args, "--csv", str(sim_csv)],
                   check=True, capture_output=True, text=True)
    subprocess.run([PY, "-m", "teleop_analysis.bag.cli", "export", str(bag), "--csv",
                    str(bag_csv)], check=True, capture_output=True)
    header = sim_csv.read_text().splitlines()[0].split(",")
    field = {"wave": "e_sent_m__elbow", "tdpa": "e_obs_s__shoulder"}[controller]
    assert field in header, header
    assert bag_csv.read_bytes() == sim_csv.read_bytes()


# ---- passivity -----------------------------------------------------------------------------------
def test_tdpa_arm_observed_energy_never_negative_and_negative_without_the_pc():
    on = run_reference(short("tdpa", "channel.T1=0.25", "channel.T2=0.25")).trajectory
    off = run_reference(short("tdpa", "channel.T1=0.25", "channel.T2=0.25",
                              "tdpa.pc=false")).trajectory
    for side in ("master", "slave"):
        w_on = np.stack([getattr(on, side)[f"e_obs__{j}"] for j in JOINTS])
        assert w_on.min() >= -1e-12                      # every joint, every step
        assert w_on.sum(axis=0).min() >= -1e-12          # the total port energy
        assert sum(getattr(on, side)[f"e_pc__{j}"][-1] for j in JOINTS) > 1e-4
        w_off = np.stack([getattr(off, side)[f"e_obs__{j}"] for j in JOINTS])
        assert w_off.min() < -0.1                        # without the PC: a deficit
    s = on.slave                                         # the PC pays exactly the deficit
    for j in JOINTS:
        acted = np.diff(s[f"e_pc__{j}"], prepend=0.0) > 0.0
        assert acted.sum() > 10
        np.testing.assert_allclose(s[f"e_obs__{j}"][acted], 0.0, atol=1e-12)


@pytest.mark.parametrize("t1, t2, filter_hz", [(0.05, 0.05, 10.0), (0.25, 0.1, 0.0)])
def test_wave_arm_channel_never_returns_more_energy_than_it_got(t1, t2, filter_hz):
    sc = short("wave", f"channel.T1={t1}", f"channel.T2={t2}",
               f"wave.filter_hz=[{filter_hz}, {filter_hz}]")
    tr = run_reference(sc).trajectory
    m, s = tr.master, tr.slave
    assert max(np.abs(s[f"f_e__{j}"]).max() for j in JOINTS) > 0.1, "it should reach the wall"
    total = 0.0
    for j in JOINTS:
        e_in = m[f"e_sent__{j}"] + s[f"e_sent__{j}"]
        e_out = m[f"e_recv__{j}"] + s[f"e_recv__{j}"]
        assert np.all(e_out <= e_in + 1e-12 * (1.0 + e_in)), j
        p_m = np.cumsum(m[f"f_disp__{j}"] * m[f"v_m__{j}"]) * sc.dt   # into the channel
        p_s = np.cumsum(s[f"f_w__{j}"] * s[f"v_sd__{j}"]) * sc.dt     # out of it
        np.testing.assert_allclose(p_m, m[f"e_sent__{j}"] - m[f"e_recv__{j}"], atol=1e-11)
        np.testing.assert_allclose(p_s, s[f"e_recv__{j}"] - s[f"e_sent__{j}"], atol=1e-11)
        assert np.all(p_m - p_s >= -1e-11), j              # stores, never creates
        total = total + (p_m - p_s)
    assert np.all(total >= -1e-11) and total[-1] > 0.0


# ---- bad input ---------------------------------------------------------------------------------
@pytest.mark.parametrize("controller, override, message", [
    ("wave", "wave.b=[2.0]", "wave.b = [2.0]: expected 2 values (one per joint)"),
    ("wave", "wave.b=[2.0, -1.0]", "wave.b[1] = -1.0: must be > 0"),
    ("wave", "wave.filter_hz=[10.0, .nan]", "wave.filter_hz[1] = nan: must be finite"),
    ("wave", "wave.matching=3", "wave.matching = 3: expected true or false"),
    ("wave", "scale.kp=2", "scale.kp = 2.0: the wave controller is derived for kp = kf = 1"),
    ("tdpa", "tdpa.k_s=[0.0, 20.0]", "tdpa.k_s[0] = 0.0: must be > 0"),
    ("tdpa", "tdpa.drift_gain=3.0", "tdpa.drift_gain = 3.0: expected a list of 2 values"),
    ("tdpa", "scale.kf=0.5", "scale.kf = 0.5: the tdpa controller is derived"),
])
def test_bad_arm_sections_are_refused_in_one_line(controller, override, message):
    with pytest.raises(ConfigError) as err:
        load_scenario(CONFIG, controller=controller, overrides=[override])
    assert message in str(err.value) and "\n" not in str(err.value)
    run = subprocess.run([PY, "-m", "teleop_runs.sim_cli", "--config", CONFIG,
                          "--controller", controller, "--set", override],
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 2 and message in run.stderr, run.stderr
    assert len(run.stderr.strip().splitlines()) == 1


# ---- pd's damping condition on arms ------------------------------------------------------------
def test_pd_arm_condition_holds_for_planar2_and_warns_per_joint(capsys):
    sc = load_scenario(CONFIG, controller="pd")
    assert capsys.readouterr().err == ""           # planar2 meets it (elbow with equality)
    (l1, r1), (l2, r2) = pd.arm_damping_margins(sc.values)
    assert l1 > r1 and l2 == pytest.approx(r2, rel=1e-12)
    load_scenario(CONFIG, controller="pd", overrides=["channel.T1=0.1"])
    err = capsys.readouterr().err
    assert err.startswith("warning: pd: damping condition fails at the round trip T = 0.15 s")
    assert "joint shoulder: 4 b_m b_s = 2 < k_m k_s T² = 3.6" in err
    assert "joint elbow:" in err and len(err.splitlines()) == 1
    load_scenario(CONFIG, controller="pd", overrides=["pd.k_s=[40.0, 10.0]"])
    err = capsys.readouterr().err              # springs not proportional: not established
    assert "pd: damping condition not established: k_s / k_m differs" in err


def test_pd_arm_condition_refuses_in_one_line():
    bad = ["channel.T1=0.1", "pd.damping_check=refuse"]
    with pytest.raises(ConfigError, match="pd: damping condition fails at the round trip"):
        load_scenario(CONFIG, controller="pd", overrides=bad)
    run = subprocess.run([PY, "-m", "teleop_runs.sim_cli", "--config", CONFIG,
                          "--controller", "pd", *[a for o in bad for a in ("--set", o)]],
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 2 and "joint elbow" in run.stderr
    assert len(run.stderr.strip().splitlines()) == 1
    load_scenario(CONFIG, controller="pd", overrides=["pd.damping_check=refuse"])  # met
