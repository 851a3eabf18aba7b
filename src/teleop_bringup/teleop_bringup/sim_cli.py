"""teleop-sim: run a scenario in one process with the reference simulator."""
from __future__ import annotations

import argparse
import sys

from .cli_common import add_scenario_arguments, scenario_from_args
from .metrics import compute_metrics
from .sim import run_reference

PROG = "teleop-sim"


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=PROG, description="Run the bilateral teleoperation scenario in one process "
        "(the reference simulator the distributed system must reproduce) and print metrics.")
    add_scenario_arguments(p)
    p.add_argument("--csv", metavar="OUT", help="write one row per sample to this CSV")
    p.add_argument("--plot", metavar="OUT.png", help="write a figure of the run")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    scenario = scenario_from_args(PROG, args)
    print(f"{PROG}: case {scenario.case}, controller {scenario.controller}, "
          f"{scenario.duration:g} s at dt = {scenario.dt * 1e3:g} ms, "
          f"T1 = {scenario.d1} samples, T2 = {scenario.d2} samples")
    result = run_reference(scenario)
    traj = result.trajectory
    if args.csv:
        traj.write_csv(args.csv)
        print(f"{PROG}: wrote {len(traj)} rows to {args.csv}")
    if args.plot:
        from .plotting import plot_run
        plot_run(traj.table(), scenario, args.plot,
                 title=f"{scenario.case} case, {scenario.controller} controller")
        print(f"{PROG}: wrote {args.plot}")
    if result.diverged:
        print(f"{PROG}: the run diverged at t = {result.diverged_at:.3f} s "
              f"(|state| > 1e3 or not finite); stopped there", file=sys.stderr)
        return 1
    print(compute_metrics(traj.table(), scenario).summary())
    return 0


if __name__ == "__main__":
    sys.exit(main())
