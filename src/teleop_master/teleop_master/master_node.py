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
from .operator_input import ARM_AXES, AXES, SOURCES, OperatorInput
from .station import MasterStation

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


# an arm's task-space target: rate and range (m/s, m); the range keeps the target within
# the planar arm's reach (0.55 m for config/planar2.yaml's links) and lets it go behind the
# wall (x_w = 0.42 m) as the scripted path does
ARM_LIMITS = dict(rate_limit=0.1, low=(0.1, 0.0), high=(0.46, 0.3))


def browser_target(station, dt: float):
    """(OperatorTarget, the Twist's field per axis) of ``station``'s hand: the 1-DOF
    joint from x_m's start (rad), or an arm's task-space target from its path's start (m)."""
    from teleop_plants.operator_target import OperatorTarget, TargetLimits
    if isinstance(station, MasterStation):
        return OperatorTarget((station.state.x,), dt), AXES
    x0, y0, _, _ = station.path.target(0.0)
    return OperatorTarget((x0, y0), dt, TargetLimits(**ARM_LIMITS)), ARM_AXES


@command("teleop-master")
def main(args: list[str] | None = None) -> int:
    return run_node(MasterNode, args, usage=(
        "teleop-master",
        "The master robot (plant, operator, observer, controller) as a ROS 2 node.",
        {**STATION_PARAMS, **MASTER_PARAMS, **MASTER_TOPICS}))


if __name__ == "__main__":
    sys.exit(main())
