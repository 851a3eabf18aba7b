"""Every message layout of the system, by field name: the one place that defines them.

Each wire message is a ``std_msgs/Float64MultiArray`` holding a batch of rows of one layout
below; ``codec`` writes the layout's name and field names into the message's
``MultiArrayDimension`` labels so that a bag explains itself. Rows are NamedTuples, so code
reads ``sample.x_m``, never ``data[2]``.

Step indices k and times t travel as float64 (exact for |k| < 2**53).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple, Union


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


class MasterTelemetry(NamedTuple):
    """Everything the master computed at step k, for evaluation (true forces included)."""

    k: float
    t: float
    x_d: float
    v_d: float
    x_m: float
    v_m: float
    f_h: float
    f_h_hat: float
    f_e_hat_T: float
    x_s_T: float
    v_s_T: float
    remote_k: float
    tau_m: float
    s_m: float
    switching: float
    lateness: float
    remote_delay: float
    safe: float = 0.0          # 1 while the link-loss watchdog holds the safe state
    rx_rejected: float = 0.0   # remote messages/rows refused so far (malformed, guard)
    rx_stale: float = 0.0      # remote samples ignored so far as stale or duplicate


class SlaveTelemetry(NamedTuple):
    """Everything the slave computed at step k, for evaluation (true forces included)."""

    k: float
    t: float
    x_s: float
    v_s: float
    f_e: float
    f_e_hat: float
    x_m_T: float
    v_m_T: float
    f_h_hat_T: float
    f_e_hat_TT: float
    remote_k: float
    a_m_T: float
    x_tilde: float
    tau_s: float
    s_s: float
    switching: float
    lateness: float
    remote_delay: float
    safe: float = 0.0          # 1 while the link-loss watchdog holds the safe state
    rx_rejected: float = 0.0   # remote messages/rows refused so far (malformed, guard)
    rx_stale: float = 0.0      # remote samples ignored so far as stale or duplicate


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


Sample = Union[MasterSample, SlaveSample]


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

    @property
    def fields(self) -> tuple[str, ...]:
        return (DELIVERY_PREFIX if self.delivered else ()) + tuple(self.row._fields)

    @property
    def width(self) -> int:
        return len(self.fields)


MASTER_SAMPLE = Layout("master_sample", MasterSample)
SLAVE_SAMPLE = Layout("slave_sample", SlaveSample)
MASTER_DELIVERY = Layout("master_delivery", MasterSample, delivered=True)
SLAVE_DELIVERY = Layout("slave_delivery", SlaveSample, delivered=True)
MASTER_TELEMETRY = Layout("master_telemetry", MasterTelemetry)
SLAVE_TELEMETRY = Layout("slave_telemetry", SlaveTelemetry)
CHANNEL_TELEMETRY = Layout("channel_telemetry", ChannelTelemetry)

LAYOUTS = {lay.name: lay for lay in (MASTER_SAMPLE, SLAVE_SAMPLE, MASTER_DELIVERY,
                                     SLAVE_DELIVERY, MASTER_TELEMETRY, SLAVE_TELEMETRY,
                                     CHANNEL_TELEMETRY)}


def rest_master_sample() -> MasterSample:
    """What the slave holds before anything arrives: the master at rest, no force (k = -1)."""
    return MasterSample(k=-1.0, t=0.0, x_m=0.0, v_m=0.0, f_h_hat=0.0, f_e_hat_T=0.0)


def rest_slave_sample() -> SlaveSample:
    """What the master holds before anything arrives: the slave at rest, no force (k = -1)."""
    return SlaveSample(k=-1.0, t=0.0, x_s=0.0, v_s=0.0, f_e_hat=0.0)
