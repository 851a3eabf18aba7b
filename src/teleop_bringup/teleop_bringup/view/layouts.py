"""The paper's Figs. 3-6 as Foxglove and PlotJuggler layouts on the view topics.

One list of panels (:data:`PANELS`: title, axis label, curves) is written out in both
formats; the committed files ``docs/foxglove_layout.json`` and
``docs/plotjuggler_layout.xml`` are its output (test/test_view_layouts.py checks they are
up to date): ``python -m teleop_bringup.view.layouts [--out docs]``.

* Foxglove: the JSON that the app's "Export layout" writes and "Import from file..." reads
  (``configById`` of Plot panels, a mosaic ``layout``); each curve is a message path such
  as ``/teleop/view/master/joint_states.position[0]`` plotted against the log time, which
  Foxglove shows in seconds from the bag's start: t itself in a lock-step bag.
* PlotJuggler (3.x): tabs of dock areas with curves named as its ROS 2 parser names the
  fields: ``<topic>/<joint name>/position`` for a JointState, ``<topic>/wrench/torque/z``
  for a WrenchStamped; "relative time offset" on, so the x axis starts at the bag's start.
"""
from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import quoteattr

from teleop_bag.cdr import JOINT_STATE, WRENCH_STAMPED
from teleop_bringup.view.builder import VIEW_PREFIX, view_topic

__all__ = ["PANELS", "Curve", "Panel", "foxglove_layout", "plotjuggler_layout"]

FOXGLOVE_FILE, PLOTJUGGLER_FILE = "foxglove_layout.json", "plotjuggler_layout.xml"
COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd")


@dataclass(frozen=True)
class Curve:
    """One signal: a view topic and its field (``position``, ``velocity``, ``effort`` of a
    JointState, ``torque_z`` of a WrenchStamped)."""

    label: str
    topic: str
    field: str

    def foxglove_path(self) -> str:
        if self.field == "torque_z":
            return f"{self.topic}.wrench.torque.z"
        return f"{self.topic}.{self.field}[0]"

    def plotjuggler_series(self) -> str:
        if self.field == "torque_z":
            return f"{self.topic}/wrench/torque/z"
        return f"{self.topic}/{view_topic(self.topic).frame}/{self.field}"


@dataclass(frozen=True)
class Panel:
    key: str
    title: str
    y_label: str
    curves: tuple[Curve, ...]


def _c(label: str, side: str, name: str, field: str) -> Curve:
    return Curve(label, f"{VIEW_PREFIX}/{side}/{name}", field)


PANELS: tuple[Panel, ...] = (
    Panel("fig3", "Fig. 3: master and slave position (wall at x_w = 1.5 rad)", "rad", (
        _c("desired x_d", "master", "desired", "position"),
        _c("master x_m", "master", "joint_states", "position"),
        _c("slave x_s", "slave", "joint_states", "position"))),
    Panel("fig45", "Figs. 4-5: slave position and the delayed master it tracks "
          "(one Table 2 case per bag)", "rad", (
        _c("slave x_s", "slave", "joint_states", "position"),
        _c("delayed master x_m^T", "slave", "master_delayed", "position"),
        _c("desired x_d", "master", "desired", "position"))),
    Panel("fig6h", "Fig. 6: operator force and its estimate", "N·m", (
        _c("true f_h", "master", "operator_force", "torque_z"),
        _c("estimate f̂_h", "master", "operator_force_estimate", "torque_z"))),
    Panel("fig6e", "Fig. 6: environment force and its estimate", "N·m", (
        _c("true f_e", "slave", "environment_force", "torque_z"),
        _c("estimate f̂_e", "slave", "environment_force_estimate", "torque_z"))),
    Panel("torques", "Control torques", "N·m", (
        _c("tau_m", "master", "joint_states", "effort"),
        _c("tau_s", "slave", "joint_states", "effort"))),
)


def check_panels(panels=PANELS) -> None:
    """Every curve names a view topic and a field its type has (AssertionError if not)."""
    for panel in panels:
        for curve in panel.curves:
            vt = view_topic(curve.topic)
            assert vt is not None, curve.topic
            fields = {JOINT_STATE: ("position", "velocity", "effort"),
                      WRENCH_STAMPED: ("torque_z",)}[vt.type_name]
            assert curve.field in fields, (curve.topic, curve.field)


