"""teleop-sim: run a scenario in one process with the reference simulator.

The run streams: each chunk of steps goes to the CSV (opened, like the figure's folder,
before the first step, so a bad path is refused at once), the metrics accumulator and, for
``--plot``, a copy thinned to at most :data:`PLOT_POINTS` rows; nothing else of the run is
kept, so memory does not grow with its length.
"""
from __future__ import annotations

import math
import sys

import numpy as np

from teleop_scenario.cli import (ArgumentParser, Exit, add_scenario_arguments,
                                 check_output_path, command, scenario_from_args)

from teleop_scenario.arm import scenario_joints

from teleop_runs.kinds import metrics_accumulator
from teleop_runs.sim import run_reference
from teleop_runs.trajectory import CsvWriter, Trajectory

PROG = "teleop-sim"
PLOT_POINTS = 200_000     # rows the figure keeps at most (every n-th step beyond)


def build_parser() -> ArgumentParser:
    p = ArgumentParser(
        prog=PROG, description="Run the bilateral teleoperation scenario in one process "
        "(the reference simulator the distributed system must reproduce) and print metrics. "
        "Exit status: 0 done, 1 the run diverged, 2 bad input (one line on stderr), "
        "130 interrupted, 143 terminated.")
    add_scenario_arguments(p)
    p.add_argument("--csv", metavar="OUT", help="write one row per sample to this CSV")
    p.add_argument("--plot", metavar="OUT.png", help="write a figure of the run")
    return p


class PlotKeeper:
    """Every ``stride``-th step of the run (the columns of the combined table)."""

    def __init__(self, steps: int):
        self.stride = max(1, math.ceil(steps / PLOT_POINTS))
        self.parts: list[dict[str, np.ndarray]] = []
        self.seen = 0

    def __call__(self, chunk: Trajectory) -> None:
        first = (-self.seen) % self.stride
        self.parts.append({k: v[first::self.stride].copy() for k, v in chunk.table().items()})
        self.seen += len(chunk)

    def table(self) -> dict[str, np.ndarray]:
        return {k: np.concatenate([p[k] for p in self.parts]) for k in self.parts[0]}


@command(PROG)
def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    scenario = scenario_from_args(args)
    for option, path in (("--csv", args.csv), ("--plot", args.plot)):
        if path:
            check_output_path(option, path)
    print(f"{PROG}: case {scenario.case}, controller {scenario.controller}, "
          f"{scenario.duration:g} s at dt = {scenario.dt * 1e3:g} ms, "
          f"T1 = {scenario.d1} samples, T2 = {scenario.d2} samples")
    metrics = metrics_accumulator(scenario)
    sinks = [lambda chunk: metrics.add(chunk.table())]
    plot = PlotKeeper(scenario.steps) if args.plot else None
    if plot is not None:
        sinks.append(plot)
    writer = (CsvWriter(args.csv, scenario.controller, scenario_joints(scenario))
              if args.csv else None)
    try:
        if writer is not None:
            sinks.append(writer.write)
        result = run_reference(scenario, sinks=sinks, keep=False)
    finally:
        if writer is not None:
            writer.close()
    if writer is not None:
        print(f"{PROG}: wrote {writer.rows} rows to {args.csv}")
    if plot is not None and plot.parts:
        from teleop_runs.kinds import plot_run
        plot_run(plot.table(), scenario, args.plot,
                 title=f"{scenario.case} case, {scenario.controller} controller"
                       + (f" (every {plot.stride}th step)" if plot.stride > 1 else ""))
        print(f"{PROG}: wrote {args.plot}")
    if result.diverged:
        print(f"{PROG}: the run diverged at t = {result.diverged_at:.3f} s "
              f"(|state| > 1e3 or not finite); stopped there", file=sys.stderr)
        return Exit.FAILED
    print(metrics.result().summary())
    return Exit.OK


if __name__ == "__main__":
    sys.exit(main())
