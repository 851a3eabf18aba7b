"""How much of the kernel's real-time budget a real-time run's threads used.

Linux throttles real-time threads: on each CPU, SCHED_FIFO/SCHED_RR threads may run for
``sched_rt_runtime_us`` of every ``sched_rt_period_us`` (950 ms of 1 s by default). Once a
CPU's real-time threads used that much of a period, the kernel runs none of them there
until the period ends, even on an idle CPU: every loop on it stops for up to the rest of
the second (ftrace of such a run: a loop woken on an idle CPU runs only after
``sched_rt_period_timer``; docs/performance.md). The system's real-time threads (plant
loops, release thread, Fast DDS threads) use 1.1-1.9 of 2 cores depending on the host's
speed, so that budget, not the timer, is what a slow host runs out of.

:class:`RtBudget` samples ``/proc/<pid>/task/*/stat`` of the run's node processes (the
launcher calls :meth:`RtBudget.sample` about once a second while the loops run) and gives
the share of all CPUs their real-time threads used between the first and the last sample;
:func:`kernel_rt_limit` reads the kernel's limit. ROS-free, Linux only (elsewhere: None).
"""
from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from pathlib import Path

PROC = Path("/proc")
RT_POLICIES = (1, 2)            # SCHED_FIFO, SCHED_RR (field 41 of /proc/<tid>/stat)
SAMPLE_EVERY_S = 1.0


def kernel_rt_limit(proc: Path = PROC) -> float | None:
    """sched_rt_runtime_us / sched_rt_period_us: the share of each CPU real-time threads
    may use (0.95 by default); None if not throttled (-1) or not readable."""
    try:
        runtime = int((proc / "sys/kernel/sched_rt_runtime_us").read_text())
        period = int((proc / "sys/kernel/sched_rt_period_us").read_text())
    except (OSError, ValueError):
        return None
    return None if runtime < 0 or period <= 0 else runtime / period


def rt_ticks(pids, proc: Path = PROC) -> dict[int, tuple[str, int]]:
    """{tid: (thread name, user + system clock ticks)} of every real-time thread of
    ``pids`` now."""
    out: dict[int, tuple[str, int]] = {}
    for pid in pids:
        try:
            tasks = list((proc / str(pid) / "task").iterdir())
        except OSError:
            continue
        for task in tasks:
            try:
                stat = (task / "stat").read_text()
            except OSError:
                continue
            fields = stat[stat.rindex(")") + 2:].split()
            if len(fields) > 38 and int(fields[38]) in RT_POLICIES:
                name = stat[stat.index("(") + 1:stat.rindex(")")]
                out[int(task.name)] = (name, int(fields[11]) + int(fields[12]))
    return out


@dataclass
class RtBudget:
    """The real-time CPU share of a set of processes while their ``loops`` (real-time
    threads of these names, e.g. both stepping threads and the release thread) all run:
    from the first sample that has them all to the last one that still has them all."""

    pids: list[int]
    loops: tuple[str, ...] = ()
    every: float = SAMPLE_EVERY_S
    proc: Path = PROC
    clock: object = time.monotonic
    _first: tuple[float, dict] | None = field(default=None, repr=False)
    _last: tuple[float, dict] | None = field(default=None, repr=False)
    _taken: float | None = field(default=None, repr=False)

    def sample(self, force: bool = False) -> None:
        """Take a sample if ``every`` s passed since the last one (or ``force``)."""
        now = self.clock()
        if not force and self._taken is not None and now - self._taken < self.every:
            return
        self._taken = now
        ticks = rt_ticks(self.pids, self.proc)
        names = [name for name, _ in ticks.values()]
        if not ticks or any(names.count(n) < self.loops.count(n) for n in set(self.loops)):
            return                      # the loops have not all started, or some ended
        if self._first is None:
            self._first = (now, ticks)
        self._last = (now, ticks)

    def share(self, cpus: int | None = None) -> float | None:
        """Real-time CPU time between the samples / (their interval x ``cpus``), over the
        threads present in both; None before two samples 0.5 s apart."""
        if self._first is None or self._last is None:
            return None
        (t0, a), (t1, b) = self._first, self._last
        if t1 - t0 < 0.5:
            return None
        hz = os.sysconf("SC_CLK_TCK")
        # the threads of both samples (the loops are in both by construction)
        used = sum(b[tid][1] - a[tid][1] for tid in b if tid in a) / hz
        return used / ((t1 - t0) * (cpus or os.cpu_count() or 1))

    def describe(self, cpus: int | None = None, limit: float | None = None) -> str | None:
        """One line for the run's report, or None without a measurement."""
        share = self.share(cpus)
        if share is None:
            return None
        n = cpus or os.cpu_count() or 1
        text = (f"real-time threads: {100 * share:.0f} % of the {n} CPUs (SCHED_FIFO, "
                f"while the loops ran)")
        if limit is None:
            return text + "; the kernel's RT throttling is off"
        return (text + f"; the kernel stops them for the rest of a second once they used "
                f"{100 * limit:.0f} % of a CPU (kernel.sched_rt_runtime_us)")


def near_limit(share: float | None, limit: float | None, margin: float = 0.85) -> bool:
    """Whether ``share`` is close enough to the throttling ``limit`` that a CPU (the load
    is never split evenly) will have reached it."""
    return share is not None and limit is not None and share >= margin * limit


def throttle_hint(share: float | None, limit: float | None) -> str:
    """What to add to a late-steps warning when the real-time threads were near_limit
    (else '')."""
    if not near_limit(share, limit):
        return ""
    return (f"; the real-time threads used {100 * share:.0f} % of the CPUs, near the "
            f"kernel's RT throttling at {100 * limit:.0f} % of each (docs/performance.md)")
