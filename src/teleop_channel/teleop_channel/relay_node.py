"""teleop-channel: the delay-injecting relay between master and slave.

The node only moves data: each direction's data path is a
:class:`~teleop_channel.relay_core.RelayCore` (admission, delay line or release queue,
impairments, encoding); the node declares the parameters, makes the publishers and the
subscriptions, runs the executor callbacks and the release thread, and logs.

lock-step mode: each sample is forwarded at once, stamped by
:class:`~teleop_channel.impairments.ImpairedLine` with the step it is delivered at (k + D1
towards the slave, k + D2 towards the master, plus any jitter; a lost sample becomes a
tick); the channel opens with one tick per direction covering steps 0 .. D - 1. With every
impairment off the line is exactly a DelayLine.
real-time mode: each sample is released T after it was sent (:class:`ReleaseQueue`) by a
real-time thread (scheduling.realtime_thread) that takes the samples from the subscriptions
itself (no other Python thread runs in the process meanwhile), waits until the next
release time (an arrival wakes it) and publishes everything due then, one message per
direction;
:class:`RealtimeImpairer` drops, delays or duplicates samples with the same seeded decisions.

Every received sample passes a :class:`SampleGuard` (stale, duplicate or out-of-sequence
indices are dropped and counted); the counters go to ``/teleop/channel/telemetry``
(:class:`ChannelTelemetry`) every ``telemetry_every`` received samples and at the end.
"""
from __future__ import annotations

import sys
import threading
import time

from rclpy.node import Node

from teleop_scenario.cli import Exit, command
from teleop_scenario.ros_params import declare_scenario

from teleop_plants import layouts

from . import codec, topics
from .node_log import DeferredLog
from .node_params import RELAY_PARAMS, declare
from .parameters import DescribedNode
from .proc_stats import cpu_seconds, peak_rss_kb, sched_policy, write_summary
from .rclpy_private import (SubscriptionWaiter, destroy_private, private_subscription,
                            take_all)
from .relay_core import RelayCore
from .run_loop import gate_open, owns_process, run_node, wait_acked
from .scheduling import (IO_PRIORITY, REALTIME_SPIN, RELEASE_PRIORITY, realtime_process,
                         realtime_thread, sleep_until)
from .station_core import MODES
from .station_node import codec_msg_type, create_tap
from .wire import wire_encode_rows, wire_own


# The release thread waits on the subscriptions until this long before a release, then
# sleeps to it on the monotonic timer: a wait set's timeout ends 30-40 us later than a
# SCHED_FIFO sleep here (p50 67 against 34 us).
RELEASE_EARLY = 0.0003
# Whether the release thread waits on the subscriptions (an arrival wakes it) or sleeps on
# the timer to its next release, at most one step (dt). An arrival is due T after it was
# sent (T > 0, tens of ms), so it is never due before the next queued release unless it
# arrived that late; polling every step finds such a sample within dt. A wait-set wait
# costs about 60 us of CPU here and an empty take 14 us, against 16 us for a timer sleep
# (A/B: bench/ab/realtime_release_and_wire.json), and the thread used to wake about 3.6 times a step.
RELEASE_WAKES_ON_ARRIVAL = False


class Direction:
    """One direction of the channel as the node wires it: its topics, publisher,
    subscription and record tap around its :class:`RelayCore`."""

    def __init__(self, node: Node, core: RelayCore, in_topic: str, out_topic: str,
                 tap: bool = False):
        self.core, self.name = core, core.name
        self.in_topic, self.out_topic = in_topic, out_topic
        sc = node.scenario
        width = core.out_layout.width
        if core.lockstep:
            # a delivery message holds about one incoming batch: at most the lookahead D rows
            depth = topics.history_depth(topics.message_bytes(max(1, int(core.delay_steps)),
                                                              width))
        else:
            # real time: one sample per message, RECORDER_SLACK_S of them for a reader behind
            depth = topics.realtime_depth(1.0 / sc.dt, topics.message_bytes(1, width))
        self.pub = node.create_publisher(codec_msg_type(), out_topic, topics.teleop_qos(depth))
        # real time: the recorder records the deliveries from batched copies (record_tap)
        self.pub_tap = self.tap = None
        if tap and not core.lockstep:
            self.pub_tap, self.tap = create_tap(
                node, out_topic, topics.message_bytes(1, width), 1.0 / sc.dt, core.run_id)
        self.sub = None
        self.sent = 0          # messages
        self.ready = False     # real time: the station's ready message arrived

    def publish(self, data: bytes) -> None:
        """One delivery message out (and its copy into the record tap); counted."""
        self.pub.publish(data)
        self.sent += 1
        if self.tap is not None:
            self.tap.add(data)


