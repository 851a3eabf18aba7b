"""Small pieces every teleop node shares: the start gate, the summary file, the main loop."""
from __future__ import annotations

import json
import signal
import sys
import time
from typing import Any, Callable, Iterable

EXIT_OK, EXIT_CONFIG, EXIT_STALLED, EXIT_DIVERGED = 0, 2, 3, 4


def gate_open(publishers: Iterable[tuple[Any, int]], subscriptions: Iterable[Any]) -> bool:
    """True once every (publisher, n) has n subscribers and every subscription a publisher.

    Lock-step runs publish nothing before this: a reliable volatile writer only delivers to
    readers it has matched, so starting earlier could lose the first samples."""
    return (all(p.get_subscription_count() >= n for p, n in publishers)
            and all(s.get_publisher_count() >= 1 for s in subscriptions))


def write_summary(path: str, summary: dict) -> None:
    if path:
        with open(path, "w") as fh:
            json.dump(summary, fh, indent=1, sort_keys=True)


def progress_line(k: int, steps: int) -> None:
    """A machine-readable progress line the launcher turns into a progress bar."""
    print(f"PROGRESS {k} {steps}", flush=True)


def run_node(make_node: Callable[[], Any], args: list[str] | None = None) -> int:
    """rclpy.init, build, spin until the node says it is done, shut down; the exit status.

    SIGTERM is turned into the same clean stop as Ctrl-C."""
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from teleop_scenario.config import ConfigError

    rclpy.init(args=args)
    node = None
    signal.signal(signal.SIGTERM, _raise_interrupt)
    try:
        try:
            node = make_node()
        except ConfigError as err:
            print(f"error: {err}", file=sys.stderr, flush=True)
            return EXIT_CONFIG
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while rclpy.ok() and not node.done:
            executor.spin_once(timeout_sec=0.1)
        node.finish()
        return node.exit_code
    except (KeyboardInterrupt, ExternalShutdownException):
        if node is not None:
            try:
                node.finish()
            except Exception:   # the context may already be shut down: nothing to wait for
                pass
        return 130
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


def _raise_interrupt(signum, frame):
    """SIGTERM ends a node the way Ctrl-C does."""
    raise KeyboardInterrupt


def wait_acked(publishers: Iterable[Any], timeout: float = 5.0) -> bool:
    """Wait until every reliable subscriber acknowledged what we published."""
    from rclpy.duration import Duration
    deadline = time.monotonic() + timeout
    ok = True
    for p in publishers:
        left = max(0.0, deadline - time.monotonic())
        ok = p.wait_for_all_acked(Duration(seconds=left)) and ok
    return ok
