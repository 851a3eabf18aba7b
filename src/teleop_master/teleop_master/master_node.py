"""teleop-master: the master robot (plant, operator, observer, controller) as a ROS 2 node.

``operator_input`` (MASTER_PARAMS): ``scripted`` (default) the hand follows the scenario's
path; ``foxglove`` (real time, internal robot) it follows a target a person drives from the
browser (teleop_master.operator_input, docs/view.md): the 1-DOF hand's x_d, or an arm's
task-space p_d.
"""
from __future__ import annotations

import sys

from teleop_channel.node_params import MASTER_PARAMS, MASTER_TOPICS, STATION_PARAMS, declare
from teleop_channel.run_loop import run_node
from teleop_channel.station_node import StationNode
from teleop_scenario.cli import command
from teleop_scenario.config import ConfigError

from .arm_station import make_master_station
from .hand_target import browser_target
from .operator_input import SOURCES, OperatorInput

DEFAULT_TOPICS = MASTER_TOPICS


class MasterNode(StationNode):
    def __init__(self, **kwargs):
        self.operator_input = None
        super().__init__("teleop_master",
                         make_station=self._make_station,
                         default_topics=DEFAULT_TOPICS,
                         side="master", **kwargs)

    def _make_station(self, scenario):
        """The scenario's station; with ``operator_input = foxglove`` its hand driven by
        the browser's operator."""
        station = make_master_station(scenario)
        source = declare(self, MASTER_PARAMS, "operator_input")
        if source not in SOURCES:
            raise ConfigError(f"operator_input = {source!r}: must be one of "
                              f"{', '.join(SOURCES)}")
        if source == "foxglove":
            if self.mode != "realtime" or getattr(station, "external", False):
                raise ConfigError("operator_input = foxglove: real time and the internal "
                                  "master robot only")
            target, axes = browser_target(station, scenario.dt)
            self.operator_input = OperatorInput(self, axes)
            station.drive_by(target, self.operator_input.take)
        return station

    def summary(self) -> dict:
        out = super().summary()
        if self.operator_input is not None:
            target = self.core.station.target
            out["operator"] = {**self.operator_input.summary(), "commands": target.commands,
                               "refused": target.refused, "clipped_steps": target.clipped,
                               "state": target.state.value, "target": list(target.position)}
        return out


@command("teleop-master")
def main(args: list[str] | None = None) -> int:
    return run_node(MasterNode, args, usage=(
        "teleop-master",
        "The master robot (plant, operator, observer, controller) as a ROS 2 node.",
        {**STATION_PARAMS, **MASTER_PARAMS, **MASTER_TOPICS}))


if __name__ == "__main__":
    sys.exit(main())
