"""The per-sample view of a run: telemetry rows as standard ROS 2 messages, one per step.

The telemetry topics carry batches of rows (``std_msgs/Float64MultiArray``, up to 1000 steps
a message); tools that plot by field name against time want one message per sample. The
view turns each telemetry row into one message per view topic below, stamped with the
sample's time, so Foxglove, PlotJuggler or a rosbag2 reader plot ``x_m`` as
``/teleop/view/master/joint_states.position[0]`` on the experiment's time axis. The
recorder builds it from the batches it already receives (no extra DDS traffic);
``teleop-bag view`` builds the same from a bag recorded without it. ROS-free (numpy).

Time of a sample (header stamp = the message's log time in the bag):

* ``sim`` (lock-step runs): ``epoch + t``, t = k dt the simulated time of the row, epoch =
  the log time of the bag's first message (the recording's start, a wall-clock time), so
  the bag's timeline starts at t = 0 and a tool's "seconds since the start" is t;
* ``wall`` (real-time runs): the wall clock at which the step was computed: the ``stamp``
  of the side's own sample of step k (``/teleop/<side>/to_channel``, set by the node when
  it publishes it);
* ``auto``: ``wall`` if the first sample row seen has a stamp, else ``sim``.

``/clock`` (``rosgraph_msgs/Clock``) carries, once per master step, that same time, as a
simulator's clock would for nodes with ``use_sim_time``.

An n-joint arm run has topics of its own (:mod:`arm_view`: JointStates with every joint by
name, the tips as PointStamped, the tip forces as WrenchStamped): the builder takes them
from its :class:`~teleop_bringup.view.arm.ArmView` or, without one, from the joints its
first telemetry message names (then without the tip forces, which need the link lengths).
"""
from __future__ import annotations

import struct
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from teleop_bag import cdr
from teleop_bringup.view.base import CLOCK_TOPIC, VIEW_PREFIX, ViewTopic

__all__ = ["CLOCK_TOPIC", "VIEW_MODES", "VIEW_PREFIX", "VIEW_TOPICS", "ViewBatch",
           "ViewBuilder", "ViewTopic", "is_view_topic", "sim_stamps", "view_rows",
           "view_topic", "view_topics"]

MASTER_JOINT, SLAVE_JOINT = "master_joint", "slave_joint"
VIEW_MODES = ("auto", "sim", "wall", "none")   # not "off": YAML reads -p view:=off as false
SIDES = ("master", "slave")
_TELEMETRY = {"master_telemetry": "master", "slave_telemetry": "slave"}
_SAMPLES = {"master_sample": "master", "slave_sample": "slave"}
_NS = 1e9
_unpack_f64 = struct.Struct("<d").unpack_from


def _joint(side: str, name: str, frame: str, fields, what: str) -> ViewTopic:
    return ViewTopic(f"{VIEW_PREFIX}/{side}/{name}", side, cdr.JOINT_STATE, frame,
                     tuple(fields), what)


def _wrench(side: str, name: str, frame: str, column: str, what: str) -> ViewTopic:
    return ViewTopic(f"{VIEW_PREFIX}/{side}/{name}", side, cdr.WRENCH_STAMPED, frame,
                     (column,), what)


