"""Real-time mode on a loaded machine: the same run as bench_realtime's, with load
processes started and stopped by the benchmark (bench/_load.py): a CPU hog per core at
normal priority, and once the hogs plus a memory/IO-heavy process. Beside each, the lone
SCHED_FIFO sleeper under the same load: the machine's own floor under that load.

Figures per load: lateness p50/p99/p99.9/max, steps more than 5 ms late (both sides, and
their fraction), missed deadlines and period jitter, delivered-delay error, messages lost
(published minus recorded: counted, never an error), demotions (a loop that fell 0.5 s
behind and went back to normal scheduling).

``python bench/bench_loaded.py [--seconds S] [--loads cpu cpu+memio]``
"""
from __future__ import annotations

from bench_realtime import floor_run, summarise, system_run

SECONDS = 60.0
LOADS = ("cpu", "cpu+memio")


def run(seconds: float = SECONDS, loads=LOADS, floor_seconds: float | None = None,
        progress=None) -> dict:
    """{load: figures} for each load (one run each), with the floor under that load."""
    floor_seconds = seconds / 2 if floor_seconds is None else floor_seconds
    out = {}
    for load in loads:
        if progress:
            progress(f"loaded ({load}): system")
        r = system_run(seconds, load=load)
        s = summarise([r])
        s["warning_lines"] = r.get("warning_lines", [])
        s["failed"] = r.get("failed")
        if progress:
            progress(f"loaded ({load}): floor")
        s.update(summarise([floor_run(floor_seconds, load=load)], "floor_"))
        s["load"] = load
        out[load] = s
    return out


if __name__ == "__main__":
    import argparse
    import json
    import sys
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seconds", type=float, default=SECONDS)
    p.add_argument("--loads", nargs="+", default=list(LOADS))
    a = p.parse_args()
    log = lambda m: print(f"[bench_loaded] {m}", file=sys.stderr, flush=True)
    print(json.dumps(run(a.seconds, a.loads, progress=log), indent=1))
