"""teleop-master: the master robot (plant, operator, observer, controller) as a ROS 2 node."""
from __future__ import annotations

import sys

from teleop_channel.node_params import MASTER_TOPICS, STATION_PARAMS
from teleop_channel.run_loop import run_node
from teleop_channel.station_node import StationNode
from teleop_scenario.cli import command

from .arm_station import make_master_station

DEFAULT_TOPICS = MASTER_TOPICS


class MasterNode(StationNode):
    def __init__(self, **kwargs):
        super().__init__("teleop_master",
                         make_station=make_master_station,
                         default_topics=DEFAULT_TOPICS,
                         side="master", **kwargs)


@command("teleop-master")
def main(args: list[str] | None = None) -> int:
    return run_node(MasterNode, args, usage=(
        "teleop-master",
        "The master robot (plant, operator, observer, controller) as a ROS 2 node.",
        {**STATION_PARAMS, **MASTER_TOPICS}))


if __name__ == "__main__":
    sys.exit(main())
