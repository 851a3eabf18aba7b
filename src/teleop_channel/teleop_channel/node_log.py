"""Logging from threads that must not wait: a deferred logger and rate-limited warnings
(ROS-free: any object with warning/info/error methods is a logger here)."""
from __future__ import annotations

import time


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
