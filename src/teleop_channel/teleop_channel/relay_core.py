"""One direction of the channel relay's data path, ROS-free: what the relay node, the
reference simulator and the fault runs all drive.

A :class:`RelayCore` takes the samples one station sends, checks them (the wire's checks,
then a :class:`~teleop_channel.guard.SampleGuard`) and returns what the other station is
delivered:

* lock-step: :meth:`RelayCore.forward` turns a serialized sample message into the
  serialized delivery message, stamped by an
  :class:`~teleop_channel.impairments.ImpairedLine` (k + D plus any jitter; a lost sample
  becomes a tick); :meth:`RelayCore.send` does the same on decoded rows (the reference
  simulator). With every impairment off a batch of consecutive samples is forwarded with
  array operations: the same checks, bytes and counters as row by row, at a tenth of the
  cost (the relay is on the critical path of every round).
* real time: :meth:`RelayCore.admit` and :meth:`RelayCore.queue` put each sample (and
  its impaired copies, :class:`~teleop_channel.impairments.RealtimeImpairer`) into a
  :class:`~teleop_channel.release.ReleaseQueue`; :meth:`RelayCore.release` returns the
  message of everything due.
"""
from __future__ import annotations

import operator
import threading
from typing import Any

from teleop_plants import layouts
from teleop_scenario.arm import layouts_for

from . import codec
from .guard import SampleGuard
from .impairments import ImpairedLine, RealtimeImpairer, impairment_params
from .node_log import foreign_warning, throttled_warning
from .release import ReleaseQueue
from .station_core import NullLog
from .wire import wire_checked, wire_encode, wire_encode_rows

DIRECTIONS = ("master_to_slave", "slave_to_master")


