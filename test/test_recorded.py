"""teleop_analysis.recorded: the one lock-step launch of the documents, and bag reuse."""
from __future__ import annotations

import json

import numpy as np
import pytest

from teleop_analysis import recorded
from teleop_runs.bag.reader import read_trajectory
from teleop_scenario.config import load_scenario


def _scenario(**over):
    items = [f"{k}={v!r}" for k, v in over.items()]
    return load_scenario(None, case="nominal", controller="impedance", duration=0.5,
                         overrides=items)


def test_the_key_changes_with_any_value_of_the_scenario():
    a, b = _scenario(), _scenario(**{"wall.k_w": 1001.0})
    assert recorded.scenario_key(a) == recorded.scenario_key(_scenario())
    assert recorded.scenario_key(a) != recorded.scenario_key(b)


@pytest.mark.slow
def test_a_reused_bag_is_the_bag_a_new_launch_writes(tmp_path):
    sc = _scenario()
    bag = tmp_path / "run.mcap"
    first = recorded.record(sc, bag, reuse=True)
    assert first.status == 0 and not first.reused and bag.exists()
    rec = json.loads(bag.with_suffix(".run.json").read_text())
    assert rec["complete"] and rec["scenario_sha256"] == recorded.scenario_key(sc)
    before = bag.read_bytes()

    again = recorded.record(sc, bag, reuse=True)
    assert again.reused and again.run_id == first.run_id and bag.read_bytes() == before

    fresh = tmp_path / "fresh.mcap"                   # what a new launch would write
    assert not recorded.record(sc, fresh).reused
    a, b = read_trajectory(bag).table(), read_trajectory(fresh).table()
    assert a.keys() == b.keys()
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)

    other = _scenario(**{"wall.k_w": 1001.0})         # another scenario: launched again
    changed = recorded.record(other, bag, reuse=True)
    assert not changed.reused and changed.run_id != first.run_id


def test_a_record_of_other_code_or_an_incomplete_run_is_not_reused(tmp_path):
    sc = _scenario()
    bag = tmp_path / "run.mcap"
    bag.write_bytes(b"not launched by this code")
    good = {"status": 0, "wall_time": 1.0, "diverged_at": None, "run_id": "x", "note": "",
            "reused": False, "complete": True, "scenario_sha256": recorded.scenario_key(sc),
            "recording_code_sha256": recorded.recording_code_sha256()}
    rec = bag.with_suffix(".run.json")
    rec.write_text(json.dumps(good))
    assert recorded._reusable(sc, bag) is not None
    for key, value in (("recording_code_sha256", "0" * 64), ("complete", False),
                       ("scenario_sha256", "1" * 64)):
        rec.write_text(json.dumps({**good, key: value}))
        assert recorded._reusable(sc, bag) is None, key
