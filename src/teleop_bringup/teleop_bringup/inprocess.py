"""The distributed system in one process: the three nodes and the recorder on one executor.

Used by the integration tests and the benchmarks; each call has its own rclpy Context, so
runs do not see each other. The nodes are exactly those the launcher starts as processes.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from teleop_channel import topics
from teleop_scenario.config import Scenario


@dataclass
class InProcessRun:
    bag: Path
    sent: dict[str, int]
    received: dict[str, int]
    wall_time: float


def scenario_parameters(scenario: Scenario):
    from rclpy.parameter import Parameter
    return [Parameter(k, value=v) for k, v in scenario.to_flat().items()]


def run_inprocess(scenario: Scenario, bag: str | Path, *, mode: str = "lockstep",
                  timeout: float = 120.0, record: bool = True) -> InProcessRun:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from teleop_channel.relay_node import RelayNode
    from teleop_master.master_node import MasterNode
    from teleop_slave.slave_node import SlaveNode

    from .recorder_node import RecorderNode

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    nodes = []
    try:
        common = scenario_parameters(scenario) + [
            Parameter("mode", value=mode),
            Parameter("recorders", value=1 if record else 0)]
        master = MasterNode(context=ctx, parameter_overrides=common)
        slave = SlaveNode(context=ctx, parameter_overrides=common)
        relay = RelayNode(context=ctx, parameter_overrides=common)
        nodes = [master, slave, relay]
        recorder = None
        if record:
            recorder = RecorderNode(context=ctx, parameter_overrides=[
                Parameter("bag_path", value=str(bag)),
                Parameter("topics", value=list(topics.ALL_TOPICS))])
            nodes.append(recorder)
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
        sent: dict[str, int] = {}
        for n in (master, slave, relay):
            sent.update(n.summary()["sent"])
        received: dict[str, int] = {}
        if recorder is not None:
            want = dict(sent)
            while recorder.received_counts() != want and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.05)
            received = dict(recorder.received_counts())
            recorder.finish()
        return InProcessRun(Path(bag), sent, received, wall)
    finally:
        for n in nodes:
            n.destroy_node()
        rclpy.try_shutdown(context=ctx)
