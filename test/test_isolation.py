"""Run isolation: every message carries its run's id, every node drops and counts another
run's, the launcher picks a free domain per run and fails a run that saw foreign traffic."""
from __future__ import annotations

import os
import re
import subprocess
import sys

import pytest
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import Float64MultiArray

from teleop_bringup.launch import domain as domains
from teleop_channel import codec, topics
from teleop_channel.wire import wire_encode_rows, wire_parse, wire_run_id
from teleop_control import registry
from teleop_plants.layouts import Delivery
from teleop_scenario.config import load_scenario

LAY = registry.get("smc").layouts
PY = sys.executable


# ---- the run id in the messages -----------------------------------------------------------
def test_run_id_travels_in_a_third_dimension():
    rows = [LAY.rest_master_sample()._replace(k=float(k), x_m=0.1 * k) for k in range(3)]
    msg = codec.encode(LAY.master_sample, rows, run_id="ab12")
    assert [d.label for d in msg.layout.dim][2] == "run=ab12"
    assert (msg.layout.dim[2].size, msg.layout.dim[2].stride) == (1, 1)
    assert codec.run_of(msg) == "ab12"
    assert codec.decode(LAY.master_sample, msg) == rows            # no field, no index moved
    raw = wire_encode_rows(LAY.master_sample, rows, "ab12")
    # the nodes' fast path: the same message (rclpy leaves its padding bytes undefined)
    assert deserialize_message(raw, Float64MultiArray) == msg
    assert wire_run_id(raw) == "ab12"
    assert codec.decode(LAY.master_sample, wire_parse(raw)) == rows


def test_messages_without_a_run_id_still_decode():
    rows = [LAY.rest_slave_sample()._replace(k=4.0)]
    old = codec.encode(LAY.slave_sample, rows)                    # what old bags hold
    assert len(old.layout.dim) == 2 and codec.run_of(old) == ""
    assert codec.decode(LAY.slave_sample, old) == rows
    assert wire_run_id(serialize_message(old)) == ""


def test_a_third_dimension_that_is_not_a_run_id_is_refused():
    msg = codec.encode(LAY.slave_sample, [LAY.rest_slave_sample()._replace(k=1.0)], "x")
    msg.layout.dim[2].label = "rows"
    with pytest.raises(codec.DecodeError, match="not run=<run id>"):
        codec.decode(LAY.slave_sample, msg)
    assert wire_run_id(b"\x00\x01\x00\x00garbage") is None


def _foreign_node(ctx, run_id="f0f0f0f0", period=0.002):
    """Publishes well-formed messages of another run on every input topic."""
    from rclpy.node import Node
    from std_msgs.msg import Float64MultiArray

    class Foreign(Node):
        def __init__(self):
            super().__init__("teleop_other_run", context=ctx)
            qos = topics.teleop_qos()
            rm, rs = LAY.rest_master_sample(), LAY.rest_slave_sample()
            self.messages = [
                (topics.CHANNEL_TO_SLAVE, codec.encode(LAY.master_delivery, [
                    Delivery(60, True, rm._replace(k=10.0, x_m=5.0))], run_id)),
                (topics.CHANNEL_TO_MASTER, codec.encode(LAY.slave_delivery, [
                    Delivery(60, True, rs._replace(k=10.0, x_s=5.0))], run_id)),
                (topics.MASTER_TO_CHANNEL, codec.encode(LAY.master_sample, [
                    rm._replace(k=0.0)], run_id)),
                (topics.SLAVE_TELEMETRY, codec.encode(LAY.slave_telemetry, [], run_id))]
            self.pubs = {t: self.create_publisher(Float64MultiArray, t, qos)
                         for t, _ in self.messages}
            self.sent = {}            # not this run's: not counted as published
            self.published = 0
            self.create_timer(period, self.tick)

        def tick(self):
            for topic, msg in self.messages:
                self.pubs[topic].publish(msg)
                self.published += 1
    return [Foreign()]


@pytest.mark.slow
def test_nodes_drop_and_count_another_runs_messages(tmp_path):
    from teleop_runs.bag.reader import read_trajectory
    from teleop_bringup.launch.inprocess import run_inprocess
    from teleop_runs.sim import run_reference
    from teleop_runs.trajectory import max_column_difference
    sc = load_scenario(duration=2.0)
    extra: list = []
    run = run_inprocess(sc, tmp_path / "run.mcap", run_id="0123456789abcdef",
                        extra_nodes=lambda ctx: extra.extend(_foreign_node(ctx)) or extra)
    assert extra[0].published > 0
    s = run.summaries
    assert s["teleop_master"]["foreign"] > 0 and s["teleop_slave"]["foreign"] > 0
    assert s["teleop_channel"]["foreign"] > 0
    assert sum(s["teleop_recorder"]["foreign"].values()) > 0
    # nothing foreign reached the guards (no rejection) or the bag (lossless, exact counts)
    assert s["teleop_master"]["rejected"] == s["teleop_slave"]["rejected"] == 0
    assert run.received == run.sent
    got, ref = read_trajectory(run.bag), run_reference(sc).trajectory
    assert max_column_difference(got.master, ref.master) == 0.0
    assert max_column_difference(got.slave, ref.slave) == 0.0


