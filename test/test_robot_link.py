"""The external robot's ROS side: a fake robot node (its own rclpy Context) publishes
shuffled JointStates with an extra joint; the station's RobotLink picks our joints by name
and publishes every command in the controller's joint order. And teleop-robot: it serves
JointState and holds the commands it takes."""
from __future__ import annotations

import math
import os
import signal
import subprocess
import sys


from helpers import wait_for
from teleop_plants.external import ExternalPlant, ExternalRobot


OURS = ("shoulder", "elbow")
CONTROLLER = ("wrist", "elbow", "shoulder")
STATE, COMMAND = "/test_robot_link/joint_states", "/test_robot_link/commands"


def robot() -> ExternalRobot:
    return ExternalRobot(OURS, CONTROLLER, STATE, COMMAND, (2.0, 2.0), (5.0, 5.0),
                         (-1.0, -1.0), (1.0, 1.0), state_timeout=1.0)


def test_shuffled_joint_states_give_commands_in_the_controllers_order():
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray
    from teleop_channel.node_log import DeferredLog
    from teleop_channel.robot_link import RobotLink

    station_ctx, robot_ctx = rclpy.Context(), rclpy.Context()
    rclpy.init(context=station_ctx)
    rclpy.init(context=robot_ctx)
    try:
        station = rclpy.create_node("station_under_test", context=station_ctx)
        fake = rclpy.create_node("fake_robot", context=robot_ctx)
        plant = ExternalPlant(robot())
        link = RobotLink(station, plant, DeferredLog(station.get_logger()), run_id="abc")
        got = []
        fake.create_subscription(Float64MultiArray, COMMAND, got.append, 10)
        pub = fake.create_publisher(JointState, STATE, 10)
        executor = SingleThreadedExecutor(context=robot_ctx)
        executor.add_node(fake)

        def publish_state():
            msg = JointState()
            msg.name = ["elbow", "gripper", "shoulder"]          # shuffled, one extra
            msg.position, msg.velocity = [0.2, 9.0, 0.1], [0.02, 0.0, 0.01]
            pub.publish(msg)
        wait_for(lambda: (publish_state(), link.ready())[1], timeout=20.0,
                 spin=lambda: executor.spin_once(timeout_sec=0.05))
        assert plant.sense_joints() == ((0.1, 0.2), (0.01, 0.02))
        wait_for(lambda: link.pub.get_subscription_count() >= 1, timeout=20.0)
        for tau in ((1.5, -0.5), (3.0, 0.25)):                  # the second clamped
            plant.actuate_joints(tau)
            link.publish()
        wait_for(lambda: len(got) == 2, timeout=20.0,
                 spin=lambda: executor.spin_once(timeout_sec=0.05))
        assert [list(m.data) for m in got] == [[0.0, -0.5, 1.5], [0.0, 0.25, 2.0]]
        dims = got[0].layout.dim
        assert dims[1].label == "wrist,elbow,shoulder" and dims[2].label == "run=abc"
        assert link.summary()["clamped"] == 1 and link.sent == 2
    finally:
        rclpy.try_shutdown(context=station_ctx)
        rclpy.try_shutdown(context=robot_ctx)


def test_teleop_robot_serves_states_and_holds_commands(tmp_path):
    """teleop-robot (slave: plant and wall) as a process: JointState with our joint named
    among an extra one, header stamps of the system clock, the plant moving under a held
    command, zero torque once the commands stop; exit 130 on SIGINT after its summary."""
    import json
    import time

    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray
    summary = tmp_path / "robot.json"
    args = [sys.executable, "-m", "teleop_bringup.robot.node", "--ros-args",
            "-p", "side:=slave", "-p", "extra_joints:=base_yaw",
            "-p", f"summary_path:={summary}",
            "-p", "hardware.slave.robot:=external", "-p", f"hardware.slave.state_topic:={STATE}",
            "-p", f"hardware.slave.command_topic:={COMMAND}"]
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            env=dict(os.environ), text=True)
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        node = rclpy.create_node("robot_client", context=ctx)
        states = []
        node.create_subscription(JointState, STATE, states.append, 100)
        pub = node.create_publisher(Float64MultiArray, COMMAND, 10)
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        spin = lambda: executor.spin_once(timeout_sec=0.05)     # noqa: E731
        wait_for(lambda: states, timeout=60.0, spin=spin)
        first = states[-1]
        assert list(first.name) == ["base_yaw", "joint1"]
        assert abs(first.header.stamp.sec + first.header.stamp.nanosec * 1e-9
                   - time.time()) < 5.0
        msg = Float64MultiArray()
        msg.data = [0.05]

        def pushed():
            pub.publish(msg)
            return states[-1].position[1] > 0.01 and states[-1].effort[1] == 0.05
        wait_for(pushed, timeout=60.0, spin=spin)
        wait_for(lambda: states[-1].effort[1] == 0.0, timeout=60.0, spin=spin)  # stale
    finally:
        rclpy.try_shutdown(context=ctx)
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=30)
    assert proc.returncode == 130, out
    s = json.loads(summary.read_text())
    assert s["commands"] >= 1 and s["stale_steps"] >= 1 and math.isfinite(s["x"])


def test_joint_state_bytes_are_rclpys():
    """joint_state_wire reads what rclpy serializes and writes what rclpy reads (the
    padding bytes aside, which rclpy leaves unset); bytes that are not a JointState are
    refused."""
    import pytest
    from rclpy.serialization import deserialize_message, serialize_message
    from sensor_msgs.msg import JointState
    from teleop_channel.joint_state_wire import (JointStateDecodeError, decode_joint_state,
                                                 encode_joint_state)
    cases = [(["base_yaw", "joint1"], [0.0, 0.1], [0.0, -0.2], [0.0, 0.5], ""),
             (["a"], [1.5], [], [], "world"), ([], [], [], [], "")]
    for names, pos, vel, eff, frame in cases:
        msg = JointState()
        msg.header.stamp.sec, msg.header.stamp.nanosec = 1798070000, 123456789
        msg.header.frame_id = frame
        msg.name, msg.position, msg.velocity, msg.effort = names, pos, vel, eff
        assert decode_joint_state(serialize_message(msg)) == (
            tuple(names), tuple(pos), tuple(vel))
        back = deserialize_message(encode_joint_state(7, 8, names, pos, vel, eff), JointState)
        assert (list(back.name), list(back.position), list(back.velocity),
                list(back.effort)) == (names, pos, vel, eff)
        assert (back.header.stamp.sec, back.header.stamp.nanosec) == (7, 8)
    for bad in (b"\x00\x01\x00\x00\x01", b"\x00\x01\x00\x00" + b"\x00" * 8 + b"\xff" * 4):
        with pytest.raises(JointStateDecodeError):
            decode_joint_state(bad)
