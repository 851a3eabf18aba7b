"""Scheduling policy of the nodes' threads: real-time priorities, demotion, nice values,
timer slack and the deadline sleep (ROS-free; Linux, best effort)."""
from __future__ import annotations

import gc
import os
import sys
import threading
import time


# -- real-time scheduling -----------------------------------------------------------------
# Real-time mode only. Under load a normal (CFS) thread waits milliseconds for a core; a
# SCHED_FIFO thread preempts normal ones at once. The stepping threads get LOOP_PRIORITY,
# the relay's release thread RELEASE_PRIORITY (just below: the plant loops' periods come
# first, a release waits at most one step); Fast DDS's threads dds_profile.DDS_PRIORITY
# (15, from the XML profile, so that they never preempt a loop); every other thread of
# the process (the main thread and rcl's) IO_PRIORITY. The recorder's threads get
# RECORDER_PRIORITY (its Fast DDS threads DDS_PRIORITY too), except its writing thread:
# a publisher's shared-memory send takes a lock on the reader's port that the reader's
# receive thread also takes, and a normal receive thread preempted while holding it
# stalled both plant loops for up to 100 ms (a priority inversion) under load. Every one
# of them blocks between messages, so their use of the CPU is bounded by the message rate.
# That use is the limit: the kernel's RT throttling (sched_rt_runtime_us = 950000 of
# sched_rt_period_us = 1000000 by default) stops every SCHED_FIFO thread of a CPU for the
# rest of the second once they used 950 ms of it, and the system's real-time threads use
# 1.1-1.9 of the 2 cores, depending on the host's speed (ftrace: a woken loop waits on an
# idle CPU until sched_rt_period_timer; docs/performance.md). So the recorder's writing
# thread, the biggest of them that is not on the control path (about 0.37 of a core), is
# a normal one at RECORDER_WRITER_NICE: off the real-time budget, and still ahead of
# normal load (its 5000-message, 5 s, history was not enough for a nice-0 writer under a
# busy loop per core; the publishers now keep RECORDER_SLACK_S of messages). A stepping
# loop that falls behind rests as long as each step takes (<= 50 % of a core) and returns
# to normal scheduling DEMOTE_AFTER s behind.
# Without the permission (no CAP_SYS_NICE / RLIMIT_RTPRIO) nothing changes but the timer
# slack; TELEOP_RT_PRIORITY=0 turns it off.
LOOP_PRIORITY, RELEASE_PRIORITY, IO_PRIORITY, RECORDER_PRIORITY = 20, 19, 10, 5
# The last REALTIME_SPIN s before a deadline or a release are a busy wait. 0: measured, a
# 50-200 us spin cuts the median lateness (50 -> 15 us) but not its p99 (the wait for a
# core, not the timer, sets that), at 5-20 % of a core per loop; see docs/performance.md.
REALTIME_SPIN = 0.0
# teleop-launch sets this variable in the recorder's environment in real-time mode
RECORDER_PRIORITY_ENV = "TELEOP_RECORDER_PRIORITY"
# The recorder's writing thread (its main thread: takes the messages, writes the bag) is not
# SCHED_FIFO but normal at this nice value (nice_thread): see the comment above.
RECORDER_WRITER_NICE = -10
PR_SET_TIMERSLACK, PR_SET_NAME = 29, 15
# A SCHED_FIFO loop this many seconds behind its schedule goes back to normal scheduling.
# While catching up it rests as long as each step took (<= 50 % of a core per loop).
DEMOTE_AFTER = 0.5


def realtime_allowed() -> bool:
    return os.environ.get("TELEOP_RT_PRIORITY", "1").strip().lower() not in ("0", "off", "no",
                                                                            "false")


def realtime_permitted() -> bool:
    """True if this process may make threads SCHED_FIFO (tried in a throwaway thread, so
    the caller's own scheduling is untouched) and TELEOP_RT_PRIORITY does not forbid it."""
    if not realtime_allowed() or not hasattr(os, "sched_setscheduler"):
        return False
    result: list[bool] = []

    def attempt():
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
            result.append(True)
        except OSError:
            result.append(False)
    t = threading.Thread(target=attempt, name="rt_probe")
    t.start()
    t.join()
    return bool(result and result[0])


