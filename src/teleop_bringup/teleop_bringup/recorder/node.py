"""MCAP recorder node: raw (CDR) subscriptions written to a rosbag2-style MCAP file.

Parameters (declared once, validated at construction):

* ``bag_path`` (string, required): the ``.mcap`` file to create (``.mcap`` is
  appended if missing, like rosbag2; an existing file is refused).
* ``topics`` (string array, required, non-empty): the topics to record.
* ``types`` (string array, optional): one message type per topic, ``''`` or
  a missing array meaning ``std_msgs/msg/Float64MultiArray``.
* ``summary_path`` (string, optional): where finish() writes a JSON summary
  ``{"bag": path, "received": {topic: count}, "bytes": file_size, "payload_bytes": n,
  "first_receive_ns"/"last_receive_ns": t, "view": {view topic: count}, ...}``.
* ``chunk_size`` (int, bytes, default 512 KiB) and ``compression``
  (``zstd`` | ``lz4`` | ``none``, default ``zstd``).
* ``durability`` (``volatile`` | ``transient_local``, default ``volatile``): the
  subscriptions' durability; ``transient_local`` (what teleop-launch uses, matching the
  teleop topics' publishers) also receives what was published before this reader matched.
* ``flush_period`` (float, s, default 1.0): the chunk in progress is closed and handed
  to the OS at least this often while messages arrive, so a SIGKILL loses at most about
  this much of the recording (``teleop-bag recover`` restores the rest).
* ``expected_path`` (string, optional): a JSON file ``{topic: messages published}`` that
  whoever stops the recorder writes before the signal (teleop-launch does, from the
  nodes' summaries): the drain then ends as soon as every count is reached (at most
  DRAIN_MAX_S), instead of after DRAIN_QUIET_S without a message.
* ``view`` (``auto`` | ``sim`` | ``wall`` | ``none``, default ``auto``): also write the
  per-sample view topics (teleop_bringup.view.builder: one JointState/WrenchStamped/Clock message
  per step, stamped with simulated time from the recording's start, or the wall clock),
  built from the telemetry batches received; ``none``: the raw topics only.
* ``foxglove`` (``[HOST:]PORT``, default ``''`` = none): serve the view live on a Foxglove
  WebSocket server there (teleop_bringup.view.live), until the recorder stops.
* ``operator`` (``''`` | ``foxglove``, default ``''``): with ``foxglove`` the live server
  lets a client publish the operator's input, a ``geometry_msgs/msg/Twist`` on
  ``/teleop/operator/twist``, which the recorder publishes on to the master station
  (teleop_bringup.view.operator_inlet); anything else a client publishes is refused and
  counted (the summary's ``operator``).
* ``view_arm`` (string, default ''): an n-joint arm run's joints and link lengths, as
  teleop_bringup.view.arm.ArmView.to_json writes them (teleop-launch sets it for arm
  scenarios): the view's arm topics, tip forces included; '' the view from the telemetry.
* ``taps`` (string array, optional): topics of ``topics`` recorded from their record taps
  (teleop_channel.record_tap: the publisher's copies, in batches, on ``<topic>/record``)
  instead of a subscription of their own; each copy is written under its topic, byte for
  byte, with log_time = when its batch arrived and publish_time = when it was published.
  teleop-launch records the four sample topics so in real time.
* ``run_id`` (string, default ''): record only the Float64MultiArray messages of this run
  (their layout's ``run=<id>`` dimension, teleop_channel.codec); every other message on
  the topics is dropped and counted (``foreign`` in the summary). '' records everything.

A bag that cannot be written (a full disk, an I/O error) stops the recording at once: one
line on stderr saying how much was recorded and that the partial bag is recoverable
(``teleop-bag recover``), the summary's ``error``, exit status 1.

Environment: ``TELEOP_RECORDER_PRIORITY=N`` (N > 0): ``main()`` gives its Fast DDS
threads SCHED_FIFO priority N, if permitted, and the thread that writes the bag normal
scheduling at nice -10 (scheduling.nice_thread: ahead of normal load, but off the
kernel's real-time budget, whose throttling stalled the plant loops); teleop-launch sets
it in real-time mode (see teleop_channel.scheduling).

Throughput: ``main()`` does not spin an executor per message: it waits on the
subscriptions and takes everything queued on each (``record_pending``), and
spins the executor only every 0.1 s for the node's services. Under any other
executor, each callback also takes what else is queued (teleop_bringup.recorder.take).

Timestamps: log_time = receive time on the node clock (system time unless
use_sim_time); publish_time = the DDS source timestamp of the sample, which
Jazzy rclpy hands to a two-argument subscription callback as
``msg_info['source_timestamp']`` (falls back to the receive time if the RMW
reports none).

A channel is added to the bag when the first message of its topic arrives, so
that ``offered_qos_profiles`` holds the publishers' QoS as rosbag2 records
them; topics that never received anything are added (with the QoS of the
publishers known by then) at finish().

``python -m teleop_bringup.recorder.node --ros-args -p bag_path:=run.mcap
-p topics:=[/a,/b]``; SIGINT or SIGTERM: drain (until the expected counts are in, or
no message came for 0.3 s; at most 2 s; a second signal cuts the drain short), then
finish.
"""

