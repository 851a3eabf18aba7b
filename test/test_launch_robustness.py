"""Launcher robustness: concurrent runs on different domains, a node failing at start."""
from __future__ import annotations

import os
import subprocess
import sys

import pytest

from teleop_runs.bag.reader import read_trajectory
from teleop_runs.sim import run_reference
from teleop_runs.trajectory import max_column_difference
from teleop_scenario.config import load_scenario

PY = sys.executable


def _env(domain: int) -> dict:
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    return env


@pytest.mark.slow
def test_two_runs_at_once_on_different_domains_do_not_cross_talk(tmp_path, ros_domain_id):
    # the same topic names on both domains, different scenarios: any cross-talk would break
    # both bit-exact comparisons (and the lossless counts)
    runs = {"a": ("nominal", "smc", (ros_domain_id % 100) + 1),
            "b": ("over", "impedance", ((ros_domain_id + 50) % 100) + 1)}
    procs = {}
    for name, (case, controller, domain) in runs.items():
        procs[name] = subprocess.Popen(
            [PY, "-m", "teleop_bringup.launch.cli", "--quiet", "--duration", "2", "--case", case,
             "--controller", controller, "--bag", str(tmp_path / f"{name}.mcap")],
            env=_env(domain), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    outs = {name: p.communicate(timeout=180) for name, p in procs.items()}
    for name, (case, controller, _) in runs.items():
        assert procs[name].returncode == 0, outs[name][1]
        got = read_trajectory(tmp_path / f"{name}.mcap")
        ref = run_reference(load_scenario(case=case, controller=controller,
                                          duration=2.0)).trajectory
        assert max_column_difference(got.master, ref.master) == 0.0
        assert max_column_difference(got.slave, ref.slave) == 0.0
