"""A plant station's data path, ROS-free: what the master and slave nodes, the reference
simulator and the fault runs all drive.

A :class:`StationCore` owns one side's receiver and stepping: the deliveries' admission
(the wire's checks, then a :class:`~teleop_channel.guard.DeliveryGuard`), the
:class:`~teleop_channel.delay.Inbox`, the link-loss
:class:`~teleop_channel.watchdog.Watchdog`, the :class:`Station` (the pure control code),
the receiver's counters in the telemetry rows and the divergence check. It publishes
nothing: the caller moves what it returns.

* lock-step: :meth:`StationCore.admit` (serialized bytes, checked) or
  :meth:`StationCore.deliver` (the reference simulator's deliveries) fill the inbox;
  :meth:`StationCore.advance` computes every step the inbox covers (at most ``cap``) and
  returns the samples and telemetry rows. The result depends on the data only, never on
  how the deliveries were batched.
* real time: :meth:`StationCore.admit` with the arrival time holds the newest sample;
  :meth:`StationCore.start` arms the watchdog on the loop's clock, and the loop calls
  :meth:`StationCore.tick` once per step.

Each refused message or row is counted and warned about at most once a second through
``log`` (any object with ``warning``, ``info`` and ``error``; the nodes give a
:class:`~teleop_channel.node_log.DeferredLog`).
"""
from __future__ import annotations

import threading
import time
from collections.abc import Callable
from operator import attrgetter
from typing import Any, Protocol, runtime_checkable

from teleop_plants.plant import diverging
from teleop_scenario.hardware import check_mode

from . import codec
from .delay import Inbox
from .guard import DeliveryGuard, lockstep_guard
from .impairments import impairment_params
from .node_log import foreign_warning, throttled_warning
from .watchdog import Watchdog
from .wire import wire_checked, wire_encode_rows

MODES = ("lockstep", "realtime")
SIDES = ("master", "slave")


@runtime_checkable
class Station(Protocol):
    """What a station offers its core (teleop_master/teleop_slave, 1-DOF or arm).

    Attributes
    ----------
    layouts : teleop_control.layouts.ControllerLayouts
        The controller's sample, delivery and telemetry layouts.
    watched : tuple of str
        Telemetry fields whose divergence stops the run (every joint's, for arms).
    joints : tuple of str
        The joints' names (empty for a 1-DOF station).
    """

    layouts: Any
    watched: tuple[str, ...]
    joints: tuple[str, ...]

    def step(self, k: int, remote: Any, safe: bool = False) -> tuple[Any, Any]:
        """Step ``k`` with the held remote sample; returns (sample, telemetry) rows."""


class NullLog:
    """A logger that drops every line (the ROS-free runs: simulator, fault matrix)."""

    def warning(self, text: str) -> None:
        """Drop ``text``."""

    def info(self, text: str) -> None:
        """Drop ``text``."""

    def error(self, text: str) -> None:
        """Drop ``text``."""


