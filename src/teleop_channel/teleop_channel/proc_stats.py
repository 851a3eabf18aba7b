"""What a node's summary says about its process: peak memory, CPU time, scheduling policy,
and the summary file itself (written atomically). ROS-free."""
from __future__ import annotations

import json
import os


def write_summary(path: str, summary: dict) -> None:
    """Write ``summary`` as JSON to ``path`` (if set), atomically: whoever waits for the
    file (teleop-launch) never reads half of it."""
    if path:
        tmp = f"{path}.tmp"
        with open(tmp, "w") as fh:
            json.dump(summary, fh, indent=1, sort_keys=True)
        os.replace(tmp, path)


def peak_rss_kb() -> int:
    """This process's peak resident set size so far, KiB (for the nodes' summaries)."""
    import resource
    return int(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)


def cpu_seconds() -> float:
    """This process's CPU time so far, user + system, s (for the nodes' summaries: where a
    launch's CPU went, teleop-launch --timings; the interpreter's exit comes after it)."""
    import resource
    ru = resource.getrusage(resource.RUSAGE_SELF)
    return round(ru.ru_utime + ru.ru_stime, 4)


_POLICY_NAMES = {0: "SCHED_OTHER", 1: "SCHED_FIFO", 2: "SCHED_RR", 3: "SCHED_BATCH",
                 5: "SCHED_IDLE", 6: "SCHED_DEADLINE"}


def sched_policy() -> str:
    """The scheduling policy of this process's main thread by name, e.g. "SCHED_BATCH"
    (a lock-step launch's nodes: teleop_bringup.launch.child_sched), for the nodes' summaries;
    "unknown" where the system does not say."""
    try:
        value = os.sched_getscheduler(0) & ~0x40000000     # without SCHED_RESET_ON_FORK
    except (OSError, AttributeError):
        return "unknown"
    return _POLICY_NAMES.get(value, str(value))
