"""MCAP recorder node: raw (CDR) subscriptions written to a rosbag2-style MCAP file.

Parameters (declared once, validated at construction):

* ``bag_path`` (string, required): the ``.mcap`` file to create (``.mcap`` is
  appended if missing, like rosbag2; an existing file is refused).
* ``topics`` (string array, required, non-empty): the topics to record.
* ``types`` (string array, optional): one message type per topic, ``''`` or
  a missing array meaning ``std_msgs/msg/Float64MultiArray``.
* ``summary_path`` (string, optional): where finish() writes a JSON summary
  ``{"bag": path, "received": {topic: count}, "bytes": file_size,
  "payload_bytes": n}``.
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

Environment: ``TELEOP_RECORDER_PRIORITY=N`` (N > 0): ``main()`` gives all its
threads (DDS receive threads and the one that writes the bag) SCHED_FIFO priority
N, if permitted; teleop-launch sets it in real-time mode (see
teleop_channel.node_tools): under load a normal-priority recorder fell more than the
publishers' 5000-message history behind and lost messages.

Throughput: ``main()`` does not spin an executor per message: it waits on the
subscriptions and takes everything queued on each (``record_pending``), and
spins the executor only every 0.1 s for the node's services. Under any other
executor, each callback also takes what else is queued (``_take_pending``).

Timestamps: log_time = receive time on the node clock (system time unless
use_sim_time); publish_time = the DDS source timestamp of the sample, which
Jazzy rclpy hands to a two-argument subscription callback as
``msg_info['source_timestamp']`` (falls back to the receive time if the RMW
reports none).

A channel is added to the bag when the first message of its topic arrives, so
that ``offered_qos_profiles`` holds the publishers' QoS as rosbag2 records
them; topics that never received anything are added (with the QoS of the
publishers known by then) at finish().

``python -m teleop_bringup.recorder_node --ros-args -p bag_path:=run.mcap
-p topics:=[/a,/b]``; SIGINT or SIGTERM: drain (until the expected counts are in, or
no message came for 0.3 s; at most 2 s; a second signal cuts the drain short), then
finish.
"""

from __future__ import annotations

import importlib
import json
import os
import signal
import sys
import threading
import time
from contextlib import ExitStack
from pathlib import Path
from typing import Any, Dict, List, Optional

import rclpy
from rclpy.clock import ClockType
from rclpy.exceptions import ParameterException, ParameterUninitializedException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile,
                       ReliabilityPolicy)
from rclpy.signals import SignalHandlerOptions

from teleop_bringup.mcap_writer import (DEFAULT_CHUNK_SIZE, MessageDefinitionNotFoundError,
                                        Ros2McapWriter, message_definition, qos_profiles_yaml,
                                        type_hash)

__all__ = ['DEFAULT_TYPE', 'RecorderNode', 'drain', 'drain_to', 'main', 'qos_to_dict']

DEFAULT_TYPE = 'std_msgs/msg/Float64MultiArray'
NODE_NAME = 'teleop_recorder'
DRAIN_QUIET_S = 0.3
DRAIN_MAX_S = 2.0
# Messages taken straight from the subscriptions per executor wake-up (see _take_pending).
TAKE_BATCH = 2000
SERVICES_EVERY_S = 0.1

# Compatible with the system's publishers (reliable, keep_all/keep_last,
# volatile) and does not drop anything on the reader side.
SUBSCRIPTION_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_ALL,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)


def _policy_str(enum_cls, value) -> str:
    try:
        return enum_cls(int(value)).short_key
    except (ValueError, AttributeError):
        return 'unknown'


def _duration_ns(value) -> int:
    ns = getattr(value, 'nanoseconds', value)
    return int(ns)


