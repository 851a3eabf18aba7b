"""The README's table of topics, layouts, QoS and node parameters, generated from the code.

``python -m teleop_bringup.interface_doc --update README.md`` rewrites the block between the
``interface-table`` markers; a test checks that the README is current.
"""
from __future__ import annotations

import argparse
import re
import sys
import tempfile
from pathlib import Path

from teleop_channel import record_tap, topics
from teleop_control import registry
from teleop_plants import layouts

BEGIN, END = "<!-- interface-table:begin -->", "<!-- interface-table:end -->"

# the layouts of the paper's controllers (each controller adds its own telemetry fields)
_DEFAULT = registry.get("smc").layouts
TOPICS = [  # topic, publisher, subscribers, layout
    (topics.MASTER_TO_CHANNEL, "teleop_master", "teleop_channel", layouts.MASTER_SAMPLE),
    (topics.CHANNEL_TO_SLAVE, "teleop_channel", "teleop_slave", layouts.MASTER_DELIVERY),
    (topics.SLAVE_TO_CHANNEL, "teleop_slave", "teleop_channel", layouts.SLAVE_SAMPLE),
    (topics.CHANNEL_TO_MASTER, "teleop_channel", "teleop_master", layouts.SLAVE_DELIVERY),
    (topics.MASTER_TELEMETRY, "teleop_master", "—", _DEFAULT.master_telemetry),
    (topics.SLAVE_TELEMETRY, "teleop_slave", "—", _DEFAULT.slave_telemetry),
    (topics.CHANNEL_TELEMETRY, "teleop_channel", "—", layouts.CHANNEL_TELEMETRY),
]


def node_parameters() -> dict[str, dict[str, object]]:
    """Each node's declared parameters that are not scenario keys, with their defaults."""
    import rclpy
    from rclpy.parameter import Parameter
    from teleop_channel.relay_node import RelayNode
    from teleop_master.master_node import MasterNode
    from teleop_scenario.config import flat_keys
    from teleop_slave.slave_node import SlaveNode

    from .recorder_node import RecorderNode

    scenario = set(flat_keys())
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    out: dict[str, dict[str, object]] = {}
    try:
        with tempfile.TemporaryDirectory() as tmp:
            makers = [MasterNode, SlaveNode, RelayNode,
                      lambda **kw: RecorderNode(parameter_overrides=[
                          Parameter("bag_path", value=str(Path(tmp) / "x.mcap")),
                          Parameter("topics", value=["/x"])], **kw)]
            for make in makers:
                node = make(context=ctx)
                try:
                    params = {}
                    for name in sorted(node._parameters):
                        if name in scenario or name in ("use_sim_time",
                                                        "start_type_description_service"):
                            continue
                        param = node._parameters[name]
                        params[name] = ("(unset)" if param.type_ == Parameter.Type.NOT_SET
                                        else param.value)
                    out[node.get_name()] = params
                finally:
                    node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
    for name in ("teleop_recorder",):   # these two were set for the probe only
        out[name]["bag_path"] = "(required)"
        out[name]["topics"] = "(required)"
    return out


def table() -> str:
    lines = ["| topic | publisher | subscriber | layout (`dim[0].label`) | fields (`dim[1].label`) |",
             "|---|---|---|---|---|"]
    for topic, pub, sub, lay in TOPICS:
        recorder = ("teleop_recorder (lock-step; in real time from the record tap)"
                    if topic in topics.SAMPLE_TOPICS else "teleop_recorder")
        lines.append(f"| `{topic}` | {pub} | {sub}, {recorder} | `{lay.name}` | "
                     f"`{','.join(lay.fields)}` |")
    for topic, pub, _sub, _lay in TOPICS:
        if topic in topics.SAMPLE_TOPICS:
            lines.append(f"| `{record_tap.record_topic(topic)}` (`{record_tap.TYPE}`) | {pub} "
                         f"(real time) | teleop_recorder | `{record_tap.LABEL}` | copies of "
                         f"`{topic}`'s messages, {record_tap.FLUSH_EVERY} a batch "
                         f"(teleop_channel.record_tap) |")
    lines += ["", "Node parameters besides the scenario (every key of `config/paper.yaml` is "
              "also a parameter of each plant and channel node, as a dotted name such as "
              "`master.plant.m`; the launcher passes the resolved scenario in a params file):",
              "", "| node | parameter | default | description (read-only) |", "|---|---|---|---|"]
    from teleop_channel.parameters import describe
    for node, params in node_parameters().items():
        for name, value in params.items():
            shown = (f"`{value!r}`" if not isinstance(value, str) or not value.startswith("(")
                     else value)
            lines.append(f"| {node} | `{name}` | {shown} | {describe(name)} |")
    return "\n".join(lines)


def update(path: Path) -> bool:
    text = path.read_text()
    new = re.sub(re.escape(BEGIN) + ".*?" + re.escape(END),
                 lambda _: f"{BEGIN}\n{table()}\n{END}", text, flags=re.S)
    if new != text:
        path.write_text(new)
    return new != text


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--update", metavar="README", help="rewrite the table in this file")
    args = p.parse_args(argv)
    if args.update:
        print("updated" if update(Path(args.update)) else "already current")
    else:
        print(table())
    return 0


if __name__ == "__main__":
    sys.exit(main())
