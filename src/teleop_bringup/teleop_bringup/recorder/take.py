"""How the recorder takes messages off its subscriptions (teleop_bringup.recorder.node).

One executor wake-up per message costs several times the recording itself (the rclpy
executor rebuilds its wait set each time), so the recorder takes every message already
queued at each wake-up (``SubscriptionTaker.take_pending``), and its ``main()`` waits on
the subscriptions alone (``SubscriptionTaker.wait``: one rcl wait set, made once,
teleop_channel.rclpy_private.SubscriptionWaiter) instead
of spinning the executor, which also polls the node's services and rebuilds its wait set
in Python.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

__all__ = ["TAKE_BATCH", "SubscriptionTaker"]

# Messages taken straight from the subscriptions per wake-up (see take_pending).
TAKE_BATCH = 2000

Handler = Callable[[str, bytes, dict], None]


class SubscriptionTaker:
    """Raw subscriptions taken directly: each entry is (topic, subscription, handler),
    the handler called as ``handler(topic, serialized bytes, message info)``."""

    def __init__(self, context: Any):
        self._context = context
        self._entries: list[tuple[str, Any, Handler]] = []
        self._lock = threading.Lock()
        self._waiter = None

    def add(self, topic: str, subscription: Any, handler: Handler) -> None:
        """Take ``subscription``'s messages for ``topic`` (in the order added)."""
        self._entries.append((topic, subscription, handler))
        self._waiter = None

    def take_pending(self) -> None:
        """Hand what is waiting on the subscriptions to their handlers, up to TAKE_BATCH
        messages: topic by topic until each is empty, again while anything came.

        Each is handled when taken, as the executor's callback would have been, so log
        times stay in write order. A second thread (multi-threaded executor) finding a
        batch in progress leaves it alone.
        """
        if not self._lock.acquire(blocking=False):
            return
        try:
            taken = 0
            while taken < TAKE_BATCH:
                before = taken
                for topic, sub, handler in self._entries:
                    handle, msg_type = sub.handle, sub.msg_type
                    while taken < TAKE_BATCH:
                        try:
                            with handle:
                                item = handle.take_message(msg_type, True)
                        except Exception:   # destroyed or shut down: the executor's business
                            return
                        if item is None:
                            break
                        handler(topic, item[0], item[1])
                        taken += 1
                if taken == before:
                    return
        finally:
            self._lock.release()

    def wait(self, timeout_sec: float) -> None:
        """Wait up to ``timeout_sec`` for a message on any of the subscriptions."""
        if self._waiter is None:
            from teleop_channel.rclpy_private import SubscriptionWaiter
            self._waiter = SubscriptionWaiter(self._context, [s for _, s, _ in self._entries])
        self._waiter.wait(timeout_sec)
