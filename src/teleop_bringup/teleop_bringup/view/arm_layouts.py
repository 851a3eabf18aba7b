"""Foxglove and PlotJuggler layouts of an arm run's view topics (teleop_bringup.view.arm).

The 1-DOF layouts (:mod:`view_layouts`) plot Figs. 3-6; an arm bag (config/planar2.yaml) has
per-joint JointStates, the tips and the tip forces instead. :data:`ARM_FILES` are written
for the joints of config/planar2.yaml (``python -m teleop_bringup.view.arm_layouts [--out
docs]``; test/test_arm_view_layouts.py checks they are up to date and that every curve
names a field the arm view carries):

* joint angles, master and slave, per joint; the slave's against the delayed master's;
* the contact force at the slave's tip (force.x, force.y), MuJoCo's against the observer's;
  the hand's force at the master's tip, true against estimated;
* the tips and the target over time; in Foxglove also the slave's tip path as an XY plot
  (x axis from a message path, ``xAxisVal: custom``).

Curves: Foxglove message paths (``/teleop/view/slave/joint_states.position[1]``,
``.wrench.force.x``, ``.point.x``); PlotJuggler's ROS 2 parser names
(``<topic>/<joint>/position``, ``<topic>/wrench/force/x``, ``<topic>/point/x``).
"""
from __future__ import annotations

import json
import sys
from dataclasses import dataclass

from teleop_bringup.view.arm import ArmView, arm_view_topics
from teleop_bringup.view.builder import VIEW_PREFIX
from teleop_bringup.view.layouts import plot_panel, plotjuggler_layout, write_layouts

__all__ = ["ARM_FILES", "ArmCurve", "ArmPanel", "arm_panels", "render"]

ARM_FILES = ("foxglove_layout_planar2.json", "plotjuggler_layout_planar2.xml")
_WRENCH = {"force_x": "wrench.force.x", "force_y": "wrench.force.y"}


@dataclass(frozen=True)
class ArmCurve:
    """One signal of an arm view topic: ``field`` position/velocity/effort (JointState, of
    joint ``joint`` at ``index``), force_x/force_y (WrenchStamped) or x/y (PointStamped)."""

    label: str
    topic: str
    field: str
    joint: str | None = None
    index: int = 0

    def foxglove_path(self) -> str:
        if self.field in _WRENCH:
            return f"{self.topic}.{_WRENCH[self.field]}"
        if self.field in ("x", "y"):
            return f"{self.topic}.point.{self.field}"
        return f"{self.topic}.{self.field}[{self.index}]"

    def plotjuggler_series(self) -> str:
        if self.field in _WRENCH:
            return f"{self.topic}/{_WRENCH[self.field].replace('.', '/')}"
        if self.field in ("x", "y"):
            return f"{self.topic}/point/{self.field}"
        return f"{self.topic}/{self.joint}/{self.field}"


@dataclass(frozen=True)
class ArmPanel:
    key: str
    title: str
    y_label: str
    curves: tuple[ArmCurve, ...]
    x_curve: ArmCurve | None = None     # an XY plot's x (Foxglove only)


def _t(side: str, name: str) -> str:
    return f"{VIEW_PREFIX}/{side}/{name}"


def _joints(label: str, side: str, name: str, field: str, joints) -> list[ArmCurve]:
    return [ArmCurve(f"{label} {j}", _t(side, name), field, j, i) for i, j in enumerate(joints)]


def _xy(label: str, side: str, name: str) -> list[ArmCurve]:
    return [ArmCurve(f"{label} {a}", _t(side, name), f"force_{a}") for a in "xy"]