class StationCore:
    """One side's data path: admission, inbox, watchdog, station step, counters.

    Parameters
    ----------
    station : Station
        The pure control code of this side.
    scenario : teleop_scenario.config.Scenario
        The run (steps, dt, delays, impairments, watchdog).
    side : {"master", "slave"}
        The master receives over T2 and sends over T1, the slave the reverse.
    mode : {"lockstep", "realtime"}
        Which receiver this is (the guard's rules, the watchdog's clock).
    run_id : str
        Only messages of this run are taken (others are counted as ``foreign``).
    log : logger, optional
        Where warnings go (default: nowhere).
    topic : str
        The input's name in log lines.
    steps : int, optional
        How many steps the run has (default: the scenario's).
    clock : callable
        Real time: the system clock the samples are stamped with.
    """

    def __init__(self, station: Station, scenario, side: str, *, mode: str = "lockstep",
                 run_id: str = "", log: Any = None, topic: str = "",
                 steps: int | None = None, clock: Callable[[], float] = time.time):
        if side not in SIDES:
            raise ValueError(f"side = {side!r}: must be one of {', '.join(SIDES)}")
        if mode not in MODES:
            raise ValueError(f"mode = {mode!r}: must be one of {', '.join(MODES)}")
        check_mode(scenario, mode)      # an external robot: real time only
        sc = self.scenario = scenario
        self.station, self.side, self.mode = station, side, mode
        self.run_id, self.topic, self.clock = run_id, topic, clock
        self.log = log if log is not None else NullLog()
        self.steps = sc.steps if steps is None else int(steps)
        self.d_in, self.d_out = (sc.d2, sc.d1) if side == "master" else (sc.d1, sc.d2)
        extra = impairment_params(sc).max_extra_steps
        self.guard = (lockstep_guard(self.d_in, self.d_out, extra) if mode == "lockstep"
                      else DeliveryGuard(self.d_in, max_ahead=int(round(1.0 / sc.dt)),
                                         max_extra_steps=extra, mode="realtime"))
        # lock-step: on the step clock, only if asked (it changes the run); real time:
        # always, armed by start()
        self.watchdog = (Watchdog.for_lockstep(sc.watchdog_timeout, sc.dt, self.d_in)
                         if mode == "lockstep" and sc.watchdog_in_lockstep else None)
        lay = self.layouts = station.layouts
        if side == "master":
            self.sample_layout, self.delivery_layout = lay.master_sample, lay.slave_delivery
            self.telemetry_layout, rest = lay.master_telemetry, lay.rest_slave_sample()
        else:
            self.sample_layout, self.delivery_layout = lay.slave_sample, lay.master_delivery
            self.telemetry_layout, rest = lay.slave_telemetry, lay.rest_master_sample()
        self.inbox = Inbox(rest)
        self.watched = tuple(station.watched)
        get = attrgetter(*self.watched)     # a tuple of the watched values (> 1 field)
        self._watched_values = get if len(self.watched) > 1 else lambda tel: (get(tel),)
        fields = self.telemetry_layout.row._fields
        self._i_rejected, self._i_stale = fields.index("rx_rejected"), fields.index("rx_stale")
        self.k = 0                      # the next step to compute
        self.rejected = 0               # messages (codec) and rows (guard) refused
        self.decode_errors = 0
        self.foreign = 0                # messages of another run, dropped
        self.diverged_at: float | None = None     # t of the step that diverged
        self.safe = False               # the link state of the last step
        self.remote_delay = float("nan")    # real time: the held sample's measured delay
        self._lock = threading.Lock()   # real time: admission (any thread) against tick()

    @property
    def finished(self) -> bool:
        """True once every step was computed or the run diverged."""
        return self.k >= self.steps or self.diverged_at is not None

    # -- data in ----------------------------------------------------------------------
    def on_foreign(self, theirs: str) -> None:
        """Count (and warn about) a message of another run (run id ``theirs``)."""
        self.foreign += 1
        foreign_warning(self.log, self.topic, theirs, self.run_id)

    def admit(self, raw, arrival: float | None = None) -> int:
        """Take a serialized delivery message: the deliveries that pass the wire's checks
        (wire_checked) and the guard go to the inbox (lock-step) or become the held sample
        (real time, delivered at ``arrival``, s on the senders' clock). Returns how many
        were admitted; refusals are counted and warned about."""
        lay = self.delivery_layout
        try:
            checked = wire_checked(lay, raw, self.run_id, self.on_foreign)
            if checked is None:
                return 0
            data, n = checked
            deliveries = codec.rows_from_flat(lay, data, n)
        except codec.DecodeError as err:
            self.decode_errors += 1
            self.rejected += 1
            throttled_warning(self.log, (id(self), "decode"),
                              f"{self.topic}: dropped a message: {err}")
            return 0
        w = lay.width
        with self._lock:
            # lock-step: a correct run's message is admitted as one run (guard.admit_run,
            # the same result as row by row at a fraction of the cost)
            if self.guard.admit_run(data[0::w], data[1::w], data[2::w], self.k):
                return self._accept(deliveries, arrival)
            return self._accept(self._filter(deliveries), arrival)

    def deliver(self, deliveries) -> int:
        """Lock-step: deliveries of a channel that cannot be wrong (the reference
        simulator's own lines, as rows) straight into the inbox, unchecked; the inbox
        ignores and counts the stale and duplicate samples among them. (The guard would
        refuse those before the inbox saw their delivery steps: a receiver that must be
        ready at every step, as the simulator's are, cannot lose one.)"""
        return self._accept(list(deliveries), None)

    def _filter(self, deliveries) -> list:
        """The deliveries the guard admits, row by row; the others counted and warned."""
        admitted = self.guard.filter(deliveries, self.k)
        if len(admitted) != len(deliveries):
            reasons = self.guard.last_reasons
            self.rejected += len(reasons)
            throttled_warning(self.log, (id(self), "rows"), lambda: (
                f"{self.topic}: dropped {len(reasons)} row(s): "
                f"{', '.join(sorted(set(reasons)))} step index"))
        return admitted

    def _accept(self, admitted, arrival: float | None) -> int:
        if self.mode == "lockstep":
            self.inbox.extend(admitted)
            return len(admitted)
        for d in admitted:          # real time: the newest becomes the held sample
            before = self.inbox.held
            self.inbox.offer(d.sample)
            if self.inbox.held is not before:
                self.remote_delay = arrival - d.sample.stamp
        return len(admitted)

    # -- lock-step ----------------------------------------------------------------------
    def advance(self, cap: int | None = None) -> tuple[list, list]:
        """Lock-step: compute every step the inbox covers, at most ``cap`` (None: no
        limit), stopping after a step that diverged. Returns (samples, telemetry rows)."""
        samples, telemetry = [], []
        if self.finished:
            return samples, telemetry
        limit = self.steps if cap is None else min(self.steps, self.k + cap)
        inbox, station, wd = self.inbox, self.station, self.watchdog
        step, take, watched = station.step, inbox.take, self._watched_values
        add_sample, add_tel = samples.append, telemetry.append
        # _counted's lock-step case inlined: within this call only the inbox's stale count
        # can change (the guard and the refusals change on admission), so a row keeps the
        # fields' default while it and the refusals so far are 0 (else _counted fills them)
        g = self.guard.counts
        clean = self.rejected - g["stale"] - g["duplicate"] == 0 and \
            g["stale"] + g["duplicate"] == 0
        k = self.k
        # inbox.ready(k) is k <= inbox.horizon, which only deliveries move
        while k < limit and k <= inbox.horizon:
            remote = take(k)
            safe = False
            if wd is not None:
                safe = wd.observe(k, remote.k)
                self._log_link(safe)
            sample, tel = step(k, remote, safe)
            if not clean or inbox.stale:
                tel = self._counted(tel)
            add_sample(sample)
            add_tel(tel)
            k = self.k = k + 1
            if diverging(*watched(tel)) and self._diverged(tel):
                break
        return samples, telemetry

    def encode_samples(self, samples) -> bytes:
        """The serialized sample message of ``samples`` (what goes to the relay)."""
        return wire_encode_rows(self.sample_layout, samples, self.run_id)

    def encode_telemetry(self, rows) -> bytes:
        """The serialized telemetry message of ``rows``."""
        return wire_encode_rows(self.telemetry_layout, rows, self.run_id)

    # -- real time ----------------------------------------------------------------------
    def start(self, t0: float) -> None:
        """Real time: the loop's first deadline is ``t0`` (s, its monotonic clock); the
        watchdog is armed when the first remote sample can arrive, D_in steps later."""
        sc = self.scenario
        self.watchdog = Watchdog(sc.watchdog_timeout, start=t0 + self.d_in * sc.dt)

    def tick(self, k: int, now: float, lateness: float) -> tuple[Any, Any]:
        """Real time: step ``k`` with the held sample at ``now`` (s, the loop's clock),
        the sample stamped when it is made (``clock``), the row recording ``lateness``
        and the held sample's measured delay. Returns (sample, telemetry row); the run
        stops (:attr:`finished`) if the step diverged (then ``k`` stays at it)."""
        with self._lock:
            remote, delay = self.inbox.held, self.remote_delay
        safe = self.watchdog.observe(now, remote.k)
        self._log_link(safe)
        sample, tel = self.station.step(k, remote, safe)
        sample = sample._replace(stamp=self.clock())
        tel = self._counted(tel, lateness=lateness, remote_delay=delay)
        if not self._diverged(tel):     # a step that diverged is not counted as done
            self.k = k + 1
        return sample, tel

    # -- both ---------------------------------------------------------------------------
    def _counted(self, tel, **more):
        """The telemetry row with this receiver's counters (and ``more`` fields) filled in."""
        g = self.guard.counts
        rejected = float(self.rejected - g["stale"] - g["duplicate"])
        stale = float(g["stale"] + g["duplicate"] + self.inbox.stale)
        if more:
            return tel._replace(rx_rejected=rejected, rx_stale=stale, **more)
        # lock-step, every step: nothing to change while both counters are 0 (the fields'
        # layout default, 0.0, which the stations leave), else the two fields set by
        # position (their indices from the layout's field names), at a third of _replace's
        # cost
        if rejected == 0.0 and stale == 0.0:
            return tel
        values = list(tel)
        values[self._i_rejected], values[self._i_stale] = rejected, stale
        return tel._make(values)

    def _diverged(self, tel) -> bool:
        if not diverging(*self._watched_values(tel)):
            return False
        self.log.error(f"diverged at t = {tel.t:.3f} s (|state| or |torque| > 1e3 or "
                       f"not finite); stopping")
        self.diverged_at = tel.t
        return True

    def _log_link(self, safe: bool) -> None:
        """Log each change of the link state (the telemetry's ``safe`` column records it)."""
        if safe == self.safe:
            return
        self.safe = safe
        if safe:
            self.log.warning(
                f"no new sample on {self.topic} for "
                f"{self.scenario.watchdog_timeout * 1e3:g} ms: entering the safe state")
        else:
            self.log.info(f"{self.topic}: samples again; leaving the safe state")

    @property
    def stale(self) -> int:
        """Remote samples ignored as stale or duplicate (by the guard and the inbox)."""
        g = self.guard.counts
        return g["stale"] + g["duplicate"] + self.inbox.stale

    def summary(self) -> dict:
        """The data path's part of a node's summary (steps, refusals, watchdog)."""
        wd = self.watchdog
        return {"steps": self.k, "rejected": self.rejected, "foreign": self.foreign,
                "decode_errors": self.decode_errors, "guard": dict(self.guard.counts),
                "stale": self.inbox.stale,
                "watchdog": None if wd is None else {
                    "entries": wd.entries, "safe_steps": wd.safe_steps,
                    "transitions": [list(t) for t in wd.transitions[:200]]}}
