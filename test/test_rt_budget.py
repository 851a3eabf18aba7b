"""rt_budget: the real-time CPU share of a run's threads, from a /proc tree built here."""
from __future__ import annotations

import os

import pytest

from teleop_bringup.launch.rt_budget import (RtBudget, kernel_rt_limit, near_limit, rt_ticks,
                                      throttle_hint)

HZ = os.sysconf("SC_CLK_TCK")


def _task(proc, pid, tid, name, policy, utime, stime=0):
    """A /proc/<pid>/task/<tid>/stat line: fields after ')' as the kernel writes them
    (state first; utime, stime at 12, 13 of those; policy at 39)."""
    fields = ["S"] + ["0"] * 40
    fields[11], fields[12], fields[38] = str(utime), str(stime), str(policy)
    d = proc / str(pid) / "task" / str(tid)
    d.mkdir(parents=True, exist_ok=True)
    (d / "stat").write_text(f"{tid} ({name}) " + " ".join(fields) + "\n")


class Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def test_kernel_limit_default_and_off(tmp_path):
    k = tmp_path / "sys/kernel"
    k.mkdir(parents=True)
    (k / "sched_rt_period_us").write_text("1000000\n")
    (k / "sched_rt_runtime_us").write_text("950000\n")
    assert kernel_rt_limit(tmp_path) == pytest.approx(0.95)
    (k / "sched_rt_runtime_us").write_text("-1\n")
    assert kernel_rt_limit(tmp_path) is None
    assert kernel_rt_limit(tmp_path / "absent") is None


def test_only_real_time_threads_count(tmp_path):
    _task(tmp_path, 10, 10, "python", 0, 500)          # SCHED_OTHER: not counted
    _task(tmp_path, 10, 11, "teleop_step", 1, 7, 3)     # SCHED_FIFO
    _task(tmp_path, 10, 12, "worker (x)", 2, 1)         # SCHED_RR; a name with ')'
    assert rt_ticks([10, 99], tmp_path) == {11: ("teleop_step", 10), 12: ("worker (x)", 1)}


def test_share_between_first_and_last_sample_with_all_loops(tmp_path):
    clock = Clock()
    budget = RtBudget([1, 2], loops=("teleop_step", "teleop_step"), proc=tmp_path,
                      clock=clock, every=1.0)
    _task(tmp_path, 1, 11, "teleop_step", 1, 0)
    budget.sample()                                     # one loop only: not yet
    assert budget.share(cpus=2) is None
    clock.t = 1.0
    _task(tmp_path, 2, 21, "teleop_step", 1, 0)
    budget.sample()                                     # t0 = 1
    clock.t = 5.0
    # 4 s later: 2 s and 1 s of CPU, one CPU-second more in a helper thread
    _task(tmp_path, 1, 11, "teleop_step", 1, 2 * HZ)
    _task(tmp_path, 2, 21, "teleop_step", 1, 1 * HZ)
    _task(tmp_path, 2, 22, "dds.ev.0", 1, 1 * HZ)       # created after t0: not in both
    budget.sample()
    assert budget.share(cpus=2) == pytest.approx(3.0 / (4.0 * 2))
    # a loop ended: later samples are not taken, the share stays
    (tmp_path / "2" / "task" / "21" / "stat").unlink()
    (tmp_path / "2" / "task" / "21").rmdir()
    clock.t = 9.0
    budget.sample()
    assert budget.share(cpus=2) == pytest.approx(3.0 / 8.0)
    line = budget.describe(cpus=2, limit=0.95)
    assert "38 % of the 2 CPUs" in line and "95 %" in line
    assert "throttling is off" in budget.describe(cpus=2, limit=None)


def test_samples_not_more_often_than_asked(tmp_path):
    clock = Clock()
    _task(tmp_path, 1, 11, "teleop_step", 1, 0)
    budget = RtBudget([1], loops=("teleop_step",), proc=tmp_path, clock=clock, every=1.0)
    budget.sample()
    clock.t = 0.6
    _task(tmp_path, 1, 11, "teleop_step", 1, HZ)
    budget.sample()                                     # 0.6 s < every: skipped
    assert budget.share(cpus=1) is None
    budget.sample(force=True)
    assert budget.share(cpus=1) == pytest.approx(1.0 / 0.6)


def test_hint_only_near_the_limit():
    assert near_limit(0.85, 0.95) and not near_limit(0.70, 0.95)
    assert not near_limit(0.99, None) and not near_limit(None, 0.95)
    assert throttle_hint(0.70, 0.95) == ""
    assert "90 % of the CPUs" in throttle_hint(0.90, 0.95)
