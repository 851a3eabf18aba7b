"""The one place that reaches into rclpy's internals, and why.

A real-time loop must be the only Python thread of its process that runs while it steps:
a second one (the executor running subscription callbacks) holds the interpreter lock for
its callbacks, and the loop, woken at its deadline, waits for it: up to the switch
interval at every step, and for as long as that thread is preempted (traced: 5,052 such
waits in 12 s for the master's loop, p99 880 us per step). So in real time the stations'
and the relay's subscriptions are taken by their real-time thread (take_all, a
SubscriptionWaiter), and no executor is given them. rclpy has no public API for any of
this: hiding a subscription from the executors edits the node's private list of
subscriptions (``node._subscriptions``), taking a message without an executor uses the
subscription handle's ``take_message``, and waiting outside the interpreter lock builds an
rcl wait set from ``rclpy.impl.implementation_singleton``. Checked against rclpy 7.1
(ROS 2 Jazzy); test/test_realtime_design.py exercises every one of them.
"""
from __future__ import annotations

import time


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
