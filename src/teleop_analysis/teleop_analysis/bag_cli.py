"""teleop-bag: look inside a recorded teleop MCAP bag."""
from __future__ import annotations

import argparse
import sys

from teleop_bringup.bag_reader import BagError, read_trajectory

PROG = "teleop-bag"


def cmd_export(args: argparse.Namespace) -> int:
    traj = read_trajectory(args.bag)
    if args.csv:
        traj.write_csv(args.csv)
        print(f"{PROG}: wrote {len(traj)} rows to {args.csv}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=PROG, description="Inspect and export teleop MCAP bags.")
    sub = p.add_subparsers(dest="command", required=True)
    e = sub.add_parser("export", help="export a bag's trajectories",
                       description="Write the run's combined trajectory (the columns of "
                       "teleop-sim --csv) from the bag's telemetry topics.")
    e.add_argument("bag", metavar="BAG")
    e.add_argument("--csv", metavar="OUT", required=True, help="combined CSV, one row per step")
    e.set_defaults(func=cmd_export)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except BagError as err:
        print(f"{PROG}: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
