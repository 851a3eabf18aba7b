"""teleop-bag export BAG --csv OUT.csv | --csv DIR | --npz FILE: the recorded tables.

The combined CSV (the columns of ``teleop-sim --csv``) is written a piece of the bag at a
time (constant memory, :func:`teleop_runs.bag.arrays.iter_trajectory`).
"""
from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

from teleop_runs.bag.reader import BagError, inspect_bag, read_tables, require_finished
from teleop_scenario.cli import BadInput, Exit

from .common import PROG, add_bag_argument

NAME = "export"
HELP = "export a bag's tables as CSV or NPZ"


def topic_file_stem(topic: str) -> str:
    """/teleop/master/telemetry -> teleop_master_telemetry (file names and npz keys)."""
    return topic.strip("/").replace("/", "_") or "root"


def is_combined_csv(out: str) -> bool:
    """--csv OUT names the combined CSV when it ends with .csv and is not a directory."""
    return out.lower().endswith(".csv") and not Path(out).is_dir()


def _select_topics(bag: str, wanted: list[str] | None) -> list[str] | None:
    if not wanted:
        return None
    known = [t.topic for t in inspect_bag(bag, layouts=False).topics]
    chosen = []
    for name in wanted:
        full = name if name.startswith("/") else "/" + name
        if full in known:
            match = [full]
        else:      # a unique tail at a '/' boundary: master/telemetry, slave/to_channel
            match = [t for t in known if t.endswith(full)]
        if len(match) != 1:
            why = "matches several topics" if match else "no such topic"
            raise BagError(f"{bag}: --topics {name!r}: {why} (topics: {', '.join(known)})")
        if match[0] not in chosen:
            chosen.append(match[0])
    return chosen


def run(args: argparse.Namespace) -> int:
    require_finished(args.bag)
    if args.csv and is_combined_csv(args.csv):
        if args.topics:
            raise BadInput("--topics selects per-topic tables; give --csv a directory "
                           "(a path not ending in .csv) or use --npz FILE")
        rows = write_combined_csv(args.bag, args.csv)
        print(f"{PROG}: wrote {rows} rows to {args.csv}")
        return Exit.OK
    selected = _select_topics(args.bag, args.topics)
    tables = read_tables(args.bag, selected)
    if selected:          # in the order asked for
        tables = {t: tables[t] for t in selected if t in tables}
    if args.csv:
        out = Path(args.csv)
        out.mkdir(parents=True, exist_ok=True)
        for topic, tab in tables.items():
            path = out / f"{topic_file_stem(topic)}.csv"
            with open(path, "w", newline="") as fh:
                w = csv.writer(fh)
                w.writerow(("log_time_ns",) + tab.fields)
                for ns, row in zip(tab.log_time, tab.data):
                    w.writerow([int(ns)] + [repr(float(v)) for v in row])
            print(f"{PROG}: {topic}: {len(tab.data)} rows of {tab.layout} -> {path}")
    else:
        import numpy as np
        arrays: dict[str, object] = {}
        for topic, tab in tables.items():
            stem = topic_file_stem(topic)
            arrays[f"{stem}.log_time_ns"] = tab.log_time
            for name, col in tab.columns().items():
                arrays[f"{stem}.{name}"] = col
        arrays["_topics"] = np.array(list(tables), dtype=str)
        arrays["_prefixes"] = np.array([topic_file_stem(t) for t in tables], dtype=str)
        arrays["_layouts"] = np.array([tab.layout for tab in tables.values()], dtype=str)
        out = Path(args.npz)
        out.parent.mkdir(parents=True, exist_ok=True)
        with open(out, "wb") as fh:          # exactly this name (np.savez would add .npz)
            np.savez_compressed(fh, **arrays)
        for topic, tab in tables.items():
            print(f"{PROG}: {topic}: {len(tab.data)} rows of {tab.layout} -> "
                  f"{out} [{topic_file_stem(topic)}.*]")
    if not tables:
        print(f"{PROG}: the bag holds no messages on the selected topics", file=sys.stderr)
    return Exit.OK


def write_combined_csv(bag: str, out: str) -> int:
    """The combined table of ``bag`` to ``out``, a piece at a time; the number of rows."""
    from teleop_runs.bag.arrays import TrajectoryStream, iter_trajectory, read_trajectory
    from teleop_runs.trajectory import CsvWriter
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    stream = TrajectoryStream()
    pieces = iter_trajectory(bag, stream=stream)
    first = next(pieces, None)
    if first is None and stream.ordered:      # no complete step: the reader says why
        traj = read_trajectory(bag)
        traj.write_csv(out)
        return len(traj)
    with CsvWriter(out, stream.controller, stream.joints) as w:
        if first is not None:
            w.write(first)
        for piece in pieces:
            w.write(piece)
    if not stream.ordered:                    # steps out of order in the bag: sort them
        traj = read_trajectory(bag)
        traj.write_csv(out)
        return len(traj)
    return w.rows


def add_parser(sub) -> argparse.ArgumentParser:
    e = sub.add_parser(
        NAME, help=HELP,
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Export the recorded data with named columns.\n\n"
        "  --csv OUT.csv            the combined table: one row per step, the columns of\n"
        "                           `teleop-sim --csv` (from the two telemetry topics)\n"
        "  --csv DIR                one CSV per topic in DIR (created), named after the\n"
        "                           topic (teleop_master_telemetry.csv, ...): a column\n"
        "                           log_time_ns, then the fields of the topic's layout\n"
        "  --npz FILE               the same per-topic tables in one NumPy .npz: arrays\n"
        "                           '<prefix>.<field>' and '<prefix>.log_time_ns', with\n"
        "                           prefix = topic without the leading '/' and '/' -> '_';\n"
        "                           '_topics', '_prefixes', '_layouts' list them\n\n"
        "--csv OUT is the combined table exactly when OUT ends in .csv and is not an\n"
        "existing directory; --topics (per-topic tables only) limits the export to the\n"
        "named topics: full names, or a unique tail such as master/telemetry.")
    add_bag_argument(e)
    e.add_argument("--topics", nargs="+", metavar="TOPIC",
                   help="per-topic export of these topics only (default: all)")
    dest = e.add_mutually_exclusive_group(required=True)
    dest.add_argument("--csv", metavar="OUT.csv|DIR",
                      help="combined CSV (OUT ends in .csv) or a directory of per-topic CSVs")
    dest.add_argument("--npz", metavar="FILE", help="per-topic tables in one .npz file")
    return e