# ---- the domain -------------------------------------------------------------------------------
def test_two_launchers_get_different_free_domains(tmp_path):
    a = domains.acquire({}, tmp_path)
    b = domains.acquire({}, tmp_path)
    try:
        assert a.chosen and b.chosen and a.id != b.id
        assert not a.shared and not b.shared
        assert 1 <= a.id <= 100 and 1 <= b.id <= 100
    finally:
        a.release()
        b.release()
    c = domains.acquire({}, tmp_path)          # released: free again
    assert c.id == a.id
    c.release()


def test_a_user_domain_in_use_is_shared_and_said_so(tmp_path):
    mine = domains.acquire({"ROS_DOMAIN_ID": "37"}, tmp_path)
    other = domains.acquire({"ROS_DOMAIN_ID": "37"}, tmp_path)
    try:
        assert (mine.id, mine.shared, other.id, other.shared) == (37, False, 37, True)
        assert "kept apart by their run ids" in other.describe()
        free = domains.acquire({}, tmp_path)
        assert free.id != 37                  # a launcher choosing one avoids it
        free.release()
    finally:
        mine.release()
        other.release()
    with pytest.raises(ValueError, match="not an integer"):
        domains.acquire({"ROS_DOMAIN_ID": "abc"}, tmp_path)
    a = domains.acquire({"TELEOP_DOMAIN_RANGE": "41-42"}, tmp_path)
    b = domains.acquire({"TELEOP_DOMAIN_RANGE": "41-42"}, tmp_path)
    c = domains.acquire({"TELEOP_DOMAIN_RANGE": "41-42"}, tmp_path)
    assert {a.id, b.id} == {41, 42} and c.shared           # all taken: shared, said so
    assert "no free one in the range: shared" in c.describe() and "free one, chosen" in a.describe()
    for d in (a, b, c):
        d.release()


# ---- two launches on the same domain at once -------------------------------------------------
def _launch(args, env, bag):
    return subprocess.Popen([PY, "-m", "teleop_bringup.launch.cli", "--quiet", *args, "--bag",
                             str(bag)], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def _sim_csv(args, path):
    subprocess.run([PY, "-m", "teleop_runs.sim_cli", *args, "--csv", str(path)],
                   check=True, capture_output=True)
    return path.read_bytes()


def _bag_csv(bag, path):
    subprocess.run([PY, "-m", "teleop_analysis.bag.cli", "export", str(bag), "--csv",
                    str(path)], check=True, capture_output=True)
    return path.read_bytes()


RUNS = {"C": ["--duration", "8"],
        "D": ["--duration", "8", "--case", "under", "--controller", "impedance"]}


@pytest.mark.slow
def test_two_launches_on_one_domain_are_never_a_silent_mix(tmp_path, ros_domain_id):
    """The issue's reproduction: two different scenarios at once on one (user-set) domain.
    Each run's bag must equal teleop-sim byte for byte (the run ids keep them apart), and a
    run that saw the other's traffic must say so and fail; neither may silently succeed
    with foreign data."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain_id))
    procs = {n: _launch(a, env, tmp_path / f"{n}.mcap") for n, a in RUNS.items()}
    outs = {n: p.communicate(timeout=300) for n, p in procs.items()}
    saw_foreign = 0
    for name, args in RUNS.items():
        out, err = outs[name]
        rc = procs[name].returncode
        errors = [ln for ln in err.splitlines() if ": error: " in ln]
        if rc == 0:                           # a clean run: its own data, all of it
            assert errors == []
            assert _bag_csv(tmp_path / f"{name}.mcap", tmp_path / f"{name}.csv") == \
                _sim_csv(args, tmp_path / f"{name}_sim.csv"), name
            continue
        assert rc == 1 and len(errors) == 1, err
        if "cannot read the bag back" in errors[0]:
            # known gap on a shared user domain: the nodes' start gate counted the other
            # run's recorder as theirs, so this run's recorder missed its first messages;
            # the run fails loudly (never a silent mix), and said why
            assert "without every published message" in err, err
        else:
            assert re.search(r"another run shares ROS_DOMAIN_ID=\d+", errors[0])
            assert _bag_csv(tmp_path / f"{name}.mcap", tmp_path / f"{name}.csv") == \
                _sim_csv(args, tmp_path / f"{name}_sim.csv"), name
        saw_foreign += 1
        assert "(yours" in err               # the launcher said which domain it used
    assert saw_foreign >= 1                  # they did overlap: the check was exercised


@pytest.mark.slow
def test_two_launches_without_a_domain_get_their_own(tmp_path, ros_domain_id):
    env = {k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"}
    # the two ids after the session's (which the session holds: a range with it would leave
    # one free domain for two launches): the ids least likely to be used by anyone else
    lo = ros_domain_id + 1 if ros_domain_id <= 98 else 1
    env["TELEOP_DOMAIN_RANGE"] = f"{lo}-{lo + 1}"
    procs = {n: _launch(a, env, tmp_path / f"{n}.mcap") for n, a in RUNS.items()}
    outs = {n: p.communicate(timeout=300) for n, p in procs.items()}
    chosen = set()
    for name, args in RUNS.items():
        out, err = outs[name]
        assert procs[name].returncode == 0, err
        chosen |= set(re.findall(r"ROS_DOMAIN_ID=(\d+) \(a free one", err))
        assert _bag_csv(tmp_path / f"{name}.mcap", tmp_path / f"{name}.csv") == \
            _sim_csv(args, tmp_path / f"{name}_sim.csv"), name
    assert len(chosen) == 2
