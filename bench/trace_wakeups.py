"""Where a real-time thread's wake-ups wait: a `perf` scheduler trace, summarised.

Record (root) around a real-time run alone, and print the trace as text::

    perf record -k CLOCK_MONOTONIC -e sched:sched_switch -e sched:sched_waking -a \\
        -o sys.data -- python bench/bench_realtime.py --only system --seconds 12 --pairs 1
    perf script -i sys.data -F comm,tid,cpu,time,event,trace > sys.txt
    python bench/trace_wakeups.py sys.txt --comm teleop_step

For each wake-up of a thread named ``--comm`` (the stepping loops are ``teleop_step``,
the relay's release thread ``teleop_release``; bench/rt_floor.py's sleeper is
``MainThread``): the wake-up latency = its switch-in minus its ``sched_waking``, grouped
by what ran on that CPU just before (``swapper``: the CPU was idle) and by the waker (the
task interrupted by the timer, or the thread that handed it a lock); and each run's
length from switch-in to switch-out. For a thread that works at each wake-up (a stepping
loop, not the floor's sleeper), a run of a few microseconds that ends asleep is a wait for
a lock, the interpreter's lock included (a thread woken by its timer that finds the GIL
held sleeps again at once, and its holder wakes it).
"""
from __future__ import annotations

import argparse
import collections
import json
import re
import sys
from dataclasses import asdict, dataclass, field

import numpy as np

EVENT = re.compile(r"^\s*(.+?)\s+(\d+)\s+\[(\d+)\]\s+([\d.]+):\s+sched:(\w+):\s+(.*)$")
FIELD = re.compile(r"(\w+)=(\S+)")
SHORT_RUN_US = 30.0


@dataclass
class Wakeup:
    latency_us: float
    waker: str          # the task running where the wake-up came from
    before: str         # what ran on the thread's CPU just before it


@dataclass
class WakeupSummary:
    """The summary of one thread name's wake-ups (µs)."""
    comm: str
    wakeups: int
    latency_p50_us: float
    latency_p99_us: float
    latency_p999_us: float
    latency_max_us: float
    from_idle_share: float
    runs: int
    short_runs: int                  # runs < SHORT_RUN_US that ended asleep
    by_before: dict = field(default_factory=dict)    # name: {n, p50_us, p99_us, max_us}
    by_waker: dict = field(default_factory=dict)
    slowest_1pct_before: dict = field(default_factory=dict)   # name: count


def _task(comm: str) -> str:
    """``swapper/1`` -> ``swapper``, ``kworker/0:1`` -> ``kworker``."""
    return comm.split("/")[0]


def parse(lines, comm: str) -> tuple[list[Wakeup], list[tuple[float, str]]]:
    """(wake-ups, runs as (µs, state at switch-out)) of the threads named ``comm``."""
    waking: dict[int, tuple[float, str]] = {}
    running: dict[int, float] = {}
    wakeups: list[Wakeup] = []
    runs: list[tuple[float, str]] = []
    for line in lines:
        m = EVENT.match(line)
        if not m:
            continue
        task, _tid, _cpu, t, name, rest = m.groups()
        t = float(t)
        if name == "sched_waking":
            f = dict(FIELD.findall(rest))
            if f.get("comm") == comm:
                waking[int(f["pid"])] = (t, task)
        elif name == "sched_switch" and "==>" in rest:
            prev, nxt = (dict(FIELD.findall(x)) for x in rest.split("==>", 1))
            if prev.get("prev_comm") == comm:
                pid = int(prev["prev_pid"])
                if pid in running:
                    runs.append(((t - running.pop(pid)) * 1e6, prev.get("prev_state", "")))
            if nxt.get("next_comm") == comm:
                pid = int(nxt["next_pid"])
                running[pid] = t
                if pid in waking:
                    tw, waker = waking.pop(pid)
                    wakeups.append(Wakeup((t - tw) * 1e6, _task(waker),
                                          _task(prev.get("prev_comm", ""))))
    return wakeups, runs


def _groups(wakeups: list[Wakeup], key, top: int = 8) -> dict:
    by = collections.defaultdict(list)
    for w in wakeups:
        by[key(w)].append(w.latency_us)
    out = {}
    for name, v in sorted(by.items(), key=lambda kv: -len(kv[1]))[:top]:
        a = np.asarray(v)
        out[name] = {"n": int(a.size), "p50_us": float(np.percentile(a, 50)),
                     "p99_us": float(np.percentile(a, 99)), "max_us": float(a.max())}
    return out


def summarise(lines, comm: str) -> WakeupSummary:
    """Summarise the wake-ups of the threads named ``comm`` in ``perf script`` text."""
    wakeups, runs = parse(lines, comm)
    if not wakeups:
        raise ValueError(f"no wake-up of a thread named {comm!r} in the trace")
    lat = np.asarray([w.latency_us for w in wakeups])
    slowest = sorted(wakeups, key=lambda w: -w.latency_us)[:max(1, len(wakeups) // 100)]
    return WakeupSummary(
        comm=comm, wakeups=len(wakeups),
        latency_p50_us=float(np.percentile(lat, 50)),
        latency_p99_us=float(np.percentile(lat, 99)),
        latency_p999_us=float(np.percentile(lat, 99.9)),
        latency_max_us=float(lat.max()),
        from_idle_share=sum(w.before == "swapper" for w in wakeups) / len(wakeups),
        runs=len(runs),
        short_runs=sum(1 for us, state in runs if us < SHORT_RUN_US and state != "R"),
        by_before=_groups(wakeups, lambda w: w.before),
        by_waker=_groups(wakeups, lambda w: w.waker),
        slowest_1pct_before=dict(collections.Counter(w.before for w in slowest).most_common(8)))


def format_summary(s: WakeupSummary) -> str:
    lines = [f"{s.comm}: {s.wakeups} wake-ups; latency p50/p99/p99.9/max "
             f"{s.latency_p50_us:.1f}/{s.latency_p99_us:.1f}/{s.latency_p999_us:.1f}/"
             f"{s.latency_max_us:.0f} us; {s.from_idle_share:.0%} from an idle CPU",
             f"  runs {s.runs}, of them shorter than {SHORT_RUN_US:g} us and ending asleep "
             f"(for a thread that works each step: a wait for a lock): {s.short_runs}"]
    for title, groups in (("what ran on the CPU before", s.by_before),
                          ("the waker", s.by_waker)):
        lines.append(f"  by {title}:")
        lines += [f"    {name:20s} n={g['n']:7d}  p50 {g['p50_us']:7.1f}  p99 "
                  f"{g['p99_us']:7.1f}  max {g['max_us']:7.0f} us" for name, g in groups.items()]
    lines.append(f"  the slowest 1 %, by what ran before: {s.slowest_1pct_before}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("trace", help="`perf script -F comm,tid,cpu,time,event,trace` output")
    p.add_argument("--comm", default="teleop_step", help="the thread name (default: %(default)s)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    a = p.parse_args(argv)
    try:
        with open(a.trace, encoding="utf-8", errors="replace") as fh:
            s = summarise(fh, a.comm)
    except (OSError, ValueError) as err:
        print(f"trace_wakeups: {err}", file=sys.stderr)
        return 2
    print(json.dumps(asdict(s), indent=1) if a.json else format_summary(s))
    return 0


if __name__ == "__main__":
    sys.exit(main())
