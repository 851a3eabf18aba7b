"""The single-process reference simulator.

It wires the same :class:`MasterStation`, :class:`SlaveStation`, :class:`DelayLine` and
:class:`Inbox` that the distributed nodes use, in the same order, so a lock-step run of the
nodes must reproduce it bit for bit. Per step k: the master takes the slave sample delivered
by k and steps; its sample goes into the T1 line; then the slave does the same with the T2
line. (The order inside a step is immaterial: each side only sees samples at least one
step old.)
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from teleop_channel.delay import DelayLine, Inbox
from teleop_channel.layouts import rest_master_sample, rest_slave_sample
from teleop_master.station import MasterStation
from teleop_plants.plant import diverging
from teleop_slave.station import SlaveStation

from teleop_scenario.config import Scenario
from .trajectory import Trajectory



@dataclass
class RunResult:
    trajectory: Trajectory
    diverged: bool
    diverged_at: float | None     # s


def run_reference(scenario: Scenario, steps: int | None = None,
                  progress: Callable[[int, int], None] | None = None) -> RunResult:
    """Run the scenario for ``steps`` samples (default: its duration)."""
    n = scenario.steps if steps is None else steps
    master, slave = MasterStation(scenario.master_params()), SlaveStation(scenario.slave_params())
    to_slave, to_master = DelayLine(scenario.d1), DelayLine(scenario.d2)
    slave_inbox, master_inbox = Inbox(rest_master_sample()), Inbox(rest_slave_sample())
    slave_inbox.add(to_slave.opening(rest_master_sample()))
    master_inbox.add(to_master.opening(rest_slave_sample()))
    m_rows, s_rows = [], []
    diverged_at = None
    for k in range(n):
        m_sample, m_tel = master.step(k, master_inbox.take(k))
        slave_inbox.add(to_slave.send(m_sample))
        s_sample, s_tel = slave.step(k, slave_inbox.take(k))
        master_inbox.add(to_master.send(s_sample))
        m_rows.append(m_tel)
        s_rows.append(s_tel)
        if diverging(m_tel.x_m, m_tel.v_m, s_tel.x_s, s_tel.v_s, m_tel.tau_m, s_tel.tau_s):
            diverged_at = m_tel.t
            break
        if progress is not None and k % 1000 == 0:
            progress(k, n)
    return RunResult(Trajectory.from_rows(m_rows, s_rows), diverged_at is not None, diverged_at)