def qos_to_dict(qos: QoSProfile) -> Dict[str, Any]:
    """rclpy QoSProfile -> the mapping mcap_writer.qos_profiles_yaml() serializes."""
    return {
        'history': _policy_str(HistoryPolicy, qos.history),
        'depth': int(qos.depth),
        'reliability': _policy_str(ReliabilityPolicy, qos.reliability),
        'durability': _policy_str(DurabilityPolicy, qos.durability),
        'deadline': _duration_ns(qos.deadline),
        'lifespan': _duration_ns(qos.lifespan),
        'liveliness': _policy_str(LivelinessPolicy, qos.liveliness),
        'liveliness_lease_duration': _duration_ns(qos.liveliness_lease_duration),
        'avoid_ros_namespace_conventions': bool(qos.avoid_ros_namespace_conventions),
    }


def _import_message_class(type_name: str):
    parts = type_name.split('/')
    if len(parts) == 2:
        parts = [parts[0], 'msg', parts[1]]
    if len(parts) != 3 or not all(parts):
        raise ValueError('invalid message type %r (expected pkg/msg/Type)' % type_name)
    package, namespace, name = parts
    try:
        module = importlib.import_module('%s.%s' % (package, namespace))
        return getattr(module, name)
    except (ImportError, AttributeError) as exc:
        raise ValueError('message type %r cannot be imported: %s' % (type_name, exc)) from None


