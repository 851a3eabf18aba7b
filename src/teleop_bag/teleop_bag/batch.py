"""Many fixed-size messages into an MCAP file as whole chunks, built with numpy.

``mcap.writer.Writer.add_message`` costs about 3 us of Python a message; the view of a 50 s
run is 650,000 messages (2 s). Here a chunk of view messages is built at once: the Message
records of each step side by side in one ``(steps, bytes per step)`` uint8 array (so the
chunk is in time order), the MessageIndex records from the same offsets, the Chunk record
compressed like the Writer's; :class:`ChunkSink` writes it to the Writer's stream between
two of the Writer's own chunks and registers it in the Writer's summary (chunk index,
statistics), which needs the Writer's private state: checked for at construction, and
without it (another mcap version) every message goes through ``add_message``.

Readers see ordinary chunks; chunks of view and raw messages overlap in time, which MCAP
allows (readers merge them by log time). A chunk's first use of a channel also holds the
channel's Schema and Channel records (duplicates of those the Writer keeps, as MCAP
allows), so a reader scanning the file from the start meets them before the messages.
"""
from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from . import cdr

__all__ = ["ChunkSink", "ViewChunk", "build_chunk", "schema_channel_records"]

_HEADER = 31            # Message record: opcode, length, channel, sequence, log, publish time
_OP_MESSAGE, _OP_MESSAGE_INDEX = 0x05, 0x07
_PRIVATE = ("_Writer__chunk_indices", "_Writer__statistics", "_Writer__record_builder")


@dataclass
class ViewChunk:
    """The uncompressed records of a chunk and what its index needs."""

    records: bytes
    start_ns: int
    end_ns: int
    index: dict[int, tuple[np.ndarray, np.ndarray]]     # channel -> (log times, offsets)

    @property
    def count(self) -> int:
        return sum(len(t) for t, _ in self.index.values())


class _StepLayout:
    """The Message records of one step of several channels, side by side: constant bytes
    (opcode, length, channel id, each message's template) and one structured dtype whose
    fields are every record's sequence, log and publish time and its template's slots."""

    def __init__(self, channels: tuple[tuple[int, cdr.CdrTemplate], ...]):
        row, names, formats, offsets = bytearray(), [], [], []
        self.starts = []
        for j, (channel, tpl) in enumerate(channels):
            base = len(row)
            self.starts.append(base)
            row += struct.pack("<BQH", _OP_MESSAGE, _HEADER - 9 + tpl.size, channel)
            row += bytes(_HEADER - 11) + tpl.data
            for name, off, fmt in (("sequence", 11, "<u4"), ("log_time", 15, "<u8"),
                                   ("publish_time", 23, "<u8")):
                names.append(f"{j}:{name}")
                formats.append(fmt)
                offsets.append(base + off)
            for slot, (off, fmt) in tpl.slots.items():
                names.append(f"{j}.{slot}")
                formats.append(fmt)
                offsets.append(base + _HEADER + off)
        self.row = np.frombuffer(bytes(row), dtype=np.uint8)
        self.dtype = np.dtype({"names": names, "formats": formats, "offsets": offsets,
                               "itemsize": len(row)})


@lru_cache(maxsize=64)
def _layout(channels: tuple[tuple[int, cdr.CdrTemplate], ...]) -> _StepLayout:
    return _StepLayout(channels)


def build_chunk(steps, prefix: bytes = b"") -> ViewChunk:
    """One chunk's records: ``prefix`` (Schema/Channel records), then for each group of
    steps ``(stamps_ns, [(channel_id, first_sequence, template, values), ...])`` the
    messages of step 0 of every channel, then of step 1, ... Each message is ``template``
    with its stamp and ``values`` (slot -> array of one value per step) filled in; its log
    and publish time are the step's stamp, sequence numbers count from first_sequence."""
    parts = [np.frombuffer(prefix, dtype=np.uint8)]
    index: dict[int, tuple[list, list]] = {}
    pos, start, end = len(prefix), None, None
    for stamps, channels in steps:
        n = len(stamps)
        if n == 0:
            continue
        stamps = np.asarray(stamps, dtype=np.int64)
        lay = _layout(tuple((c, tpl) for c, _, tpl, _ in channels))
        block = np.empty((n, lay.row.size), dtype=np.uint8)
        block[:] = lay.row
        rec = block.reshape(-1).view(lay.dtype)
        sec, nanosec = cdr.split_stamps(stamps)
        steps_i = np.arange(n, dtype=np.int64)
        for j, (channel, seq0, _tpl, values) in enumerate(channels):
            rec[f"{j}:sequence"] = (seq0 + steps_i) & 0xFFFFFFFF
            rec[f"{j}:log_time"] = stamps
            rec[f"{j}:publish_time"] = stamps
            rec[f"{j}.sec"] = sec
            rec[f"{j}.nanosec"] = nanosec
            for slot, value in values.items():
                rec[f"{j}.{slot}"] = value
            times, offsets = index.setdefault(channel, ([], []))
            times.append(stamps)
            offsets.append(pos + lay.starts[j] + lay.row.size * steps_i)
        parts.append(block.reshape(-1))
        pos += block.size
        lo, hi = int(stamps.min()), int(stamps.max())
        start = lo if start is None else min(start, lo)
        end = hi if end is None else max(end, hi)
    return ViewChunk(np.concatenate(parts).tobytes(), start or 0, end or 0,
                     {c: (np.concatenate(t), np.concatenate(o)) for c, (t, o) in index.items()})


