"""A launched node's output as the launcher reads it: control lines, its error, its tail.

A node writes two machine-readable lines to its standard output (run_loop.control_line):
``PROGRESS k steps`` (the progress bar) and ``DIVERGED t`` (where a plant diverged). The rest
is text: a line ``teleop-...: error: ...`` is the node's one-line error, warnings and errors
are echoed, and the last 40 lines are kept for the report of a failed node.

Nothing a node writes stops the reading: a control line glued to other output (two threads
of a node writing at once) is still read, and whatever does not parse is kept as text. A
reader that stopped would leave the node blocked on a full pipe.
"""
from __future__ import annotations

import re
import signal
import subprocess
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

_RECORD = re.compile(r"(?=PROGRESS |DIVERGED )")
_PROGRESS = re.compile(r"PROGRESS (\d+) (\d+)")
_DIVERGED = re.compile(r"DIVERGED ([-+0-9.eEinfINFa]+)")


@dataclass
class Child:
    name: str
    proc: subprocess.Popen
    tail: deque = field(default_factory=lambda: deque(maxlen=40))
    progress: tuple[int, int] | None = None
    diverged_at: float | None = None
    error: str | None = None          # the node's own one-line error ("prog: error: ...")

    def describe_exit(self) -> str:
        rc = self.proc.returncode
        if rc is not None and rc < 0:
            return f"killed by {signal.Signals(-rc).name}"
        return f"exit status {rc}"


def split_line(line: str) -> tuple[list[tuple[str, object]], str]:
    """([("progress", (k, steps)) or ("diverged", t), ...], the text left) of one line of
    output: its control records, in order, wherever in the line they start, and the rest."""
    if "PROGRESS " not in line and "DIVERGED " not in line:
        return [], line
    records, text = [], []
    for piece in _RECORD.split(line):
        m = _PROGRESS.match(piece)
        if m:
            records.append(("progress", (int(m[1]), int(m[2]))))
            piece = piece[m.end():]
        else:
            m = _DIVERGED.match(piece)
            if m:
                try:
                    records.append(("diverged", float(m[1])))
                    piece = piece[m.end():]
                except ValueError:
                    pass
        text.append(piece)
    return records, "".join(text).strip()


def pump(child: Child, echo: Callable[[str], None]) -> None:
    """Read a child's output to its end: control records update ``child``, its error line
    is kept, warnings and errors are passed to ``echo``."""
    assert child.proc.stdout is not None
    for raw in child.proc.stdout:
        records, line = split_line(raw.rstrip("\n"))
        for kind, value in records:
            if kind == "progress":
                child.progress = value
            else:
                child.diverged_at = value
        if records and not line:
            continue
        child.tail.append(line)
        if ": error: " in line and line.startswith("teleop-"):
            child.error = line.split(": error: ", 1)[1]
            continue              # the launcher reports it, once
        if "[WARN]" in line or "[ERROR]" in line:
            echo(f"[{child.name}] {line}")