class RecorderNode(Node):
    """Records raw messages of the ``topics`` parameter into an MCAP file (see module doc).

    Extra keyword arguments (``context=``, ``parameter_overrides=``,
    ``namespace=``...) go to rclpy.node.Node.
    """

    def __init__(self, node_name: str = NODE_NAME, **kwargs: Any):
        super().__init__(node_name, **kwargs)
        self._lock = threading.Lock()
        self._take_lock = threading.Lock()
        self._wait_set = None
        self._taken_from: List[Any] = []     # (topic, subscription), in `topics` order
        self._finished = False
        self._writer: Optional[Ros2McapWriter] = None

        bag_path = self.declare_parameter('bag_path', '').value
        self.declare_parameter('topics', Parameter.Type.STRING_ARRAY)
        self.declare_parameter('types', Parameter.Type.STRING_ARRAY)
        summary_path = self.declare_parameter('summary_path', '').value
        chunk_size = self.declare_parameter('chunk_size', DEFAULT_CHUNK_SIZE).value
        compression = self.declare_parameter('compression', 'zstd').value
        self._flush_period = self.declare_parameter('flush_period', 1.0).value
        self._expected_path = self.declare_parameter('expected_path', '').value
        durability = self.declare_parameter('durability', 'volatile').value
        if durability not in ('volatile', 'transient_local'):
            raise ValueError("parameter 'durability' must be volatile or transient_local, got %r"
                             % (durability,))
        self._qos = QoSProfile(
            history=SUBSCRIPTION_QOS.history, reliability=SUBSCRIPTION_QOS.reliability,
            durability=(DurabilityPolicy.TRANSIENT_LOCAL if durability == 'transient_local'
                        else DurabilityPolicy.VOLATILE))
        self.scheduling = None

        topics = self._string_array('topics')
        types = self._string_array('types')

        if not isinstance(bag_path, str) or not bag_path.strip():
            raise ValueError("parameter 'bag_path' is required (a non-empty string)")
        if not topics:
            raise ValueError("parameter 'topics' must be a non-empty string array")
        if any(not t.strip() for t in topics):
            raise ValueError("parameter 'topics' contains an empty topic name: %r" % (topics,))
        if len(set(topics)) != len(topics):
            raise ValueError("parameter 'topics' has duplicates: %r" % (topics,))
        if types and len(types) != len(topics):
            raise ValueError("parameter 'types' must be empty or have one entry per topic "
                             '(%d topics, %d types)' % (len(topics), len(types)))
        if not isinstance(chunk_size, int) or chunk_size <= 0:
            raise ValueError("parameter 'chunk_size' must be a positive integer (bytes), got %r"
                             % (chunk_size,))
        if not isinstance(self._flush_period, (int, float)) or not self._flush_period > 0:
            raise ValueError("parameter 'flush_period' must be > 0 s, got %r"
                             % (self._flush_period,))
        if str(compression).lower() not in ('zstd', 'lz4', 'none', ''):
            raise ValueError("parameter 'compression' must be zstd, lz4 or none, got %r"
                             % (compression,))
        types = [t.strip() or DEFAULT_TYPE for t in types] or [DEFAULT_TYPE] * len(topics)

        path = Path(bag_path).expanduser()
        if path.suffix != '.mcap':
            path = path.with_name(path.name + '.mcap')
        self._summary_path = Path(summary_path).expanduser() if summary_path else None

        # Everything that can fail on a bad type, before creating the file.
        classes = {}
        self._definitions: Dict[str, str] = {}
        self._hashes: Dict[str, str] = {}
        for type_name in set(types):
            classes[type_name] = _import_message_class(type_name)
            try:
                self._definitions[type_name] = message_definition(type_name)
            except MessageDefinitionNotFoundError as exc:
                raise ValueError('no message definition for %r: %s' % (type_name, exc)) from None
            try:
                self._hashes[type_name] = type_hash(type_name)
            except MessageDefinitionNotFoundError:
                self._hashes[type_name] = ''  # taken from the publishers at the first message

        resolved_topics = []
        for topic in topics:
            try:
                # Relative names live in the node's namespace; record the real name.
                resolved = self.resolve_topic_name(topic)
            except Exception as exc:
                raise ValueError('invalid topic name %r: %s' % (topic, exc)) from None
            if resolved in resolved_topics:
                raise ValueError('topics %r: two resolve to %r' % (topics, resolved))
            resolved_topics.append(resolved)

        self._types: Dict[str, str] = dict(zip(resolved_topics, types))
        self._counts: Dict[str, int] = {t: 0 for t in resolved_topics}
        self._payload_bytes = 0
        self._last_receive = time.monotonic()
        self._last_flush = self._last_receive
        self._clock = self.get_clock()
        self._clock_kind = self._clock.clock_type
        self._writer = Ros2McapWriter(
            path, chunk_size=chunk_size,
            compression=None if str(compression).lower() in ('none', '') else compression)
        try:
            for topic, type_name in self._types.items():
                sub = self.create_subscription(
                    classes[type_name], topic, self._make_callback(topic), self._qos,
                    raw=True)
                self._taken_from.append((topic, sub))
        except BaseException:
            self._finished = True
            self._writer.finish()
            raise
        self.get_logger().info('recording %d topic(s) to %s: %s'
                               % (len(self._types), path, ', '.join(self._types)))

    # ------------------------------------------------------------ helpers
    def _string_array(self, name: str) -> List[str]:
        try:
            param = self.get_parameter(name)
        except ParameterUninitializedException:
            return []
        if param.type_ == Parameter.Type.NOT_SET:
            return []
        if param.type_ != Parameter.Type.STRING_ARRAY:
            raise ValueError('parameter %r must be a string array' % name)
        return [str(v) for v in param.value]

    def _make_callback(self, topic: str):
        def callback(data: bytes, info: Dict[str, Any]) -> None:
            self._on_message(topic, data, info)
            self._take_pending()
        return callback

    def _take_pending(self) -> None:
        """Record what else is waiting on the subscriptions, up to TAKE_BATCH messages.

        One executor wake-up per message costs several times the recording itself (the
        rclpy executor rebuilds its wait set each time), so a wake-up takes every message
        already queued: topic by topic until each is empty, again while anything came.
        Each is stamped when taken, as the executor's callback would have been, so log
        times stay in write order. A second thread (multi-threaded executor) finding a
        batch in progress leaves it alone.
        """
        if not self._take_lock.acquire(blocking=False):
            return
        try:
            taken = 0
            while taken < TAKE_BATCH:
                before = taken
                for topic, sub in self._taken_from:
                    handle, msg_type = sub.handle, sub.msg_type
                    while taken < TAKE_BATCH:
                        try:
                            with handle:
                                item = handle.take_message(msg_type, True)
                        except Exception:   # destroyed or shut down: the executor's business
                            return
                        if item is None:
                            break
                        self._on_message(topic, item[0], item[1])
                        taken += 1
                if taken == before:
                    return
        finally:
            self._take_lock.release()

    def record_pending(self, timeout_sec: float) -> int:
        """Wait up to ``timeout_sec`` for messages on the subscriptions, record all queued
        ones; the number recorded. What ``main()`` spins instead of the executor: a wait
        on the subscriptions alone costs a fraction of an executor wake-up (which also
        polls the node's services and rebuilds its wait set in Python)."""
        from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
        subs = [sub for _, sub in self._taken_from]
        ws = self._wait_set
        if ws is None:
            ws = self._wait_set = _rclpy.WaitSet(len(subs), 0, 0, 0, 0, 0,
                                                 self.context.handle)
        with self.context.handle, ExitStack() as stack:
            ws.clear_entities()
            for sub in subs:
                stack.enter_context(sub.handle)
                ws.add_subscription(sub.handle)
            ws.wait(int(timeout_sec * 1e9))
        before = sum(self._counts.values())
        self._take_pending()
        return sum(self._counts.values()) - before

    def _now_ns(self) -> int:
        """The node clock's time: system time (time.time_ns(), 40x cheaper than
        Clock.now()) unless a ROS time override (use_sim_time) is active."""
        clock = self._clock
        if self._clock_kind == ClockType.SYSTEM_TIME or (
                self._clock_kind == ClockType.ROS_TIME and not clock.ros_time_is_active):
            return time.time_ns()
        return clock.now().nanoseconds

    def _on_message(self, topic: str, data: bytes, info: Dict[str, Any]) -> None:
        log_time = self._now_ns()
        # DDS source timestamp (publisher clock at write); 0/None if the RMW has none.
        publish_time = info.get('source_timestamp') or log_time
        with self._lock:
            if self._finished:
                return
            writer = self._writer
            if not writer.has_topic(topic):
                self._add_channel(topic)
            writer.write(topic, data, log_time, publish_time)
            self._counts[topic] += 1
            self._payload_bytes += len(data)
            now = self._last_receive = time.monotonic()
            if now - self._last_flush >= self._flush_period:   # bounded loss on SIGKILL
                writer.flush()
                self._last_flush = now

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
        local_hash = self._hashes.get(type_name, '')
        advertised = {str(p.topic_type_hash) for p in publishers
                      if getattr(p.topic_type_hash, 'version', -1) >= 1}
        if local_hash and advertised and advertised != {local_hash}:
            self.get_logger().warning(
                'topic %s: publishers advertise type hash(es) %s, local %s definition has %s'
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

    def expected_counts(self) -> Optional[Dict[str, int]]:
        """The counts of ``expected_path`` (None: no such parameter or file, or unreadable)."""
        if not self._expected_path:
            return None
        try:
            data = json.loads(Path(self._expected_path).read_text(encoding='utf-8'))
            return {str(t): int(n) for t, n in data.items()}
        except (OSError, ValueError, AttributeError, TypeError):
            return None

    def received_counts(self) -> Dict[str, int]:
        """Messages received (and written) per topic."""
        with self._lock:
            return dict(self._counts)

    def finish(self) -> Optional[Dict[str, Any]]:
        """Close the bag and write the summary; idempotent. Returns the summary dict."""
        with self._lock:
            if self._finished or self._writer is None:
                return None
            self._finished = True
            try:
                for topic in self._types:
                    if not self._writer.has_topic(topic):
                        self._add_channel(topic, receiving=False)
            finally:
                self._writer.finish()
            counts = dict(self._counts)
            payload = self._payload_bytes
        path = self._writer.path
        summary = {
            'bag': str(path),
            'received': counts,
            'bytes': path.stat().st_size,
            'payload_bytes': payload,
        }
        if self._summary_path is not None:
            self._summary_path.parent.mkdir(parents=True, exist_ok=True)
            tmp = self._summary_path.with_name(self._summary_path.name + '.tmp')
            tmp.write_text(json.dumps(summary, indent=2) + '\n', encoding='utf-8')
            os.replace(tmp, self._summary_path)
        try:
            self.get_logger().info('bag finished: %s (%d messages, %d bytes)'
                                   % (path, sum(counts.values()), summary['bytes']))
        except Exception:  # logging after rclpy shutdown
            pass
        return summary

    def destroy_node(self):
        try:
            self.finish()
        finally:
            super().destroy_node()


def drain(executor, node: RecorderNode, quiet_s: float = DRAIN_QUIET_S,
          max_s: float = DRAIN_MAX_S, should_stop=lambda: False) -> None:
    """Spin ``executor`` until ``node`` got nothing for ``quiet_s`` (at most ``max_s``)."""
    start = time.monotonic()
    deadline = start + max_s
    while not should_stop():
        now = time.monotonic()
        if now >= deadline or now - max(start, node.last_receive_monotonic) >= quiet_s:
            return
        if not node.context.ok():
            return
        executor.spin_once(timeout_sec=min(0.05, quiet_s))


def drain_to(node: RecorderNode, expected: Dict[str, int], max_s: float = DRAIN_MAX_S,
             should_stop=lambda: False) -> bool:
    """Record until every recorded topic of ``expected`` has its count (at most
    ``max_s``); True if they all have. What main() does when the stopper said what was
    published (topics this recorder does not record are ignored)."""
    deadline = time.monotonic() + max_s
    recorded = node.received_counts()
    want = {}
    for topic, n in expected.items():
        try:
            name = node.resolve_topic_name(topic)
        except Exception:   # not a topic name: nothing to wait for
            continue
        if name in recorded:
            want[name] = n
    while not should_stop() and node.context.ok():
        got = node.received_counts()
        if all(got[t] >= n for t, n in want.items()):
            return True
        if time.monotonic() >= deadline:
            return False
        node.record_pending(0.01)
    return False


def _env_priority() -> int:
    try:
        return int(os.environ.get('TELEOP_RECORDER_PRIORITY', '0') or 0)
    except ValueError:
        return 0


def main(args: Optional[List[str]] = None) -> int:
    """Console entry point ``teleop-recorder``."""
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
            rclpy.logging.get_logger(NODE_NAME).error('cannot start recording: %s' % exc)
            return 2
        executor.add_node(node)
        priority = _env_priority()
        if priority > 0:
            from teleop_channel.node_tools import realtime_process
            node.scheduling = realtime_process(priority)
        # Record from the subscriptions directly (record_pending); spin the executor for
        # the node's services (parameters, type descriptions) every SERVICES_EVERY_S.
        next_spin = 0.0
        while not signals_seen and rclpy.ok():
            node.record_pending(0.1)
            now = time.monotonic()
            if now >= next_spin:
                executor.spin_once(timeout_sec=0.0)
                next_spin = now + SERVICES_EVERY_S
        if signals_seen and rclpy.ok():
            expected = node.expected_counts()
            if expected is not None:
                t0 = time.monotonic()
                if not drain_to(node, expected, should_stop=lambda: len(signals_seen) > 1):
                    got = node.received_counts()
                    short = {t: (got.get(node.resolve_topic_name(t), 0), n)
                             for t, n in expected.items()
                             if got.get(node.resolve_topic_name(t), n) < n}
                    node.get_logger().warning(
                        'stopping after %.1f s without every published message: %s'
                        % (time.monotonic() - t0, ', '.join(
                            '%s %d of %d' % (t, a, b) for t, (a, b) in short.items())))
            else:
                drain(executor, node, should_stop=lambda: len(signals_seen) > 1)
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
    return 0


if __name__ == '__main__':
    sys.exit(main())
