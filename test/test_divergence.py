"""A run that diverges before every side's telemetry is in the bag (Table 2's over case on
config/planar2.yaml: the slave at ~0.76 s, before the master's first telemetry batch): the
launcher ends with one line saying when and which quantity, exit 1; the bag's divergence
is found again by teleop_runs.divergence, and njoint_report records it as measured."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from teleop_runs.divergence import Divergence, describe, find
from teleop_scenario.config import load_scenario

PY = sys.executable
CONFIG = str(Path(__file__).resolve().parents[1] / "config" / "planar2.yaml")


@pytest.fixture(scope="module")
def over_bag(tmp_path_factory):
    bag = tmp_path_factory.mktemp("over") / "over.mcap"
    run = subprocess.run([PY, "-m", "teleop_bringup.launch.cli", "--config", CONFIG, "--case",
                          "over", "--controller", "smc", "--duration", "1.2", "--quiet",
                          "--bag", str(bag)], capture_output=True, text=True, timeout=180)
    return bag, run


@pytest.mark.slow
def test_launcher_ends_with_one_line_saying_the_run_diverged(over_bag):
    bag, run = over_bag
    assert run.returncode == 1, run.stdout + run.stderr
    last = run.stderr.strip().splitlines()[-1]
    assert last.startswith("teleop-launch: error: the run diverged at t = 0.7"), last
    assert "(slave: tau_s__" in last and "exit status 1" in last, last
    assert "BagError" not in run.stderr and "cannot read the bag back" not in run.stderr
    assert run.stderr.count(": error: ") == 1


@pytest.mark.slow
def test_the_bag_shows_when_and_which_quantity(over_bag):
    bag, _ = over_bag
    div = find(bag, 0.757)
    assert div.side == "slave" and div.quantity.split("__")[0] in ("x_s", "v_s", "tau_s")
    assert abs(div.value) > 1e3 and div.rows["master"] == 0 and div.rows["slave"] > 700
    assert div.error is None


def test_describe_without_a_readable_bag(tmp_path):
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"not a bag")
    div = find(bad, 0.5)
    assert div.side is None and div.error
    line = describe(div, 1)
    assert line.startswith("the run diverged at t = 0.500 s (the bag is not readable: ")
    assert line.endswith("exit status 1") and "\n" not in line
    assert describe(Divergence(1.0), 1).startswith(
        "the run diverged at t = 1.000 s (the diverging quantity is not in the bag")


@pytest.mark.slow
def test_njoint_report_records_the_divergence_as_measured(tmp_path):
    from teleop_analysis import njoint_report
    from teleop_analysis.njoint.tables import metrics_table
    sc = load_scenario(CONFIG, controller="smc", case="over", duration=1.2)
    run = njoint_report.launch(njoint_report.Run("smc", "over", sc), tmp_path, lambda s: None)
    assert run.status == 1 and run.diverged_at == pytest.approx(0.757, abs=0.01)
    assert run.divergence is not None and run.divergence.side == "slave"
    table = metrics_table([run])
    assert "DIVERGED at 0.757 s" in table and "tau_s__" in table
    assert not njoint_report.failed_runs([run])       # a measured outcome, not a failure
