"""teleop-launch's command line: its arguments and the default bag path (teleop_bringup.launch.cli
runs it)."""
from __future__ import annotations

from datetime import datetime
from pathlib import Path

from teleop_scenario.cli import ArgumentParser, add_scenario_arguments

from teleop_bringup.launch.params import LATE_WARN, OPERATORS, ROBOTS
from teleop_bringup.view.live import DEFAULT_ADDRESS

PROG = "teleop-launch"
MODES = ("lockstep", "realtime")


def build_parser() -> ArgumentParser:
    p = ArgumentParser(
        prog=PROG, description="Run the distributed teleoperation system (master, slave and "
        "channel nodes, MCAP recorder) as separate processes and record the run. Exit "
        "status: 0 done, 1 the run failed (diverged, a node died, a message lost or foreign, "
        "a full disk: one line says why), 2 bad input, 130 interrupted, 143 terminated.")
    add_scenario_arguments(p)
    p.add_argument("--mode", choices=MODES, default="lockstep",
                   help="lockstep: deterministic, as fast as possible, bit-exact against "
                        "teleop-sim (default); realtime: 1/dt against the wall clock")
    p.add_argument("--robots", choices=ROBOTS, default="internal",
                   help="internal: the simulated plants inside the stations (default); "
                        "external: each station drives a teleop-robot process over "
                        "JointState and effort commands, as a ros2_control robot "
                        "(--mode realtime only; docs/hardware.md)")
    p.add_argument("--bag", metavar="PATH",
                   help="bag file (default: bags/<case>_<controller>_<mode>_<time>.mcap; "
                        ".mcap is appended if missing)")
    p.add_argument("--timeout", type=float, metavar="S",
                   help="give up after S wall seconds (default: generous for the mode)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--timings", action="store_true",
                   help="print where the wall time went (start-up, stepping, finishing, "
                        "report...) and the CPU time of each process on stderr at the end")
    p.add_argument("--no-view", dest="view", action="store_false",
                   help="record the raw topics only, without the per-sample view topics "
                        "(/teleop/view/..., /clock; see docs/view.md)")
    p.add_argument("--foxglove", nargs="?", const=DEFAULT_ADDRESS, metavar="[HOST:]PORT",
                   help=f"serve the view live to Foxglove (WebSocket) at HOST:PORT while "
                        f"the run lasts (default {DEFAULT_ADDRESS}; HOST defaults to "
                        f"127.0.0.1: another interface only if named)")
    p.add_argument("--operator", choices=OPERATORS, default="scripted",
                   help="scripted: the simulated hand follows the scenario's path (default); "
                        "foxglove: a person drives its target from Foxglove's Teleop panel "
                        "through the --foxglove server (--mode realtime; docs/view.md)")
    p.add_argument("--node-param", dest="node_params", action="append", default=[],
                   metavar="NODE:NAME=VALUE",
                   help="an extra ROS parameter for one node (master, slave, channel or "
                        "recorder), e.g. master:stall_timeout=5 or recorder:flush_period=0.5 "
                        "(repeatable; checked against the node's parameters before the run)")
    p.add_argument("--late-bound", type=float, metavar="S",
                   help="real time: a step that starts more than S after its deadline is "
                        "late (default: one period, dt)")
    p.add_argument("--late-warn", type=float, default=LATE_WARN, metavar="FRACTION",
                   help=f"real time: warn when more than this fraction of the steps are late "
                        f"(default {LATE_WARN:g})")
    return p


def default_bag_path(case: str, controller: str, mode: str) -> Path:
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    return Path("bags") / f"{case}_{controller}_{mode}_{stamp}.mcap"


