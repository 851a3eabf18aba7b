"""The scheduling policy teleop-launch gives its node processes in lock-step mode.

A lock-step launch is throughput work: four interpreters pass batches of samples to one
another as fast as they can, and the result does not depend on when anything runs (it
is bit-identical for any schedule). On 2 CPUs the four processes keep 73-87 % of the
machine busy, and every hand-over is a wakeup. Under ``SCHED_OTHER`` a woken process
preempts the one running (wakeup preemption), so a sender is often switched out in the
middle of its ``publish`` by the reader it has just woken, and switched back in later:
the kernel took 15 % of the master's CPU and 35 % of the relay's, most of it in the
context-switch path (``perf``). ``SCHED_BATCH`` (Linux, any user, ``sched(7)``) is the
same fair scheduler without wakeup preemption: the sender finishes its turn, the reader
runs next.
Interleaved A/Bs of the 50 s paper scenario on the 2-vCPU VM (docs/performance.md,
"What each design choice bought"): the whole launcher under ``chrt -b 0`` against as it
was, 16 pairs: stepping faster in 13, median time ratio 0.93 (0.66-1.19); this switch, 8 pairs
(``bench/ablation.py --variants normal_sched``): stepping 3.65 s against 4.17 s, CPU
8.6 s against 9.8 s, bit-exact both.

Real-time mode is not touched: its loops and Fast DDS threads are SCHED_FIFO, and its
other threads keep the normal policy. ``TELEOP_LOCKSTEP_SCHED=other`` leaves lock-step
nodes with the launcher's own policy, normally SCHED_OTHER (comparisons,
``bench/ablation.py``). Each node says the policy it ran under in its summary
(``proc_stats.sched_policy``). ROS-free.
"""
from __future__ import annotations

import os
from collections.abc import Callable, Mapping

LOCKSTEP_SCHED_ENV = "TELEOP_LOCKSTEP_SCHED"
POLICIES = ("batch", "other")         # the first is the default


def lockstep_policy(env: Mapping[str, str]) -> str:
    """The policy asked for in ``env`` (``LOCKSTEP_SCHED_ENV``; default ``batch``). A
    value that is not one of POLICIES is refused with a ValueError naming the variable."""
    text = (env.get(LOCKSTEP_SCHED_ENV) or "").strip().lower()
    if not text:
        return POLICIES[0]
    if text not in POLICIES:
        raise ValueError(f"{LOCKSTEP_SCHED_ENV}={text!r}: must be one of "
                         f"{', '.join(POLICIES)}")
    return text


def apply_policy(policy: str) -> bool:
    """Put the calling process (and the threads it creates from then on) under
    ``policy``: ``batch`` is SCHED_BATCH at priority 0 with the nice value kept;
    ``other`` changes nothing. False where the system refuses or has no such policy
    (the process then runs as before)."""
    if policy == "other":
        return True
    if policy != "batch":
        raise ValueError(f"scheduling policy {policy!r}: must be one of {', '.join(POLICIES)}")
    batch = getattr(os, "SCHED_BATCH", None)
    if batch is None or not hasattr(os, "sched_setscheduler"):
        return False
    try:
        os.sched_setscheduler(0, batch, os.sched_param(0))
    except OSError:
        return False
    return True


def preexec(policy: str | None, then: Callable[[], None]) -> Callable[[], None]:
    """A child's pre-exec function: ``then()``, and the policy (None: none set)."""
    if policy is None:
        return then

    def run() -> None:
        then()
        apply_policy(policy)
    return run

