"""The controller interface: the registry's names are the ones every entry point offers, and
the example controller `pd` (one module, one config section) runs like the paper's two."""

from __future__ import annotations

import subprocess
import sys

import pytest

from teleop_runs.bag.reader import read_trajectory
from teleop_bringup.launch.inprocess import run_inprocess
from teleop_runs.sim import run_reference
from teleop_runs.trajectory import max_column_difference
from teleop_control import registry
from teleop_scenario.config import load_scenario
from teleop_scenario.schema import SCHEMA

PY = sys.executable


def test_registry_has_the_paper_controllers_and_the_example():
    assert {"impedance", "smc", "pd"} <= set(registry.names())
    fields = registry.get("pd").layouts.master_telemetry.fields
    assert fields[fields.index("tau_m") + 1] == "coupling"     # the controller's own field
    with pytest.raises(KeyError, match="known: "):
        registry.get("nope")


def test_schema_holds_every_controller_section():
    assert set(SCHEMA["pd"]) == {"k_m", "b_m", "k_s", "b_s", "damping_check"}
    assert set(SCHEMA["slave"]["sliding"]) == {"k_g", "phi"}


def test_pd_lockstep_in_process_is_bit_exact(tmp_path):
    sc = load_scenario(controller="pd", duration=1.0,
                       overrides=["channel.T1=0.004", "channel.T2=0.007"])
    run = run_inprocess(sc, tmp_path / "run.mcap")
    assert run.received == run.sent
    got, ref = read_trajectory(run.bag), run_reference(sc).trajectory
    assert got.controller == "pd" and len(got) == len(ref) == sc.steps
    assert max_column_difference(got.master, ref.master) == 0.0
    assert max_column_difference(got.slave, ref.slave) == 0.0
    assert list(got.table()) == [c for c, _, _ in registry.get("pd").csv()]


@pytest.mark.slow
def test_pd_launch_csv_equals_teleop_sim(tmp_path):
    args = ["--controller", "pd", "--duration", "2"]
    bag, sim_csv, bag_csv = tmp_path / "pd.mcap", tmp_path / "sim.csv", tmp_path / "bag.csv"
    run = subprocess.run([PY, "-m", "teleop_bringup.launch.cli", *args, "--quiet", "--bag", str(bag)],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    subprocess.run([PY, "-m", "teleop_runs.sim_cli", *args, "--csv", str(sim_csv)],
                   check=True, capture_output=True)
    subprocess.run([PY, "-m", "teleop_analysis.bag.cli", "export", str(bag), "--csv",
                    str(bag_csv)], check=True, capture_output=True)
    assert "coupling_m" in sim_csv.read_text().splitlines()[0]
    assert bag_csv.read_text() == sim_csv.read_text()


@pytest.mark.parametrize("argv, message", [
    (["--controller", "pd", "--set", "pd.k_s=-1"], "pd.k_s = -1: must be >= 0"),
    (["--controller", "nope"], "invalid choice: 'nope'"),
])
def test_bad_controller_input_is_refused_exit_2(argv, message):
    run = subprocess.run([PY, "-m", "teleop_runs.sim_cli", *argv, "--duration", "0.1"],
                         capture_output=True, text=True)
    assert run.returncode == 2
    assert message in run.stderr.strip().splitlines()[-1], run.stderr


def test_sim_help_lists_every_registered_controller():
    out = subprocess.run([PY, "-m", "teleop_runs.sim_cli", "--help"], capture_output=True,
                         text=True, check=True).stdout
    for name in registry.names():
        assert name in out
