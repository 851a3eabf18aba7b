"""The committed arm layouts (docs/foxglove_layout_planar2.json, plotjuggler_layout_planar2.xml)
are the generated ones, and every curve reads a field of a decoded arm view message that
carries the telemetry column it names."""

from __future__ import annotations

import json
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from teleop_bringup.view import arm_layouts as arm_view_layouts
from teleop_bringup.view.arm import ArmView, arm_view_topics
from teleop_bringup.view.builder import view_rows
from teleop_scenario.arm import layouts_for
from teleop_scenario.config import load_scenario

DOCS = Path(__file__).resolve().parents[1] / "docs"
SC = load_scenario(str(DOCS.parent / "config" / "planar2.yaml"))
TOPICS = arm_view_topics(ArmView.of_scenario(SC))
LAYOUTS = layouts_for(SC)


def test_committed_arm_layouts_are_generated_ones():
    for name, text in arm_view_layouts.render().items():
        assert (DOCS / name).read_text(encoding="utf-8") == text, \
            f"docs/{name} is stale: python -m teleop_bringup.view.arm_layouts"


def _decoded(topic: str):
    """One message of ``topic`` from rows whose values are their (row, column) index."""
    from rosbags.typesys import Stores, get_typestore
    vt = next(v for v in TOPICS if v.topic == topic)
    fields = getattr(LAYOUTS, f"{vt.side}_telemetry").fields
    rows = np.arange(2 * len(fields), dtype=float).reshape(2, len(fields)) * 0.01 + 0.5
    batch = view_rows(vt.side, rows, fields, np.array([1, 2], dtype=np.int64), TOPICS)
    raw = batch.messages(vt)[0].tobytes()
    return get_typestore(Stores.ROS2_JAZZY).deserialize_cdr(raw, vt.type_name), \
        dict(zip(fields, rows[0]))


def _follow(msg, path: str):
    value = msg
    for name, index in re.findall(r"\.(\w+)(?:\[(\d+)\])?", path):
        value = getattr(value, name)
        if index:
            value = value[int(index)]
    return value


def test_foxglove_paths_read_the_columns_they_name():
    doc = json.loads((DOCS / arm_view_layouts.ARM_FILES[0]).read_text())
    assert set(re.findall(r'"(Plot![a-z]+)"', json.dumps(doc["layout"]))) == set(doc["configById"])
    panels = arm_view_layouts.arm_panels(("shoulder", "elbow"))
    seen = 0
    for panel in panels:
        cfg = doc["configById"][f"Plot!{panel.key}"]
        curves = list(panel.curves) + ([panel.x_curve] if panel.x_curve else [])
        paths = [p["value"] for p in cfg["paths"]] + (
            [cfg["xAxisPath"]["value"]] if panel.x_curve else [])
        for curve, path in zip(curves, paths):
            msg, row = _decoded(curve.topic)
            value = _follow(msg, path[len(curve.topic):])
            if curve.field in ("position", "velocity", "effort"):
                assert list(msg.name) == ["shoulder", "elbow"]
                vt = next(v for v in TOPICS if v.topic == curve.topic)
                column = vt.fields[("position", "velocity", "effort").index(curve.field)]
                assert value == row[f"{column}__{curve.joint}"], path
            elif curve.field in ("x", "y"):
                assert value in row.values(), path             # a tip or target column
            else:
                assert np.isfinite(value), path                # J^-T tau of the rows
            seen += 1
    assert seen == sum(len(p.curves) + (p.x_curve is not None) for p in panels) >= 20


def test_plotjuggler_series_are_named_as_its_ros2_parser_names_them():
    root = ET.parse(DOCS / arm_view_layouts.ARM_FILES[1]).getroot()
    names = [c.get("name") for c in root.iter("curve")]
    assert names and len(names) == len(set(names)) + 2     # slave joints in two panels
    types = {vt.topic: vt.type_name for vt in TOPICS}
    for name in names:
        if "/wrench/force/" in name:
            assert types[name.split("/wrench/")[0]] == "geometry_msgs/msg/WrenchStamped"
        elif "/point/" in name:
            assert types[name.split("/point/")[0]] == "geometry_msgs/msg/PointStamped"
        else:
            topic, joint, field = name.rsplit("/", 2)
            msg, _ = _decoded(topic)
            assert joint in list(msg.name) and field in ("position", "velocity", "effort")
