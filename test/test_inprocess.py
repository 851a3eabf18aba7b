"""The three nodes and the recorder in one process: lock-step is bit-exact against teleop-sim."""
from __future__ import annotations

import numpy as np
import pytest

from teleop_runs.bag.reader import read_trajectory
from teleop_bringup.launch.inprocess import run_inprocess
from teleop_runs.sim import run_reference
from teleop_runs.trajectory import max_column_difference
from teleop_scenario.config import load_scenario


@pytest.mark.parametrize("case", ["nominal", "over", "under"])
@pytest.mark.parametrize("controller", ["impedance", "smc"])
def test_lockstep_in_process_is_bit_exact(case, controller, tmp_path):
    sc = load_scenario(case=case, controller=controller, duration=1.0,
                       overrides=["channel.T1=0.004", "channel.T2=0.007"])
    run = run_inprocess(sc, tmp_path / "run.mcap")
    assert run.received == run.sent, "the recorder lost messages"
    got = read_trajectory(run.bag)
    ref = run_reference(sc).trajectory
    assert len(got) == len(ref) == sc.steps
    assert max_column_difference(got.master, ref.master) == 0.0
    assert max_column_difference(got.slave, ref.slave) == 0.0
    np.testing.assert_array_equal(got.column("x_s"), ref.column("x_s"))
