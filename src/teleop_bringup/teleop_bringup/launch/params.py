"""teleop-launch's inputs for the nodes: the params file, ``--node-param``, the bag path.

Everything here is checked before a node starts, so that bad input is one line and exit
status 2 rather than a node's traceback: each ``--node-param NODE:NAME=VALUE`` against the
node's parameter table (teleop_channel.node_params; the recorder's in
:data:`RECORDER_PARAMS`), the bag destination with
:func:`teleop_scenario.cli.check_output_path`.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from teleop_channel import topics
from teleop_channel.node_params import MASTER_PARAMS, RELAY_PARAMS, STATION_PARAMS, coerce
from teleop_channel.twist_wire import TWIST
from teleop_scenario.cli import BadInput, check_output_path
from teleop_scenario.config import flat_keys, yaml_load

# the same table as teleop_bringup.recorder.node.RECORDER_PARAMS (that module imports rclpy);
# chunk_size is teleop_bag.writer.DEFAULT_CHUNK_SIZE (a test pins it): not imported from there,
# for mcap's writer costs the launcher 0.05-0.1 s before it can start the nodes
DEFAULT_CHUNK_SIZE = 512 * 1024
# real time: the launcher warns when more than this fraction of the steps were late
LATE_WARN = 0.001

NODES = {   # process name -> (module, ROS node name)
    "recorder": ("teleop_bringup.recorder.node", "teleop_recorder"),
    "master": ("teleop_master.master_node", "teleop_master"),
    "slave": ("teleop_slave.slave_node", "teleop_slave"),
    "channel": ("teleop_channel.relay_node", "teleop_channel"),
}
# --robots external: a teleop-robot process per side (docs/hardware.md), started first
ROBOT_NODES = {
    "robot_master": ("teleop_bringup.robot.node", "teleop_robot_master"),
    "robot_slave": ("teleop_bringup.robot.node", "teleop_robot_slave"),
}
ROBOTS = ("internal", "external")
# the launcher's robots publish a joint besides ours, so that the stations pick by name
ROBOT_EXTRA_JOINT = "base_yaw"


def robot_topics(side: str) -> tuple[str, str]:
    """(JointState topic, effort command topic) of a side's robot under teleop-launch."""
    return (f"/teleop/robot/{side}/joint_states",
            f"/teleop/robot/{side}/effort_controller/commands")


def with_external_robots(scenario):
    """The scenario with both robots external on the launcher's topics (a side the
    scenario already makes external keeps its own hardware section)."""
    from teleop_scenario import hardware
    from teleop_scenario.config import Scenario
    given = scenario.values.get(hardware.SECTION) or {}
    section = {}
    for side in hardware.SIDES:
        if given.get(side, {}).get("robot") == "external":
            section[side] = given[side]
            continue
        state, cmd = robot_topics(side)
        joint = f"{side}_joint"
        section[side] = hardware.validate(
            {hardware.SECTION: {side: {"robot": "external", "joints": [joint],
                                       "controller_joints": [joint], "state_topic": state,
                                       "command_topic": cmd}}}, True)[side]
    return Scenario(dict(scenario.values, **{hardware.SECTION: section}))


RECORDER_PARAMS: dict[str, Any] = {
    "bag_path": "", "topics": [""], "types": [""], "summary_path": "",
    "chunk_size": DEFAULT_CHUNK_SIZE, "compression": "zstd", "flush_period": 1.0,
    "durability": "volatile", "run_id": "", "view": "auto", "foxglove": "", "view_arm": "",
    "operator": "",
    "expected_path": "", "taps": [""],
}
STATION_TOPICS = ("in_topic", "out_topic", "telemetry_topic")
PARAMS = {
    "master": {**STATION_PARAMS, **MASTER_PARAMS, **{t: "" for t in STATION_TOPICS}},
    "slave": {**STATION_PARAMS, **{t: "" for t in STATION_TOPICS}},
    "channel": RELAY_PARAMS,
    "recorder": RECORDER_PARAMS,
}
SET_BY_LAUNCHER = {"mode": "--mode", "run_id": "the launcher (one per run)",
                   "bag_path": "--bag", "summary_path": "the launcher",
                   "expected_path": "the launcher"}