from __future__ import annotations

import json
import os
import signal
import sys
import threading
import time
from pathlib import Path
from typing import Any, Optional

import rclpy
from rclpy.clock import ClockType
from rclpy.exceptions import ParameterException, ParameterUninitializedException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile
from rclpy.signals import SignalHandlerOptions

from teleop_channel.parameters import DescribedNode
from teleop_scenario.cli import BadInput, Exit, RunFailed, command

# the parameters (name -> default), also what teleop-launch checks --node-param against
from teleop_bringup.launch.params import RECORDER_PARAMS
from teleop_bag.metadata import qos_profiles_yaml
from teleop_bag.writer import Ros2McapWriter
from teleop_bringup.recorder.drain import DRAIN_MAX_S, DRAIN_QUIET_S, drain, drain_at_stop, drain_to
from teleop_bringup.recorder.params import DEFAULT_TYPE, check_parameters, load_types
from teleop_bringup.recorder.qos import SUBSCRIPTION_QOS, qos_to_dict
from teleop_bringup.recorder.take import SubscriptionTaker

__all__ = ["DEFAULT_TYPE", "DRAIN_MAX_S", "DRAIN_QUIET_S", "RECORDER_PARAMS", "RecorderNode",
           "drain", "drain_to", "main", "qos_to_dict"]

PROG = "teleop-recorder"
NODE_NAME = "teleop_recorder"
SERVICES_EVERY_S = 0.1