class RelayCore:
    """One direction of the channel: admission, delay line or release queue, impairments,
    encoding, and its counters.

    Parameters
    ----------
    scenario : teleop_scenario.config.Scenario
        The run (delays, impairments, dt, steps).
    index : int
        0: master to slave (T1), 1: slave to master (T2); also the impairments' stream.
    lockstep : bool
        Lock-step (stamped deliveries) or real time (released at stamp + T).
    run_id : str
        Only messages of this run are taken (others are counted as ``foreign``).
    log : logger, optional
        Where warnings go (default: nowhere).
    topic : str
        The input's name in log lines.
    """

    def __init__(self, scenario, index: int, *, lockstep: bool, run_id: str = "",
                 log: Any = None, topic: str = ""):
        lay = layouts_for(scenario)     # the controller's layouts (per joint for arms)
        self.index, self.name = index, DIRECTIONS[index]
        self.lockstep, self.run_id, self.topic = lockstep, run_id, topic
        self.log = log if log is not None else NullLog()
        if index == 0:
            self.in_layout, self.out_layout = lay.master_sample, lay.master_delivery
            self.rest, delay, steps = lay.rest_master_sample(), "T1", scenario.d1
        else:
            self.in_layout, self.out_layout = lay.slave_sample, lay.slave_delivery
            self.rest, delay, steps = lay.rest_slave_sample(), "T2", scenario.d2
        delay_s = scenario.values["channel"][delay]
        params = impairment_params(scenario)
        self.delay_steps = steps
        self.line = ImpairedLine(steps, params, index, self.rest)
        self.impairer = RealtimeImpairer(params, index, scenario.dt, delay_s)
        self.guard = SampleGuard(sequential=lockstep, max_ahead=int(round(1.0 / scenario.dt)))
        self.releases = ReleaseQueue(delay_s)
        self._lock = threading.Lock()   # real time: the release queue
        self.received = 0      # samples admitted
        self.forwarded = 0     # samples delivered
        self.rejected = 0      # malformed messages (the guard counts refused indices)
        self.foreign = 0       # messages of another run, dropped
        self.last_k = -1       # the newest sample admitted

    @property
    def counts(self):
        """The impairments' counters (the delay line's or the real-time impairer's)."""
        return self.line.counts if self.lockstep else self.impairer.counts

    def stats(self) -> tuple[float, ...]:
        """This direction's part of a ChannelTelemetry row (after the last indices)."""
        c = self.counts
        return (float(self.received), float(self.forwarded), float(c.lost),
                float(c.jittered), float(c.reordered), float(c.duplicated),
                float(self.rejected + self.guard.rejected))

    def on_foreign(self, theirs: str) -> None:
        """Count (and warn about) a message of another run (run id ``theirs``)."""
        self.foreign += 1
        foreign_warning(self.log, self.topic, theirs, self.run_id)

    # -- admission ----------------------------------------------------------------------
    def _checked(self, raw):
        """(flat values, rows) of a serialized sample message after the wire's checks;
        None (counted) for another run's or a malformed message."""
        try:
            return wire_checked(self.in_layout, raw, self.run_id, self.on_foreign)
        except codec.DecodeError as err:
            self.rejected += 1
            throttled_warning(self.log, (id(self), "decode"),
                              f"{self.topic}: dropped a message: {err}")
            return None

    def admit(self, raw) -> list:
        """The samples of a serialized message that pass the wire's checks and the guard
        (refusals counted and warned about)."""
        checked = self._checked(raw)
        if checked is None:
            return []
        return self._guarded(codec.rows_from_flat(self.in_layout, *checked))

    def _guarded(self, samples) -> list:
        admitted = [s for s in samples if self.guard.admit(s)]
        if len(admitted) != len(samples):
            throttled_warning(self.log, (id(self), "rows"), lambda: (
                f"{self.topic}: dropped {len(samples) - len(admitted)} sample(s): stale, "
                f"duplicate or out-of-sequence step index"))
        self.received += len(admitted)
        if admitted:
            self.last_k = max(self.last_k, int(admitted[-1].k))
        return admitted

    # -- lock-step ----------------------------------------------------------------------
    def opening_rows(self) -> list:
        """Lock-step: the deliveries that open the channel (a tick covering 0 .. D - 1)."""
        return self.line.opening(self.rest)

    def opening(self) -> bytes:
        """Lock-step: the message that opens the channel (:meth:`opening_rows`)."""
        return wire_encode_rows(self.out_layout, self.opening_rows(), self.run_id)

    def send(self, samples) -> list:
        """Lock-step: the deliveries that may be released after ``samples`` (decoded
        rows) passed the guard and the delay line."""
        fast = self._send_run(samples)
        if fast is not None:
            return fast
        return self._stamped(self._guarded(samples))

    def _send_run(self, samples) -> list | None:
        """:meth:`send` with every impairment off, for samples that are exactly the next
        ones (every run's shape): the same deliveries and counters without the per-sample
        checks; None, with nothing done, for anything else (then row by row)."""
        if self.line.enabled or not samples:
            return None
        ks = [s.k for s in samples]
        if not self.guard.admit_consecutive(ks):
            return None
        first, n = int(ks[0]), len(ks)
        steps = self.line.send_run(first, n)
        if steps is None:       # the guard and the line always agree on the order
            raise RuntimeError(f"{self.name}: delay line out of step with the guard")
        new = tuple.__new__       # Delivery(k + D, True, sample) without its constructor
        rows = [new(layouts.Delivery, (k + steps, True, s))
                for k, s in zip(range(first, first + n), samples)]
        self.received += n
        self.last_k = max(self.last_k, first + n - 1)
        self.forwarded += n
        return rows

    def _stamped(self, admitted) -> list:
        line = self.line
        rows = [row for s in admitted for row in line.send(s)]
        self.forwarded += sum(1 for r in rows if r.valid)
        return rows

    def forward(self, raw) -> tuple[bytes | None, int]:
        """Lock-step: (the serialized delivery message, or None if there is nothing to
        deliver; how many samples were admitted) for a serialized sample message."""
        checked = self._checked(raw)
        if checked is None:
            return None, 0
        fast = self._forward_run(*checked)
        if fast is not None:
            return fast
        admitted = self._guarded(codec.rows_from_flat(self.in_layout, *checked))
        rows = self._stamped(admitted)
        return (wire_encode_rows(self.out_layout, rows, self.run_id) if rows else None,
                len(admitted))

    def _forward_run(self, data, n: int) -> tuple[bytes, int] | None:
        """With every impairment off, a batch of consecutive samples at once (module
        doc); None, with nothing done, for anything else (then row by row)."""
        if self.line.enabled:
            return None
        w = self.in_layout.width
        ks = data[0::w]
        # consecutive: integers (checked) strictly increasing over a span of n - 1
        if n == 0 or ks[-1] - ks[0] != n - 1 or not all(map(operator.lt, ks, ks[1:])):
            return None
        if not self.guard.admit_run(ks[0], n):
            return None
        steps = self.line.send_run(int(ks[0]), n)
        if steps is None:       # the guard and the line always agree on the order
            raise RuntimeError(f"{self.name}: delay line out of step with the guard")
        out = codec.delivered_flat(data, n, w, steps)
        self.received += n
        self.last_k = max(self.last_k, int(ks[-1]))
        self.forwarded += n
        return wire_encode(self.out_layout, out, n, self.run_id), n

    # -- real time ----------------------------------------------------------------------
    def queue(self, admitted, arrival: float) -> None:
        """Real time: queue each admitted sample (and its impaired copies) for release;
        ``arrival``: when the message arrived (s, system clock)."""
        with self._lock:
            for s in admitted:
                for extra in self.impairer.decide(s).extra_delays:
                    self.releases.push(s, arrival, extra)

    def next_release(self) -> float | None:
        """Real time: the earliest queued release time (s, system clock), or None."""
        with self._lock:
            return self.releases.next_release()

    def release(self, now: float) -> tuple[bytes | None, int]:
        """Real time: (the delivery message of every sample due at ``now``, or None;
        how many it holds)."""
        with self._lock:
            due = self.releases.pop_due(now)
        if not due:
            return None, 0
        rows = [layouts.Delivery(-1, True, s) for s in due]
        self.forwarded += len(due)
        for s in due:
            self.impairer.released(s.k)
        return wire_encode_rows(self.out_layout, rows, self.run_id), len(due)

    def ready_message(self) -> bytes:
        """Real time: the empty delivery message that opens the run at the station."""
        return wire_encode(self.out_layout, (), 0, self.run_id)
