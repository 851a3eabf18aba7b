"""A plant station as a ROS 2 node: the part the master and slave nodes share.

The node only moves data: it decodes deliveries into an :class:`Inbox`, calls the station's
``step(k, remote)`` (the pure control code), and encodes samples and telemetry.

lock-step mode (default): event driven, no timers in the loop. Whenever deliveries arrive
the node computes every step its inbox covers (the channel delay gives a lookahead of D
steps), publishing the samples in batches of at most D steps (``max_batch``) and the
telemetry every ``lockstep_telemetry_batch`` steps; the result depends on the data only,
never on scheduling, so it reproduces the reference simulator bit for bit.

real-time mode: a thread steps at 1/dt against absolute deadlines on the monotonic clock
(deadline_k = t0 + k dt, so sleeps never accumulate drift), holds the newest delivered
sample, publishes each sample at once and telemetry in batches; telemetry records each
step's lateness and the measured delay of the held sample. The thread is SCHED_FIFO and the
node process's other threads too, where permitted (node_tools.realtime_thread/_process).

Faults (docs/faults.md): every delivery passes the codec's checks and a
:class:`~teleop_channel.guard.DeliveryGuard` (stale, duplicate, out-of-order, far-future or
inconsistent step indices are dropped, counted and warned about at most once a second), and
a :class:`~teleop_channel.watchdog.Watchdog` puts the station into its safe state when no new
remote sample arrived for ``watchdog.timeout`` (real time; in lock-step only if
``watchdog.in_lockstep``), publishing the change in the telemetry's ``safe`` column and the
log, and leaving it at the first new sample.

Both modes publish serialized bytes and take raw bytes (wire.wire_encode_rows / wire.wire_checked):
the same Float64MultiArray messages, without building Python message objects.
"""
from __future__ import annotations

import threading
import time
from operator import attrgetter
from typing import Any
from collections.abc import Callable

from teleop_plants.plant import diverging
from teleop_scenario.cli import Exit
from teleop_scenario.ros_params import declare_scenario

from . import codec, record_tap
from .delay import Inbox
from .guard import DeliveryGuard, lockstep_guard
from .impairments import impairment_params
from .node_params import STATION_PARAMS, declare
from .node_tools import (control_line, DEMOTE_AFTER, IO_PRIORITY, LOOP_PRIORITY, REALTIME_SPIN,
                         demote_thread, destroy_private, foreign_warning, gate_open,
                         owns_process, cpu_seconds, peak_rss_kb, private_subscription,
                         progress_line, realtime_process, realtime_thread, sched_policy,
                         sleep_until, take_all,
                         throttled_warning, wait_acked, write_summary, DeferredLog)
from .parameters import DescribedNode
from .topics import (RECORDER_SLACK_S, history_depth, message_bytes, realtime_depth,
                     teleop_qos)
from .watchdog import Watchdog
from .wire import wire_checked, wire_encode_rows, wire_own

MODES = ("lockstep", "realtime")
# lock-step: telemetry is off the critical path: publish it every this many steps (fewer,
# larger messages for the recorder) instead of with every sample batch
LOCKSTEP_TELEMETRY_BATCH = 1000


