"""teleop_bringup.launch.child_sched: the lock-step nodes' scheduling policy."""
from __future__ import annotations

import os
import subprocess
import sys

import pytest

from teleop_bringup.launch import child_sched
from teleop_channel.proc_stats import sched_policy

PY = sys.executable


def test_the_default_is_batch_and_other_is_accepted():
    assert child_sched.lockstep_policy({}) == "batch"
    assert child_sched.lockstep_policy({"TELEOP_LOCKSTEP_SCHED": ""}) == "batch"
    assert child_sched.lockstep_policy({"TELEOP_LOCKSTEP_SCHED": " Other "}) == "other"


def test_an_unknown_policy_is_refused_naming_the_variable():
    with pytest.raises(ValueError, match=r"^TELEOP_LOCKSTEP_SCHED='fifo': must be one of "
                                         r"batch, other$"):
        child_sched.lockstep_policy({"TELEOP_LOCKSTEP_SCHED": "fifo"})


@pytest.mark.parametrize("policy, expected", [("batch", "SCHED_BATCH"),
                                              ("other", "SCHED_OTHER")])
def test_a_child_started_with_the_preexec_runs_under_the_policy(policy, expected):
    before = sched_policy()
    code = "from teleop_channel.proc_stats import sched_policy; print(sched_policy())"
    out = subprocess.run([PY, "-c", code], capture_output=True, text=True, check=True,
                         preexec_fn=child_sched.preexec(policy, lambda: None))
    assert out.stdout.strip() == expected
    assert sched_policy() == before                 # the parent is left as it was


def test_no_policy_leaves_the_preexec_as_it_was():
    def then():
        pass
    assert child_sched.preexec(None, then) is then


def test_launch_refuses_a_bad_policy_with_one_line(tmp_path):
    env = {**os.environ, "TELEOP_LOCKSTEP_SCHED": "idle"}
    proc = subprocess.run([PY, "-m", "teleop_bringup.launch.cli", "--quiet", "--bag",
                           str(tmp_path / "x.mcap")], capture_output=True, text=True,
                          env=env, timeout=60)
    assert proc.returncode == 2
    assert proc.stderr.strip() == ("teleop-launch: error: TELEOP_LOCKSTEP_SCHED='idle': "
                                   "must be one of batch, other")
    assert not (tmp_path / "x.mcap").exists()
