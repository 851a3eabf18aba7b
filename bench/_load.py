"""Machine load for the loaded benchmarks and the load test: processes started and stopped
by the benchmark itself.

Kinds:

* ``cpu``: one busy loop per core (pure user-space computation), normal scheduling
  (SCHED_OTHER, the caller's nice value: 0 in ``make bench``);
* ``memio``: one process that streams through 256 MiB of memory (reads and writes every
  page, so the memory bus and the caches are busy) and writes 16 MiB to a file and fsyncs
  it on every pass (page cache, writeback and the disk), normal scheduling too.

``with machine_load("cpu+memio"):`` starts them (``cpu``, ``memio`` or both joined by
``+``) and kills them, by pid, on the way out. ``python bench/_load.py cpu|memio DIR``
is one load process (what the context manager starts).
"""
from __future__ import annotations

import contextlib
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

KINDS = ("cpu", "memio")
MEM_BYTES = 256 << 20
IO_BYTES = 16 << 20


def _cpu() -> None:
    x = 0
    while True:
        for i in range(100_000):
            x = (x * 31 + i) & 0xFFFFFFFF


def _memio(folder: str) -> None:
    import numpy as np
    mem = np.ones(MEM_BYTES // 8, dtype=np.float64)
    block = os.urandom(IO_BYTES)
    path = Path(folder) / "memio.bin"
    with open(path, "wb") as fh:
        while True:
            mem *= 1.0000001           # every page read and written
            fh.seek(0)
            fh.write(block)
            fh.flush()
            os.fsync(fh.fileno())


@contextlib.contextmanager
def machine_load(spec: str | None):
    """Run the load processes of ``spec`` (None or "" = none) for the ``with`` block."""
    kinds = [k for k in (spec or "").split("+") if k]
    bad = [k for k in kinds if k not in KINDS]
    if bad:
        raise ValueError(f"unknown load {bad[0]!r}: one of {', '.join(KINDS)}")
    procs: list[subprocess.Popen] = []
    with tempfile.TemporaryDirectory(prefix="bench-load-") as tmp:
        try:
            for kind in kinds:
                n = (os.cpu_count() or 1) if kind == "cpu" else 1
                for _ in range(n):
                    procs.append(subprocess.Popen(
                        [sys.executable, str(Path(__file__).resolve()), kind, tmp],
                        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
            time.sleep(0.5 if procs else 0.0)      # running before the measurement starts
            yield [p.pid for p in procs]
        finally:
            for p in procs:
                if p.poll() is None:
                    p.kill()
            for p in procs:
                p.wait()


def main(argv: list[str]) -> int:
    if len(argv) != 2 or argv[0] not in KINDS:
        print(f"usage: _load.py {'|'.join(KINDS)} DIR", file=sys.stderr)
        return 2
    _cpu() if argv[0] == "cpu" else _memio(argv[1])
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