def parse_node_params(items: list[str]) -> dict[str, dict]:
    """``NODE:NAME=VALUE`` items as {ROS node name: {parameter: value}}, each value checked
    against the node's parameter and converted to its type (BadInput otherwise)."""
    out: dict[str, dict] = {}
    # flat_keys loads the arms' scenario (0.13 s with numpy): only when there is an item
    scenario = set(flat_keys()) if items else set()
    for item in items:
        node, sep, rest = item.partition(":")
        name, eq, text = rest.partition("=")
        name = name.strip()
        if not sep or not eq or not name or node not in NODES:
            raise BadInput(f"--node-param {item!r}: expected NODE:NAME=VALUE with NODE one "
                           f"of {', '.join(NODES)}")
        if name in scenario:
            raise BadInput(f"--node-param {item!r}: {name} is a scenario key: use --set "
                           f"{name}={text}")
        spec = PARAMS[node]
        if name in SET_BY_LAUNCHER:
            raise BadInput(f"--node-param {item!r}: {name} is set by "
                           f"{SET_BY_LAUNCHER[name]}")
        if name not in spec:
            raise BadInput(f"--node-param {item!r}: {node} has no parameter {name!r} "
                           f"(its parameters: {', '.join(sorted(spec))})")
        try:
            value = coerce(name, yaml_load(text), spec[name])
        except yaml.YAMLError:
            raise BadInput(f"--node-param {item!r}: not a valid YAML value") from None
        except ValueError as err:
            raise BadInput(f"--node-param {node}:{err}") from None
        out.setdefault(NODES[node][1], {})[name] = value
    return out


def bag_destination(path: str | Path) -> Path:
    """The bag file the recorder will write for ``--bag path`` (``.mcap`` appended when
    missing, as the recorder and rosbag2 do), checked: BadInput if it exists or cannot be
    created (its folder is created when missing)."""
    p = Path(path).expanduser()
    if p.suffix != ".mcap":
        p = p.with_name(p.name + ".mcap")
    if p.exists() or p.is_symlink():
        raise BadInput(f"--bag {str(p)!r} exists; the recorder never overwrites a bag")
    return check_output_path("--bag", p, make_folder=True)


class _NoAliasDumper(getattr(yaml, "CSafeDumper", yaml.SafeDumper)):   # libyaml if there
    """The params file as rcl's parser (rcl_yaml_param_parser) reads it back.

    * It refuses YAML anchors/aliases: shared sections are written out in full.
    * It types a plain scalar by its own rules, not YAML 1.1's: ``224049504813e113`` (a
      run id, 16 hex digits) is a plain string to PyYAML, which writes it unquoted, and a
      double (2.24e124) to rcl, which then refused the run id (1 launch in about 1,300).
      So every string value is written quoted (rcl takes a quoted scalar as a string);
      the keys stay plain."""

    def ignore_aliases(self, data):
        return True


def _quoted_str(dumper: yaml.SafeDumper, value: str) -> yaml.ScalarNode:
    return dumper.represent_scalar("tag:yaml.org,2002:str", value, style="'")


def _plain_keys(dumper: yaml.SafeDumper, data: dict) -> yaml.MappingNode:
    pairs = [(dumper.represent_scalar("tag:yaml.org,2002:str", k) if isinstance(k, str)
              else dumper.represent_data(k), dumper.represent_data(v))
             for k, v in data.items()]
    return yaml.MappingNode("tag:yaml.org,2002:map", pairs, flow_style=False)


_NoAliasDumper.add_representer(str, _quoted_str)
_NoAliasDumper.add_representer(dict, _plain_keys)


def view_params(mode: str, view: bool = True, foxglove: str | None = None,
                operator: str = "scripted") -> dict:
    """The recorder's view parameters: simulated time in lock-step, wall clock in real
    time (teleop_bringup.view.builder), the live server's address, and whether its clients
    drive the operator (``operator``, only when ``foxglove``)."""
    out = {"view": ("sim" if mode == "lockstep" else "wall") if view else "none",
           "foxglove": foxglove or ""}
    if operator == "foxglove":
        out["operator"] = "foxglove"
    return out


OPERATORS = ("scripted", "foxglove")


def operator_line(summary: dict) -> str:
    """The run report's line on the browser's operator (the recorder's ``operator``)."""
    refused = {r: n for r, n in summary["refused"].items() if n}
    return (f"operator (browser): {summary['messages']} Twist(s) accepted on "
            f"{summary['topic']} from {summary['channels']} client channel(s), "
            f"{summary['released']} hold(s) on a client leaving; refused: "
            + (", ".join(f"{n} ({r})" for r, n in refused.items()) if refused else "none"))


def check_operator(operator: str, scenario, mode: str, robots: str,
                   foxglove: str | None) -> None:
    """``--operator foxglove`` needs real time, ``--foxglove`` and the internal master robot
    (its simulated hand is what the person drives); ValueError (one line) otherwise."""
    if operator != "foxglove":
        return
    from teleop_scenario.hardware import external_robot
    why = ("needs --mode realtime" if mode != "realtime" else
           "needs --foxglove (the live server the browser connects to)" if foxglove is None
           else "drives the internal master's simulated hand; the master here is external"
           if robots == "external" or external_robot(scenario.values, "master") else None)
    if why:
        raise ValueError(f"--operator foxglove {why}")


