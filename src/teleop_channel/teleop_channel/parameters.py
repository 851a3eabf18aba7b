"""Descriptors for every node parameter: what ``ros2 param describe`` shows.

One table of the nodes' own parameters (name -> description) and, for the scenario keys, a
description derived from the scenario schema (teleop_scenario.config.describe_key). Every
parameter is read-only: the nodes read their parameters once, at start. The
interface table of docs/interfaces.md is generated from the same descriptors
(tools/interface_doc.py).
"""
from __future__ import annotations

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node

from teleop_scenario import hardware
from teleop_scenario.config import describe_key, flat_keys, one_dof_keys

NODE_PARAMETERS = {
    "mode": "lockstep (deterministic, as fast as possible) or realtime (1/dt against the "
            "monotonic clock)",
    "in_topic": "topic of the deliveries from the channel",
    "out_topic": "topic this station publishes its samples on",
    "telemetry_topic": "topic of this node's telemetry",
    "master_in_topic": "topic of the master's samples",
    "master_out_topic": "topic of the deliveries to the master",
    "slave_in_topic": "topic of the slave's samples",
    "slave_out_topic": "topic of the deliveries to the slave",
    "recorders": "recorders each publisher waits for before the run starts",
    "record_tap": "real time: also publish a copy of each sample message, in batches of 50, "
                  "on TOPIC/record, for a recorder that records the sample topics from "
                  "there (teleop_channel.record_tap; teleop-launch's recorder does)",
    "max_batch": "lock-step batch cap in steps: 0 the lookahead D = min(D1, D2), > 0 that many, "
                 "< 0 none",
    "telemetry_batch": "real time: telemetry rows per message",
    "telemetry_every": "relay: publish its counters every this many received samples",
    "summary_path": "write a JSON summary of the run here at the end ('' none)",
    "stall_timeout": "s without progress after which a lock-step node stops (exit 3)",
    "progress_every": "print a progress line every this many steps (0 none)",
    "bag_path": "the MCAP file to write (required)",
    "topics": "topics to record (required)",
    "taps": "recorder: topics of 'topics' recorded from their publishers' record taps "
            "(TOPIC/record, batched copies; teleop-launch's real-time runs) instead of a "
            "subscription of their own",
    "types": "message type of each recorded topic (default std_msgs/msg/Float64MultiArray)",
    "chunk_size": "MCAP chunk size in bytes",
    "compression": "chunk compression: zstd, lz4 or none",
    "flush_period": "s: close a chunk at least this often, so a killed recorder loses little",
    "durability": "QoS durability of the recorder's subscriptions: volatile or transient_local",
    "side": "teleop-robot: which robot it serves: master (device and the simulated hand) or "
            "slave (the plant against the wall); its joints and topics are the scenario's "
            "hardware.<side> (docs/hardware.md)",
    "command_timeout": "teleop-robot: s after which the last command is stale (zero torque)",
    "extra_joints": "teleop-robot: more joints (comma-separated names, at rest) published "
                    "before ours in each JointState, as a larger robot's would be",
    "run_id": "identity of the run: traffic of another run is ignored and counted",
    "view": "recorder: the per-sample view topics: auto, sim (simulated time), wall (wall "
            "clock) or none (docs/view.md)",
    "expected_path": "recorder: a JSON file of the messages published per topic, written "
                     "before the stop signal: the drain ends when every count is in",
    "foxglove": "recorder: serve the view live on a Foxglove WebSocket server at [HOST:]PORT "
                "('' none)",
    "arrivals_kept": "teleop-robot: the summary lists the arrival time (s, epoch: the DDS "
                     "reception) of the first this many commands, in order (0 none; "
                     "bench/bench_external.py's latency)",
    "operator": "recorder: 'foxglove' lets the live server's clients publish the operator's "
                "input (geometry_msgs/msg/Twist on /teleop/operator/twist, docs/view.md); "
                "'' none (the server offers no client publishing)",
    "operator_input": "master: who drives the hand: scripted (the scenario's path) or "
                      "foxglove (a person in the browser, real time; docs/view.md)",
    "view_arm": "recorder: an n-joint arm run's joints and link lengths (JSON, set by "
                "teleop-launch for arm scenarios): the view's arm topics with the tip forces; "
                "'' the view from the telemetry",
}
# rclpy's own parameters (declared through DescribedNode too): no description of ours
RCLPY_PARAMETERS = ("use_sim_time", "start_type_description_service")
_KEYS: dict[str, set[str]] = {}


def _scenario_keys(which: str) -> set[str]:
    """``one_dof``: the 1-DOF scenario's keys and ``robots.model`` (no file read, well
    under 1 ms); ``all``: flat_keys(), which also loads and validates the arms' default
    scenario (numpy and the task-space path with it: 0.1 s of a node's start-up, so only
    asked for a name that is neither a 1-DOF key nor a node parameter)."""
    if which not in _KEYS:
        if which == "one_dof":
            _KEYS[which] = (set(one_dof_keys()) | {"robots.model"}
                            | set(hardware.flat_defaults()))
        else:
            _KEYS[which] = set(flat_keys())
    return _KEYS[which]


def describe(name: str) -> str:
    """The description of a node or scenario parameter ('' if it has none). A scenario
    key's description wins over a node parameter's of the same name (there is none)."""
    if name in _scenario_keys("one_dof"):
        return describe_key(name)
    if name in NODE_PARAMETERS:
        return NODE_PARAMETERS[name]
    if name in RCLPY_PARAMETERS:
        return ""
    if name in _scenario_keys("all"):
        return describe_key(name)
    return ""


class DescribedNode(Node):
    """A Node whose declare_parameter attaches the descriptor (description, read-only)."""

    def declare_parameter(self, name, value=None, descriptor=None, ignore_override=False):
        if descriptor is None:
            descriptor = ParameterDescriptor(name=name, description=describe(name),
                                             read_only=True)
        return super().declare_parameter(name, value, descriptor, ignore_override)
