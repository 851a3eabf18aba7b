"""Small pieces every teleop node shares: the start gate, the summary file, the main loop."""
from __future__ import annotations

import gc
import json
import os
import sys
import threading
import time
from typing import Any
from collections.abc import Callable, Iterable

_OWN_PROCESS = False        # run_node() sets it: the node is the process's only business


def owns_process() -> bool:
    """True in a node process started by run_node(): process-wide settings (scheduling of
    every thread, the GC) are the node's to make. False when nodes share a process."""
    return _OWN_PROCESS


def gate_open(publishers: Iterable[tuple[Any, int]], subscriptions: Iterable[Any]) -> bool:
    """True once every (publisher, n) has n subscribers and every subscription a publisher.

    Lock-step runs publish nothing before this: a reliable volatile writer only delivers to
    readers it has matched, so starting earlier could lose the first samples."""
    return (all(p.get_subscription_count() >= n for p, n in publishers)
            and all(s.get_publisher_count() >= 1 for s in subscriptions))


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
    (a lock-step launch's nodes: teleop_bringup.child_sched), for the nodes' summaries;
    "unknown" where the system does not say."""
    try:
        value = os.sched_getscheduler(0) & ~0x40000000     # without SCHED_RESET_ON_FORK
    except (OSError, AttributeError):
        return "unknown"
    return _POLICY_NAMES.get(value, str(value))


def progress_line(k: int, steps: int) -> None:
    """A machine-readable progress line the launcher turns into a progress bar."""
    control_line(f"PROGRESS {k} {steps}")


def control_line(text: str) -> None:
    """One machine-readable line to the launcher, written whole (one write of the text
    and its newline: print writes them apart, and another thread's output between the two
    glued two lines into one, which the launcher then could not read)."""
    sys.stdout.write(text + "\n")
    sys.stdout.flush()


def wants_help(args: list[str] | None) -> bool:
    """-h/--help among a node's own arguments (before any --ros-args)."""
    argv = sys.argv[1:] if args is None else list(args)
    head = argv[:argv.index("--ros-args")] if "--ros-args" in argv else argv
    return any(a in ("-h", "--help") for a in head)


def node_help(prog: str, summary: str, params: dict[str, Any], scenario: bool) -> int:
    """Print a node's usage: how to start it and its parameters with their defaults."""
    print(f"usage: {prog} [--ros-args (-p NAME:=VALUE | --params-file FILE) ...]\n\n"
          f"{summary}\n\nparameters (default):")
    for name in sorted(params):
        default = params[name]
        shown = "[]" if default == [""] else repr(default)
        print(f"  {name:18s} {shown}")
    if scenario:
        print("  and every key of the scenario (config/paper.yaml) as a dotted name, e.g. "
              "master.plant.m, channel.T1")
    print("\nExit status: 0 done, 1 failed, 2 bad parameter, 3 stalled, 4 diverged, "
          "130 interrupted, 143 terminated.")
    return 0


def run_node(make_node: Callable[[], Any], args: list[str] | None = None, *,
             usage: tuple[str, str, dict] | None = None) -> int:
    """rclpy.init, build, spin until the node says it is done, shut down; the exit status.

    Meant to run inside :func:`teleop_scenario.cli.command` (the node mains do): a node
    that refuses its parameters raises a one-line error (exit 2); Ctrl-C (130) and SIGTERM
    (143) first finish the node (its last telemetry, its summary). ``usage``: (prog, summary,
    parameters) that ``--help`` prints."""
    if usage is not None and wants_help(args):
        return node_help(*usage, scenario=True)
    import rclpy
    from rclpy.exceptions import ParameterException
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions
    from teleop_scenario.cli import BadInput, Terminated

    global _OWN_PROCESS
    _OWN_PROCESS = True
    # rclpy handles SIGINT (it wakes the executor); SIGTERM stays the command's (Terminated)
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.SIGINT)
    node = None
    try:
        try:
            node = make_node()
        except ParameterException as err:      # e.g. a string for a double parameter
            raise BadInput(f"bad parameter: {' '.join(str(err).split())}") from None
        executor = make_executor()
        executor.add_node(node)
        while rclpy.ok() and not node.done:
            executor.spin_once(timeout_sec=0.1)
        node.finish()
        return node.exit_code
    except (KeyboardInterrupt, ExternalShutdownException, Terminated) as err:
        if node is not None:
            try:
                node.finish()
            except Exception:   # the context may already be shut down: nothing to wait for
                pass
        if isinstance(err, Terminated):
            raise
        raise KeyboardInterrupt from None
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


EXECUTORS = ("events", "single")


def executor_kind() -> str:
    """The executor the nodes spin: $TELEOP_EXECUTOR, ``events`` (default) or ``single``."""
    kind = os.environ.get("TELEOP_EXECUTOR", "events") or "events"
    if kind not in EXECUTORS:
        raise ValueError(f"TELEOP_EXECUTOR={kind!r}: must be one of {', '.join(EXECUTORS)}")
    return kind


def make_executor(context=None):
    """rclpy.experimental.EventsExecutor (C++ event queue: a callback costs a fraction of
    the SingleThreadedExecutor's wait-set rebuild), or the SingleThreadedExecutor with
    TELEOP_EXECUTOR=single (the reference the benchmarks compare against)."""
    if executor_kind() == "events":
        from rclpy.experimental import EventsExecutor
        return EventsExecutor(context=context)
    from rclpy.executors import SingleThreadedExecutor
    return SingleThreadedExecutor(context=context)


def wait_acked(publishers: Iterable[Any], timeout: float = 5.0) -> bool:
    """Wait until every reliable subscriber acknowledged what we published."""
    from rclpy.duration import Duration
    deadline = time.monotonic() + timeout
    ok = True
    for p in publishers:
        left = max(0.0, deadline - time.monotonic())
        ok = p.wait_for_all_acked(Duration(seconds=left)) and ok
    return ok


