"""teleop-bag recover SRC DST: a finished copy of a truncated bag (SRC is never modified)."""
from __future__ import annotations

import argparse
from pathlib import Path

from teleop_runs.bag.reader import BagError
from teleop_scenario.cli import BadInput, Exit

from .common import PROG

NAME = "recover"
HELP = "write a finished copy of a truncated bag"


def run(args: argparse.Namespace) -> int:
    from teleop_bag.errors import BagRecoverError
    from teleop_bag.recover import recover
    dst = Path(args.dst)
    if (dst.exists() or dst.is_symlink()) and not args.force:
        raise BadInput(f"{args.dst}: exists; pass --force to overwrite it")
    try:
        stats = recover(args.src, args.dst, overwrite=args.force)
    except BagRecoverError as err:
        raise BagError(str(err)) from None
    src = stats.source
    state = "finished already" if src.finished else f"truncated: {src.reason}"
    print(f"{PROG}: {args.src} ({state}): wrote {stats.dst} with {stats.messages} message(s) "
          f"on {stats.channels} channel(s)")
    for topic, n in sorted(stats.topics.items()):
        print(f"  {topic}: {n}")
    return Exit.OK


def add_parser(sub) -> argparse.ArgumentParser:
    rc = sub.add_parser(
        NAME, help=HELP,
        description="Read a bag from its start up to the first damaged record (a recorder "
        "killed with SIGKILL leaves the chunk in progress and no summary) and write "
        "everything readable to DST as a finished MCAP bag (same schemas, channels with "
        "their metadata, messages; summary and index rebuilt). SRC is never modified.")
    rc.add_argument("src", metavar="SRC", help="the damaged .mcap file")
    rc.add_argument("dst", metavar="DST", help="the finished copy to write")
    rc.add_argument("--force", action="store_true", help="overwrite DST if it exists")
    return rc
