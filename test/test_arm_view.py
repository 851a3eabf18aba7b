"""The view of arm bags (teleop_bringup.view.arm): a tiny 2-joint bag built from a reference
run of config/planar2.yaml, read back by rosbags and mcap-ros2: JointStates carrying both
joints by name, the tips as PointStamped, the tip forces as WrenchStamped equal to J^-T tau;
the encoder's bytes equal rclpy's; without the link lengths no tip forces; `teleop-bag view
--config` of an arm bag; and a launch of the arms with the live Foxglove view."""

from __future__ import annotations

import asyncio
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from teleop_analysis.bag import cli as bag_cli
from teleop_bag import cdr
from teleop_runs.metrics.arm import tip_forces
from teleop_bringup.view.arm import ArmView
from teleop_bag.writer import Ros2McapWriter
from teleop_runs.sim import run_reference
from teleop_bringup.view.builder import view_topics
from teleop_bringup.view.recording import METADATA_NAME, ViewRecorder
from teleop_channel import topics
from teleop_channel.wire import wire_encode
from teleop_scenario.arm import layouts_for
from teleop_scenario.config import load_scenario

PY = sys.executable
CONFIG = str(Path(__file__).resolve().parents[1] / "config" / "planar2.yaml")
SHORT = ["path.times=[0.0, 0.3, 1.3, 2.3, 2.8, 3.5]", "path.x=[0.25, 0.25, 0.46, 0.46, 0.30, 0.25]",
         "path.y=[0.15, 0.15, 0.20, 0.20, 0.20, 0.15]",
         "path.phases=[start, contact, hold, release, return]"]
JOINTS = ("shoulder", "elbow")
EPOCH = 1_797_000_000_000_000_000
STEPS = 1500                      # 1.5 s: free motion, then the wall from about 1.04 s


