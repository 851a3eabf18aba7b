"""The executor every teleop node spins (run_loop.run_node): rclpy's EventsExecutor, or the
SingleThreadedExecutor the benchmarks compare against ($TELEOP_EXECUTOR)."""
from __future__ import annotations

import os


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
