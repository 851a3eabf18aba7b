"""docs/foxglove_layout.json and docs/plotjuggler_layout.xml: up to date with
teleop_bringup.view.layouts, and every curve names a field the view messages have."""
from __future__ import annotations

import json
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from teleop_bringup.view import layouts as view_layouts
from teleop_bringup.view.builder import view_rows, view_topic
from teleop_control import registry

PAPER = registry.get("smc").layouts

DOCS = Path(__file__).resolve().parents[1] / "docs"


def test_committed_layouts_are_generated_ones():
    for name, text in view_layouts.render().items():
        assert (DOCS / name).read_text(encoding="utf-8") == text, \
            f"docs/{name} is stale: python -m teleop_bringup.view.layouts"


def _decoded(topic: str):
    """One view message of ``topic`` decoded with the standard definitions."""
    from rosbags.typesys import Stores, get_typestore
    vt = view_topic(topic)
    fields = getattr(PAPER, f"{vt.side}_telemetry").fields
    rows = np.arange(2 * len(fields), dtype=float).reshape(2, len(fields)) + 0.5
    batch = view_rows(vt.side, rows, fields, np.array([1, 2], dtype=np.int64))
    raw = batch.messages(vt)[0].tobytes()
    return get_typestore(Stores.ROS2_JAZZY).deserialize_cdr(raw, vt.type_name), rows[0], fields


def _follow(msg, path: str):
    """Evaluate a Foxglove message path's field part (``.a.b[0]``) on a message."""
    value = msg
    for name, index in re.findall(r"\.(\w+)(?:\[(\d+)\])?", path):
        value = getattr(value, name)
        if index:
            value = value[int(index)]
    return value


def test_foxglove_paths_resolve_to_the_telemetry_columns():
    doc = json.loads((DOCS / view_layouts.FOXGLOVE_FILE).read_text())
    ids = set(doc["configById"])
    assert set(re.findall(r'"(Plot![a-z0-9]+)"', json.dumps(doc["layout"]))) == ids
    seen = 0
    for panel in view_layouts.PANELS:
        paths = doc["configById"][f"Plot!{panel.key}"]["paths"]
        for curve, path in zip(panel.curves, paths):
            topic, rest = path["value"][:len(curve.topic)], path["value"][len(curve.topic):]
            assert topic == curve.topic and view_topic(topic) is not None
            msg, row, fields = _decoded(topic)
            vt = view_topic(topic)
            column = vt.fields[("position", "velocity", "effort").index(curve.field)] \
                if curve.field != "torque_z" else vt.fields[0]
            assert _follow(msg, rest) == row[fields.index(column)], path["value"]
            seen += 1
    assert seen == sum(len(p.curves) for p in view_layouts.PANELS) >= 11


def test_plotjuggler_series_are_named_as_its_ros2_parser_names_them():
    root = ET.parse(DOCS / view_layouts.PLOTJUGGLER_FILE).getroot()
    names = [c.get("name") for c in root.iter("curve")]
    assert len(names) == sum(len(p.curves) for p in view_layouts.PANELS)
    for name in names:
        if name.endswith("/wrench/torque/z"):
            topic = name[:-len("/wrench/torque/z")]
            assert view_topic(topic).type_name == "geometry_msgs/msg/WrenchStamped"
        else:          # JointState: <topic>/<joint name>/<position|velocity|effort>
            topic, joint, field = name.rsplit("/", 2)
            msg, _, _ = _decoded(topic)
            assert list(msg.name) == [joint] and field in ("position", "velocity", "effort")
    area = root.find("./tabbed_widget/Tab/Container/DockSplitter")
    assert int(area.get("count")) == len(area.findall("DockArea")) == len(view_layouts.PANELS)
