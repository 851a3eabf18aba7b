"""A real-time run on a loaded machine loses nothing (issue 14).

teleop-launch --mode realtime runs for LOAD_SECONDS while the test keeps a CPU hog per
core busy at normal priority (started and stopped by the test). Asserted: every message
published is in the bag (the launcher's own count; a loss, if one ever happens, fails the
test with the counts per topic), the run kept its schedule well enough that no loop was
demoted to normal scheduling, and, during the run, each process's threads have the
scheduling the design gives them (docs/performance.md): the stepping and release threads
SCHED_FIFO 20 and 19, Fast DDS's threads SCHED_FIFO 15 (the XML profile), every other thread of
the plant nodes SCHED_FIFO 10 and of the recorder SCHED_FIFO 5, but the recorder's writing
(main) thread, normal at nice -10 (off the kernel's real-time budget). Timing figures are not
asserted (a shared machine): they are printed, and measured in bench/ (bench_loaded.py).
"""
from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

from helpers import wait_for
from teleop_bringup.launch.params import NODES
from teleop_channel.dds_profile import DDS_PRIORITY
from teleop_channel.scheduling import (IO_PRIORITY, LOOP_PRIORITY, RECORDER_PRIORITY,
                                       RECORDER_WRITER_NICE, RELEASE_PRIORITY,
                                       realtime_permitted)

PY = sys.executable
LOAD_SECONDS = 12.0
SCHED_OTHER, SCHED_FIFO = 0, 1

pytestmark = pytest.mark.skipif(not realtime_permitted(),
                                reason="SCHED_FIFO is not permitted here (the design needs it)")


def _threads(pid: int) -> dict[int, tuple[str, int, int, int]]:
    """{tid: (name, policy, rt priority, nice)} from /proc."""
    out = {}
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            stat = (task / "stat").read_text()
        except OSError:
            continue
        name = stat[stat.index("(") + 1:stat.rindex(")")]
        fields = stat[stat.rindex(")") + 2:].split()
        out[int(task.name)] = (name, int(fields[38]), int(fields[37]), int(fields[16]))
    return out


def _children(pid: int) -> dict[str, int]:
    kids = {}
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            pids = [int(x) for x in (task / "children").read_text().split()]
        except OSError:
            continue
        for p in pids:
            try:
                cmd = Path(f"/proc/{p}/cmdline").read_bytes().split(b"\0")
            except OSError:
                continue
            if len(cmd) > 2 and cmd[1] == b"-m":
                kids[cmd[2].decode()] = p          # the node's module
    return kids


# the nodes' modules, as the launcher starts them (python -m MODULE)
RECORDER, MASTER = NODES["recorder"][0], NODES["master"][0]


def _expected(name: str, node: str, main: bool) -> tuple[int, int, int | None]:
    """(policy, rt priority, nice or None: any) the design gives a thread."""
    if node == RECORDER and main:               # the writing thread
        return SCHED_OTHER, 0, RECORDER_WRITER_NICE
    return (*_fifo(name, node), None)


def _fifo(name: str, node: str) -> tuple[int, int]:
    if name.startswith("dds.") and name != "dds.shm.wdog":    # the watchdog: not in the
        return SCHED_FIFO, DDS_PRIORITY                          # profile (1 Hz, idle)
    if name == "teleop_step":
        return SCHED_FIFO, LOOP_PRIORITY
    if name == "teleop_release":
        return SCHED_FIFO, RELEASE_PRIORITY
    return SCHED_FIFO, RECORDER_PRIORITY if node == RECORDER else IO_PRIORITY


@pytest.mark.slow
@pytest.mark.realtime_host
def test_realtime_run_under_cpu_load_loses_nothing(tmp_path):
    hogs = [subprocess.Popen([PY, "-c", "while True: pass"]) for _ in range(os.cpu_count() or 1)]
    bag = tmp_path / "loaded.mcap"
    try:
        proc = subprocess.Popen([PY, "-m", "teleop_bringup.launch.cli", "--quiet", "--mode",
                                 "realtime", "--duration", f"{LOAD_SECONDS:g}", "--bag",
                                 str(bag)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True)
        try:
            kids = wait_for(lambda: len(_children(proc.pid)) == 4 and _children(proc.pid),
                            timeout=60)
            # the loops run: every thread has its scheduling by now
            wait_for(lambda: any(n == "teleop_step" for n, _, _, _ in
                                 _threads(kids[MASTER]).values()), timeout=60)
            time.sleep(1.0)
            wrong = []
            for node, pid in kids.items():
                for tid, (name, policy, prio, nice) in _threads(pid).items():
                    want_policy, want_prio, want_nice = _expected(name, node, tid == pid)
                    if ((policy, prio) != (want_policy, want_prio)
                            or want_nice not in (None, nice)):
                        wrong.append(f"{node}/{name} ({tid}): policy {policy} priority "
                                     f"{prio} nice {nice}")
            out, err = proc.communicate(timeout=LOAD_SECONDS + 120)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.communicate()
    finally:
        for h in hogs:
            h.kill()
            h.wait()
    table = re.findall(r"^(/teleop/\S+)\s+(\d+)\s+(\d+)", out, re.M)
    lost = {t: int(p) - int(r) for t, p, r in table if int(p) != int(r)}
    print(next((ln for ln in out.splitlines() if ln.startswith("real-time:")), "no summary"))
    assert len(table) == 7, err[-2000:]
    assert not lost, f"the recorder lost messages under load: {lost} (published - recorded)"
    assert proc.returncode == 0, err[-2000:]
    assert "cannot hold the real-time schedule" not in err, err[-2000:]
    assert not wrong, "threads without their designed scheduling: " + "; ".join(wrong)