def plot_panel(title: str, curves, y_label: str) -> dict:
    """One Foxglove Plot panel's config: the curves against the receive time (the stamps)."""
    return {
        "foxglovePanelTitle": title,
        "paths": [{"value": c.foxglove_path(), "enabled": True, "label": c.label,
                   "color": COLORS[i % len(COLORS)], "timestampMethod": "receiveTime"}
                  for i, c in enumerate(curves)],
        "showLegend": True, "legendDisplay": "floating", "showPlotValuesInLegend": False,
        "showXAxisLabels": True, "showYAxisLabels": True, "isSynced": True,
        "xAxisVal": "timestamp", "xAxisLabel": "time (s)", "yAxisLabel": y_label,
        "sidebarDimension": 240,
    }


def foxglove_layout(panels=PANELS) -> dict:
    """The layout as Foxglove exports it: Fig. 3 | Fig. 6 (f_h) over Figs. 4-5 | Fig. 6
    (f_e), the torques below."""
    config = {}
    for panel in panels:
        config[f"Plot!{panel.key}"] = plot_panel(panel.title, panel.curves, panel.y_label)
    ids = [f"Plot!{p.key}" for p in panels]

    def row(a, b):
        return {"direction": "row", "first": a, "second": b, "splitPercentage": 50}
    grid = {"direction": "column", "first": row(ids[0], ids[2]),
            "second": row(ids[1], ids[3]), "splitPercentage": 50}
    layout = grid
    if len(ids) > 4:
        layout = {"direction": "column", "first": grid, "second": ids[4],
                  "splitPercentage": 75}
    return {"configById": config, "globalVariables": {}, "userNodes": {},
            "playbackConfig": {"speed": 1}, "layout": layout}


def plotjuggler_layout(panels=PANELS) -> str:
    """The layout as PlotJuggler 3.x saves it: one tab, the panels stacked."""
    areas = []
    for panel in panels:
        curves = "".join(f'\n       <curve name={quoteattr(c.plotjuggler_series())} '
                         f'color="{COLORS[i % len(COLORS)]}"/>'
                         for i, c in enumerate(panel.curves))
        areas.append(f'     <DockArea name={quoteattr(panel.title)}>\n'
                     f'      <plot mode="TimeSeries" style="Lines" flip_x="false" '
                     f'flip_y="false">\n'
                     f'       <range left="0" right="1" bottom="0" top="1"/>\n'
                     f'       <limitY/>{curves}\n'
                     f'      </plot>\n'
                     f'     </DockArea>')
    sizes = ";".join([f"{1 / len(panels):.6f}"] * len(panels))
    return ("<?xml version='1.0' encoding='UTF-8'?>\n"
            "<root>\n"
            ' <tabbed_widget name="Main Window" parent="main_window">\n'
            '  <Tab tab_name="Figs. 3-6" containers="1">\n'
            "   <Container>\n"
            f'    <DockSplitter orientation="-" sizes="{sizes}" count="{len(panels)}">\n'
            + "\n".join(areas) + "\n"
            "    </DockSplitter>\n"
            "   </Container>\n"
            "  </Tab>\n"
            '  <currentTabIndex index="0"/>\n'
            " </tabbed_widget>\n"
            ' <use_relative_time_offset enabled="1"/>\n'
            " <Plugins/>\n"
            " <customMathEquations/>\n"
            " <snippets/>\n"
            "</root>\n")


def render() -> dict[str, str]:
    """File name -> text of both layouts."""
    check_panels()
    return {FOXGLOVE_FILE: json.dumps(foxglove_layout(), indent=2, ensure_ascii=False) + "\n",
            PLOTJUGGLER_FILE: plotjuggler_layout()}


def write_layouts(prog: str, description: str, render_files, argv: list[str] | None) -> int:
    """The layout writer's command line: ``render_files()`` -> {file name: text} into --out."""
    p = argparse.ArgumentParser(prog=prog, description=description)
    p.add_argument("--out", default="docs", help="directory (default: docs)")
    args = p.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for name, text in render_files().items():
        (out / name).write_text(text, encoding="utf-8")
        print(f"wrote {out / name}")
    return 0


def main(argv: list[str] | None = None) -> int:
    return write_layouts("python -m teleop_bringup.view.layouts", "Write the Foxglove and "
                         "PlotJuggler layouts of the view topics (Figs. 3-6).", render, argv)

if __name__ == "__main__":
    sys.exit(main())
