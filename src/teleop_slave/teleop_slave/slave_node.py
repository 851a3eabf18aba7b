"""teleop-slave: the slave robot (plant, wall, observer, controller) as a ROS 2 node."""
from __future__ import annotations

import sys

from teleop_channel.node_params import SLAVE_TOPICS, STATION_PARAMS
from teleop_channel.run_loop import run_node
from teleop_channel.station_node import StationNode
from teleop_scenario.cli import command

from .arm_station import make_slave_station

DEFAULT_TOPICS = SLAVE_TOPICS


class SlaveNode(StationNode):
    def __init__(self, **kwargs):
        super().__init__("teleop_slave",
                         make_station=make_slave_station,
                         default_topics=DEFAULT_TOPICS,
                         side="slave", **kwargs)


@command("teleop-slave")
def main(args: list[str] | None = None) -> int:
    return run_node(SlaveNode, args, usage=(
        "teleop-slave",
        "The slave robot (plant, wall, observer, controller) as a ROS 2 node.",
        {**STATION_PARAMS, **SLAVE_TOPICS}))


if __name__ == "__main__":
    sys.exit(main())