VIEW_TOPICS: tuple[ViewTopic, ...] = (
    _joint("master", "joint_states", MASTER_JOINT, ("x_m", "v_m", "tau_m"),
           "master x_m (rad), v_m (rad/s), applied torque tau_m (N·m)"),
    _joint("master", "desired", MASTER_JOINT, ("x_d", "v_d", None),
           "desired path x_d, v_d (effort NaN)"),
    _joint("master", "slave_delayed", SLAVE_JOINT, ("x_s_T", "v_s_T", None),
           "the slave's x_s, v_s as the master holds them (delayed by T2; effort NaN)"),
    _wrench("master", "operator_force", MASTER_JOINT, "f_h",
            "true operator torque f_h (torque.z, N·m)"),
    _wrench("master", "operator_force_estimate", MASTER_JOINT, "f_h_hat",
            "master observer's estimate f̂_h (torque.z)"),
    _wrench("master", "environment_force_estimate_delayed", SLAVE_JOINT, "f_e_hat_T",
            "the slave's f̂_e as the master holds it (delayed by T2; torque.z)"),
    _joint("slave", "joint_states", SLAVE_JOINT, ("x_s", "v_s", "tau_s"),
           "slave x_s (rad), v_s (rad/s), applied torque tau_s (N·m)"),
    _joint("slave", "master_delayed", MASTER_JOINT, ("x_m_T", "v_m_T", None),
           "the master's x_m, v_m as the slave holds them (delayed by T1; effort NaN)"),
    _wrench("slave", "environment_force", SLAVE_JOINT, "f_e",
            "true environment torque f_e (torque.z, N·m)"),
    _wrench("slave", "environment_force_estimate", SLAVE_JOINT, "f_e_hat",
            "slave observer's estimate f̂_e (torque.z)"),
    _wrench("slave", "operator_force_estimate_delayed", MASTER_JOINT, "f_h_hat_T",
            "the master's f̂_h as the slave holds it (delayed by T1; torque.z)"),
    _wrench("slave", "environment_force_estimate_echo", SLAVE_JOINT, "f_e_hat_TT",
            "f̂_e echoed back by the master (delayed by T1 + T2; torque.z)"),
    ViewTopic(CLOCK_TOPIC, "master", cdr.CLOCK, "", (),
              "the sample's time (the view's stamps), once per master step"),
)
_BY_TOPIC = {vt.topic: vt for vt in VIEW_TOPICS}


def view_topics(arm=None) -> tuple[ViewTopic, ...]:
    """The view topics of a run: :data:`VIEW_TOPICS` (1-DOF), or those of ``arm`` (an
    :class:`~teleop_bringup.view.arm.ArmView`)."""
    if arm is None:
        return VIEW_TOPICS
    from teleop_bringup.view.arm import arm_view_topics
    return arm_view_topics(arm)


def view_topic(topic: str, arm: bool = False) -> ViewTopic | None:
    """The view topic named ``topic``, or None: the 1-DOF one where both views have it
    unless ``arm`` (an arm's, with a placeholder joint)."""
    found = None if arm else _BY_TOPIC.get(topic)
    if found is None and topic.startswith(VIEW_PREFIX + "/"):
        from teleop_bringup.view.arm import ArmView, arm_view_topics
        found = next((vt for vt in arm_view_topics(ArmView(("joint",), (1.0,), (1.0,)))
                      if vt.topic == topic), None)
    if found is None and topic == CLOCK_TOPIC:
        found = _BY_TOPIC[topic]
    return found


def is_view_topic(topic: str) -> bool:
    if topic in _BY_TOPIC:
        return True
    from teleop_bringup.view.arm import ARM_TOPIC_NAMES
    return topic in ARM_TOPIC_NAMES


@lru_cache(maxsize=None)
def _needed(side: str, topics: tuple[ViewTopic, ...] = VIEW_TOPICS) -> tuple[str, ...]:
    """The telemetry columns the view of ``side`` reads."""
    from teleop_bringup.view.arm import needed_columns
    cols = {"k", "t"}
    for vt in topics:
        if vt.side == side:
            cols.update(needed_columns(vt) if vt.joints else
                        (f for f in vt.fields if f is not None))
    return tuple(sorted(cols))


def sim_stamps(epoch_ns: int, t: np.ndarray) -> np.ndarray:
    """``epoch + t`` in int64 ns (t in s, rounded to the nearest ns)."""
    return np.int64(epoch_ns) + np.rint(np.asarray(t, dtype=np.float64) * _NS).astype(np.int64)