def _set_timer_slack_ns(ns: int) -> None:
    """prctl(PR_SET_TIMERSLACK) for the calling thread: sleeps end within ``ns`` of their
    time instead of the default 50 us (ignored for SCHED_FIFO threads, which have none)."""
    try:
        import ctypes
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_TIMERSLACK, int(ns), 0, 0, 0)
    except (OSError, AttributeError):
        pass


def _set_thread_name(name: str) -> None:
    """prctl(PR_SET_NAME): the calling thread's name as ps, top and the kernel's tracers
    show it (15 bytes at most)."""
    try:
        import ctypes
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_NAME, name.encode()[:15], 0, 0, 0)
    except (OSError, AttributeError):
        pass


def realtime_thread(priority: int = LOOP_PRIORITY) -> str:
    """Make the calling thread a real-time one (best effort); says what it got. The
    thread's OS name becomes its Python name (``threading.current_thread().name``)."""
    _set_timer_slack_ns(1)
    _set_thread_name(threading.current_thread().name)
    if not realtime_allowed() or not hasattr(os, "sched_setscheduler"):
        return "normal (TELEOP_RT_PRIORITY=0)" if not realtime_allowed() else "normal"
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        return f"SCHED_FIFO {priority}"
    except (OSError, PermissionError) as err:
        return f"normal (SCHED_FIFO refused: {err.strerror or err})"


def demote_thread(k: int, lateness: float) -> str:
    """Back to normal scheduling for the calling thread (a real-time loop that fell
    DEMOTE_AFTER s behind: the machine cannot hold the schedule, so stop preempting it),
    at RECORDER_WRITER_NICE: at nice 0 such a loop lost to the machine's normal load and to
    the external robots' nice -10 loops (teleop-robot), and crawled at a tenth of real
    time."""
    try:
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    except (OSError, AttributeError):
        pass
    nice = nice_thread(RECORDER_WRITER_NICE)
    return f"{nice} (demoted at step {k}, {lateness:.2f} s late)"


def realtime_process(priority: int = IO_PRIORITY, *, include_main: bool = True) -> str:
    """SCHED_FIFO ``priority`` for every thread the process has now (threads created later
    by one of them inherit it; ``include_main=False`` leaves the main thread as it is), a
    GIL switch interval short enough that a woken real-time thread gets the interpreter
    within 0.5 ms, and the objects of the start-up frozen out of the cyclic GC (a full
    collection of the imported modules' objects stops every thread for 5-10 ms); says
    what it got."""
    sys.setswitchinterval(0.0005)
    gc.freeze()
    if not realtime_allowed() or not hasattr(os, "sched_setscheduler"):
        return "normal"
    done = 0
    try:
        tids = [int(t) for t in os.listdir("/proc/self/task")]
    except OSError:
        tids = [os.getpid()]
    for tid in tids:
        if tid == os.getpid() and not include_main:
            continue
        try:
            if os.sched_getscheduler(tid) == os.SCHED_OTHER:
                os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
                done += 1
        except ProcessLookupError:      # a thread that ended meanwhile
            continue
        except OSError as err:
            return f"normal (SCHED_FIFO refused: {err.strerror or err})"
    return f"SCHED_FIFO {priority} ({done} threads)"


def nice_thread(nice: int = RECORDER_WRITER_NICE) -> str:
    """Normal (CFS) scheduling at ``nice`` for the calling thread only (Linux keeps the nice
    value per thread); threads it creates later inherit it. Best effort; says what it got.

    A CFS thread's CPU time does not count against the kernel's real-time budget
    (``sched_rt_runtime_us``, 95 % of each CPU by default), and at nice -10 its weight
    (9548) is 9.3 times a nice-0 thread's (1024): against one busy loop per core it still
    gets about 90 % of a core when it wants one."""
    try:
        os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), int(nice))
        return f"normal, nice {int(nice)}"
    except (OSError, AttributeError) as err:
        return f"normal (nice {int(nice)} refused: {getattr(err, 'strerror', None) or err})"


def sleep_until(deadline: float, spin: float = 0.0, clock=time.monotonic) -> None:
    """Sleep until ``deadline`` (s on ``clock``): a coarse sleep to ``spin`` s before it,
    then a busy wait that releases the GIL on every turn (time.sleep(0))."""
    while True:
        left = deadline - clock()
        if left <= 0.0:
            return
        time.sleep(left - spin if left > spin else 0.0)