def bits(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


@pytest.fixture(scope="module")
def run():
    sc = load_scenario(CONFIG, controller="smc", duration=STEPS / 1000, overrides=SHORT)
    return sc, run_reference(sc).trajectory


def _messages(sc, tr, batch=400):
    lay = layouts_for(sc)
    m = np.stack([tr.master[f] for f in lay.master_telemetry.fields], axis=1)
    s = np.stack([tr.slave[f] for f in lay.slave_telemetry.fields], axis=1)
    out, log = [], EPOCH
    for k0 in range(0, len(m), batch):
        for layout, topic, rows in ((lay.master_telemetry, topics.MASTER_TELEMETRY, m),
                                    (lay.slave_telemetry, topics.SLAVE_TELEMETRY, s)):
            part = rows[k0:k0 + batch]
            out.append((topic, wire_encode(layout, part.reshape(-1), len(part)), log))
            log += 1000
    return out


def _record(path: Path, messages, arm) -> dict:
    with Ros2McapWriter(path) as w:
        for topic in {t for t, _, _ in messages}:
            w.add_topic(topic, "std_msgs/msg/Float64MultiArray", "[]")
        view = ViewRecorder(w, "sim", chunk_bytes=100_000, arm=arm)
        for topic, raw, log in messages:
            w.write(topic, raw, log)
            view.offer(topic, raw, log)
        return view.finish()


def _decoded(path: Path) -> dict:
    """topic -> (log times, messages decoded by rosbags)."""
    from mcap.reader import make_reader
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    out: dict = {}
    with open(path, "rb") as fh:
        for schema, ch, msg in make_reader(fh).iter_messages(log_time_order=True):
            if ch.topic.startswith("/teleop/view/") or ch.topic == "/clock":
                t, ms = out.setdefault(ch.topic, ([], []))
                t.append(msg.log_time)
                ms.append(store.deserialize_cdr(msg.data, schema.name))
    return out


@pytest.fixture(scope="module")
def arm_bag(run, tmp_path_factory):
    sc, tr = run
    path = tmp_path_factory.mktemp("armview") / "arm.mcap"
    counts = _record(path, _messages(sc, tr), ArmView.of_scenario(sc))
    return path, counts


def test_encoder_bytes_are_rclpys_for_n_joints_and_points():
    from rclpy.serialization import serialize_message
    from geometry_msgs.msg import PointStamped
    from sensor_msgs.msg import JointState
    tpl = cdr.joint_states_template(JOINTS, "slave_base")
    ours = tpl.encode(np.array([EPOCH + 5]), position_0=0.5, position_1=-1.25,
                      velocity_0=np.nan, velocity_1=3.0, effort_0=2.0, effort_1=np.inf)[0]
    m = JointState(name=list(JOINTS), position=[0.5, -1.25], velocity=[float("nan"), 3.0],
                   effort=[2.0, float("inf")])
    m.header.frame_id = "slave_base"
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(EPOCH + 5, 10**9)
    tpl2 = cdr.point_template("master_base")
    ours2 = tpl2.encode(np.array([EPOCH]), x=0.25, y=0.15)[0]
    p = PointStamped()
    p.header.frame_id = "master_base"
    p.header.stamp.sec, p.header.stamp.nanosec = divmod(EPOCH, 10**9)
    p.point.x, p.point.y = 0.25, 0.15
    for template, row, msg in ((tpl, ours, m), (tpl2, ours2, p)):
        theirs = np.frombuffer(serialize_message(msg), dtype=np.uint8)
        keep = np.ones(template.size, dtype=bool)
        keep[list(template.padding)] = False
        assert theirs.size == template.size
        np.testing.assert_array_equal(row[keep], theirs[keep])


def test_arm_bag_view_carries_every_joint_by_name(run, arm_bag):
    sc, tr = run
    path, counts = arm_bag
    expected = {vt.topic for vt in view_topics(ArmView.of_scenario(sc))}
    assert set(counts) == expected and set(counts.values()) == {STEPS}
    got = _decoded(path)
    assert set(got) == expected
    times, states = got["/teleop/view/slave/joint_states"]
    assert times == [EPOCH + k * 1_000_000 for k in range(STEPS)]     # t on the time axis
    assert all(tuple(m.name) == JOINTS for m in states)
    for i, j in enumerate(JOINTS):
        pos = np.array([m.position[i] for m in states])
        vel = np.array([m.velocity[i] for m in states])
        eff = np.array([m.effort[i] for m in states])
        assert np.array_equal(bits(pos), bits(tr.slave[f"x_s__{j}"]))
        assert np.array_equal(bits(vel), bits(tr.slave[f"v_s__{j}"]))
        assert np.array_equal(bits(eff), bits(tr.slave[f"tau_s__{j}"]))
    torque = got["/teleop/view/slave/environment_torque"][1]
    assert all(np.isnan(m.position).all() and len(m.effort) == 2 for m in torque)
    f_e = np.array([[m.effort[0], m.effort[1]] for m in torque])
    assert np.array_equal(bits(f_e[:, 1]), bits(tr.slave["f_e__elbow"]))
    assert np.any(f_e != 0.0)                                       # the wall was touched
    delayed = got["/teleop/view/slave/master_delayed"][1][-1]
    assert delayed.position[0] == tr.slave["x_m_T__shoulder"][-1]
    assert np.isnan(delayed.effort).all()


def test_arm_bag_view_has_the_tips_and_the_tip_forces(run, arm_bag):
    sc, tr = run
    got = _decoded(arm_bag[0])
    tip = got["/teleop/view/slave/tip"][1]
    assert all(m.header.frame_id == "slave_base" and m.point.z == 0.0 for m in tip)
    assert np.array_equal(bits([m.point.x for m in tip]), bits(tr.slave["p_s_x"]))
    target = got["/teleop/view/master/target"][1]
    assert np.array_equal(bits([m.point.y for m in target]), bits(tr.master["p_d_y"]))
    f_true, f_hat = tip_forces(tr.table(), sc)          # the metrics' J_s^-T tau
    for topic, ref in (("environment_force", f_true), ("environment_force_estimate", f_hat)):
        msgs = got[f"/teleop/view/slave/{topic}"][1]
        force = np.array([[m.wrench.force.x, m.wrench.force.y, m.wrench.force.z,
                           m.wrench.torque.z] for m in msgs])
        np.testing.assert_allclose(force[:, :2], ref, rtol=1e-12, atol=1e-12)
        assert not force[:, 2:].any()
    contact = np.abs(f_true[:, 0]) > 0
    assert contact.any() and np.all(f_true[contact, 0] > 0)   # normal force, into the wall
    hand = np.array([[m.wrench.force.x, m.wrench.force.y]
                     for m in got["/teleop/view/master/operator_force"][1]])
    assert np.abs(hand).max() > 0.1                            # the hand drives the master


def test_metadata_names_the_joints(arm_bag):
    from mcap.reader import make_reader
    with open(arm_bag[0], "rb") as fh:
        meta = {m.name: m.metadata for m in make_reader(fh).iter_metadata()}
    assert meta[METADATA_NAME]["joints"] == "shoulder,elbow"
    assert meta[METADATA_NAME]["tip_forces"] == "yes"


def test_without_link_lengths_the_joints_come_from_the_telemetry(run, tmp_path):
    sc, tr = run
    counts = _record(tmp_path / "auto.mcap", _messages(sc, tr, batch=700), None)
    assert "/teleop/view/slave/environment_force" not in counts
    assert "/teleop/view/master/desired" not in counts            # the 1-DOF topic is not
    got = _decoded(tmp_path / "auto.mcap")
    assert tuple(got["/teleop/view/master/joint_states"][1][0].name) == JOINTS
    assert len(got["/teleop/view/slave/tip"][1]) == STEPS


def test_bag_view_of_an_arm_bag_with_its_config(run, tmp_path, capsys):
    sc, tr = run
    raw = tmp_path / "raw.mcap"
    with Ros2McapWriter(raw) as w:
        for t in (topics.MASTER_TELEMETRY, topics.SLAVE_TELEMETRY):
            w.add_topic(t, "std_msgs/msg/Float64MultiArray", "[]")
        for topic, data, log in _messages(sc, tr):
            w.write(topic, data, log)
    assert bag_cli.main(["view", str(raw), "-o", str(tmp_path / "a.mcap")]) == 0
    assert "no tip forces without the link lengths" in capsys.readouterr().err
    assert "/teleop/view/slave/environment_force" not in _decoded(tmp_path / "a.mcap")
    args = ["view", str(raw), "-o", str(tmp_path / "b.mcap"), "--config", CONFIG,
            "--set", *SHORT]
    assert bag_cli.main(args) == 0
    out = capsys.readouterr()
    assert "19 topics of 1500 message(s) (sim time)" in out.out and not out.err
    assert bag_cli.main(["info", str(tmp_path / "b.mcap")]) == 0
    info = capsys.readouterr().out
    assert "arm joints shoulder, elbow, tip forces yes" in info
    assert "View: the contact force at the slave's tip, J_s^-T tau_e" in info
    force = _decoded(tmp_path / "b.mcap")["/teleop/view/slave/environment_force"][1]
    np.testing.assert_allclose([m.wrench.force.x for m in force], tip_forces(tr.table(), sc)[0][:, 0],
                               rtol=1e-12, atol=1e-12)


@pytest.mark.slow
def test_launch_of_the_arms_records_and_serves_the_arm_view(tmp_path):
    from test_view_launch import JOINT_STATES, foxglove_client, free_port
    from rosbags.typesys import Stores, get_typestore
    from teleop_runs.bag.reader import read_trajectory
    bag, port = tmp_path / "arms.mcap", free_port()
    proc = subprocess.Popen([PY, "-m", "teleop_bringup.launch.cli", "--config", CONFIG,
                             "--duration", "3", "--quiet", "--bag", str(bag), "--foxglove",
                             f"127.0.0.1:{port}", "--set", *SHORT],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _proto, _info, channels, frames = asyncio.run(foxglove_client(port, proc))
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, err[-3000:]
    sc = load_scenario(CONFIG, duration=3.0, overrides=SHORT)
    expected = {vt.topic for vt in view_topics(ArmView.of_scenario(sc))}
    assert "view: 19 topics (/teleop/view/..., /clock), 3000..3000 messages each" in out
    assert set(channels) == expected                      # advertised live: the arm's topics
    assert set(_decoded(bag)) == expected
    tr = read_trajectory(bag)
    store = get_typestore(Stores.ROS2_JAZZY)
    assert frames
    rows = {round(t * 1000): k for k, t in enumerate(tr.master["t"])}
    start = min(_decoded(bag)[JOINT_STATES][0])
    for frame in frames:
        stamp = int.from_bytes(frame[5:13], "little")
        m = store.deserialize_cdr(frame[13:], "sensor_msgs/msg/JointState")
        k = rows[round((stamp - start) / 1e6)]
        assert tuple(m.name) == JOINTS
        assert list(m.position) == [tr.master["x_m__shoulder"][k], tr.master["x_m__elbow"][k]]