def schema_channel_records(schema_id: int, type_name: str, text: str, channel_id: int,
                           topic: str, metadata: dict[str, str]) -> tuple[int, bytes, bytes]:
    """(schema id, Schema record, Channel record) of a topic, as bytes (for write_steps)."""
    from mcap.data_stream import RecordBuilder
    from mcap.records import Channel, Schema
    builder = RecordBuilder()
    Schema(id=schema_id, name=type_name, encoding="ros2msg",
           data=text.encode("utf-8")).write(builder)
    schema = builder.end()
    Channel(id=channel_id, topic=topic, message_encoding="cdr",
            schema_id=schema_id, metadata=metadata).write(builder)
    return schema_id, schema, builder.end()


def _message_index(channel: int, times: np.ndarray, offsets: np.ndarray) -> bytes:
    pairs = np.empty((len(times), 2), dtype="<u8")
    pairs[:, 0], pairs[:, 1] = times, offsets
    body = pairs.tobytes()
    return struct.pack("<BQHI", _OP_MESSAGE_INDEX, 2 + 4 + len(body), channel,
                       len(body)) + body


# zstd level -1: view chunks as small as level 3 makes them (98.6 vs 98.8 kB for 1000 master
# steps, 741 kB) in 60 % of the time
ZSTD_LEVEL = -1


def _compressor(compression: str):
    """bytes -> bytes for a Chunk record's ``compression``."""
    if compression == "zstd":
        import zstandard
        return zstandard.ZstdCompressor(level=ZSTD_LEVEL).compress
    if compression == "lz4":
        import lz4.frame
        return lz4.frame.compress
    return bytes


class ChunkSink:
    """Writes :class:`ViewChunk` s into a running ``mcap.writer.Writer`` (see module doc).

    Parameters
    ----------
    writer : mcap.writer.Writer
        Started; its chunks in progress are left alone.
    stream
        The file object the Writer writes to (``tell()`` and ``write()``).
    compression : str
        ``zstd``, ``lz4`` or ``""`` (none), as the Writer's.
    """

    def __init__(self, writer, stream, compression: str):
        self._writer, self._stream = writer, stream
        self.compression = compression
        self._compress = _compressor(compression)
        self.fast = all(hasattr(writer, name) for name in _PRIVATE)

    def write(self, chunk: ViewChunk) -> None:
        """Append ``chunk`` (whose channels the Writer has registered)."""
        if not chunk.count:
            return
        w = self._writer
        if not self.fast or w._Writer__record_builder.count:
            self._one_by_one(chunk)
            return
        from mcap.records import Chunk, ChunkIndex
        from mcap.data_stream import RecordBuilder
        data = self._compress(chunk.records)
        builder = RecordBuilder()
        Chunk(message_start_time=chunk.start_ns, message_end_time=chunk.end_ns,
              uncompressed_size=len(chunk.records),
              uncompressed_crc=zlib.crc32(chunk.records), compression=self.compression,
              data=data).write(builder)
        record = builder.end()
        start = self._stream.tell()
        self._stream.write(record)
        index_start = start + len(record)
        offsets, parts, pos = {}, [], index_start
        for channel, (times, offs) in sorted(chunk.index.items()):
            offsets[channel] = pos
            part = _message_index(channel, times, offs)
            parts.append(part)
            pos += len(part)
        index_bytes = b"".join(parts)
        self._stream.write(index_bytes)
        w._Writer__chunk_indices.append(ChunkIndex(
            message_start_time=chunk.start_ns, message_end_time=chunk.end_ns,
            chunk_start_offset=start, chunk_length=len(record),
            message_index_offsets=offsets, message_index_length=len(index_bytes),
            compression=self.compression, compressed_size=len(data),
            uncompressed_size=len(chunk.records)))
        st = w._Writer__statistics
        st.message_start_time = (chunk.start_ns if st.message_count == 0
                                 else min(st.message_start_time, chunk.start_ns))
        st.message_end_time = max(st.message_end_time, chunk.end_ns)
        for channel, (times, _) in chunk.index.items():
            st.channel_message_counts[channel] += len(times)
        st.message_count += chunk.count
        st.chunk_count += 1

    def _one_by_one(self, chunk: ViewChunk) -> None:
        """Without the Writer's internals: every message through add_message."""
        from mcap.stream_reader import breakup_chunk
        from mcap.records import Chunk, Message
        whole = Chunk(message_start_time=0, message_end_time=0,
                      uncompressed_size=len(chunk.records), uncompressed_crc=0,
                      compression="", data=chunk.records)
        for rec in breakup_chunk(whole, validate_crc=False):
            if isinstance(rec, Message):
                self._writer.add_message(channel_id=rec.channel_id, log_time=rec.log_time,
                                         data=rec.data, publish_time=rec.publish_time,
                                         sequence=rec.sequence)