def arm_panels(joints: tuple[str, ...]) -> tuple[ArmPanel, ...]:
    """The panels of an arm run with these joints."""
    return (
        ArmPanel("joints", "Joint angles, master and slave", "rad", tuple(
            _joints("master q", "master", "joint_states", "position", joints)
            + _joints("slave q", "slave", "joint_states", "position", joints))),
        ArmPanel("tracking", "Slave joints and the delayed master they track", "rad", tuple(
            _joints("slave q", "slave", "joint_states", "position", joints)
            + _joints("delayed master q^T", "slave", "master_delayed", "position", joints))),
        ArmPanel("contact", "Contact force at the slave's tip: MuJoCo and the observer", "N",
                 tuple(_xy("true f_e", "slave", "environment_force")
                       + _xy("estimate f̂_e", "slave", "environment_force_estimate"))),
        ArmPanel("hand", "Hand force at the master's tip: true and estimated", "N",
                 tuple(_xy("true f_h", "master", "operator_force")
                       + _xy("estimate f̂_h", "master", "operator_force_estimate"))),
        ArmPanel("tips", "Tips and target over time", "m", (
            ArmCurve("target x", _t("master", "target"), "x"),
            ArmCurve("master tip x", _t("master", "tip"), "x"),
            ArmCurve("slave tip x", _t("slave", "tip"), "x"),
            ArmCurve("master tip y", _t("master", "tip"), "y"),
            ArmCurve("slave tip y", _t("slave", "tip"), "y"))),
        ArmPanel("path", "The slave's tip path in the plane (y against x)", "y (m)",
                 (ArmCurve("slave tip", _t("slave", "tip"), "y"),),
                 x_curve=ArmCurve("x (m)", _t("slave", "tip"), "x")),
    )


def check_panels(panels: tuple[ArmPanel, ...], joints: tuple[str, ...]) -> None:
    """Every curve names an arm view topic (AssertionError if not)."""
    names = {vt.topic for vt in arm_view_topics(ArmView(joints, (1.0,) * len(joints),
                                                        (1.0,) * len(joints)))}
    for panel in panels:
        for curve in (*panel.curves, *((panel.x_curve,) if panel.x_curve else ())):
            assert curve.topic in names, curve.topic


def foxglove_layout(panels: tuple[ArmPanel, ...]) -> dict:
    """The layout as Foxglove exports it: the panels two to a row."""
    config = {}
    for panel in panels:
        cfg = plot_panel(panel.title, panel.curves, panel.y_label)
        if panel.x_curve is not None:
            cfg.update(xAxisVal="custom", xAxisLabel=panel.x_curve.label, isSynced=False,
                       xAxisPath={"value": panel.x_curve.foxglove_path(), "enabled": True})
        config[f"Plot!{panel.key}"] = cfg
    ids = [f"Plot!{p.key}" for p in panels]
    rows = [{"direction": "row", "first": ids[i], "second": ids[i + 1], "splitPercentage": 50}
            if i + 1 < len(ids) else ids[i] for i in range(0, len(ids), 2)]
    layout = rows[-1]
    for n, row in enumerate(reversed(rows[:-1]), 2):
        layout = {"direction": "column", "first": row, "second": layout,
                  "splitPercentage": 100 / n}
    return {"configById": config, "globalVariables": {}, "userNodes": {},
            "playbackConfig": {"speed": 1}, "layout": layout}


def render(joints: tuple[str, ...] | None = None) -> dict[str, str]:
    """File name -> text of both layouts (joints: config/planar2.yaml's by default)."""
    if joints is None:
        from teleop_scenario.arm import joints as scenario_joints
        from teleop_scenario.config import default_config_path, load_scenario
        joints = scenario_joints(load_scenario(default_config_path("planar2.yaml")))
    panels = arm_panels(tuple(joints))
    check_panels(panels, tuple(joints))
    timeseries = tuple(p for p in panels if p.x_curve is None)   # PlotJuggler: time series
    return {ARM_FILES[0]: json.dumps(foxglove_layout(panels), indent=2,
                                     ensure_ascii=False) + "\n",
            ARM_FILES[1]: plotjuggler_layout(timeseries).replace(
                'tab_name="Figs. 3-6"', 'tab_name="2-DOF arms"')}


def main(argv: list[str] | None = None) -> int:
    return write_layouts("python -m teleop_bringup.view.arm_layouts", "Write the Foxglove "
                         "and PlotJuggler layouts of an arm run's view topics "
                         "(config/planar2.yaml's joints).", render, argv)

if __name__ == "__main__":
    sys.exit(main())
