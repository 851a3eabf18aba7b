"""How the recorder drains at its stop signal (teleop_bringup.recorder.node's main).

Without ``expected_path``: until DRAIN_QUIET_S without a message (at most DRAIN_MAX_S).
With it (teleop-launch writes the published counts there before the signal): until every
count is in, at most DRAIN_MAX_S, and a warning names the topics still short.
"""
from __future__ import annotations

import time

DRAIN_QUIET_S = 0.3
DRAIN_MAX_S = 2.0


def drain(executor, node, quiet_s: float = DRAIN_QUIET_S,
          max_s: float = DRAIN_MAX_S, should_stop=lambda: False) -> None:
    """Spin ``executor`` until ``node`` got nothing for ``quiet_s`` (at most ``max_s``)."""
    start = time.monotonic()
    deadline = start + max_s
    while not should_stop():
        now = time.monotonic()
        if now >= deadline or now - max(start, node.last_receive_monotonic) >= quiet_s:
            return
        if not node.context.ok():
            return
        executor.spin_once(timeout_sec=min(0.05, quiet_s))


def drain_to(node, expected: dict[str, int], max_s: float = DRAIN_MAX_S,
             should_stop=lambda: False) -> bool:
    """Record until every recorded topic of ``expected`` has its count (at most
    ``max_s``); True if they all have. What main() does when the stopper said what was
    published (topics this recorder does not record are ignored)."""
    deadline = time.monotonic() + max_s
    recorded = node.received_counts()
    want = {}
    for topic, n in expected.items():
        try:
            name = node.resolve_topic_name(topic)
        except Exception:   # not a topic name: nothing to wait for
            continue
        if name in recorded:
            want[name] = n
    while not should_stop() and node.context.ok():
        got = node.received_counts()
        if all(got[t] >= n for t, n in want.items()):
            return True
        if time.monotonic() >= deadline:
            return False
        node.record_pending(0.01)
    return False


def drain_at_stop(executor, node, should_stop) -> None:
    """After the stop signal: record until the counts of ``expected_path`` are in (a
    warning names the topics still short), or, without it, until DRAIN_QUIET_S quiet."""
    expected = node.expected_counts()
    if expected is None:
        drain(executor, node, should_stop=should_stop)
        return
    t0 = time.monotonic()
    if drain_to(node, expected, should_stop=should_stop):
        return
    got = node.received_counts()
    short = {t: (got.get(node.resolve_topic_name(t), 0), n) for t, n in expected.items()
             if got.get(node.resolve_topic_name(t), n) < n}
    node.get_logger().warning(
        f"stopping after {time.monotonic() - t0:.1f} s without every published message: "
        + ", ".join(f"{t} {a} of {b}" for t, (a, b) in short.items()))
