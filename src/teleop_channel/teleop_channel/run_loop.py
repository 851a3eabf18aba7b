"""A node process's life: the start gate, the launcher's control lines, --help, and the main
loop (rclpy.init, build, spin until done, finish, shut down)."""
from __future__ import annotations

import sys
import time
from typing import Any
from collections.abc import Callable, Iterable

from .executor import make_executor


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


def wait_acked(publishers: Iterable[Any], timeout: float = 5.0) -> bool:
    """Wait until every reliable subscriber acknowledged what we published."""
    from rclpy.duration import Duration
    deadline = time.monotonic() + timeout
    ok = True
    for p in publishers:
        left = max(0.0, deadline - time.monotonic())
        ok = p.wait_for_all_acked(Duration(seconds=left)) and ok
    return ok