class StationNode(DescribedNode):
    """Wraps a station (``step(k, remote) -> (sample, telemetry)``) between three topics."""

    def __init__(self, name: str, *, make_station: Callable[[Any], Any],
                 default_topics: dict[str, str], watched: tuple[str, ...], side: str,
                 **kwargs):
        """``watched``: telemetry fields whose divergence stops the run (exit status 4);
        ``side``: "master" (receives over T2, sends over T1) or "slave" (the reverse)."""
        super().__init__(name, **kwargs)
        self.scenario = declare_scenario(self)
        self.mode = declare(self, STATION_PARAMS, "mode")
        if self.mode not in MODES:
            from teleop_scenario.config import ConfigError
            raise ConfigError(f"mode = {self.mode!r}: must be one of {', '.join(MODES)}")
        topics = {key: self.declare_parameter(key, value).value
                  for key, value in default_topics.items()}
        # recorders each publisher waits for (besides the peer), so none misses the start
        self.recorders = declare(self, STATION_PARAMS, "recorders")
        # lock-step batch cap: 0 (default) the lookahead D = min(D1, D2) steps, > 0 that
        # many, < 0 none. Capping at D keeps both sides computing at once: uncapped, a
        # side that starts late computes 2 D steps in one go, and from then on the two
        # take turns (each waits while the other computes), half the speed on 2 cores.
        self.max_batch = declare(self, STATION_PARAMS, "max_batch")
        self.telemetry_batch = declare(self, STATION_PARAMS, "telemetry_batch")
        self.lockstep_telemetry_batch = LOCKSTEP_TELEMETRY_BATCH
        self.summary_path = declare(self, STATION_PARAMS, "summary_path")
        self.run_id = declare(self, STATION_PARAMS, "run_id")
        self.realtime_spin = REALTIME_SPIN
        self.scheduling: dict = {}
        self.stall_timeout = declare(self, STATION_PARAMS, "stall_timeout")
        self.progress_every = declare(self, STATION_PARAMS, "progress_every")
        self.steps = self.scenario.steps
        lookahead = min(self.scenario.d1, self.scenario.d2)
        self.batch_cap = (lookahead if self.max_batch == 0 else
                          self.max_batch if self.max_batch > 0 else self.steps)

        sc = self.scenario
        self.d_in, self.d_out = (sc.d2, sc.d1) if side == "master" else (sc.d1, sc.d2)
        extra = impairment_params(sc).max_extra_steps
        self.guard = (lockstep_guard(self.d_in, self.d_out, extra) if self.mode == "lockstep"
                      else DeliveryGuard(self.d_in, max_ahead=int(round(1.0 / sc.dt)),
                                         max_extra_steps=extra, mode="realtime"))
        self.decode_errors = 0
        self.foreign = 0          # messages of another run (another run id), dropped
        # lock-step: on the step clock, only if asked (it changes the run); real time: always
        self.watchdog = (Watchdog.for_lockstep(sc.watchdog_timeout, sc.dt, self.d_in)
                         if self.mode == "lockstep" and sc.watchdog_in_lockstep else None)
        self.station = make_station(self.scenario)
        self._watched = getattr(self.station, "watched", watched)   # per joint for arms
        get = attrgetter(*self._watched)   # a tuple of the watched values (> 1 field)
        self._watched_values = get if len(self._watched) > 1 else lambda tel: (get(tel),)
        lay = self.station.layouts     # the controller's layouts (teleop_control)
        if side == "master":
            self.sample_layout, self.delivery_layout = lay.master_sample, lay.slave_delivery
            self.telemetry_layout, rest_sample = lay.master_telemetry, lay.rest_slave_sample()
        else:
            self.sample_layout, self.delivery_layout = lay.slave_sample, lay.master_delivery
            self.telemetry_layout, rest_sample = lay.slave_telemetry, lay.rest_master_sample()
        self.inbox = Inbox(rest_sample)
        fields = self.telemetry_layout.row._fields
        self._i_rejected, self._i_stale = fields.index("rx_rejected"), fields.index("rx_stale")
        qos = teleop_qos()
        out_qos, tel_qos = self._publisher_qos()
        self.topics = topics
        self.pub_out = self.create_publisher(codec_msg_type(), topics["out_topic"], out_qos)
        self.pub_tel = self.create_publisher(codec_msg_type(), topics["telemetry_topic"],
                                             tel_qos)
        # raw: the callback gets the serialized bytes (wire.wire_checked checks them).
        # Real time: the stepping thread takes the deliveries itself (no executor sees the
        # subscription), so that no other Python thread of this process runs while the
        # loop steps (node_tools.private_subscription).
        self.sub_in = self.create_subscription(codec_msg_type(), topics["in_topic"],
                                               self._on_delivery, qos, raw=True)
        self.taken_by_loop = 0          # deliveries the real-time loop took itself
        self.loop_t0: float | None = None   # real time: the loop's first deadline (s, epoch)
        if self.mode == "realtime":
            private_subscription(self, self.sub_in)
        self.sent = {topics["out_topic"]: 0, topics["telemetry_topic"]: 0}
        # real time: the recorder records the samples from batched copies (record_tap),
        # so the 1 kHz sample topic has one reader, the relay
        self.pub_tap = self.tap = None
        if declare(self, STATION_PARAMS, "record_tap") and self.mode == "realtime":
            self.pub_tap, self.tap = create_tap(
                self, topics["out_topic"], message_bytes(1, self.sample_layout.width),
                1.0 / self.scenario.dt, self.run_id)
        self.rejected = 0
        self.k = 0
        self.done = False
        self.exit_code = Exit.OK
        self._open = False
        self._relay_open = False        # real time: the relay's opening arrived
        self._ready_sent = False        # real time: this station's ready message went out
        self._finished = False
        self._last_progress = time.monotonic()
        self._lock = threading.Lock()
        self._remote_delay = float("nan")
        self._telemetry: list = []     # lock-step telemetry not yet published
        self._thread: threading.Thread | None = None
        self._gate_timer = self.create_timer(0.01, self._check_gate)
        self._stall_timer = self.create_timer(1.0, self._check_stall)
        # every log line goes through here: the stepping thread never calls rclpy's logger
        self.log = DeferredLog(self.get_logger())
        self._log_timer = self.create_timer(0.1, self.log.flush)

    def _publisher_qos(self):
        """The samples' and the telemetry's QoS: histories capped by bytes (topics); in
        real time they keep RECORDER_SLACK_S of messages for a reader behind, within the
        same cap."""
        out_bytes = message_bytes(self.batch_cap if self.mode == "lockstep" else 1,
                                  self.sample_layout.width)
        if self.mode == "lockstep":
            tel_bytes = message_bytes(self.lockstep_telemetry_batch,
                                      self.telemetry_layout.width)
            return teleop_qos(history_depth(out_bytes)), teleop_qos(history_depth(tel_bytes))
        rate = 1.0 / self.scenario.dt
        batch = max(1, self.telemetry_batch)
        tel_bytes = message_bytes(batch, self.telemetry_layout.width)
        return (teleop_qos(realtime_depth(rate, out_bytes)),
                teleop_qos(realtime_depth(rate / batch, tel_bytes)))

    # -- start and stop ------------------------------------------------------------------
    def _check_gate(self) -> None:
        if self._open or not gate_open(self._gate_publishers(), (self.sub_in,)):
            return
        if self.mode == "realtime":
            if not self._ready_sent:
                # real time: tell the relay this station is matched both ways (an empty
                # sample message); the relay opens the run when both stations said so
                self._publish_sample(wire_encode_rows(self.sample_layout, [], self.run_id))
                self._ready_sent = True
            if not self._relay_opened():
                return
        self._open = True
        self._gate_timer.cancel()
        self._last_progress = time.monotonic()
        if self.mode == "lockstep":
            self._advance()
        else:
            if owns_process():      # not when sharing a process (in-process runs, tests)
                self.scheduling["process"] = realtime_process(IO_PRIORITY)
            self._thread = threading.Thread(target=self._realtime_loop, daemon=True,
                                            name="teleop_step")
            self._thread.start()

    def _gate_publishers(self) -> list:
        """(publisher, readers it waits for): the peer on the samples, and the recorders on
        the samples or, with a record tap, on the tap; the recorders on the telemetry."""
        pubs = [(self.pub_out, 1 + (0 if self.tap is not None else self.recorders)),
                (self.pub_tel, self.recorders)]
        if self.tap is not None:
            pubs.append((self.pub_tap, self.recorders))
        return pubs

    def _publish_sample(self, data: bytes) -> None:
        """Real time: one sample message out (and its copy into the record tap)."""
        self.pub_out.publish(data)
        self.sent[self.topics["out_topic"]] += 1
        if self.tap is not None:
            self.tap.add(data)

    def _relay_opened(self) -> bool:
        """Real time: whether the relay's opening, its first message on this station's
        input, arrived (taken here, before the loop runs). Both stations start at it: a
        station whose own discovery finished first waited otherwise alone, and started
        seconds before the other (Fast DDS's participant announcements, 3 s apart after
        the first five, were measured missed), its step indices then that far ahead,
        beyond the receivers' tolerance of 1 s: every delivery refused, for the whole run."""
        for raw, arrival in take_all(self.sub_in):
            try:
                own = wire_own(raw, self.run_id, self._on_foreign) is not None
            except codec.DecodeError:
                own = False
            if own:
                self._relay_open = True
                self._hold(self._admit(raw), arrival)   # rows: none in the opening
        return self._relay_open

    def _check_stall(self) -> None:
        if self.done or time.monotonic() - self._last_progress < self.stall_timeout:
            return
        what = ("waiting for subscribers/publishers to match" if not self._open else
                f"no remote data to compute step {self.k} (the peer or the channel stalled)")
        self.log.error(f"stalled for {self.stall_timeout:g} s: {what}; stopping")
        self.log.flush()
        self.exit_code = Exit.STALLED
        self.done = True

    def finish(self) -> None:
        """Wait until subscribers acknowledged everything, then write the summary (once)."""
        if self._finished:
            return
        self._finished = True
        if self._thread is not None:
            self.done = True            # a real-time loop still stepping stops at once
            self._thread.join(timeout=5.0)
        try:
            self._flush_telemetry()
            if self.tap is not None:
                self.tap.flush()
            # real time: a recorder behind gets up to the writers' slack to catch up
            wait_acked([p for p in (self.pub_out, self.pub_tel, self.pub_tap) if p is not None],
                       RECORDER_SLACK_S if self.mode == "realtime" else 5.0)
        except Exception:   # interrupted: the context may be gone, nothing to wait for
            pass
        self.log.flush()
        write_summary(self.summary_path, self.summary())

    def summary(self) -> dict:
        wd = self.watchdog
        return {"node": self.get_name(), "mode": self.mode, "steps": self.k,
                "sent": dict(self.sent), "rejected": self.rejected, "run_id": self.run_id,
                "foreign": self.foreign, "peak_rss_kb": peak_rss_kb(),
                "cpu_s": cpu_seconds(), "sched": sched_policy(),
                "decode_errors": self.decode_errors, "guard": dict(self.guard.counts),
                "stale": self.inbox.stale, "exit_code": self.exit_code,
                "taken_by_loop": self.taken_by_loop, "loop_t0": self.loop_t0,
                "tap": None if self.tap is None else {
                    "messages": self.tap.messages, "batches": self.tap.batches},
                "watchdog": None if wd is None else {
                    "entries": wd.entries, "safe_steps": wd.safe_steps,
                    "transitions": [list(t) for t in wd.transitions[:200]]},
                **({"scheduling": dict(self.scheduling)} if self.scheduling else {})}

    def destroy_node(self):
        destroy_private(self)
        return super().destroy_node()

    # -- data in ------------------------------------------------------------------------
    def _on_foreign(self, theirs: str) -> None:
        self.foreign += 1
        foreign_warning(self.log, self.topics["in_topic"], theirs, self.run_id)

    def _on_delivery(self, msg) -> None:
        """Executor callback (lock-step; in real time only if an executor took a message
        of the private subscription, which rclpy 7.1 never does)."""
        admitted = self._admit(msg)
        if self.mode == "lockstep":
            self.inbox.extend(admitted)
            self._advance()
        else:
            self._hold(admitted, time.time())

    def _admit(self, msg) -> list:
        """The deliveries of a serialized message that pass the codec and the guard."""
        try:
            lay = self.delivery_layout
            checked = wire_checked(lay, msg, self.run_id, self._on_foreign)
            if checked is None:
                return []
            data, n = checked
            deliveries = codec.rows_from_flat(lay, data, n)
        except codec.DecodeError as err:
            self.decode_errors += 1
            self.rejected += 1
            throttled_warning(self.log, (id(self), "decode"),
                              f"{self.topics['in_topic']}: dropped a message: {err}")
            return []
        w = lay.width
        with self._lock:
            # lock-step: a correct run's message is admitted as one run (guard.admit_run,
            # the same result as row by row at a fraction of the cost)
            if self.guard.admit_run(data[0::w], data[1::w], data[2::w], self.k):
                return deliveries
            admitted = self.guard.filter(deliveries, self.k)
        if len(admitted) != len(deliveries):
            reasons = self.guard.last_reasons
            self.rejected += len(reasons)
            throttled_warning(self.log, (id(self), "rows"), lambda: (
                f"{self.topics['in_topic']}: dropped {len(reasons)} row(s): "
                f"{', '.join(sorted(set(reasons)))} step index"))
        return admitted

    def _hold(self, admitted, arrival: float) -> None:
        """Real time: the newest admitted sample becomes the held one; its delivered delay
        is ``arrival`` (s, system clock) minus its sender's stamp."""
        with self._lock:
            for d in admitted:
                before = self.inbox.held
                self.inbox.offer(d.sample)
                if self.inbox.held is not before:
                    self._remote_delay = arrival - d.sample.stamp

    def _take_deliveries(self) -> None:
        """Real time, in the stepping thread: every delivery queued on the subscription.
        Arrival = the DDS reception time of the message (when it reached this process)."""
        for raw, arrival in take_all(self.sub_in):
            self.taken_by_loop += 1
            self._hold(self._admit(raw), arrival)

    # -- lock-step ----------------------------------------------------------------------
    def _advance(self) -> None:
        if not self._open or self.done:
            return
        samples, telemetry = [], []
        cap = self.batch_cap
        inbox, station = self.inbox, self.station
        wd = self.watchdog
        while self.k < self.steps and inbox.ready(self.k):
            remote = inbox.take(self.k)
            safe = False
            if wd is not None:
                safe = wd.observe(self.k, remote.k)
                self._log_link(wd, safe)
            sample, tel = station.step(self.k, remote, safe)
            tel = self._counted(tel)
            samples.append(sample)
            telemetry.append(tel)
            self.k += 1
            if self._diverged(tel):
                break
            if len(samples) >= cap:
                self._publish(samples, telemetry)
                samples, telemetry = [], []
        if samples:
            self._publish(samples, telemetry)
        if self.k >= self.steps:
            self.done = True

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
        control_line(f"DIVERGED {tel.t!r}")
        self.exit_code = Exit.DIVERGED
        self.done = True
        return True

    def _publish(self, samples, telemetry) -> None:
        """The samples at once (the peer waits for them), the telemetry in batches of
        ``lockstep_telemetry_batch`` steps (and whatever is left at the end)."""
        self.pub_out.publish(wire_encode_rows(self.sample_layout, samples, self.run_id))
        self.sent[self.topics["out_topic"]] += 1
        self._telemetry.extend(telemetry)
        if (len(self._telemetry) >= self.lockstep_telemetry_batch or self.done
                or self.k >= self.steps):
            self._flush_telemetry()
        self._last_progress = time.monotonic()
        self._report_progress(len(samples))

    def _flush_telemetry(self) -> None:
        if self._telemetry:
            rows, self._telemetry = self._telemetry, []
            self.pub_tel.publish(wire_encode_rows(self.telemetry_layout, rows, self.run_id))
            self.sent[self.topics["telemetry_topic"]] += 1

    def _report_progress(self, n: int) -> None:
        every = self.progress_every
        if every > 0 and (self.k // every != (self.k - n) // every or self.k >= self.steps):
            progress_line(self.k, self.steps)

    # -- real-time ----------------------------------------------------------------------
    def _realtime_loop(self) -> None:
        self.scheduling["loop"] = realtime_thread(LOOP_PRIORITY)
        spin = self.realtime_spin
        dt = self.scenario.dt
        t0 = time.monotonic() + 0.05
        self.loop_t0 = time.time() + (t0 - time.monotonic())   # the first deadline, wall clock
        # armed when the first remote sample can arrive: one channel delay after the start
        wd = self.watchdog = Watchdog(self.scenario.watchdog_timeout,
                                      start=t0 + self.d_in * dt)
        telemetry = []
        not_before = 0.0
        try:
            for k in range(self.steps):
                deadline = t0 + k * dt
                # late: rest as long as the last step took (at most half a core while
                # catching up, so a SCHED_FIFO loop never starves the machine)
                sleep_until(max(deadline, not_before), spin)
                started = time.monotonic()
                lateness = started - deadline
                if lateness > DEMOTE_AFTER and self.scheduling["loop"].startswith("SCHED"):
                    self.scheduling["loop"] = demote_thread(k, lateness)
                    self.log.warning(
                        f"step {k} is {lateness:.2f} s late: the machine cannot hold the "
                        f"real-time schedule; the loop continues at normal priority")
                self._take_deliveries()
                with self._lock:
                    remote, delay = self.inbox.held, self._remote_delay
                safe = wd.observe(time.monotonic(), remote.k)
                self._log_link(wd, safe)
                sample, tel = self.station.step(k, remote, safe)
                sample = sample._replace(stamp=time.time())
                self._publish_sample(wire_encode_rows(self.sample_layout, [sample], self.run_id))
                tel = self._counted(tel, lateness=lateness, remote_delay=delay)
                telemetry.append(tel)
                if self._diverged(tel):
                    return
                self.k = k + 1
                self._last_progress = time.monotonic()
                if len(telemetry) >= self.telemetry_batch:
                    self._publish_realtime_telemetry(telemetry)
                    telemetry = []
                if self.done:      # stalled, or finish() (interrupted)
                    return
                now = time.monotonic()
                not_before = now + (now - started)
            self.done = True
        except Exception as err:    # a dead loop must say so, not look like a stall
            self._loop_failed(err)
        finally:
            if telemetry:
                self._publish_realtime_telemetry(telemetry)

    def _loop_failed(self, err: Exception) -> None:
        """The real-time thread raised: log it (the launcher shows the line), stop (exit 1)."""
        import traceback
        traceback.print_exc()
        self.log.error(f"the real-time loop failed at step {self.k}: "
                       f"{type(err).__name__}: {err}; stopping")
        self.exit_code = Exit.FAILED
        self.done = True

    def _log_link(self, wd: Watchdog, safe: bool) -> None:
        """Log each change of the link state (the telemetry's ``safe`` column records it)."""
        if safe == getattr(self, "_was_safe", False):
            return
        self._was_safe = safe
        if safe:
            self.log.warning(
                f"no new sample on {self.topics['in_topic']} for "
                f"{self.scenario.watchdog_timeout * 1e3:g} ms: entering the safe state")
        else:
            self.log.info(f"{self.topics['in_topic']}: samples again; leaving the "
                          f"safe state")

    def _publish_realtime_telemetry(self, rows) -> None:
        try:
            self.pub_tel.publish(wire_encode_rows(self.telemetry_layout, rows, self.run_id))
        except Exception:   # the context is gone (interrupted): nothing to publish to
            return
        self.sent[self.topics["telemetry_topic"]] += 1
        self._report_progress(len(rows))


def codec_msg_type():
    from std_msgs.msg import Float64MultiArray
    return Float64MultiArray


def create_tap(node, topic: str, msg_bytes: int, rate: float, run_id: str):
    """(publisher, record_tap.TapWriter) of ``topic``'s record tap on
    ``record_tap.record_topic(topic)``: reliable and transient-local like every teleop topic,
    its history RECORDER_SLACK_S of batches (``rate``: messages per s of ``topic``, each
    about ``msg_bytes`` B) within the byte cap (topics.realtime_depth)."""
    from std_msgs.msg import UInt8MultiArray
    every = record_tap.FLUSH_EVERY
    depth = realtime_depth(rate / every, every * (msg_bytes + 12) + 64)
    pub = node.create_publisher(UInt8MultiArray, record_tap.record_topic(topic),
                                teleop_qos(depth))
    return pub, record_tap.TapWriter(pub.publish, run_id, every)
