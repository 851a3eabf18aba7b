"""The fault matrix of docs/faults.md: every row of :mod:`faults` (pure parts) and
:mod:`faults_live` (the live nodes), run and written as one table.

``python -m teleop_bringup.faults.matrix --update docs/faults.md`` regenerates the document.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from collections.abc import Callable

from teleop_bringup.faults.row import FaultRow
from teleop_bringup.faults.pure import FAULTS
from teleop_bringup.faults.live import LIVE_FAULTS

BEGIN, END = "<!-- fault-matrix:begin -->", "<!-- fault-matrix:end -->"


def all_faults() -> dict[str, Callable[[], FaultRow]]:
    """The rows of the pure parts (faults) and of the live nodes (faults_live), in order."""
    return {**FAULTS, **LIVE_FAULTS}


def markdown(rows: list[FaultRow]) -> str:
    def cell(text: str) -> str:
        return text.replace("|", "\\|").replace("\n", " ")
    lines = ["| fault injected | what the system did | lost (counted) | recovered? | test |",
             "|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {cell(r.fault)} | {cell(r.behaviour)} | {cell(r.lost)} | "
                     f"{cell(r.recovered)} | `{r.test}` |")
    return "\n".join(lines)


def update(path: Path, rows: list[FaultRow]) -> bool:
    """Rewrite the table between the markers; True if the file changed."""
    text = path.read_text()
    if BEGIN not in text or END not in text:
        raise SystemExit(f"{path}: no {BEGIN} ... {END} markers")
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    new = f"{head}{BEGIN}\n{markdown(rows)}\n{END}{tail}"
    if new != text:
        path.write_text(new)
        return True
    return False


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m teleop_bringup.faults.matrix",
                                description="Run the fault scenarios and print (or update) "
                                            "the fault matrix of docs/faults.md.")
    p.add_argument("--update", metavar="FILE", help="rewrite the table in FILE")
    every = all_faults()
    p.add_argument("names", nargs="*", help=f"rows to run (default: all of {', '.join(every)})")
    args = p.parse_args(argv)
    if args.update and args.names:
        p.error("--update rewrites the whole table: run it without row names")
    unknown = [n for n in args.names if n not in every]
    if unknown:
        p.error(f"unknown row(s): {', '.join(unknown)}")
    rows = [every[n]() for n in (args.names or every)]
    if args.update:
        changed = update(Path(args.update), rows)
        print(f"{args.update}: {'updated' if changed else 'already current'}")
    else:
        print(markdown(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
