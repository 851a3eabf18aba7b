"""A plant station as a ROS 2 node: the part the master and slave nodes share.

The node only moves data: the station's data path is a
:class:`~teleop_channel.station_core.StationCore` (admission, inbox, guard, watchdog,
station step, counters, divergence); the node declares the parameters, makes the
publishers and the subscription, runs the executor callbacks, the real-time thread and the
timers, and logs.

lock-step mode (default): event driven, no timers in the loop. Whenever deliveries arrive
the node has the core compute every step its inbox covers (the channel delay gives a
lookahead of D steps), publishing the samples in batches of at most D steps (``max_batch``)
and the telemetry every ``lockstep_telemetry_batch`` steps; the result depends on the data
only, never on scheduling, so it reproduces the reference simulator bit for bit.

real-time mode: a thread steps at 1/dt against absolute deadlines on the monotonic clock
(deadline_k = t0 + k dt, so sleeps never accumulate drift), holds the newest delivered
sample, publishes each sample at once and telemetry in batches; telemetry records each
step's lateness and the measured delay of the held sample. The thread is SCHED_FIFO and the
node process's other threads too, where permitted (scheduling.realtime_thread/_process).

Faults (docs/faults.md): every delivery passes the codec's checks and a
:class:`~teleop_channel.guard.DeliveryGuard` (stale, duplicate, out-of-order, far-future or
inconsistent step indices are dropped, counted and warned about at most once a second), and
a :class:`~teleop_channel.watchdog.Watchdog` puts the station into its safe state when no new
remote sample arrived for ``watchdog.timeout`` (real time; in lock-step only if
``watchdog.in_lockstep``), publishing the change in the telemetry's ``safe`` column and the
log, and leaving it at the first new sample.

An external robot (a station whose plant is a teleop_plants.external.ExternalPlant,
docs/hardware.md; real time only) adds a :class:`~teleop_channel.robot_link.RobotLink`: the
run opens once the robot sent a valid state, each step starts by taking its newest states and
ends by publishing the gated command.

Both modes publish serialized bytes and take raw bytes (wire.wire_encode_rows / wire.wire_checked):
the same Float64MultiArray messages, without building Python message objects.
"""
from __future__ import annotations

import threading
import time
from typing import Any
from collections.abc import Callable

from teleop_scenario.cli import Exit
from teleop_scenario.ros_params import declare_scenario

from . import codec, record_tap
from .node_log import DeferredLog
from .node_params import STATION_PARAMS, declare
from .parameters import DescribedNode
from .proc_stats import cpu_seconds, peak_rss_kb, sched_policy, write_summary
from .rclpy_private import destroy_private, private_subscription, take_all
from .robot_link import RobotLink
from .run_loop import control_line, gate_open, owns_process, progress_line, wait_acked
from .scheduling import (DEMOTE_AFTER, IO_PRIORITY, LOOP_PRIORITY, REALTIME_SPIN,
                         demote_thread, realtime_process, realtime_thread, sleep_until)
from .station_core import MODES, Station, StationCore
from .topics import (RECORDER_SLACK_S, history_depth, message_bytes, realtime_depth,
                     teleop_qos)
from .wire import wire_own

# lock-step: telemetry is off the critical path: publish it every this many steps (fewer,
# larger messages for the recorder) instead of with every sample batch
LOCKSTEP_TELEMETRY_BATCH = 1000


