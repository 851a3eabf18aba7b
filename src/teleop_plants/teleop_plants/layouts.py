"""Every message layout of the system, by field name: the one place that defines them.

The base rows below carry what every controller exchanges and records; a controller
(:mod:`teleop_control`) may add fields of its own to the samples and the telemetry (its
``*_fields`` tuples), and :func:`layout_set` builds the rows and layouts of that controller,
named fields appended where the base leaves room (before ``stamp`` in the samples, between
the torque and ``lateness`` in the telemetry). A bag explains itself either way: the field
names travel in the message labels.

Each wire message is a ``std_msgs/Float64MultiArray`` holding a batch of rows of one layout
below; ``codec`` writes the layout's name and field names into the message's
``MultiArrayDimension`` labels so that a bag explains itself. Rows are NamedTuples, so code
reads ``sample.x_m``, never ``data[2]``.

Step indices k and times t travel as float64 (exact for |k| < 2**53).
"""
from __future__ import annotations

from collections import namedtuple
from dataclasses import dataclass
from functools import cached_property, lru_cache
from typing import NamedTuple


class MasterSample(NamedTuple):
    """Master to slave, one per step: the master's state, its estimate of the operator's
    force, and the echo of the f̂_e^T it received (so the slave gets f̂_e^TT)."""

    k: float
    t: float
    x_m: float
    v_m: float
    f_h_hat: float
    f_e_hat_T: float
    stamp: float = 0.0   # sender's wall clock at publish (s), real-time mode only


class SlaveSample(NamedTuple):
    """Slave to master, one per step: the slave's estimate of the environment force and
    its state."""

    k: float
    t: float
    x_s: float
    v_s: float
    f_e_hat: float
    stamp: float = 0.0   # sender's wall clock at publish (s), real-time mode only


# The telemetry rows: a head that every station fills, the controller's fields, a tail.
MASTER_TELEMETRY_HEAD = ("k", "t", "x_d", "v_d", "x_m", "v_m", "f_h", "f_h_hat", "f_e_hat_T",
                         "x_s_T", "v_s_T", "remote_k", "tau_m")
SLAVE_TELEMETRY_HEAD = ("k", "t", "x_s", "v_s", "f_e", "f_e_hat", "x_m_T", "v_m_T",
                        "f_h_hat_T", "f_e_hat_TT", "remote_k", "tau_s")
# lateness (s, real time) and remote_delay (s, age of the held sample); safe: 1 while the
# link-loss watchdog holds the safe state; rx_rejected: remote messages/rows refused so far
# (malformed, guard); rx_stale: remote samples ignored so far as stale or duplicate
TELEMETRY_TAIL = ("lateness", "remote_delay", "safe", "rx_rejected", "rx_stale")
TELEMETRY_TAIL_DEFAULTS = (0.0, 0.0, 0.0)   # safe, rx_rejected, rx_stale


class ChannelTelemetry(NamedTuple):
    """The relay's counters, per direction (m2s: master to slave, s2m: slave to master),
    cumulative since the start: samples received, forwarded (delivered, copies included),
    lost, jittered (delivered late), reordered (overtaken), duplicated (copies made) and
    rejected (malformed messages and refused step indices)."""

    m2s_last_k: float
    s2m_last_k: float
    m2s_received: float
    m2s_forwarded: float
    m2s_lost: float
    m2s_jittered: float
    m2s_reordered: float
    m2s_duplicated: float
    m2s_rejected: float
    s2m_received: float
    s2m_forwarded: float
    s2m_lost: float
    s2m_jittered: float
    s2m_reordered: float
    s2m_duplicated: float
    s2m_rejected: float


Sample = MasterSample | SlaveSample   # or a controller's extension of them


class Delivery(NamedTuple):
    """Channel to receiver: one sample stamped with the step at which it is delivered.

    ``valid`` False marks a tick: no new data, it only tells a lock-step receiver that every
    step up to ``deliver_k`` is covered (the channel opens with one at D - 1, since nothing
    can arrive before step D). In real-time mode deliver_k is -1: the arrival time counts.
    On the wire a delivery is the row ``deliver_k, valid`` followed by the sample's fields.
    """

    deliver_k: int
    valid: bool
    sample: Sample


DELIVERY_PREFIX = ("deliver_k", "valid")


@dataclass(frozen=True)
class Layout:
    """A wire layout: its name, the row type, and whether rows are Delivery-wrapped."""

    name: str
    row: type
    delivered: bool = False

    # cached: asked for every message and row on the hot paths (the instance is frozen,
    # so the cached values can never go stale)
    @cached_property
    def fields(self) -> tuple[str, ...]:
        return (DELIVERY_PREFIX if self.delivered else ()) + tuple(self.row._fields)

    @cached_property
    def width(self) -> int:
        return len(self.fields)


