"""What every bag reader checks first: the file is there and is MCAP; a channel is the cdr
Float64MultiArray of a teleop bag. The errors are :class:`BagError`: one line, exit 2."""
from __future__ import annotations

from pathlib import Path

from teleop_scenario.cli import Exit, register_error

FLOAT64_MULTIARRAY = "std_msgs/msg/Float64MultiArray"
MCAP_MAGIC = b"\x89MCAP0\r\n"


class BagError(Exception):
    """A file that is not a readable teleop bag (the message says why, in one line; every
    command reports it as ``prog: error: ...``, exit 2: registered with the CLI's errors)."""


register_error(BagError, Exit.BAD_INPUT)


def resolve(path: str | Path):
    """(the .mcap file of ``path`` (a file or a folder holding one), make_reader,
    DecoderFactory); BagError if it is missing, empty or not MCAP."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    p = Path(path)
    if not p.exists():
        raise BagError(f"{p}: no such file")
    if p.is_dir():
        found = sorted(p.glob("*.mcap"))
        if not found:
            raise BagError(f"{p}: a folder with no .mcap file")
        p = found[0]
    if p.stat().st_size == 0:
        raise BagError(f"{p}: empty file")
    with open(p, "rb") as fh:
        magic = fh.read(8)
    if magic != MCAP_MAGIC:
        raise BagError(f"{p}: not an MCAP file")
    return p, make_reader, DecoderFactory


def check_channel(topic: str, encoding: str, schema: str) -> None:
    """BagError unless a channel holds Float64MultiArray messages in CDR."""
    if encoding != "cdr" or schema != FLOAT64_MULTIARRAY:
        raise BagError(f"{topic}: {encoding or '?'}-encoded {schema or 'schemaless'} "
                       f"messages, not the cdr {FLOAT64_MULTIARRAY} of a teleop bag "
                       f"(was it written by another tool?)")