class StationNode(DescribedNode):
    """Wraps a :class:`~teleop_channel.station_core.Station` between three topics."""

    def __init__(self, name: str, *, make_station: Callable[[Any], Station],
                 default_topics: dict[str, str], side: str, **kwargs):
        """``side``: "master" (receives over T2, sends over T1) or "slave" (the reverse)."""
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
        # every log line goes through here: the stepping thread never calls rclpy's logger
        self.log = DeferredLog(self.get_logger())
        self.core = StationCore(make_station(self.scenario), self.scenario, side,
                                mode=self.mode, run_id=self.run_id, log=self.log,
                                topic=topics["in_topic"])
        self.sample_layout = self.core.sample_layout
        self.telemetry_layout = self.core.telemetry_layout
        qos = teleop_qos()
        out_qos, tel_qos = self._publisher_qos()
        self.topics = topics
        self.pub_out = self.create_publisher(codec_msg_type(), topics["out_topic"], out_qos)
        self.pub_tel = self.create_publisher(codec_msg_type(), topics["telemetry_topic"],
                                             tel_qos)
        # raw: the callback gets the serialized bytes (wire.wire_checked checks them).
        # Real time: the stepping thread takes the deliveries itself (no executor sees the
        # subscription), so that no other Python thread of this process runs while the
        # loop steps (rclpy_private.private_subscription).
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
        tapped = declare(self, STATION_PARAMS, "record_tap") and self.mode == "realtime"
        if tapped:
            self.pub_tap, self.tap = create_tap(
                self, topics["out_topic"], message_bytes(1, self.sample_layout.width),
                1.0 / self.scenario.dt, self.run_id)
        station = self.core.station
        self.robot = self.pub_robot_tap = None
        if getattr(station, "external", False):
            robot_tap = None
            if tapped:      # the commands recorded from their tap too
                self.pub_robot_tap, robot_tap = create_tap(
                    self, station.plant.robot.command_topic,
                    message_bytes(1, len(station.plant.robot.controller_joints)),
                    1.0 / self.scenario.dt, self.run_id)
            self.robot = RobotLink(self, station.plant, self.log, self.run_id, robot_tap)
        self.done = False
        self.exit_code = Exit.OK
        self._open = False
        self._relay_open = False        # real time: the relay's opening arrived
        self._ready_sent = False        # real time: this station's ready message went out
        self._finished = False
        self._last_progress = time.monotonic()
        self._telemetry: list = []     # lock-step telemetry not yet published
        self._thread: threading.Thread | None = None
        self._gate_timer = self.create_timer(0.01, self._check_gate)
        self._stall_timer = self.create_timer(1.0, self._check_stall)
        self._log_timer = self.create_timer(0.1, self.log.flush)

    @property
    def k(self) -> int:
        """The next step to compute."""
        return self.core.k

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
        if self.robot is not None and not self.robot.ready():
            return
        if self.mode == "realtime":
            if not self._ready_sent:
                # real time: tell the relay this station is matched both ways (an empty
                # sample message); the relay opens the run when both stations said so
                self._publish_sample(self.core.encode_samples([]))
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
        the samples or, with a record tap, on the tap; the recorders on the telemetry (and on
        an external robot's command tap)."""
        pubs = [(self.pub_out, 1 + (0 if self.tap is not None else self.recorders)),
                (self.pub_tel, self.recorders)]
        if self.tap is not None:
            pubs.append((self.pub_tap, self.recorders))
        if self.pub_robot_tap is not None:
            pubs.append((self.pub_robot_tap, self.recorders))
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
                own = wire_own(raw, self.run_id, self.core.on_foreign) is not None
            except codec.DecodeError:
                own = False
            if own:
                self._relay_open = True
                self.core.admit(raw, arrival)   # rows: none in the opening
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
            if self.robot is not None:
                self.robot.flush_tap()
            # real time: a recorder behind gets up to the writers' slack to catch up
            wait_acked([p for p in (self.pub_out, self.pub_tel, self.pub_tap,
                                    self.pub_robot_tap) if p is not None],
                       RECORDER_SLACK_S if self.mode == "realtime" else 5.0)
        except Exception:   # interrupted: the context may be gone, nothing to wait for
            pass
        self.log.flush()
        write_summary(self.summary_path, self.summary())

    def summary(self) -> dict:
        """The node's summary: the data path's counters and the process's statistics."""
        return {"node": self.get_name(), "mode": self.mode, **self.core.summary(),
                "sent": {**self.sent, **({self.robot.robot.command_topic: self.robot.sent}
                                         if self.robot is not None else {})},
                "run_id": self.run_id,
                "peak_rss_kb": peak_rss_kb(), "cpu_s": cpu_seconds(), "sched": sched_policy(),
                "exit_code": self.exit_code,
                **({"robot": self.robot.summary()} if self.robot is not None else {}),
                "taken_by_loop": self.taken_by_loop, "loop_t0": self.loop_t0,
                "tap": None if self.tap is None else {
                    "messages": self.tap.messages, "batches": self.tap.batches},
                **({"scheduling": dict(self.scheduling)} if self.scheduling else {})}

    def destroy_node(self):
        destroy_private(self)
        return super().destroy_node()

    # -- data in ------------------------------------------------------------------------
    def _on_delivery(self, msg) -> None:
        """Executor callback (lock-step; in real time only if an executor took a message
        of the private subscription, which rclpy 7.1 never does)."""
        if self.mode == "lockstep":
            self.core.admit(msg)
            self._advance()
        else:
            self.core.admit(msg, time.time())

    # -- lock-step ----------------------------------------------------------------------
    def _advance(self) -> None:
        """Every step the inbox covers, published in batches of at most ``batch_cap``."""
        if not self._open or self.done:
            return
        core = self.core
        while True:
            samples, telemetry = core.advance(self.batch_cap)
            if not samples:
                break
            if core.diverged_at is not None:
                self._stop_diverged()
            elif core.k >= self.steps:
                self.done = True
            self._publish(samples, telemetry)
            if self.done:
                break

    def _stop_diverged(self) -> None:
        control_line(f"DIVERGED {self.core.diverged_at!r}")
        self.exit_code = Exit.DIVERGED
        self.done = True

    def _publish(self, samples, telemetry) -> None:
        """The samples at once (the peer waits for them), the telemetry in batches of
        ``lockstep_telemetry_batch`` steps (and whatever is left at the end)."""
        self.pub_out.publish(self.core.encode_samples(samples))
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
            self.pub_tel.publish(self.core.encode_telemetry(rows))
            self.sent[self.topics["telemetry_topic"]] += 1

    def _report_progress(self, n: int) -> None:
        every = self.progress_every
        if every > 0 and (self.k // every != (self.k - n) // every or self.k >= self.steps):
            progress_line(self.k, self.steps)

    # -- real-time ----------------------------------------------------------------------
    def _take_deliveries(self) -> None:
        """Real time, in the stepping thread: every delivery queued on the subscription.
        Arrival = the DDS reception time of the message (when it reached this process)."""
        for raw, arrival in take_all(self.sub_in):
            self.taken_by_loop += 1
            self.core.admit(raw, arrival)

    def _realtime_loop(self) -> None:
        self.scheduling["loop"] = realtime_thread(LOOP_PRIORITY)
        spin = self.realtime_spin
        dt = self.scenario.dt
        core, robot = self.core, self.robot
        t0 = time.monotonic() + 0.05
        self.loop_t0 = time.time() + (t0 - time.monotonic())   # the first deadline, wall clock
        core.start(t0)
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
                if robot is not None:
                    robot.take()
                sample, tel = core.tick(k, time.monotonic(), lateness)
                if robot is not None:
                    robot.publish()
                self._publish_sample(core.encode_samples([sample]))
                telemetry.append(tel)
                if core.diverged_at is not None:
                    self._stop_diverged()
                    return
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

    def _publish_realtime_telemetry(self, rows) -> None:
        try:
            self.pub_tel.publish(self.core.encode_telemetry(rows))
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