class RecorderNode(DescribedNode):
    """Records raw messages of the ``topics`` parameter into an MCAP file (see module doc).

    Extra keyword arguments (``context=``, ``parameter_overrides=``,
    ``namespace=``...) go to rclpy.node.Node.
    """

    def __init__(self, node_name: str = NODE_NAME, **kwargs: Any):
        super().__init__(node_name, **kwargs)
        self._lock = threading.Lock()
        # the subscriptions, taken directly (in `topics` order)
        self._taker = SubscriptionTaker(self.context)
        self._finished = False
        self._summary_written = False
        self._writer: Optional[Ros2McapWriter] = None

        spec = RECORDER_PARAMS
        bag_path = self.declare_parameter("bag_path", spec["bag_path"]).value
        self.declare_parameter("topics", Parameter.Type.STRING_ARRAY)
        self.declare_parameter("types", Parameter.Type.STRING_ARRAY)
        self.declare_parameter("taps", Parameter.Type.STRING_ARRAY)
        summary_path = self.declare_parameter("summary_path", spec["summary_path"]).value
        chunk_size = self.declare_parameter("chunk_size", spec["chunk_size"]).value
        compression = self.declare_parameter("compression", spec["compression"]).value
        self._flush_period = self.declare_parameter("flush_period", spec["flush_period"]).value
        self._expected_path = self.declare_parameter("expected_path",
                                                     spec["expected_path"]).value
        durability = self.declare_parameter("durability", spec["durability"]).value
        self.run_id = self.declare_parameter("run_id", spec["run_id"]).value
        self.error: Optional[str] = None      # why the recording stopped early (a bag error)
        view_mode = self.declare_parameter("view", spec["view"]).value
        foxglove = self.declare_parameter("foxglove", spec["foxglove"]).value
        view_arm = self.declare_parameter("view_arm", spec["view_arm"]).value
        from teleop_bringup.view.operator_inlet import OperatorRelay
        self._operator = OperatorRelay.of_parameter(
            self, self.declare_parameter("operator", spec["operator"]).value, foxglove)
        topics = self._string_array("topics")
        taps = self._string_array("taps")
        types = check_parameters(bag_path, topics, self._string_array("types"), chunk_size,
                                 self._flush_period, compression, durability, view_mode,
                                 taps)
        self._qos = QoSProfile(
            history=SUBSCRIPTION_QOS.history, reliability=SUBSCRIPTION_QOS.reliability,
            durability=(DurabilityPolicy.TRANSIENT_LOCAL if durability == "transient_local"
                        else DurabilityPolicy.VOLATILE))
        self.scheduling = None

        path = Path(bag_path).expanduser()
        if path.suffix != ".mcap":
            path = path.with_name(path.name + ".mcap")
        self._summary_path = Path(summary_path).expanduser() if summary_path else None

        # everything that can fail on a bad type, before creating the file
        classes, self._definitions, self._hashes = load_types(types)

        resolved_topics = []
        for topic in topics:
            try:
                # Relative names live in the node's namespace; record the real name.
                resolved = self.resolve_topic_name(topic)
            except Exception as exc:
                raise ValueError("invalid topic name %r: %s" % (topic, exc)) from None
            if resolved in resolved_topics:
                raise ValueError("topics %r: two resolve to %r" % (topics, resolved))
            resolved_topics.append(resolved)

        self._types: dict[str, str] = dict(zip(resolved_topics, types))
        self._taps = {resolved for topic, resolved in zip(topics, resolved_topics)
                      if topic in taps}
        self._tap_batches: dict[str, int] = {t: 0 for t in self._taps}
        self._tap_errors = 0
        self._counts: dict[str, int] = {t: 0 for t in resolved_topics}
        self._foreign: dict[str, int] = {t: 0 for t in resolved_topics}
        # run filter: the Float64MultiArray topics of a run with a run id
        self._filtered = {t for t, ty in self._types.items() if self.run_id and ty == DEFAULT_TYPE}
        self._payload_bytes = 0
        self._first_log = self._last_log = None      # receive times (ns) of the subscriptions'
        self._last_receive = time.monotonic()
        self._last_flush = self._last_receive
        self._clock = self.get_clock()
        self._clock_kind = self._clock.clock_type
        self._view_errors = 0
        self._open(path, chunk_size, compression, view_mode, foxglove, view_arm)
        self._subscribe(classes, path, view_mode)

    def _open(self, path: Path, chunk_size: int, compression: str, view_mode: str,
              foxglove: str, view_arm: str = "") -> None:
        """The bag writer, the view recorder and the live server."""
        from teleop_bringup.view.arm import ArmView
        from teleop_bringup.view.builder import view_topics
        self._view = self._live = None
        try:
            arm = ArmView.from_json(view_arm)
        except ValueError as exc:
            raise ValueError("parameter 'view_arm': %s" % exc) from None
        if foxglove:
            from teleop_bringup.view.live import LiveView, parse_address
            try:
                self._live = LiveView(*parse_address(foxglove), topics=view_topics(arm),
                                      operator=self._operator and self._operator.inlet)
            except Exception as exc:   # a bad address, the port in use
                raise ValueError("parameter 'foxglove' = %r: %s" % (foxglove, exc)) from None
        self._writer = Ros2McapWriter(
            path, chunk_size=chunk_size,
            compression=None if str(compression).lower() in ("none", "") else compression)
        if view_mode != "none" or self._live is not None:
            from teleop_bringup.view.recording import ViewRecorder
            self._view = ViewRecorder(self._writer if view_mode != "none" else None,
                                      "auto" if view_mode == "none" else view_mode,
                                      live=self._live, chunk_bytes=chunk_size, arm=arm)

    def _subscribe(self, classes: dict, path: Path, view_mode: str) -> None:
        """A raw subscription per topic (the writer is finished if one cannot be made)."""
        try:
            for topic, type_name in self._types.items():
                handler = self._on_tap if topic in self._taps else self._on_message
                source, cls = topic, classes[type_name]
                if topic in self._taps:
                    from std_msgs.msg import UInt8MultiArray
                    from teleop_channel.record_tap import record_topic
                    source, cls = record_topic(topic), UInt8MultiArray
                sub = self.create_subscription(
                    cls, source, self._make_callback(topic, handler), self._qos, raw=True)
                self._taker.add(topic, sub, handler)
        except BaseException:
            self._finished = True
            self._writer.finish()
            if self._live is not None:
                self._live.stop()
            raise
        self.get_logger().info("recording %d topic(s) to %s: %s%s"
                               % (len(self._types), path, ", ".join(
                                   t + (" (from its record tap)" if t in self._taps else "")
                                   for t in self._types),
                                  "" if view_mode == "none" else " (and the view, %s time)"
                                  % view_mode))
        if self._live is not None:
            self.get_logger().info("live view (Foxglove WebSocket): %s" % self._live.url)

    # ------------------------------------------------------------ helpers
    def _string_array(self, name: str) -> list[str]:
        try:
            param = self.get_parameter(name)
        except ParameterUninitializedException:
            return []
        if param.type_ == Parameter.Type.NOT_SET:
            return []
        if param.type_ != Parameter.Type.STRING_ARRAY:
            raise ValueError("parameter %r must be a string array" % name)
        return [str(v) for v in param.value]

    def _make_callback(self, topic: str, handler):
        def callback(data: bytes, info: dict[str, Any]) -> None:
            handler(topic, data, info)
            self._taker.take_pending()
        return callback

    def record_pending(self, timeout_sec: float) -> int:
        """Wait up to ``timeout_sec`` for messages on the subscriptions, record all queued
        ones; the number recorded. What ``main()`` spins instead of the executor
        (teleop_bringup.recorder.take)."""
        self._taker.wait(timeout_sec)
        before = sum(self._counts.values())
        self._taker.take_pending()
        return sum(self._counts.values()) - before

    def _now_ns(self) -> int:
        """The node clock's time: system time (time.time_ns(), 40x cheaper than
        Clock.now()) unless a ROS time override (use_sim_time) is active."""
        clock = self._clock
        if self._clock_kind == ClockType.SYSTEM_TIME or (
                self._clock_kind == ClockType.ROS_TIME and not clock.ros_time_is_active):
            return time.time_ns()
        return clock.now().nanoseconds

    def _on_message(self, topic: str, data: bytes, info: dict[str, Any],
                    log_time: Optional[int] = None) -> None:
        """Record one message (log_time: now, unless given: a record tap's arrival)."""
        if log_time is None:
            log_time = self._now_ns()
        # DDS source timestamp (publisher clock at write); 0/None if the RMW has none.
        publish_time = info.get("source_timestamp") or log_time
        if topic in self._filtered:
            from teleop_channel.wire import wire_run_id
            if wire_run_id(data) != self.run_id:
                self._count_foreign(topic)
                return
        with self._lock:
            if self._finished or self.error is not None:
                return
            writer = self._writer
            try:
                if not writer.has_topic(topic):
                    self._add_channel(topic)
                writer.write(topic, data, log_time, publish_time)
                if self._first_log is None:
                    self._first_log = log_time
                self._last_log = log_time
                self._counts[topic] += 1
                self._payload_bytes += len(data)
                if self._view is not None:
                    self._offer_view(topic, data, log_time)
                now = self._last_receive = time.monotonic()
                if now - self._last_flush >= self._flush_period:   # bounded loss on SIGKILL
                    if self._view is not None:
                        self._view.flush()
                    writer.flush()
                    self._last_flush = now
            except OSError as exc:
                self._failed(exc)

    def _on_tap(self, topic: str, data: bytes, info: dict[str, Any]) -> None:
        """A record-tap batch of ``topic``: each copy recorded as if it had come itself,
        stamped with its publish time (teleop_channel.record_tap)."""
        from teleop_channel import record_tap
        try:
            run_id, entries = record_tap.decode(data)
        except record_tap.TapDecodeError as exc:
            self._tap_errors += 1
            from teleop_channel.node_log import throttled_warning
            throttled_warning(self.get_logger(), (id(self), "tap", topic),
                              "%s: dropped a record-tap message: %s" % (topic, exc))
            return
        if self.run_id and run_id != self.run_id:
            self._count_foreign(topic)
            return
        self._tap_batches[topic] += 1
        arrival = self._now_ns()        # the batch's: every copy in it came now
        for publish_ns, payload in entries:
            self._on_message(topic, payload, {"source_timestamp": publish_ns}, arrival)

    def _count_foreign(self, topic: str) -> None:
        self._foreign[topic] += 1
        if sum(self._foreign.values()) == 1:
            self.get_logger().warning(
                "%s: dropped a message of another run (this run %r): another teleop run "
                "shares this ROS domain" % (topic, self.run_id))

    def _failed(self, exc: OSError) -> None:
        """The bag cannot be written (ENOSPC, EIO, ...): stop recording, say what is kept."""
        from teleop_scenario.cli import describe_os_error
        path = self._writer.path
        try:
            size = path.stat().st_size
        except OSError:
            size = 0
        n = sum(self._counts.values())
        reason = describe_os_error(exc).split(": ", 1)[-1] if exc.filename else \
            describe_os_error(exc)
        self.error = (
            f"cannot write the bag: {reason}; {n} message(s) recorded before ({size / 2**20:.2f}"
            f" MiB on disk); the partial bag {path} is kept and recoverable: `teleop-bag "
            f"recover {path} OUT.mcap` (OUT on a disk with free space)")
        self._finished = True
        try:
            self._writer.abandon()
        except Exception:
            pass

    def _offer_view(self, topic: str, data: bytes, log_time: int) -> None:
        """The view takes what it needs; a message it cannot read is recorded all the same
        (the raw topics are the record) and only warned about."""
        try:
            self._view.offer(topic, data, log_time)
        except Exception as exc:
            self._view_errors += 1
            from teleop_channel.node_log import throttled_warning
            throttled_warning(self.get_logger(), (id(self), "view", topic),
                              "view: %s: message not in the view: %s" % (topic, exc))

    def _add_channel(self, topic: str, *, receiving: bool = True) -> None:
        type_name = self._types[topic]
        try:
            publishers = self.get_publishers_info_by_topic(topic)
        except Exception:  # graph query failure must not lose the message
            publishers = []
        profiles = [qos_to_dict(p.qos_profile) for p in publishers]
        if not profiles and receiving:
            # A message came but its publisher is not (yet) in the graph cache:
            # record what we asked for, which that publisher matched.
            profiles = [qos_to_dict(SUBSCRIPTION_QOS)]
        local_hash = self._hashes.get(type_name, "")
        advertised = {str(p.topic_type_hash) for p in publishers
                      if getattr(p.topic_type_hash, "version", -1) >= 1}
        if local_hash and advertised and advertised != {local_hash}:
            self.get_logger().warning(
                "topic %s: publishers advertise type hash(es) %s, local %s definition has %s"
                % (topic, sorted(advertised), type_name, local_hash))
        if not local_hash and len(advertised) == 1:
            local_hash = advertised.pop()
        self._writer.add_topic(topic, type_name, qos_profiles_yaml(profiles), local_hash,
                               definition=self._definitions[type_name])

    # ------------------------------------------------------------ public API
    @property
    def bag_path(self) -> Optional[Path]:
        return self._writer.path if self._writer is not None else None

    @property
    def last_receive_monotonic(self) -> float:
        """time.monotonic() of the last recorded message (node creation if none)."""
        return self._last_receive

    @property
    def finished(self) -> bool:
        return self._finished

    def expected_counts(self) -> Optional[dict[str, int]]:
        """The counts of ``expected_path`` (None: no such parameter or file, or unreadable)."""
        if not self._expected_path:
            return None
        try:
            data = json.loads(Path(self._expected_path).read_text(encoding="utf-8"))
            expected = {str(t): int(n) for t, n in data.items()}
        except (OSError, ValueError, AttributeError, TypeError):
            return None
        if self._operator is not None:      # the run is over: what this node sent, too
            expected.update(self._operator.close())
        return expected

    def foreign_counts(self) -> dict[str, int]:
        """Messages of another run dropped, per topic (``run_id`` set)."""
        return dict(self._foreign)

    def received_counts(self) -> dict[str, int]:
        """Messages received (and written) per topic."""
        with self._lock:
            return dict(self._counts)

    def finish(self) -> Optional[dict[str, Any]]:
        """Close the bag and write the summary; idempotent. Returns the summary dict."""
        with self._lock:
            if self._writer is None or self._summary_written:
                return None
            view_counts = {}
            if not self._finished:
                self._finished = True
                try:
                    try:
                        for topic in self._types:
                            if not self._writer.has_topic(topic):
                                self._add_channel(topic, receiving=False)
                        if self._view is not None:
                            try:
                                view_counts = self._view.finish()
                            except Exception as exc:   # the raw topics are the record
                                self._view_errors += 1
                                self.get_logger().error("view: not finished: %s" % exc)
                    finally:
                        self._writer.finish()
                except OSError as exc:      # the summary did not fit on the disk
                    self._failed(exc)
            if self._live is not None:
                self._live.stop()
            self._summary_written = True
            counts = dict(self._counts)
            payload = self._payload_bytes
        path = self._writer.path
        try:
            size = path.stat().st_size
        except OSError:
            size = 0
        from teleop_channel.proc_stats import cpu_seconds, peak_rss_kb, sched_policy
        summary = {
            "bag": str(path),
            "received": counts,
            "bytes": size,
            "payload_bytes": payload,
            "run_id": self.run_id,
            "foreign": dict(self._foreign),
            "error": self.error,
            "peak_rss_kb": peak_rss_kb(),
            "cpu_s": cpu_seconds(),
            "sched": sched_policy(),
            "first_receive_ns": self._first_log,
            "last_receive_ns": self._last_log,
            "view": view_counts if self._view is not None and self._view.writer else {},
            "view_errors": self._view_errors,
        }
        if self._taps:
            summary["taps"] = {"batches": dict(self._tap_batches), "errors": self._tap_errors}
        if self._live is not None:
            summary["live_published"] = self._live.published
        if self._operator is not None:
            summary["operator"] = self._operator.summary()
        if self._summary_path is not None:
            self._summary_path.parent.mkdir(parents=True, exist_ok=True)
            tmp = self._summary_path.with_name(self._summary_path.name + ".tmp")
            tmp.write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
            os.replace(tmp, self._summary_path)
        try:
            if self.error is None:
                self.get_logger().info("bag finished: %s (%d messages, %d bytes)"
                                       % (path, sum(counts.values()), summary["bytes"]))
        except Exception:  # logging after rclpy shutdown
            pass
        return summary

    def destroy_node(self):
        try:
            self.finish()
        finally:
            super().destroy_node()


