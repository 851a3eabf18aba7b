"""The view while recording: a :class:`~teleop_bringup.view.builder.ViewBuilder` fed from the
recorded messages, its batches written into the bag as chunks of their own and handed to
a live sink (the Foxglove server of :mod:`live_view`). Used by the recorder node and by
``teleop-bag view``. ROS-free.

The bag says what it holds in a metadata record ``teleop_view``: ``time`` (``sim`` or
``wall``), ``epoch_ns`` (the sim-mode epoch: the log time of the bag's first message),
``topics`` and ``source`` (``recorder`` or ``teleop-bag view``); an arm run's also
``joints`` (comma-separated) and ``tip_forces`` (``yes``: the link lengths were known).
"""
from __future__ import annotations

from teleop_channel import topics

from teleop_bringup.view.builder import SIDES, ViewBatch, ViewBuilder

__all__ = ["METADATA_NAME", "SOURCE_TOPICS", "ViewRecorder"]

METADATA_NAME = "teleop_view"
METADATA_VERSION = "1"
# the topics whose messages the view is made of (telemetry rows; sample stamps in real time)
SOURCE_TOPICS = frozenset({topics.MASTER_TELEMETRY, topics.SLAVE_TELEMETRY,
                           topics.MASTER_TO_CHANNEL, topics.SLAVE_TO_CHANNEL})
_SAMPLE_TOPICS = {topics.MASTER_TO_CHANNEL: "master", topics.SLAVE_TO_CHANNEL: "slave"}


class ViewRecorder:
    """Feeds the view and writes it (see module doc).

    Parameters
    ----------
    writer : Ros2McapWriter or None
        The bag (None: build for ``live`` only).
    mode : str
        ``auto``, ``sim`` or ``wall`` (:mod:`view`).
    live : object, optional
        Has ``publish(batch)``; gets every batch as it is made.
    chunk_bytes : int
        Batches are written once they hold this many bytes of messages (or at flush()).
    source : str
        Written into the metadata record.
    epoch_ns : int, optional
        The sim-mode epoch; None: the log time of the first message offered.
    arm : ArmView, optional
        An arm run's joints and link lengths (teleop_bringup.view.arm); None: from the
        telemetry (ViewBuilder).
    """

    def __init__(self, writer, mode: str = "auto", *, live=None, chunk_bytes: int = 512 * 1024,
                 source: str = "recorder", epoch_ns: int | None = None, arm=None):
        self.writer, self.live, self.source = writer, live, source
        self.builder = ViewBuilder(mode, epoch_ns, arm=arm)
        self.chunk_bytes = chunk_bytes
        self._pending: list[ViewBatch] = []
        self._pending_bytes = 0
        self._registered = False

    def offer(self, topic: str, raw, log_time_ns: int) -> None:
        """A recorded message (every one: the first sets the epoch); taken if the view is
        made of it."""
        if self.builder.epoch_ns is None:
            self.builder.epoch_ns = int(log_time_ns)
        if topic not in SOURCE_TOPICS:
            return
        if topic in _SAMPLE_TOPICS:
            if self.builder.wants_samples():
                self._take(self.builder.feed_sample(_SAMPLE_TOPICS[topic], raw))
            return
        self._take(self.builder.feed(raw, log_time_ns))

    def flush(self) -> None:
        """Write the batches held back (the recorder's periodic flush)."""
        if self._pending and self.writer is not None:
            self._register()
            merged = [ViewBatch.concat(bs) for bs in (
                [b for b in self._pending if b.side == side] for side in SIDES) if bs]
            groups = [(b.stamps_ns, [(vt.topic, vt.template, values)
                                     for vt, values in b.values]) for b in merged]
            self.writer.write_steps(groups)
        self._pending, self._pending_bytes = [], 0

    def finish(self) -> dict[str, int]:
        """Everything still waiting, written; the metadata record; the messages per topic."""
        self._take(self.builder.flush())
        self.flush()
        counts = {t: n for t, n in self.builder.counts.items() if n}
        if self.writer is not None and counts:
            record = {"version": METADATA_VERSION, "time": self.builder.mode,
                      "epoch_ns": str(self.builder.epoch_ns or 0), "source": self.source,
                      "topics": ",".join(counts)}
            arm = self.builder.arm
            if arm is not None:
                record["joints"] = ",".join(arm.joints)
                record["tip_forces"] = "yes" if arm.master_links or arm.slave_links else "no"
            self.writer.add_metadata(METADATA_NAME, record)
        return counts

    def _take(self, batches: list[ViewBatch]) -> None:
        for batch in batches:
            if self.live is not None:
                self.live.publish(batch)
            if self.writer is None:
                continue
            self._pending.append(batch)
            self._pending_bytes += len(batch) * sum(vt.template.size + 31
                                                    for vt, _ in batch.values)
        if self._pending_bytes >= self.chunk_bytes:
            self.flush()

    def _register(self) -> None:
        if self._registered:
            return
        self._registered = True
        for vt in self.builder.topics:
            self.writer.add_topic(vt.topic, vt.type_name, "[]")
