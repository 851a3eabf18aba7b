"""n-joint arms end to end (config/planar2.yaml): the scenario's validation, the per-joint
layouts, teleop-sim, the distributed lock-step run bit-exact against it (in one process and
as processes, MuJoCo contact included), the CSV export, and the estimated contact torque
against MuJoCo's ground truth."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from teleop_analysis.njoint import verdict
from teleop_runs.bag.reader import read_trajectory
from teleop_bringup.launch.inprocess import run_inprocess
from teleop_runs.kinds import compute_metrics
from teleop_runs.sim import run_reference
from teleop_runs.trajectory import max_column_difference
from teleop_scenario.arm import layouts_for
from teleop_scenario.kinds import ARM, ONE_DOF, kind
from teleop_scenario.config import ConfigError, Scenario, load_scenario

PY = sys.executable
CONFIG = str(Path(__file__).resolve().parents[1] / "config" / "planar2.yaml")
# a short run that still reaches the wall, pushes, holds and lets go (t in s, x, y in m)
SHORT = ["path.times=[0.0, 0.3, 1.3, 2.3, 2.8, 3.5]", "path.x=[0.25, 0.25, 0.46, 0.46, 0.30, 0.25]",
         "path.y=[0.15, 0.15, 0.20, 0.20, 0.20, 0.15]",
         "path.phases=[start, contact, hold, release, return]"]


def short(controller: str = "smc", duration: float = 4.0, extra=()) -> Scenario:
    return load_scenario(CONFIG, controller=controller, duration=duration,
                         overrides=SHORT + list(extra))


def test_scenario_declares_its_arms_and_the_paper_scenario_stays_1dof():
    sc = load_scenario(CONFIG)
    assert kind(sc) == ARM and kind(load_scenario()) == ONE_DOF
    assert sc.values["robots"]["joints"] == ["shoulder", "elbow"]
    # Table 2's case scales the slave's nominal model
    over = load_scenario(CONFIG, case="over")
    assert over.values["slave"]["nominal"]["m_scale"] == 3.0
    assert over.values["slave"]["observer"]["m_scale"] == 3.0      # null: follows nominal
    # the flat form the nodes get rebuilds the same scenario
    for s in (sc, over):
        assert Scenario.from_flat(s.to_flat()).to_flat() == s.to_flat()


def test_layouts_name_every_joint_and_rest_at_the_start():
    sc = load_scenario(CONFIG)
    lay = layouts_for(sc)
    fields = lay.master_sample.fields
    assert fields[:4] == ("k", "t", "x_m__shoulder", "x_m__elbow")
    assert "f_e_hat_T__elbow" in fields and fields[-1] == "stamp"
    assert "s_s__shoulder" in lay.slave_telemetry.fields
    rest = lay.rest_master_sample()
    assert rest.k == -1.0 and (rest.x_m__shoulder, rest.x_m__elbow) == (-0.3318, 2.0376)


@pytest.mark.parametrize("override, message", [
    ("master.arm.mass=[1.0]", "master.arm.mass = [1.0]: expected 2 values (one per joint)"),
    ("slave.impedance.k_bar=[20.0, -1.0]", "slave.impedance.k_bar[1] = -1.0: must be >= 0"),
    ("robots.joints=[a, a]", "joint names must differ"),
    ("robots.q0=[0.0, 0.0]", "the slave starts inside the wall"),
    ("path.phases=[a, b]", "path: a task path needs"),
    ("robots.model=cube", "robots.model = 'cube': must be one of mass_damper, planar_arm"),
])
def test_bad_arm_scenarios_are_refused_in_one_line(override, message):
    with pytest.raises(ConfigError, match=None) as err:
        load_scenario(CONFIG, overrides=[override])
    assert message in str(err.value) and "\n" not in str(err.value)
    run = subprocess.run([PY, "-m", "teleop_runs.sim_cli", "--config", CONFIG, "--set",
                          override], capture_output=True, text=True, timeout=60)
    assert run.returncode == 2 and message in run.stderr
    assert len(run.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("controller", ["impedance", "smc", "pd"])
def test_lockstep_in_process_is_bit_exact_with_contact(controller, tmp_path):
    sc = short(controller)
    ref = run_reference(sc)
    assert not ref.diverged
    cols = ref.trajectory.table()
    contact = np.any([cols[f"f_e__{j}"] != 0.0 for j in ("shoulder", "elbow")], axis=0)
    assert 0.2 < contact.mean() < 0.8              # it touched the wall and let go
    run = run_inprocess(sc, tmp_path / "arm.mcap")
    assert run.received == run.sent
    got = read_trajectory(run.bag)
    assert got.joints == ("shoulder", "elbow")     # found from the bag's field names
    assert list(got.table()) == list(ref.trajectory.table())   # (impedance, smc: one layout)
    assert len(got) == len(ref.trajectory) == sc.steps
    assert max_column_difference(got.master, ref.trajectory.master) == 0.0
    assert max_column_difference(got.slave, ref.trajectory.slave) == 0.0
    for name, column in ref.trajectory.table().items():
        assert np.array_equal(got.table()[name], column, equal_nan=True), name


@pytest.mark.slow
def test_launch_csv_equals_teleop_sim_bytes(tmp_path):
    args = ["--config", CONFIG, "--duration", "4"] + [a for s in SHORT for a in ("--set", s)]
    bag, sim_csv, bag_csv = tmp_path / "arm.mcap", tmp_path / "sim.csv", tmp_path / "bag.csv"
    run = subprocess.run([PY, "-m", "teleop_bringup.launch.cli", *args, "--quiet", "--bag",
                          str(bag)], capture_output=True, text=True, timeout=180)
    assert run.returncode == 0, run.stdout + run.stderr
    sim = subprocess.run([PY, "-m", "teleop_runs.sim_cli", *args, "--csv", str(sim_csv)],
                         check=True, capture_output=True, text=True)
    assert "tip force" in sim.stdout                 # the arm metrics' summary
    subprocess.run([PY, "-m", "teleop_analysis.bag.cli", "export", str(bag), "--csv",
                    str(bag_csv)], check=True, capture_output=True)
    header = sim_csv.read_text().splitlines()[0].split(",")
    assert header[:8] == ["k", "t", "p_d_x", "p_d_y", "p_m_x", "p_m_y", "p_s_x", "p_s_y"]
    assert "f_e_hat__elbow" in header and "s_s__shoulder" in header
    assert bag_csv.read_bytes() == sim_csv.read_bytes()
    metrics = subprocess.run([PY, "-m", "teleop_analysis.bag.cli", "metrics", str(bag), *args,
                              "--json"], capture_output=True, text=True, timeout=60)
    assert metrics.returncode == 0, metrics.stderr
    assert '"f_e_error_held"' in metrics.stdout and '"held_contact"' in metrics.stdout


@pytest.mark.slow
def test_estimated_contact_torque_tracks_mujoco_ground_truth():
    """The full 50 s scenario (impedance: no switching term): the observer's contact torque
    against MuJoCo's qfrc_constraint, and the normal force in the held push."""
    sc = load_scenario(CONFIG, controller="impedance")
    result = run_reference(sc)
    assert not result.diverged
    m = compute_metrics(result.trajectory.table(), sc)
    cols = result.trajectory.table()
    tau_e = np.stack([cols["f_e__shoulder"], cols["f_e__elbow"]], axis=1)
    contact = np.any(tau_e != 0.0, axis=1)
    scale = float(np.sqrt(np.mean(np.sum(tau_e[contact] ** 2, axis=1))))
    print(f"contact: RMS |tau_e| {scale:.3f} N·m, RMS error {m.f_e_rms_error_contact:.4f} N·m; "
          f"held force {m.hold_force_mean:.3f} ± {m.hold_force_std:.4f} N, tip-force RMS "
          f"error onset {m.f_e_error_onset:.3f} N, held {m.f_e_error_held:.4f} N")
    assert m.f_e_rms_error_contact < 0.1 * scale
    assert m.hold_force_mean > 1.0 and m.f_e_error_onset < verdict.FORCE_LIMIT * m.hold_force_mean
    assert m.f_e_error_held < 0.02 * m.hold_force_mean