class RelayNode(DescribedNode):
    def __init__(self, **kwargs):
        super().__init__("teleop_channel", **kwargs)
        sc = self.scenario = declare_scenario(self)
        self.mode = declare(self, RELAY_PARAMS, "mode")
        if self.mode not in MODES:
            from teleop_scenario.config import ConfigError
            raise ConfigError(f"mode = {self.mode!r}: must be one of {', '.join(MODES)}")
        p = {key: declare(self, RELAY_PARAMS, key) for key in (
            "master_in_topic", "slave_out_topic", "slave_in_topic", "master_out_topic")}
        self.recorders = declare(self, RELAY_PARAMS, "recorders")
        self.telemetry_every = declare(self, RELAY_PARAMS, "telemetry_every")
        telemetry_topic = declare(self, RELAY_PARAMS, "telemetry_topic")
        self.summary_path = declare(self, RELAY_PARAMS, "summary_path")
        self.run_id = declare(self, RELAY_PARAMS, "run_id")
        self.realtime_spin = REALTIME_SPIN
        self.scheduling: dict = {}
        self.steps = sc.steps
        qos = topics.teleop_qos()
        lockstep = self.mode == "lockstep"
        tap = declare(self, RELAY_PARAMS, "record_tap")
        # the release thread never calls rclpy's logger (node_log.DeferredLog)
        self.log = DeferredLog(self.get_logger())
        ends = ((p["master_in_topic"], p["slave_out_topic"]),
                (p["slave_in_topic"], p["master_out_topic"]))
        self.dirs = [
            Direction(self, RelayCore(sc, i, lockstep=lockstep, run_id=self.run_id,
                                      log=self.log, topic=in_topic),
                      in_topic, out_topic, tap)
            for i, (in_topic, out_topic) in enumerate(ends)]
        self.telemetry_topic = telemetry_topic
        self.pub_tel = self.create_publisher(codec_msg_type(), telemetry_topic, qos)
        self.telemetry_sent = 0
        self._tel_lock = threading.Lock()
        self._received_since_telemetry = 0
        for d in self.dirs:
            d.sub = self.create_subscription(codec_msg_type(), d.in_topic,
                                             lambda msg, d=d: self._on_sample(d, msg), qos,
                                             raw=True)
            if self.mode == "realtime":     # the release thread takes them (rclpy_private)
                private_subscription(self, d.sub)
        self.done = False
        self.exit_code = Exit.OK
        self._open = False
        self._finished = False
        self._thread: threading.Thread | None = None
        self._gate_timer = self.create_timer(0.01, self._check_gate)
        self._log_timer = self.create_timer(0.1, self.log.flush)

    @property
    def foreign(self) -> int:
        """Messages of another run (another run id) dropped, both directions."""
        return sum(d.core.foreign for d in self.dirs)

    def _check_gate(self) -> None:
        # the stations and the recorders on the deliveries (with a record tap, the
        # recorders on the tap instead), the recorders on the telemetry
        pubs = [(d.pub, 1 + (0 if d.tap is not None else self.recorders)) for d in self.dirs]
        pubs += [(d.pub_tap, self.recorders) for d in self.dirs if d.tap is not None]
        if self._open or not gate_open(pubs + [(self.pub_tel, self.recorders)],
                                       [d.sub for d in self.dirs]):
            return
        if self.mode == "realtime" and not self._stations_ready():
            return
        self._open = True
        self._gate_timer.cancel()
        if self.mode == "lockstep":
            for d in self.dirs:
                d.pub.publish(d.core.opening())
                d.sent += 1
        else:
            # real time: an empty delivery message to each station opens the run; both
            # stations start their loops when it arrives (station_node._check_gate), so
            # their step indices are a few ms apart however long each one's discovery took
            for d in self.dirs:
                d.publish(d.core.ready_message())
            if owns_process():      # not when sharing a process (in-process runs, tests)
                self.scheduling["process"] = realtime_process(IO_PRIORITY)
            self._thread = threading.Thread(target=self._release_loop, daemon=True,
                                            name="teleop_release")
            self._thread.start()

    def _stations_ready(self) -> bool:
        """Real time: whether each station's ready message (its first message, sent once
        its own matches are complete) arrived; taken here, before the release thread runs.
        Only then is the opening sent: a station matched one way only (a writer can see a
        reader before the reader sees the writer) would otherwise get it seconds late."""
        for d in self.dirs:
            for raw, arrival in take_all(d.sub):
                try:
                    own = wire_own(raw, self.run_id, d.core.on_foreign)
                except codec.DecodeError:
                    own = None
                if own is not None:
                    d.ready = True
                    d.core.queue(d.core.admit(raw), arrival)   # rows: none in it
        return all(d.ready for d in self.dirs)

    def destroy_node(self):
        destroy_private(self)
        return super().destroy_node()

    def _all_sent(self) -> bool:
        return all(x.core.last_k >= self.steps - 1 for x in self.dirs)

    def _on_sample(self, d: Direction, msg) -> None:
        """Executor callback: lock-step forwarding (in real time only if an executor took
        a message of a private subscription, which rclpy 7.1 never does)."""
        if self.mode == "lockstep":
            out, n = d.core.forward(msg)
            if out is not None:
                d.pub.publish(out)
                d.sent += 1
            self._count_for_telemetry(n)
            if self._all_sent():
                self.done = True
        else:
            admitted = d.core.admit(msg)
            d.core.queue(admitted, time.time())
            self._count_for_telemetry(len(admitted))

    def _take_samples(self) -> None:
        """Real time, in the release thread: every sample queued on both subscriptions;
        arrival = the DDS reception time."""
        for d in self.dirs:
            for raw, arrival in take_all(d.sub):
                admitted = d.core.admit(raw)
                d.core.queue(admitted, arrival)
                self._count_for_telemetry(len(admitted))

    def _release_loop(self) -> None:
        """Release every sample at its time (stamp + T). The thread takes the samples
        itself: it sleeps on the timer to the earliest release or one step (dt), whichever
        comes first, busy-waits the last ``realtime_spin`` s, publishes all that is due, one
        message per direction, then takes what arrived meanwhile (with
        RELEASE_WAKES_ON_ARRIVAL it waits on the two subscriptions instead, until
        RELEASE_EARLY s before the earliest release, and an arrival wakes it)."""
        try:
            self._release_until_done()
        except Exception as err:    # a dead release thread must say so, not go quiet
            import traceback
            traceback.print_exc()
            self.log.error(f"the release thread failed: {type(err).__name__}: "
                           f"{err}; stopping")
            self.exit_code = Exit.FAILED
            self.done = True

    def _release_until_done(self) -> None:
        self.scheduling["release"] = realtime_thread(RELEASE_PRIORITY)
        spin, poll = self.realtime_spin, self.scenario.dt
        waiter = (SubscriptionWaiter(self.context, [d.sub for d in self.dirs])
                  if RELEASE_WAKES_ON_ARRIVAL else None)
        while not self.done:
            self._release_due(time.time())
            self._take_samples()
            nexts = [t for t in (d.core.next_release() for d in self.dirs) if t is not None]
            if not nexts and self._all_sent():
                self.done = True
                return
            if waiter is None:
                sleep_until(min(nexts + [time.time() + poll]), spin, clock=time.time)
                continue
            if not nexts:
                waiter.wait(0.05)
                continue
            release = min(nexts)
            left = release - time.time()
            if left > RELEASE_EARLY:
                waiter.wait(left - RELEASE_EARLY)    # an arrival ends it early: look again
                continue
            sleep_until(release, spin, clock=time.time)

    def _release_due(self, now: float) -> None:
        for d in self.dirs:
            out, _ = d.core.release(now)
            if out is not None:
                d.publish(out)

    def _count_for_telemetry(self, n: int) -> None:
        self._received_since_telemetry += n
        if self._received_since_telemetry >= self.telemetry_every:
            self._received_since_telemetry = 0
            self._publish_telemetry()

    def _publish_telemetry(self) -> None:
        """The counters as one ChannelTelemetry row (the recorder keeps them with the run)."""
        m, s = (d.core for d in self.dirs)
        row = layouts.ChannelTelemetry(float(m.last_k), float(s.last_k), *m.stats(),
                                       *s.stats())
        with self._tel_lock:
            self.pub_tel.publish(wire_encode_rows(layouts.CHANNEL_TELEMETRY, [row], self.run_id))
            self.telemetry_sent += 1

    def finish(self) -> None:
        if self._finished:
            return
        self._finished = True
        if self._thread is not None:
            self.done = True            # interrupted: the release thread stops (<= 50 ms)
            self._thread.join(timeout=5.0)
        try:
            self._publish_telemetry()
            for d in self.dirs:
                if d.tap is not None:
                    d.tap.flush()
            wait_acked([d.pub for d in self.dirs] + [self.pub_tel]
                       + [d.pub_tap for d in self.dirs if d.pub_tap is not None],
                       topics.RECORDER_SLACK_S if self.mode == "realtime" else 5.0)
        except Exception:   # interrupted: the context may be gone, nothing to wait for
            pass
        self.log.flush()
        write_summary(self.summary_path, self.summary())

    def summary(self) -> dict:
        return {"node": self.get_name(), "mode": self.mode,
                "sent": {**{d.out_topic: d.sent for d in self.dirs},
                         self.telemetry_topic: self.telemetry_sent},
                "forwarded": {d.name: d.core.forwarded for d in self.dirs},
                "tap": {d.out_topic: None if d.tap is None else {
                    "messages": d.tap.messages, "batches": d.tap.batches} for d in self.dirs},
                "impairments": {d.name: d.core.counts.as_dict() for d in self.dirs},
                "guard": {d.name: dict(d.core.guard.counts) for d in self.dirs},
                "rejected": sum(d.core.rejected for d in self.dirs),
                "exit_code": self.exit_code,
                "run_id": self.run_id, "foreign": self.foreign, "peak_rss_kb": peak_rss_kb(),
                "cpu_s": cpu_seconds(), "sched": sched_policy(),
                **({"scheduling": dict(self.scheduling)} if self.scheduling else {})}


@command("teleop-channel")
def main(args: list[str] | None = None) -> int:
    return run_node(RelayNode, args, usage=(
        "teleop-channel", "The delay-injecting channel relay between master and slave.",
        RELAY_PARAMS))


if __name__ == "__main__":
    sys.exit(main())