@dataclass
class ViewBatch:
    """Consecutive steps of one side: their stamps and, per view topic, the values of its
    template's slots (arrays of one value per step; ``stamps_ns[i]`` is step i's stamp and
    log time)."""

    side: str
    stamps_ns: np.ndarray
    values: list[tuple[ViewTopic, dict[str, np.ndarray]]]

    def __len__(self) -> int:
        return len(self.stamps_ns)

    @staticmethod
    def concat(batches: list[ViewBatch]) -> ViewBatch:
        """Consecutive batches of one side as one (fewer, larger blocks to write)."""
        if len(batches) == 1:
            return batches[0]
        first = batches[0]
        values = [(vt, {slot: np.concatenate([b.values[i][1][slot] for b in batches])
                        for slot in vals}) for i, (vt, vals) in enumerate(first.values)]
        return ViewBatch(first.side, np.concatenate([b.stamps_ns for b in batches]), values)

    def messages(self, vt: ViewTopic) -> np.ndarray:
        """The serialized messages of ``vt`` ((n, size) uint8, row i = step i)."""
        for topic, values in self.values:
            if topic == vt:
                return vt.template.encode(self.stamps_ns, **values)
        raise KeyError(vt.topic)


def view_rows(side: str, rows: np.ndarray, fields: tuple[str, ...],
              stamps_ns: np.ndarray, topics: tuple[ViewTopic, ...] = VIEW_TOPICS) -> ViewBatch:
    """The view of telemetry ``rows`` ((n, len(fields)) float64) of ``side`` on ``topics``.

    Raises ValueError if a column a view topic needs is not among ``fields``."""
    index = {name: i for i, name in enumerate(fields)}
    nan = np.full(len(rows), np.nan)

    def col(name: str | None) -> np.ndarray:
        if name is None:
            return nan
        if name not in index:
            raise ValueError(f"{side} telemetry has no column {name!r} (fields: "
                             f"{', '.join(fields)})")
        return rows[:, index[name]]

    out = []
    for vt in topics:
        if vt.side != side:
            continue
        if vt.joints:
            from teleop_bringup.view.arm import arm_values
            values = arm_values(vt, col)
        elif vt.type_name == cdr.JOINT_STATE:
            values = dict(zip(("position", "velocity", "effort"), map(col, vt.fields)))
        elif vt.type_name == cdr.WRENCH_STAMPED:   # force, torque x and y: 0
            values = {"torque_z": col(vt.fields[0])}
        else:
            values = {}
        out.append((vt, values))
    return ViewBatch(side, np.asarray(stamps_ns, dtype=np.int64), out)


@dataclass(frozen=True)
class _Header:
    prefix: bytes                  # the serialized bytes before the first value
    size: int
    name: str                      # layout name
    fields: tuple[str, ...]
    n: int                         # rows


@dataclass
class _Side:
    pending: list = field(default_factory=list)     # [(rows, fields)] not yet stamped
    stamps: dict = field(default_factory=dict)      # wall mode: step k -> ns
    samples: list = field(default_factory=list)     # wall mode: sample messages not read yet
    last: tuple | None = None                       # (t, ns) of the last stamped row


