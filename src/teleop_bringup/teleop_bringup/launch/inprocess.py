"""The distributed system in one process: the three nodes and the recorder on one executor.

Used by the integration tests and the benchmarks; each call has its own rclpy Context, so
runs do not see each other. The nodes are exactly those the launcher starts as processes.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from collections.abc import Callable

from teleop_channel import topics
from teleop_scenario.config import Scenario


@dataclass
class InProcessRun:
    bag: Path
    sent: dict[str, int]
    received: dict[str, int]
    wall_time: float
    summaries: dict = None    # each node's summary() at the end (counters, guards, ...)


def scenario_parameters(scenario: Scenario):
    from rclpy.parameter import Parameter
    return [Parameter(k, value=v) for k, v in scenario.to_flat().items()]


def run_inprocess(scenario: Scenario, bag: str | Path, *, mode: str = "lockstep",
                  timeout: float = 120.0, record: bool = True,
                  extra_nodes: Callable[[Any], list] | None = None,
                  run_id: str | None = None) -> InProcessRun:
    """Run the scenario; ``extra_nodes(context)`` may add nodes to the same executor (tests
    inject faults with them; each must have a ``sent`` dict of messages per topic, counted
    as published). ``run_id``: the run id every node gets; default a random one (so two
    in-process runs on one ROS domain cannot mix), or none when ``extra_nodes`` are given
    (their messages, which carry no run id, must reach the receivers' guards)."""
    if run_id is None:
        import secrets
        run_id = "" if extra_nodes is not None else secrets.token_hex(8)
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from teleop_channel.relay_node import RelayNode
    from teleop_master.master_node import MasterNode
    from teleop_slave.slave_node import SlaveNode

    from teleop_bringup.recorder.node import RecorderNode

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    nodes = []
    try:
        common = scenario_parameters(scenario) + [
            Parameter("mode", value=mode), Parameter("run_id", value=run_id),
            Parameter("recorders", value=1 if record else 0)]
        master = MasterNode(context=ctx, parameter_overrides=common)
        slave = SlaveNode(context=ctx, parameter_overrides=common)
        relay = RelayNode(context=ctx, parameter_overrides=common)
        nodes = [master, slave, relay]
        recorder = None
        if record:
            recorder = RecorderNode(context=ctx, parameter_overrides=[
                Parameter("bag_path", value=str(bag)),
                Parameter("topics", value=list(topics.ALL_TOPICS)),
                Parameter("durability", value="transient_local"),
                Parameter("run_id", value=run_id)])
            nodes.append(recorder)
        extras = list(extra_nodes(ctx)) if extra_nodes is not None else []
        nodes += extras
        executor = SingleThreadedExecutor(context=ctx)
        for n in nodes:
            executor.add_node(n)
        start = time.monotonic()
        deadline = start + timeout
        while not (master.done and slave.done and relay.done):
            failed = [n.get_name() for n in (master, slave, relay) if n.exit_code != 0]
            if failed:
                raise RuntimeError(f"in-process run failed: {', '.join(failed)} stopped")
            if time.monotonic() > deadline:
                raise TimeoutError(f"in-process run did not finish in {timeout:g} s "
                                   f"(master at step {master.k}, slave at {slave.k})")
            executor.spin_once(timeout_sec=0.05)
        wall = time.monotonic() - start
        for n in extras:                   # the run is over: they publish no more
            executor.remove_node(n)
        for n in (master, slave, relay):   # final telemetry, acknowledged, as in a process
            n.finish()
        def published() -> dict[str, int]:
            # recomputed while waiting: a callback already taken by the executor may still
            # publish after its node left it
            out: dict[str, int] = {}
            for n in (master, slave, relay):
                out.update(n.summary()["sent"])
            for n in extras:
                for topic, count in n.sent.items():
                    out[topic] = out.get(topic, 0) + count
            return out
        sent = published()
        received: dict[str, int] = {}
        if recorder is not None:
            while recorder.received_counts() != sent and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.05)
                sent = published()
            received = dict(recorder.received_counts())
            recorder.finish()
        settle = time.monotonic() + 0.2    # let the nodes take what is still in flight
        while time.monotonic() < settle:
            executor.spin_once(timeout_sec=0.02)
        summaries = {n.get_name(): n.summary() for n in (master, slave, relay)}
        if recorder is not None:
            summaries["teleop_recorder"] = {"foreign": dict(recorder.foreign_counts())}
        return InProcessRun(Path(bag), sent, received, wall, summaries)
    finally:
        for n in nodes:
            n.destroy_node()
        rclpy.try_shutdown(context=ctx)