# -- subscriptions a real-time thread takes from itself ------------------------------------
# A real-time loop must be the only Python thread of its process that runs while it steps:
# a second one (the executor running subscription callbacks) holds the interpreter lock for
# its callbacks, and the loop, woken at its deadline, waits for it: up to the switch
# interval at every step, and for as long as that thread is preempted (traced: 5,052 such
# waits in 12 s for the master's loop, p99 880 us per step). So in real time the stations'
# and the relay's subscriptions are taken by their real-time thread (take_all, a
# SubscriptionWaiter), and no executor is given them.


def private_subscription(node, sub) -> None:
    """Hide ``sub`` from every executor that spins ``node`` (rclpy executors take the
    entities they serve from ``node.subscriptions``): only its owner takes from it. The
    node still destroys it (destroy_subscription works on it as before)."""
    subs = getattr(node, "_subscriptions", None)
    if isinstance(subs, list) and sub in subs:
        subs.remove(sub)
        node._teleop_private = getattr(node, "_teleop_private", []) + [sub]


def destroy_private(node) -> None:
    """Destroy the subscriptions private_subscription hid (call before destroy_node)."""
    for sub in getattr(node, "_teleop_private", []):
        try:
            sub.destroy()
        except Exception:   # already gone with the context
            pass
    node._teleop_private = []


def take_all(sub, limit: int = 10000):
    """Yield (serialized message, arrival s) for every message queued on a raw
    subscription, without waiting. Arrival: the DDS reception time (system clock), or
    the time of the take if the middleware gives none."""
    handle, msg_type = sub.handle, sub.msg_type
    for _ in range(limit):
        try:
            with handle:
                item = handle.take_message(msg_type, True)
        except Exception:   # destroyed or shut down: nothing more to take
            return
        if item is None:
            return
        raw, info = item
        ns = info.get("received_timestamp") or 0
        yield raw, (ns / 1e9 if ns else time.time())


class SubscriptionWaiter:
    """Waits, outside the interpreter lock, until a message is queued on one of ``subs``
    or ``timeout`` s passed (an rcl wait set; what the recorder and the relay's release
    thread block on)."""

    def __init__(self, context, subs):
        from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
        self.context, self.subs = context, list(subs)
        self._ws = _rclpy.WaitSet(len(self.subs), 0, 0, 0, 0, 0, context.handle)

    def wait(self, timeout: float) -> None:
        from contextlib import ExitStack
        with self.context.handle, ExitStack() as stack:
            self._ws.clear_entities()
            for sub in self.subs:
                stack.enter_context(sub.handle)
                self._ws.add_subscription(sub.handle)
            self._ws.wait(max(0, int(timeout * 1e9)))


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
    DEMOTE_AFTER s behind: the machine cannot hold the schedule, so stop preempting it)."""
    try:
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    except (OSError, AttributeError):
        pass
    return f"normal (demoted at step {k}, {lateness:.2f} s late)"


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



# rclpy's own throttling (``logger.warning(..., throttle_duration_sec=...)``) identifies
# its caller with inspect.getframeinfo on every call, throttled or not: about 1 ms a call
# in a node's process (0.93 ms measured), more with more modules loaded. A receiver that
# warns about each message it drops then needs a millisecond or more per message, the
# time between messages in real time: a real-time loop draining its queue of rejected
# deliveries never got out (measured: a master loop 10 s late at its second step, another
# stuck for 30 s until the stall timeout). So the nodes decide themselves, at the cost of
# a clock read, whether a warning is due.
_LAST_WARNED: dict = {}


class DeferredLog:
    """A logger for the threads that must not wait: a line is handed over (a deque append,
    thread-safe) and logged by whoever calls :meth:`flush`, the node's executor thread on
    a timer and at the end. rclpy's logger costs about 1 ms a call here (it finds its
    caller with inspect), as long as a whole 1 ms step: a real-time loop that logged each
    change of its link state crawled (in a test process, with more modules to search, it
    stood still).
    Keeps the newest ``maxlen`` lines if nobody flushes."""

    def __init__(self, logger, maxlen: int = 1000):
        from collections import deque
        self.logger = logger
        self._pending: deque = deque(maxlen=maxlen)

    def warning(self, text: str) -> None:
        self._pending.append(("warning", text))

    def info(self, text: str) -> None:
        self._pending.append(("info", text))

    def error(self, text: str) -> None:
        self._pending.append(("error", text))

    def flush(self) -> None:
        # one call site per severity: rclpy refuses a call site whose severity changes
        while self._pending:
            level, text = self._pending.popleft()
            if level == "warning":
                self.logger.warning(text)
            elif level == "info":
                self.logger.info(text)
            else:
                self.logger.error(text)


def throttled_warning(logger, key, text, period: float = 1.0, clock=time.monotonic) -> bool:
    """``logger.warning(text)`` unless a warning with the same ``key`` was logged less than
    ``period`` s ago (``text`` may be a callable, built only when logged). True if logged."""
    now = clock()
    last = _LAST_WARNED.get(key)
    if last is not None and now - last < period:
        return False
    _LAST_WARNED[key] = now
    logger.warning(text() if callable(text) else text)
    return True


def foreign_warning(logger, topic: str, theirs: str, ours: str) -> None:
    """The (rate-limited) warning of a receiver that dropped another run's message."""
    throttled_warning(logger, (id(logger), "foreign", topic), lambda: (
        f"{topic}: dropped a message of another run (run id {theirs or 'none'!r}, this run "
        f"{ours or 'none'!r}): another teleop run shares this ROS domain"))
