"""teleop-bag plot BAG --out PNG: positions, forces and estimates, torques, sliding variables."""
from __future__ import annotations

import argparse
from pathlib import Path

from teleop_runs.bag.reader import read_trajectory, require_finished
from teleop_scenario.cli import Exit, add_scenario_arguments

from .common import PROG, add_bag_argument, scenario

NAME = "plot"
HELP = "figure of a recorded run"


def run(args: argparse.Namespace) -> int:
    from teleop_runs.kinds import plot_run
    sc = scenario(args)
    require_finished(args.bag)
    traj = read_trajectory(args.bag)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    title = args.title if args.title is not None else Path(args.bag).name
    plot_run(traj.table(), sc, str(out), title=title)
    print(f"{PROG}: wrote {out}")
    return Exit.OK


def add_parser(sub) -> argparse.ArgumentParser:
    pl = sub.add_parser(
        NAME, help=HELP,
        description="Plot the run of a bag: positions (desired, master, slave, the wall "
        "line), forces with their estimates, control torques and sliding variables against "
        "time in seconds; wall-contact intervals (f_e > 0) are shaded. The wall line is "
        "the scenario's wall.x_w (pass the run's --config/--set if they differ).")
    add_bag_argument(pl)
    pl.add_argument("--out", metavar="PNG", required=True, help="image to write")
    pl.add_argument("--title", help="figure title (default: the bag's file name)")
    add_scenario_arguments(pl, options=("config", "set"), of_run=True)
    return pl
