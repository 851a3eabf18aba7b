"""A pytest selection run N times in a row: how often it passes on this machine.

For the tests that depend on the host holding a rate (``-m external``, ``-m realtime_host``,
not in ``make test``): each run is a fresh ``pytest`` process; per run its exit code, its
pass/fail counts (pytest's summary line), its wall time and the 1-minute load average at
its start. ``--out`` writes the JSON (with the machine and the commit).

    .venv/bin/python bench/repeat_tests.py -m external --runs 8 \\
        --out bench/ab/external_launch_repeats.json
"""
from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import time

from _common import PY, ROOT, machine

SUMMARY = re.compile(r"(\d+) (passed|failed|error|errors|skipped|deselected)")


def one_run(marker: str, tests: list[str]) -> dict:
    """One pytest process of the selection: its exit code, counts, wall time, load."""
    load = os.getloadavg()[0]
    t0 = time.perf_counter()
    proc = subprocess.run([PY, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-m", marker,
                           *tests], cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    last = next((ln for ln in reversed(proc.stdout.splitlines()) if SUMMARY.search(ln)), "")
    counts = {k.rstrip("s") if k.startswith("error") else k: int(n)
              for n, k in SUMMARY.findall(last)}
    return {"exit": proc.returncode, "counts": counts, "wall_s": round(wall, 2),
            "load_average": round(load, 2), "summary": last.strip("= ")}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("-m", dest="marker", required=True, help="pytest marker expression")
    p.add_argument("--runs", type=int, default=8)
    p.add_argument("--out", help="write the JSON here")
    p.add_argument("tests", nargs="*", default=["test"])
    a = p.parse_args()
    if a.runs < 1:
        p.error("--runs must be >= 1")
    runs = []
    for i in range(a.runs):
        runs.append(one_run(a.marker, a.tests))
        print(f"run {i + 1}/{a.runs}: exit {runs[-1]['exit']} ({runs[-1]['summary']})",
              flush=True)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                            capture_output=True, text=True).stdout.strip()
    out = {"command": f"pytest -m {a.marker!r} {' '.join(a.tests)}", "commit": commit,
           "machine": machine(), "runs": runs,
           "passed_runs": sum(r["exit"] == 0 for r in runs), "of": len(runs)}
    text = json.dumps(out, indent=1)
    if a.out:
        (ROOT / a.out).write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
