"""teleop-launch end to end: separate processes, lossless bag, bit-exact CSV, failures."""
from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from helpers import wait_for
from teleop_runs.bag.reader import message_counts, read_rows, read_trajectory
from teleop_channel import topics

PY = sys.executable


def launch(*args, **kw):
    return subprocess.Popen([PY, "-m", "teleop_bringup.launch.cli", "--quiet", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, **kw)


def children_of(pid: int) -> list[int]:
    out = []
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            out += [int(x) for x in (task / "children").read_text().split()]
        except OSError:
            pass
    return out


def alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:   # a zombie is dead for our purposes
        return Path(f"/proc/{pid}/stat").read_text().split()[2] != "Z"
    except OSError:
        return False


def published_table(stdout: str) -> dict[str, tuple[int, int]]:
    rows = re.findall(r"^(/teleop/\S+)\s+(\d+)\s+(\d+)", stdout, re.M)
    return {t: (int(a), int(b)) for t, a, b in rows}


@pytest.mark.slow
def test_launch_end_to_end_is_lossless_and_bit_exact(tmp_path):
    bag = tmp_path / "run.mcap"
    args = ["--duration", "2", "--case", "under", "--controller", "smc",
            "--set", "channel.T1=0.02"]
    proc = launch(*args, "--bag", str(bag))
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    assert bag.exists()
    table = published_table(out)
    assert len(table) == len(topics.ALL_TOPICS)
    counts = message_counts(bag)
    for topic, (published, recorded) in table.items():
        assert published == recorded == counts[topic] > 0, topic
    assert "tracking RMS" in out
    # exported CSV against teleop-sim's for the same arguments: the same bytes
    sim_csv, bag_csv = tmp_path / "sim.csv", tmp_path / "bag.csv"
    subprocess.run([PY, "-m", "teleop_runs.sim_cli", *args, "--csv", str(sim_csv)],
                   check=True, capture_output=True)
    subprocess.run([PY, "-m", "teleop_analysis.bag.cli", "export", str(bag), "--csv",
                    str(bag_csv)], check=True, capture_output=True)
    assert bag_csv.read_text() == sim_csv.read_text()


def test_a_run_id_that_looks_like_a_number_runs(tmp_path):
    """16 hex digits can look like a double to rcl's params parser (224049504813e113): the
    master refused such a run id with exit 2 before the recorder had made the bag (a
    fresh-clone CI run). Through the real Launcher and nodes, lossless, the id in the bag."""
    from teleop_bringup.launch.cli import Launcher
    from teleop_scenario.config import load_scenario
    bag = tmp_path / "run.mcap"
    launcher = Launcher(load_scenario(None, duration=0.3), "lockstep", bag, 120.0, quiet=True)
    launcher.run_id = "224049504813e113"
    assert launcher.run() == 0, launcher.result.error
    res = launcher.result
    assert res.error is None and res.sent and res.sent == res.received
    assert sum(message_counts(bag).values()) >= sum(res.sent.values())
    # each process's CPU (teleop-launch --timings' cpu line): every node's, from its summary
    assert {"master", "slave", "channel", "recorder", "launcher", "all"} == set(res.cpu)
    assert all(v > 0 for v in res.cpu.values())
    assert res.cpu["all"] == sum(v for k, v in res.cpu.items() if k != "all")
    # lock-step nodes run under SCHED_BATCH (teleop_bringup.launch.child_sched), each says so
    assert {n: s.get("sched") for n, s in res.summaries.items()} == dict.fromkeys(
        ("master", "slave", "channel", "recorder"), "SCHED_BATCH")


def test_a_failed_launch_says_why_when_no_bag_is_left():
    from teleop_bringup.launch.cli import LaunchResult
    res = LaunchResult(2, Path("x.mcap"), error="node 'master' (teleop_master) refused its "
                                                "parameters: bad parameter: run_id")
    note = res.no_bag(FileNotFoundError("x.mcap: no such\nfile"))
    assert note == ("no readable bag (x.mcap: no such file); node 'master' (teleop_master) "
                    "refused its parameters: bad parameter: run_id")
    assert LaunchResult(1, Path("x.mcap")).no_bag(OSError("gone")) == "no readable bag (gone)"


@pytest.mark.slow
def test_killed_node_stops_the_run_and_leaves_no_process(tmp_path):
    bag = tmp_path / "run.mcap"
    proc = launch("--mode", "realtime", "--duration", "20", "--bag", str(bag))
    try:
        kids = wait_for(lambda: len(children_of(proc.pid)) == 4 and children_of(proc.pid),
                        timeout=30)
        cmdlines = {pid: Path(f"/proc/{pid}/cmdline").read_bytes() for pid in kids}
        slave = next(pid for pid, c in cmdlines.items() if b"teleop_slave.slave_node" in c)
        wait_for(lambda: bag.exists() and bag.stat().st_size > 10000, timeout=30)
        os.kill(slave, signal.SIGKILL)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode != 0
    assert "node 'slave'" in err and "SIGKILL" in err
    wait_for(lambda: not any(alive(p) for p in kids), timeout=10)
    assert message_counts(bag)           # finished: the summary's statistics are there
    rows = read_rows(bag)                # and every message decodes
    assert sum(map(len, rows.values())) > 0


@pytest.mark.slow
def test_ctrl_c_finishes_the_bag_and_stops_every_child(tmp_path):
    bag = tmp_path / "run.mcap"
    proc = launch("--mode", "realtime", "--duration", "20", "--bag", str(bag))
    try:
        kids = wait_for(lambda: len(children_of(proc.pid)) == 4 and children_of(proc.pid),
                        timeout=30)
        wait_for(lambda: bag.exists() and bag.stat().st_size > 10000, timeout=30)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130
    assert "interrupted" in err
    wait_for(lambda: not any(alive(p) for p in kids), timeout=10)
    assert message_counts(bag)           # finished: the summary's statistics are there


@pytest.mark.slow
@pytest.mark.realtime_host
def test_realtime_mode_sanity(tmp_path):
    bag = tmp_path / "rt.mcap"
    proc = launch("--mode", "realtime", "--duration", "3", "--bag", str(bag))
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    traj = read_trajectory(bag)
    assert len(traj) == 3000
    for side in (traj.master, traj.slave):
        np.testing.assert_array_equal(side["k"], np.arange(3000))
        late = side["lateness"]
        assert np.all(late >= 0.0)
        assert np.median(late) < 2e-3
        delay = side["remote_delay"][np.isfinite(side["remote_delay"])]
        assert delay.size > 2000
        # a sample is never delivered early, and typically close to T = 50 ms
        assert np.min(delay) >= 0.05 - 1e-3
        assert np.median(delay) < 0.05 + 0.05
    assert "real-time: step lateness" in out
    # the deadline report: steps later than one period, counted from the bag
    late = int(np.count_nonzero(traj.master["lateness"] > 1e-3)
               + np.count_nonzero(traj.slave["lateness"] > 1e-3))
    assert f"deadlines: {late} of 6000 steps" in out
    # the sample topics came from the record taps: their messages arrive 50 at a time
    # (one log time per batch), each with its own publish time (teleop_channel.record_tap)
    from mcap.reader import make_reader
    times: dict = {}
    with open(bag, "rb") as fh:
        for _, channel, m in make_reader(fh).iter_messages(log_time_order=False):
            times.setdefault(channel.topic, []).append((m.log_time, m.publish_time))
    # every sample crossed each hop once: the stations' 3000 steps each on their topics,
    # and all of them released by the relay (which packs the samples due at one wake-up
    # into one message, so its topics hold fewer messages than samples on a busy host)
    rows = read_rows(bag, topics.SAMPLE_TOPICS)
    for topic in topics.SAMPLE_TOPICS:
        ks = [int(getattr(r, "sample", r).k) for r in rows[topic]]
        assert ks == list(range(3000)), topic
    for topic in topics.SAMPLE_TOPICS:
        logs, publishes = zip(*times[topic])
        assert len(set(logs)) <= len(logs) // 50 + 2, topic
        assert len(set(publishes)) == len(publishes), topic
        assert all(p <= g for g, p in zip(logs, publishes)), topic


def test_launch_refuses_bad_configuration(tmp_path):
    proc = launch("--set", "channel.T2=0", "--bag", str(tmp_path / "x.mcap"))
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 2
    assert err.strip() == "teleop-launch: error: channel.T2 = 0: must be > 0"
