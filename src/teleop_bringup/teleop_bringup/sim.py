"""The single-process reference simulator.

It wires the same :class:`MasterStation`, :class:`SlaveStation`, channel lines and
:class:`Inbox` that the distributed nodes use, in the same order, so a lock-step run of the
nodes must reproduce it bit for bit. Per step k: the master takes the slave sample delivered
by k and steps; its sample goes into the T1 line; then the slave does the same with the T2
line. (The order inside a step is immaterial: each side only sees samples at least one
step old.)

The lines are :class:`~teleop_channel.impairments.ImpairedLine` (directions 0 and 1, the
scenario's ``channel.impairments``), which is exactly a DelayLine while every impairment is
off, so there is one code path. With ``watchdog.in_lockstep`` each side also runs the
link-loss watchdog on the step clock and steps in its safe state while it fires.

Memory: the telemetry rows of :data:`CHUNK` steps at a time become numpy arrays (a chunk),
which go to the ``sinks`` (a CSV writer, a metrics accumulator, ...) and, with ``keep``,
into the run's preallocated trajectory (about 8 bytes per field a step); with
``keep=False`` a run of any length needs the same memory.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from collections.abc import Callable, Iterable

import numpy as np

from teleop_channel.delay import Inbox
from teleop_channel.impairments import ImpairedLine, impairment_params
from teleop_channel.watchdog import Watchdog
from teleop_master.arm_station import make_master_station
from teleop_plants.plant import diverging
from teleop_slave.arm_station import make_slave_station

from teleop_scenario.config import Scenario
from .trajectory import Trajectory, telemetry_layouts

CHUNK = 4096         # steps per chunk handed to the sinks


@dataclass
class RunResult:
    trajectory: Trajectory | None   # None when run with keep=False
    diverged: bool
    diverged_at: float | None     # s
    # what the channel and the receivers did: per direction the ImpairmentCounts and the
    # receiver's stale count; per side the watchdog's entries, safe steps and transitions
    faults: dict = field(default_factory=dict)   # (the per-step safe state: telemetry `safe`)


class _Chunks:
    """Telemetry rows gathered CHUNK steps at a time into arrays, for the sinks and the kept
    trajectory (preallocated for the whole run)."""

    def __init__(self, n: int, controller: str, keep: bool,
                 sinks: Iterable[Callable[[Trajectory], None]], joints: tuple[str, ...] = ()):
        self.sinks, self.controller, self.joints = list(sinks), controller, tuple(joints)
        mt, st = telemetry_layouts(controller, self.joints)
        wm, ws = mt.width, st.width
        self.master = np.empty((n, wm)) if keep else None
        self.slave = np.empty((n, ws)) if keep else None
        self.m_rows: list = []
        self.s_rows: list = []
        self.done = 0

    def add(self, m_tel, s_tel) -> None:
        self.m_rows.append(m_tel)
        self.s_rows.append(s_tel)
        if len(self.m_rows) >= CHUNK:
            self.flush()

    def flush(self) -> None:
        if not self.m_rows:
            return
        m, s = np.array(self.m_rows, dtype=float), np.array(self.s_rows, dtype=float)
        self.m_rows, self.s_rows = [], []
        a, b = self.done, self.done + len(m)
        if self.master is not None:
            self.master[a:b], self.slave[a:b] = m, s
        self.done = b
        chunk = Trajectory.from_arrays(m, s, self.controller, self.joints)
        for sink in self.sinks:
            sink(chunk)

    def trajectory(self) -> Trajectory | None:
        self.flush()
        if self.master is None:
            return None
        return Trajectory.from_arrays(self.master[:self.done], self.slave[:self.done],
                                      self.controller, self.joints)


def run_reference(scenario: Scenario, steps: int | None = None,
                  progress: Callable[[int, int], None] | None = None, *,
                  sinks: Iterable[Callable[[Trajectory], None]] = (),
                  keep: bool = True) -> RunResult:
    """Run the scenario for ``steps`` samples (default: its duration).

    Each chunk of steps goes, as a :class:`Trajectory`, to every callable of ``sinks`` in
    step order; ``keep=False`` keeps no trajectory (``RunResult.trajectory`` is None)."""
    n = scenario.steps if steps is None else steps
    # the stations the scenario declares: 1-DOF plants, or n-joint arms (teleop_scenario.arm)
    master, slave = make_master_station(scenario), make_slave_station(scenario)
    diverged = _divergence(master, slave)
    params = impairment_params(scenario)
    rest_m, rest_s = master.layouts.rest_master_sample(), master.layouts.rest_slave_sample()
    to_slave = ImpairedLine(scenario.d1, params, 0, rest_m)
    to_master = ImpairedLine(scenario.d2, params, 1, rest_s)
    slave_inbox, master_inbox = Inbox(rest_m), Inbox(rest_s)
    slave_inbox.extend(to_slave.opening(rest_m))
    master_inbox.extend(to_master.opening(rest_s))
    watch = scenario.watchdog_in_lockstep
    wd_m = Watchdog.for_lockstep(scenario.watchdog_timeout, scenario.dt, scenario.d2)
    wd_s = Watchdog.for_lockstep(scenario.watchdog_timeout, scenario.dt, scenario.d1)
    chunks = _Chunks(n, scenario.controller, keep, sinks, getattr(master, "joints", ()))
    diverged_at = None
    for k in range(n):
        remote = master_inbox.take(k)
        m_safe = wd_m.observe(k, remote.k) if watch else False
        m_sample, m_tel = master.step(k, remote, m_safe)
        slave_inbox.extend(to_slave.send(m_sample))
        remote = slave_inbox.take(k)
        s_safe = wd_s.observe(k, remote.k) if watch else False
        s_sample, s_tel = slave.step(k, remote, s_safe)
        master_inbox.extend(to_master.send(s_sample))
        chunks.add(m_tel, s_tel)
        if diverged(m_tel, s_tel):
            diverged_at = m_tel.t
            break
        if progress is not None and k % 1000 == 0:
            progress(k, n)
    trajectory = chunks.trajectory()
    faults = {
        "master_to_slave": dict(to_slave.counts.as_dict(), rx_stale=slave_inbox.stale),
        "slave_to_master": dict(to_master.counts.as_dict(), rx_stale=master_inbox.stale),
    }
    if watch:
        for side, wd in (("master", wd_m), ("slave", wd_s)):
            faults[f"{side}_watchdog"] = {
                "entries": wd.entries, "safe_steps": wd.safe_steps,
                "transitions": [(int(t.time), t.safe) for t in wd.transitions]}
    return RunResult(trajectory, diverged_at is not None, diverged_at, faults)


def _divergence(master, slave) -> Callable:
    """The stop criterion on a step's telemetry: |state| or |torque| > 1e3 or not finite
    (every joint's, for arms: the stations' ``watched`` fields)."""
    if not hasattr(master, "watched"):
        return lambda m, s: diverging(m.x_m, m.v_m, s.x_s, s.v_s, m.tau_m, s.tau_s)
    wm, ws = master.watched, slave.watched
    return lambda m, s: diverging(*(getattr(m, f) for f in wm), *(getattr(s, f) for f in ws))