class ViewBuilder:
    """Turns the serialized messages of a run into :class:`ViewBatch` es (see module doc).

    ``feed`` takes every serialized Float64MultiArray of the sample and telemetry topics,
    in the order they were recorded, and returns the batches now complete; ``flush`` (at
    the end) those still waiting for a stamp.

    Parameters
    ----------
    mode : str
        ``auto``, ``sim`` or ``wall`` (module doc).
    epoch_ns : int, optional
        The sim-mode epoch (ns); None: the log time of the first message fed.
    arm : ArmView, optional
        An arm run's joints and link lengths (:mod:`arm_view`); None: the 1-DOF view, or
        the arm view of the joints the telemetry names (no tip forces).
    """

    def __init__(self, mode: str = "auto", epoch_ns: int | None = None, *, arm=None):
        if mode not in ("auto", "sim", "wall"):
            raise ValueError(f"view mode {mode!r}: must be auto, sim or wall")
        self.mode = mode
        self.epoch_ns = epoch_ns
        self.arm = arm
        self.sides = {s: _Side() for s in SIDES}
        self._headers: dict[int, _Header] = {}       # message length -> its header
        # the topics: the arm's if given, else settled by the first telemetry message
        self._topics: tuple[ViewTopic, ...] | None = view_topics(arm) if arm else None
        self._counts: dict[str, int] = {}

    @property
    def topics(self) -> tuple[ViewTopic, ...]:
        """The view topics of this run (the 1-DOF ones until telemetry says otherwise)."""
        return self._topics if self._topics is not None else VIEW_TOPICS

    @property
    def counts(self) -> dict[str, int]:
        """Messages made per view topic, in the topics' order."""
        return {vt.topic: self._counts.get(vt.topic, 0) for vt in self.topics}

    def _settle(self, name: str, fields: tuple[str, ...]) -> None:
        """The topics of the run whose telemetry has ``fields`` (ValueError if they differ
        from the arm given or settled before)."""
        from teleop_plants.joint_layouts import joints_of
        joints = joints_of(fields)
        if self._topics is None:
            if joints:
                from teleop_bringup.view.arm import ArmView
                self.arm = ArmView(joints)
            self._topics = view_topics(self.arm)
        have = self.arm.joints if self.arm is not None else ()
        if joints != have:
            raise ValueError(f"{name} names the joints ({', '.join(joints) or 'none'}), the "
                             f"view has ({', '.join(have) or 'none'})")

    @property
    def resolved(self) -> bool:
        return self.mode != "auto"

    def wants_samples(self) -> bool:
        """Whether sample messages still matter (auto until resolved, and wall)."""
        return self.mode != "sim"

    def feed(self, raw, log_time_ns: int | None = None) -> list[ViewBatch]:
        """One serialized message; the batches it completes. Messages of other layouts are
        ignored; a malformed one raises codec.DecodeError."""
        if self.epoch_ns is None and log_time_ns is not None:
            self.epoch_ns = int(log_time_ns)
        raw = bytes(raw)
        head = self._header(raw)
        if head is None or not head.n:
            return []
        if head.name in _TELEMETRY:
            side = _TELEMETRY[head.name]
            rows = np.frombuffer(raw, dtype=np.float64, offset=head.size).reshape(head.n, -1)
            self.sides[side].pending.append((rows, head.fields))
            return self._emit(side)
        if head.name in _SAMPLES and self.wants_samples():
            return self._on_samples(_SAMPLES[head.name], raw, head)
        return []

    def _header(self, raw: bytes) -> _Header | None:
        """What precedes the values of a serialized message: parsed once per layout and
        row count (samples come one row a message, 1000 a second), then only compared."""
        head = self._headers.get(len(raw))
        if head is not None and raw.startswith(head.prefix):
            return head
        from teleop_channel.wire import wire_parse
        msg = wire_parse(raw)
        dims = msg.layout.dim
        # two dimensions, and a third one carrying the run id (teleop_channel.codec)
        if len(dims) not in (2, 3) or dims[0].label not in _TELEMETRY.keys() | _SAMPLES.keys():
            return None
        name, fields = dims[0].label, tuple(dims[1].label.split(","))
        n = dims[0].size
        if len(msg.data) != n * len(fields):
            raise ValueError(f"{name}: {len(msg.data)} values for {n} rows of "
                             f"{len(fields)} fields")
        if name in _TELEMETRY:
            self._settle(name, fields)
        need = (_needed(_TELEMETRY[name], self.topics) if name in _TELEMETRY
                else ("k", "stamp"))
        missing = [f for f in need if f not in fields]
        if missing:
            raise ValueError(f"{name} without the column(s) {', '.join(missing)}")
        size = len(raw) - 8 * len(msg.data)
        head = self._headers[len(raw)] = _Header(raw[:size], size, name, fields, n)
        return head

    def feed_sample(self, side: str, raw) -> list[ViewBatch]:
        """A serialized sample message of ``side`` (its ``to_channel`` topic): in wall mode
        only queued, and read with the others in one go when telemetry needs the stamps
        (samples come one a step)."""
        if self.mode == "sim":
            return []
        if self.mode == "auto":
            return self.feed(raw)
        st = self.sides[side]
        st.samples.append(bytes(raw))
        return self._emit(side) if st.pending else []

    def flush(self) -> list[ViewBatch]:
        """The rows still waiting: stamped as well as can be (auto: as sim; wall: rows
        whose sample never came extrapolate the last stamp by their t)."""
        if self.mode == "auto":
            self.mode = "sim"
        out = []
        for side in SIDES:
            out += self._emit(side, final=True)
        return out

    # -- internals ------------------------------------------------------------------------
    def _on_samples(self, side: str, raw: bytes, head: _Header):
        """Step k -> stamp (ns) of each sample row (struct, not numpy: one row a message)."""
        width = len(head.fields)
        ik, istamp = head.fields.index("k"), head.fields.index("stamp")
        if self.mode == "auto":
            first = _unpack_f64(raw, head.size + 8 * istamp)[0]
            self.mode = "wall" if first != 0.0 else "sim"
            if self.mode == "sim":
                return [b for s in SIDES for b in self._emit(s)]
        book = self.sides[side].stamps
        for i in range(head.n):
            base = head.size + 8 * width * i
            k, = _unpack_f64(raw, base + 8 * ik)
            stamp, = _unpack_f64(raw, base + 8 * istamp)
            book[int(k)] = round(stamp * _NS)
        return self._emit(side) if self.sides[side].pending else []

    def _read_samples(self, st: _Side) -> None:
        """The queued sample messages into the stamp book, with numpy: all of one length
        share the header checked once (others are read one by one)."""
        queued, st.samples = st.samples, []
        by_length: dict[int, list[bytes]] = {}
        for raw in queued:
            by_length.setdefault(len(raw), []).append(raw)
        for length, group in by_length.items():
            head = self._header(group[0])
            if head is None or head.name not in _SAMPLES or not head.n:
                continue
            arr = np.frombuffer(b"".join(group), dtype=np.uint8).reshape(len(group), length)
            ok = (arr[:, :head.size] == np.frombuffer(head.prefix, dtype=np.uint8)).all(axis=1)
            for i in np.flatnonzero(~ok).tolist():          # another layout, same length
                self.feed(group[i])
            values = arr[ok, head.size:].copy().view("<f8").reshape(-1, len(head.fields))
            ks = values[:, head.fields.index("k")]
            stamps = np.rint(values[:, head.fields.index("stamp")] * _NS).astype(np.int64)
            good = np.isfinite(ks)
            st.stamps.update(zip(ks[good].astype(np.int64).tolist(), stamps[good].tolist()))

    def _emit(self, side: str, final: bool = False) -> list[ViewBatch]:
        st = self.sides[side]
        if not st.pending or self.mode == "auto":
            return []
        if st.samples:
            self._read_samples(st)
        out = []
        while st.pending:
            rows, fields = st.pending[0]
            stamps = self._stamps(st, rows, fields, final)
            if stamps is None:
                break
            done = len(stamps)
            if done:
                batch = view_rows(side, rows[:done], fields, stamps, self.topics)
                for vt, _ in batch.values:
                    self._counts[vt.topic] = self._counts.get(vt.topic, 0) + done
                out.append(batch)
                st.last = (float(rows[done - 1, fields.index("t")]), int(stamps[-1]))
            if done == len(rows):
                st.pending.pop(0)
            else:
                st.pending[0] = (rows[done:], fields)
                break
        return out

    def _stamps(self, st: _Side, rows, fields, final: bool) -> np.ndarray | None:
        """Stamps of the leading rows that have one (all of them in sim mode)."""
        t = rows[:, fields.index("t")]
        if self.mode == "sim":
            return sim_stamps(self.epoch_ns or 0, t)
        book = st.stamps
        out = []
        for k in rows[:, fields.index("k")].tolist():
            ns = book.pop(int(k), None)
            if ns is None:
                break
            out.append(ns)
        if len(out) < len(rows) and final:     # samples that never came
            rest = t[len(out):]
            if out:
                ref_t, ref_ns = float(t[len(out) - 1]), out[-1]
            elif st.last is not None:
                ref_t, ref_ns = st.last
            else:
                ref_t, ref_ns = 0.0, self.epoch_ns or 0
            out.extend(sim_stamps(ref_ns, rest - ref_t).tolist())
        if not out and not final:
            return None
        return np.asarray(out, dtype=np.int64)