def _row(name: str, fields: tuple[str, ...], defaults: tuple[float, ...] = ()) -> type:
    row = namedtuple(name, fields, defaults=defaults)
    row.__module__ = __name__
    return row


@dataclass(frozen=True)
class LayoutSet:
    """The seven wire layouts of one controller (see :func:`layout_set`)."""

    master_sample: Layout
    slave_sample: Layout
    master_delivery: Layout
    slave_delivery: Layout
    master_telemetry: Layout
    slave_telemetry: Layout
    channel_telemetry: Layout

    def all(self) -> tuple[Layout, ...]:
        return (self.master_sample, self.slave_sample, self.master_delivery,
                self.slave_delivery, self.master_telemetry, self.slave_telemetry,
                self.channel_telemetry)

    def rest_master_sample(self):
        """What the slave holds before anything arrives: the master at rest (k = -1)."""
        return _rest(self.master_sample.row)

    def rest_slave_sample(self):
        """What the master holds before anything arrives: the slave at rest (k = -1)."""
        return _rest(self.slave_sample.row)


def _rest(row: type):
    n = len(row._fields) - len(row._field_defaults)
    return row(-1.0, *([0.0] * (n - 1)))


@lru_cache(maxsize=None)
def layout_set(master_sample: tuple[str, ...] = (), slave_sample: tuple[str, ...] = (),
               master_telemetry: tuple[str, ...] = (),
               slave_telemetry: tuple[str, ...] = ()) -> LayoutSet:
    """The layouts of a controller that adds the named fields to each row (none: the base).

    Samples: the base fields, then the controller's, then ``stamp``. Telemetry: the head
    (up to the torque), the controller's fields, then the tail (``lateness`` ...).
    """
    for extra in (master_sample, slave_sample, master_telemetry, slave_telemetry):
        if len(set(extra)) != len(extra):
            raise ValueError(f"duplicate field names in {extra}")
    ms = (MasterSample if not master_sample else
          _row("MasterSample", MasterSample._fields[:-1] + master_sample + ("stamp",), (0.0,)))
    ss = (SlaveSample if not slave_sample else
          _row("SlaveSample", SlaveSample._fields[:-1] + slave_sample + ("stamp",), (0.0,)))
    mt = _row("MasterTelemetry", MASTER_TELEMETRY_HEAD + master_telemetry + TELEMETRY_TAIL,
              TELEMETRY_TAIL_DEFAULTS)
    st = _row("SlaveTelemetry", SLAVE_TELEMETRY_HEAD + slave_telemetry + TELEMETRY_TAIL,
              TELEMETRY_TAIL_DEFAULTS)
    return LayoutSet(Layout("master_sample", ms), Layout("slave_sample", ss),
                     Layout("master_delivery", ms, delivered=True),
                     Layout("slave_delivery", ss, delivered=True),
                     Layout("master_telemetry", mt), Layout("slave_telemetry", st),
                     Layout("channel_telemetry", ChannelTelemetry))


def layout_from_labels(name: str, fields: tuple[str, ...]) -> Layout:
    """A layout as a message's labels describe it (reading bags of any controller)."""
    delivered = fields[:2] == DELIVERY_PREFIX
    names = fields[2:] if delivered else fields
    return Layout(name, _cached_row(name, tuple(names)), delivered)


@lru_cache(maxsize=None)
def _cached_row(name: str, fields: tuple[str, ...]) -> type:
    return _row("".join(p.title() for p in name.split("_")), fields)


def rest_master_sample() -> MasterSample:
    """The base master sample at rest (k = -1); a controller's: LayoutSet.rest_master_sample."""
    return _rest(MasterSample)


def rest_slave_sample() -> SlaveSample:
    """The base slave sample at rest (k = -1); a controller's: LayoutSet.rest_slave_sample."""
    return _rest(SlaveSample)


# The base layouts: exactly the wire layouts of every controller that adds no sample fields
# (the paper's two among them). Telemetry always carries a controller's fields: take it
# from the controller's LayoutSet (teleop_control.registry.get(name).layouts).
BASE = layout_set()
MASTER_SAMPLE, SLAVE_SAMPLE = BASE.master_sample, BASE.slave_sample
MASTER_DELIVERY, SLAVE_DELIVERY = BASE.master_delivery, BASE.slave_delivery
CHANNEL_TELEMETRY = BASE.channel_telemetry
LAYOUT_NAMES = tuple(lay.name for lay in BASE.all())
