"""teleop-launch --robots external: both robots are teleop-robot processes behind the
ros2_control contract (docs/hardware.md), 10 s of real time. Nothing is lost (the four robot
topics counted and recorded like every topic), the bag holds the robots' states and the
stations' commands, and the slave meets the wall and holds it. The assertions are on counts
and physics, loosely, never on speed: a loaded machine may run late.

Not part of `make test` (marker ``external``; `make test-external` runs it): it needs a
machine that holds 1 kHz for five real-time processes. Measured: 8 of 8 launches passed at a
load average of 10-14 on 2 cores (docs/hardware.md); one earlier launch failed outright (a
station refused its peer's samples as from the future), a gap not isolated yet."""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from teleop_channel.joint_state_wire import decode_joint_state
from teleop_runs.bag.reader import message_counts, read_trajectory
from teleop_bringup.launch.params import ROBOT_EXTRA_JOINT, robot_topics

STEPS = 10000                   # 10 s at dt = 1 ms
X_WALL = 1.5                    # config/paper.yaml's wall; the path's level 2.0 is beyond it


@pytest.fixture(scope="module")
def external_run(tmp_path_factory):
    """One 10 s real-time launch with both robots external (the module's tests share it)."""
    bag = tmp_path_factory.mktemp("external") / "ext.mcap"
    proc = subprocess.run(
        [sys.executable, "-m", "teleop_bringup.launch.cli", "--quiet", "--mode", "realtime",
         "--robots", "external", "--duration", "10", "--set", "path.t_rise=0.5",
         "--set", "path.rise_time=4", "--bag", str(bag)],
        capture_output=True, text=True, timeout=600)
    return proc, bag


@pytest.mark.external
def test_external_robots_run_lossless_and_record_states_and_commands(external_run):
    proc, bag = external_run
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    table = dict((t, (int(a), int(b))) for t, a, b in (
        line.split() for line in proc.stdout.splitlines()
        if line.startswith("/teleop/") and len(line.split()) == 3))
    counts = message_counts(bag)
    for side in ("master", "slave"):
        state, command = robot_topics(side)
        for topic in (state, command):
            published, recorded = table[topic]
            assert published == recorded == counts[topic] > 0, topic
        assert table[command][0] == STEPS, command      # one command per step
    for topic, (published, recorded) in table.items():
        assert published == recorded == counts.get(topic, 0), topic

    from mcap.reader import make_reader
    names = {}
    with open(bag, "rb") as fh:
        for _, channel, m in make_reader(fh).iter_messages(
                topics=[robot_topics(s)[0] for s in ("master", "slave")]):
            names.setdefault(channel.topic, decode_joint_state(m.data)[0])
    for side in ("master", "slave"):
        assert names[robot_topics(side)[0]] == (ROBOT_EXTRA_JOINT, f"{side}_joint")


@pytest.mark.external
def test_external_slave_meets_and_holds_the_wall(external_run):
    proc, bag = external_run
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    slave = read_trajectory(bag).slave
    assert len(slave["k"]) == STEPS
    hold = slave["t"] >= 7.0            # x_d at its level (2.0) since 4.5 s
    x_s, f_e_hat = slave["x_s"][hold], slave["f_e_hat"][hold]
    assert np.all(np.isfinite(x_s))
    # against the wall: at it, not far through it, and pushing on it (the observer's f_e)
    assert np.quantile(x_s, 0.1) > X_WALL - 0.05, np.quantile(x_s, [0.1, 0.5, 0.9])
    assert np.quantile(x_s, 0.9) < X_WALL + 0.1
    assert np.median(f_e_hat) > 0.05, np.quantile(f_e_hat, [0.1, 0.5, 0.9])
