"""The single-process reference simulator.

It drives the same data path the distributed nodes run: a
:class:`~teleop_channel.station_core.StationCore` per side (guard, inbox, watchdog,
station, counters, divergence) and a :class:`~teleop_channel.relay_core.RelayCore` per
direction (guard, delay line, impairments), so a lock-step run of the nodes must reproduce
it bit for bit. Per step k: the master steps with the slave sample delivered by k; its
sample goes through the T1 direction to the slave's core; then the slave does the same
through T2. Each side computes every step its inbox covers before the other one runs (up
to D steps ahead, as the nodes do; each side only sees samples at least D steps old, so
the schedule is immaterial); the rows are paired step by step for the sinks, and the run
ends with the first step that diverged, on either side. The cores are handed rows here
(RelayCore.send, StationCore.deliver: the channel's own deliveries, which need no
receiver's guard), the nodes serialized messages.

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

import struct
from collections import deque
from itertools import chain
from dataclasses import dataclass, field
from collections.abc import Callable, Iterable

import numpy as np

from teleop_channel.relay_core import RelayCore
from teleop_channel.station_core import Station, StationCore
from teleop_master.arm_station import make_master_station
from teleop_slave.arm_station import make_slave_station

from teleop_scenario.config import Scenario
from teleop_runs.trajectory import Trajectory, telemetry_layouts

CHUNK = 4096         # steps per chunk handed to the sinks
BATCH = 64           # telemetry rows turned into array rows at a time


@dataclass
class RunResult:
    trajectory: Trajectory | None   # None when run with keep=False
    diverged: bool
    diverged_at: float | None     # s
    # what the channel and the receivers did: per direction the ImpairmentCounts and the
    # receiver's stale count; per side the watchdog's entries, safe steps and transitions
    # (of every step computed: in a run that diverged, up to D steps past the divergence)
    faults: dict = field(default_factory=dict)   # (the per-step safe state: telemetry `safe`)


class _Chunks:
    """Telemetry rows gathered CHUNK steps at a time into arrays, for the sinks and the kept
    trajectory (preallocated for the whole run).

    The rows become array rows BATCH at a time, so their objects are freed soon after they
    were made (a small working set: the stations' new rows reuse warm memory)."""

    def __init__(self, n: int, controller: str, keep: bool,
                 sinks: Iterable[Callable[[Trajectory], None]], joints: tuple[str, ...] = ()):
        self.sinks, self.controller, self.joints = list(sinks), controller, tuple(joints)
        mt, st = telemetry_layouts(controller, self.joints)
        wm, ws = self.wm, self.ws = mt.width, st.width
        self.master = np.empty((n, wm)) if keep else None
        self.slave = np.empty((n, ws)) if keep else None
        self.m_rows: list = []          # rows not yet in the chunk's arrays (< BATCH)
        self.s_rows: list = []
        self._m = self._s = None        # the chunk being filled: arrays of CHUNK rows
        self.filled = 0                 # rows in it
        self.done = 0                   # rows handed over

    def take(self, m_rows: deque, s_rows: deque, n: int) -> None:
        """The next ``n`` rows of each deque, in step order; every CHUNK rows a chunk."""
        while n > 0:
            gathered = len(self.m_rows)
            room = min(n, BATCH - gathered, CHUNK - self.filled - gathered)
            self.m_rows.extend([m_rows.popleft() for _ in range(room)])
            self.s_rows.extend([s_rows.popleft() for _ in range(room)])
            n -= room
            gathered += room
            if gathered >= BATCH or self.filled + gathered >= CHUNK:
                self._convert()

    def _convert(self) -> None:
        """The gathered rows into the chunk's arrays; a full chunk to the sinks."""
        rows = len(self.m_rows)
        if not rows:
            return
        if self._m is None:
            self._m, self._s = np.empty((CHUNK, self.wm)), np.empty((CHUNK, self.ws))
        a, b = self.filled, self.filled + rows      # b <= CHUNK (take)
        self._m[a:b], self._s[a:b] = _array(self.m_rows, self.wm), _array(self.s_rows, self.ws)
        self.m_rows, self.s_rows = [], []
        self.filled = b
        if b == CHUNK:
            self._hand()

    def _hand(self) -> None:
        """The chunk's rows to the kept trajectory and, as a Trajectory, to the sinks."""
        m, s = self._m[:self.filled], self._s[:self.filled]
        self._m = self._s = None
        a, b = self.done, self.done + self.filled
        self.filled = 0
        if self.master is not None:
            self.master[a:b], self.slave[a:b] = m, s
        self.done = b
        chunk = Trajectory.from_arrays(m, s, self.controller, self.joints)
        for sink in self.sinks:
            sink(chunk)

    def flush(self) -> None:
        """Every row taken so far to the sinks (a last, shorter chunk)."""
        self._convert()
        if self.filled:
            self._hand()

    def trajectory(self) -> Trajectory | None:
        self.flush()
        if self.master is None:
            return None
        return Trajectory.from_arrays(self.master[:self.done], self.slave[:self.done],
                                      self.controller, self.joints)


def _array(rows: list, width: int) -> np.ndarray:
    """np.array(rows, dtype=float) of rows of ``width`` values (the same float64 of each
    value; read-only), at a fraction of its cost: one native struct.pack of them all,
    which refuses any other number of values."""
    n = len(rows) * width
    pack = _PACK.get(n)
    if pack is None:
        pack = _PACK[n] = struct.Struct(f"{n}d").pack
    return np.frombuffer(pack(*chain.from_iterable(rows)), dtype=float).reshape(len(rows),
                                                                               width)


_PACK: dict = {}     # values per batch -> its packer


def run_reference(scenario: Scenario, steps: int | None = None,
                  progress: Callable[[int, int], None] | None = None, *,
                  sinks: Iterable[Callable[[Trajectory], None]] = (),
                  keep: bool = True) -> RunResult:
    """Run the scenario for ``steps`` samples (default: its duration).

    Each chunk of steps goes, as a :class:`Trajectory`, to every callable of ``sinks`` in
    step order; ``keep=False`` keeps no trajectory (``RunResult.trajectory`` is None)."""
    # the stations the scenario declares: 1-DOF plants, or n-joint arms (teleop_scenario.arm)
    return run_stations(make_master_station(scenario), make_slave_station(scenario), scenario,
                        steps, progress, sinks=sinks, keep=keep)


def run_stations(master_station: Station, slave_station: Station, scenario: Scenario,
                 steps: int | None = None,
                 progress: Callable[[int, int], None] | None = None, *,
                 sinks: Iterable[Callable[[Trajectory], None]] = (),
                 keep: bool = True) -> RunResult:
    """:func:`run_reference` with stations built by the caller (e.g. a master whose hand
    adds an excitation: the transparency Bode), on the scenario's channel and watchdog.

    Parameters
    ----------
    master_station, slave_station : Station
        The two sides (teleop_channel.station_core.Station), not yet stepped.
    scenario : Scenario
        The channel (delays D1, D2, impairments), the watchdog and the run's length.
    steps, progress, sinks, keep
        As for :func:`run_reference`.
    """
    n = scenario.steps if steps is None else steps
    master = StationCore(master_station, scenario, "master", steps=n)
    slave = StationCore(slave_station, scenario, "slave", steps=n)
    to_slave = RelayCore(scenario, 0, lockstep=True)
    to_master = RelayCore(scenario, 1, lockstep=True)
    slave.deliver(to_slave.opening_rows())
    master.deliver(to_master.opening_rows())
    chunks = _Chunks(n, scenario.controller, keep, sinks, master.station.joints)
    rows: dict = {"master": deque(), "slave": deque()}     # computed, not yet paired
    k, end = 0, n
    while k < end:
        moved = False
        for core, line, peer in ((master, to_slave, slave), (slave, to_master, master)):
            samples, tel = core.advance()
            rows[core.side].extend(tel)
            if samples:
                moved = True
                peer.deliver(line.send(samples))
        if not moved:       # a delay line always covers the next D steps
            raise RuntimeError(f"lock-step stalled at step {k}")
        # the run ends with the first step that diverged, on either side
        hit = min((c for c in (master, slave) if c.diverged_at is not None),
                  key=lambda c: c.k, default=None)
        end = n if hit is None else hit.k
        ready = min(len(rows["master"]), len(rows["slave"]), end - k)
        # the rows of steps k .. k + ready - 1 to the chunks, progress(j, n) right after the
        # row of each step j that is a multiple of 1000 (but the diverged run's last)
        stop = k + ready
        if progress is not None:
            for j in range(-(-k // 1000) * 1000, stop, 1000):
                if hit is None or j < end - 1:
                    chunks.take(rows["master"], rows["slave"], j + 1 - k)
                    progress(j, n)
                    k = j + 1
        chunks.take(rows["master"], rows["slave"], stop - k)
        k = stop
    trajectory = chunks.trajectory()
    faults = {
        "master_to_slave": dict(to_slave.counts.as_dict(), rx_stale=slave.stale),
        "slave_to_master": dict(to_master.counts.as_dict(), rx_stale=master.stale),
    }
    if scenario.watchdog_in_lockstep:
        for side, core in (("master", master), ("slave", slave)):
            wd = core.watchdog
            faults[f"{side}_watchdog"] = {
                "entries": wd.entries, "safe_steps": wd.safe_steps,
                "transitions": [(int(t.time), t.safe) for t in wd.transitions]}
    diverged_at = None if hit is None else hit.diverged_at
    return RunResult(trajectory, hit is not None, diverged_at, faults)