def _env_priority() -> int:
    try:
        return int(os.environ.get("TELEOP_RECORDER_PRIORITY", "0") or 0)
    except ValueError:
        return 0


@command(PROG)
def main(args: Optional[list[str]] = None) -> int:
    """Console entry point ``teleop-recorder``: 0 once the bag is finished (a SIGINT or
    SIGTERM is how a recording ends), 2 on a bad parameter, 1 if the bag could not be
    written (the one-line error says how much was kept)."""
    from teleop_channel.run_loop import node_help, wants_help
    if wants_help(args):
        return node_help(PROG, "The MCAP recorder node (bag_path and topics are required).",
                         RECORDER_PARAMS, scenario=False)
    signals_seen = []

    def on_signal(signum, _frame):
        # No exception from here: it could land in the middle of a bag write.
        signals_seen.append(signum)

    # Our handlers, not rclpy's: rclpy's would shut the context down at once,
    # leaving no chance to drain the messages still in flight.
    previous = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        previous[sig] = signal.signal(sig, on_signal)

    node = None
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        executor = SingleThreadedExecutor()
        try:
            node = RecorderNode()
        except (ValueError, ParameterException, OSError) as exc:
            raise BadInput("cannot start recording: %s" % " ".join(str(exc).split())) from None
        executor.add_node(node)
        priority = _env_priority()
        if priority > 0:
            from teleop_channel.scheduling import nice_thread, realtime_process
            # every thread SCHED_FIFO but this one, which writes the bag: normal, nice -10,
            # off the kernel's real-time budget (teleop_channel.scheduling)
            node.scheduling = (f"{realtime_process(priority, include_main=False)}; "
                               f"writer {nice_thread()}")
        # Record from the subscriptions directly (record_pending); spin the executor for
        # the node's services (parameters, type descriptions) every SERVICES_EVERY_S.
        next_spin = 0.0
        while not signals_seen and rclpy.ok() and node.error is None:
            node.record_pending(0.1)
            now = time.monotonic()
            if now >= next_spin:
                executor.spin_once(timeout_sec=0.0)
                next_spin = now + SERVICES_EVERY_S
        if signals_seen and rclpy.ok() and node.error is None:
            drain_at_stop(executor, node, lambda: len(signals_seen) > 1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        try:
            if node is not None:
                node.finish()
                node.destroy_node()
        finally:
            rclpy.try_shutdown()
            for sig, handler in previous.items():
                signal.signal(sig, handler)
    if node is not None and node.error is not None:
        raise RunFailed(node.error)
    return Exit.OK


if __name__ == "__main__":
    sys.exit(main())