@pytest.mark.slow
@pytest.mark.realtime_host
def test_realtime_run_of_the_arms(tmp_path):
    """The 2-DOF scenario in real time (1/dt against the monotonic clock): every step of
    both arms recorded in order, no step started before its deadline, no sample delivered
    before its delay, and the launcher's deadline report (and its warning) true to the bag.

    How late the steps are is the machine's: the arms' real-time threads need 0.7-0.9 of
    this 2-vCPU VM, and a fresh-clone suite once saw a median of 4.6 ms (0.04-0.07 ms
    alone, both before and after the change then tested). Timing figures live in
    `make bench`; this test holds under any load."""
    import re

    from teleop_bringup.launch.params import LATE_WARN
    bag = tmp_path / "rt.mcap"
    run = subprocess.run([PY, "-m", "teleop_bringup.launch.cli", "--quiet", "--config", CONFIG,
                          "--mode", "realtime", "--duration", "3", "--bag", str(bag)],
                         capture_output=True, text=True, timeout=180)
    assert run.returncode == 0, run.stdout + run.stderr
    traj = read_trajectory(bag)
    assert len(traj) == 3000 and traj.joints == ("shoulder", "elbow")
    late = 0
    for side in (traj.master, traj.slave):
        np.testing.assert_array_equal(side["k"], np.arange(3000))
        assert np.all(np.isfinite(side["lateness"])) and np.min(side["lateness"]) >= 0.0
        late += int(np.count_nonzero(side["lateness"] > 1e-3))
        delay = side["remote_delay"][np.isfinite(side["remote_delay"])]
        assert delay.size > 2000 and np.min(delay) >= 0.05 - 1e-3
    report = re.search(r"deadlines: (\d+) of (\d+) steps", run.stdout)
    assert report, run.stdout
    assert (int(report[1]), int(report[2])) == (late, 6000)
    assert ("did not hold the real-time schedule" in run.stderr) == (late / 6000 > LATE_WARN)
    # 3 s end before the arm reaches the wall: the metrics line says so
    assert "tracking RMS (free motion)" in run.stdout and "| no contact |" in run.stdout