def check_foxglove(address: str) -> tuple[str, int]:
    """(host, port) of ``--foxglove``; ValueError (one line) if it cannot be listened on."""
    import socket

    from teleop_bringup.view.live import parse_address
    host, port = parse_address(address)
    if port == 0:
        raise ValueError(f"--foxglove {address}: give a port (not 0)")
    try:
        with socket.create_server((host, port)):
            pass
    except OSError as err:
        raise ValueError(f"--foxglove {address}: cannot listen on {host}:{port} "
                         f"({err.strerror or err})") from None
    return host, port


def _view_arm(scenario) -> dict:
    """The recorder's ``view_arm`` of an arm scenario (joints, link lengths), else none."""
    from teleop_scenario.kinds import ARM, kind
    if kind(scenario) != ARM:     # the 1-DOF launcher's start imports no numpy (arm_view's)
        return {}
    from teleop_bringup.view.arm import ArmView
    arm = ArmView.of_scenario(scenario)
    return {"view_arm": arm.to_json()} if arm is not None else {}


def write_params(path: Path, scenario, mode: str, bag: Path, run_dir: Path,
                 extra: dict[str, dict] | None = None, run_id: str = "",
                 view: dict | None = None) -> None:
    """The params file of every node: the resolved scenario, the mode, the run id, where
    each writes its summary, the recorder's view, and the checked ``--node-param`` values."""
    from teleop_scenario.hardware import external_robot
    values = {k: v for k, v in scenario.values.items() if k != "cases"}
    # real time: the recorder takes the 1 kHz sample topics from the publishers' record
    # taps (teleop_channel.record_tap), so each of them has one reader, its peer
    tapped = mode == "realtime"
    common = dict(values, mode=mode, recorders=1, run_id=run_id, record_tap=tapped)
    params = {
        "teleop_master": {"ros__parameters": dict(
            common, summary_path=str(run_dir / "master.json"),
            progress_every=max(1, scenario.steps // 200))},
        "teleop_slave": {"ros__parameters": dict(common, summary_path=str(run_dir / "slave.json"))},
        "teleop_channel": {"ros__parameters": dict(common,
                                                   summary_path=str(run_dir / "channel.json"))},
        "teleop_recorder": {"ros__parameters": {
            "bag_path": str(bag), "topics": list(topics.ALL_TOPICS),
            "durability": "transient_local", "run_id": run_id,
            "summary_path": str(run_dir / "recorder.json"),
            "expected_path": str(run_dir / "expected.json"), **(view or view_params(mode)),
            **({"taps": list(topics.SAMPLE_TOPICS)} if tapped else {}),
            **_view_arm(scenario)}},
    }
    robots = {side: external_robot(scenario.values, side) for side in ("master", "slave")}
    if any(robots.values()):
        # the robots' states and the stations' commands: from their record taps in real
        # time too (the robots publish the states' taps, the stations the commands')
        rec = params["teleop_recorder"]["ros__parameters"]
        extra_topics = [t for r in robots.values() if r for t in (r.state_topic,
                                                                    r.command_topic)]
        rec["types"] = [""] * len(rec["topics"]) + [
            "sensor_msgs/msg/JointState" if i % 2 == 0 else ""
            for i in range(len(extra_topics))]
        rec["topics"] = rec["topics"] + extra_topics
        if tapped:
            rec["taps"] = rec["taps"] + extra_topics
    if (view or {}).get("operator"):
        # the browser's operator: the master takes the Twists, the recorder records them
        rec = params["teleop_recorder"]["ros__parameters"]
        rec["types"] = rec.get("types", [""] * len(rec["topics"])) + [TWIST]
        rec["topics"] = rec["topics"] + [topics.OPERATOR_TOPIC]
        params["teleop_master"]["ros__parameters"]["operator_input"] = "foxglove"
    for side, r in robots.items():
        if r is not None:
            params[ROBOT_NODES[f"robot_{side}"][1]] = {"ros__parameters": dict(
                values, side=side, extra_joints=ROBOT_EXTRA_JOINT, run_id=run_id,
                record_tap=tapped, summary_path=str(run_dir / f"robot_{side}.json"))}
    for node, values in (extra or {}).items():
        params[node]["ros__parameters"].update(values)
    path.write_text(yaml.dump(params, Dumper=_NoAliasDumper, sort_keys=False))
