"""teleop-bag metrics BAG: the run's metrics (those of teleop-sim and teleop-launch).

Read a piece of the bag at a time: constant memory whatever the run's length.
"""
from __future__ import annotations

import argparse
import json
import math

from teleop_runs.bag.reader import require_finished
from teleop_scenario.cli import Exit, add_scenario_arguments

from .common import add_bag_argument, run_diverged, scenario

NAME = "metrics"
HELP = "the run's metrics from a bag"


def run(args: argparse.Namespace) -> int:
    from teleop_runs.bag.arrays import TrajectoryStream, iter_trajectory, read_trajectory
    from teleop_runs.kinds import metrics_accumulator, compute_metrics
    sc = scenario(args)
    require_finished(args.bag)
    acc, last, stream = metrics_accumulator(sc), None, TrajectoryStream()
    for piece in iter_trajectory(args.bag, stream=stream):
        acc.add(piece.table())
        last = piece
    steps = stream.steps
    if stream.ordered:
        m = acc.result(diverged=last is not None and run_diverged(last))
    else:                        # steps out of order in the bag: sort the whole run
        traj = read_trajectory(args.bag)
        m, steps = compute_metrics(traj.table(), sc, diverged=run_diverged(traj)), len(traj)
    if args.json:
        print(json.dumps({k: (None if isinstance(v, float) and math.isnan(v) else v)
                          for k, v in m.as_dict().items()}, indent=2))
    else:
        print(f"{steps} steps; " + m.summary())
    return Exit.OK


def add_parser(sub) -> argparse.ArgumentParser:
    mt = sub.add_parser(
        NAME, help=HELP,
        description="Compute the run's metrics (free-motion tracking RMS against the "
        "delayed master over the free-motion window, peak penetration, the held-contact "
        "force, force transmission and estimation errors per phase window, peak |s| after "
        "the reaching phase; windows: teleop_runs.phases) from the bag's telemetry. The metrics "
        "depend on the scenario (delay T1, kp, wall, path): give the options the run used.")
    add_bag_argument(mt)
    add_scenario_arguments(mt, options=("config", "case", "controller", "duration", "set"),
                           of_run=True)
    mt.add_argument("--json", action="store_true", help="print the metrics as JSON")
    return mt
