"""The teleop-bag dispatcher: builds one subcommand per module of :data:`VERBS` and runs it.

It never grows: a verb is a module of this package (see the package docstring); adding one
is adding its module and its name below.
"""
from __future__ import annotations

import importlib
import os
import sys

from teleop_scenario.cli import ArgumentParser, command, known_error, one_line

from .common import PROG

VERBS = ("info", "export", "plot", "metrics", "recover", "view")


def verb_modules() -> list:
    return [importlib.import_module(f"{__package__}.{name}") for name in VERBS]


def build_parser() -> ArgumentParser:
    p = ArgumentParser(
        prog=PROG, description="Inspect, export and plot teleop MCAP bags (as written by "
        "teleop-launch). Exit status: 0 done, 2 bad input (one line on stderr: a missing, "
        "empty, truncated or non-MCAP bag, a bad option), 1 a failure while writing.",
        epilog="Run `teleop-bag SUBCOMMAND --help` for the options of each subcommand.")
    sub = p.add_subparsers(dest="command", required=True, metavar="SUBCOMMAND")
    for module in verb_modules():
        module.add_parser(sub).set_defaults(run=module.run)
    return p


@command(PROG)
def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except Exception as err:
        if known_error(err) is not None or os.environ.get("TELEOP_DEBUG"):
            raise
        # a damaged bag the checks did not catch: one line, no traceback
        from teleop_runs.bag.reader import BagError
        raise BagError(f"{getattr(args, 'bag', '')}: cannot read ({type(err).__name__}: "
                       f"{one_line(err)}) [TELEOP_DEBUG=1 shows the traceback]") from None


if __name__ == "__main__":
    sys.exit(main())
