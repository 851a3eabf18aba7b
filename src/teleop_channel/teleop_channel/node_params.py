"""The nodes' own parameters (besides the scenario keys): name -> default, one place (no ROS).

The station and relay nodes declare their parameters from these tables, the recorder from
``teleop_bringup.recorder.node.RECORDER_PARAMS`` (the same form), and teleop-launch checks
``--node-param NODE:NAME=VALUE`` against them before it starts anything (:func:`coerce`):
an unknown name or a value of the wrong type is a one-line error, exit 2, instead of an
rclpy traceback in the node. The type of a parameter is the type of its default (rclpy's
rule): ``float`` also takes an integer (converted), ``str`` takes any scalar, a
``list[str]`` default (written ``[""]`` here, rclpy declares a string array) a list of
strings.

``run_id``: the run a node belongs to (teleop-launch draws a random one per run). Every
message a node publishes carries it in its layout (:mod:`codec`) and every node drops and
counts what carries another (docs: README, "Run isolation"). Empty: no run id, as for
nodes started by hand or in-process.
"""
from __future__ import annotations

from typing import Any
from collections.abc import Mapping

from . import topics

COMMON_PARAMS: dict[str, Any] = {
    "mode": "lockstep",          # lockstep | realtime
    "recorders": 0,              # recorders every publisher waits for before the start
    "summary_path": "",          # where finish() writes the node's JSON summary
    "run_id": "",                # the run's id (hex); '' = none
    "record_tap": False,         # real time: sample copies in batches on TOPIC/record
}

STATION_PARAMS: dict[str, Any] = {
    **COMMON_PARAMS,
    "max_batch": 0,              # lock-step batch cap: 0 = the lookahead D, < 0 = none
    "telemetry_batch": 50,       # real time: telemetry rows per message
    "stall_timeout": 30.0,       # s without progress before the node stops (exit 3)
    "progress_every": 0,         # steps between PROGRESS lines (0: none)
}

# the master station's own: who drives the hand (scripted: the scenario's path; foxglove:
# a person in the browser, real time only, teleop_master.operator_input)
MASTER_PARAMS: dict[str, Any] = {"operator_input": "scripted"}

MASTER_TOPICS = {"out_topic": topics.MASTER_TO_CHANNEL, "in_topic": topics.CHANNEL_TO_MASTER,
                 "telemetry_topic": topics.MASTER_TELEMETRY}
SLAVE_TOPICS = {"out_topic": topics.SLAVE_TO_CHANNEL, "in_topic": topics.CHANNEL_TO_SLAVE,
                "telemetry_topic": topics.SLAVE_TELEMETRY}

RELAY_PARAMS: dict[str, Any] = {
    **COMMON_PARAMS,
    "master_in_topic": topics.MASTER_TO_CHANNEL,
    "slave_out_topic": topics.CHANNEL_TO_SLAVE,
    "slave_in_topic": topics.SLAVE_TO_CHANNEL,
    "master_out_topic": topics.CHANNEL_TO_MASTER,
    "telemetry_every": 1000,     # received samples between channel telemetry rows
    "telemetry_topic": topics.CHANNEL_TELEMETRY,
}

ROBOT_PARAMS: dict[str, Any] = {
    "side": "slave",             # master | slave: which hardware.<side> it serves
    "command_timeout": 0.05,     # s: a command older than this is dropped (zero torque)
    "extra_joints": "",          # comma-separated joints published besides ours
    "summary_path": "",
    "run_id": "",                # the run whose record tap this is (teleop-launch sets it)
    "record_tap": False,         # also publish the states in batches on <state_topic>/record
    "arrivals_kept": 0,          # the summary keeps the first this many command arrivals
}


def declare(node: Any, spec: Mapping[str, Any], name: str) -> Any:
    """``node.declare_parameter(name, spec[name]).value``."""
    return node.declare_parameter(name, spec[name]).value


def type_name(default: Any) -> str:
    if isinstance(default, bool):
        return "a boolean"
    if isinstance(default, int):
        return "an integer"
    if isinstance(default, float):
        return "a number"
    if isinstance(default, list):
        return "a list of strings"
    return "a string"


def coerce(name: str, value: Any, default: Any) -> Any:
    """``value`` as the type of ``default`` (rclpy's rule, integers allowed for floats);
    ValueError naming what was expected."""
    want = type_name(default)
    if isinstance(default, bool):
        ok = isinstance(value, bool)
    elif isinstance(default, int):
        ok = isinstance(value, int) and not isinstance(value, bool)
    elif isinstance(default, float):
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        value = float(value) if ok else value
    elif isinstance(default, list):
        ok = isinstance(value, list) and all(isinstance(v, str) for v in value)
    else:
        ok = isinstance(value, (str, int, float)) and not isinstance(value, bool)
        value = str(value) if ok else value
    if not ok:
        raise ValueError(f"{name} = {value!r}: expected {want} (default {default!r})")
    return value
