"""ROS-free MCAP writer that produces files the way rosbag2 (Jazzy) does.

No rclpy here: the module only needs the ``mcap`` package and numpy (and, optionally,
``ament_index_python`` and PyYAML).  What "the way rosbag2 does" means, as
checked against ``rosbag2_storage_mcap/src/mcap_storage.cpp`` and
``rosbag2_cpp/.../local_message_definition_source.cpp``:

* header profile ``ros2``;
* one schema per message type: name ``pkg/msg/Type``, encoding ``ros2msg``,
  data = the .msg file text, then for every dependency (depth first, sorted,
  each type once) ``"\\n" + "=" * 80 + "\\nMSG: pkg/Type\\n"`` + its .msg text;
* one channel per topic: message encoding ``cdr``, metadata
  ``offered_qos_profiles`` (the YAML list of the publishers' QoS, rosbag2
  metadata version 9 strings such as ``reliable``) and ``topic_type_hash``
  (``RIHS01_<sha256>``);
* a metadata record named ``rosbag2`` with ``serialized_metadata`` (the bag
  metadata YAML) written at the end, as rosbag2's ``update_metadata`` does.

Messages go into bounded chunks (``chunk_size`` bytes of uncompressed records);
the file object is flushed to the OS after every chunk, so a SIGKILL loses at
most the chunk in progress: the data section stays a valid sequence of
complete records that a recovery tool can scan (``mcap recover``).

``write_steps`` writes many fixed-size messages (the per-sample view) as chunks of their
own, built with numpy (teleop_bag.batch), between the Writer's chunks.
"""

from __future__ import annotations

import os
import threading
from pathlib import Path
from typing import Any, Optional
from collections.abc import Mapping, Sequence

from mcap.writer import CompressionType, Writer

from .definitions import message_definition, type_hash
from .errors import MessageDefinitionNotFoundError
from .metadata import MESSAGE_ENCODING, QosDict, dump_yaml, qos_profiles_yaml, rosbag2_metadata

__all__ = ["DEFAULT_CHUNK_SIZE", "PROFILE", "Ros2McapWriter"]

PROFILE = "ros2"
SCHEMA_ENCODING = "ros2msg"
DEFAULT_CHUNK_SIZE = 512 * 1024
LIBRARY = "teleop_bag.writer"

_type_hash = type_hash  # add_topic's argument shadows the name
_qos_yaml = qos_profiles_yaml  # add_topic's argument shadows the name


def _parse_qos_yaml(text: str) -> Any:
    """Best effort: the structured form of a QoS YAML string (for the metadata record)."""
    try:
        import yaml  # noqa: PLC0415 (optional dependency)
    except ImportError:
        return text
    try:
        return yaml.safe_load(text) or []
    except yaml.YAMLError:
        return text


# --------------------------------------------------------------------------
# The writer
# --------------------------------------------------------------------------

class _FlushingStream:
    """File wrapper that hands every write to the OS at once.

    mcap.Writer only writes to its stream at record boundaries outside chunks
    (header, each finished chunk + its message indexes, metadata, summary), so
    flushing after each write() means flushing after each chunk.
    """

    def __init__(self, raw, fsync: bool):
        self._raw = raw
        self._fsync = fsync
        self.bytes_written = 0

    def write(self, data) -> int:
        n = self._raw.write(data)
        self._raw.flush()
        if self._fsync:
            os.fsync(self._raw.fileno())
        self.bytes_written += len(data)
        return n

    def tell(self) -> int:
        return self._raw.tell()

    def flush(self) -> None:
        self._raw.flush()

    def close(self) -> None:
        self._raw.close()


_COMPRESSION = {
    None: CompressionType.NONE,
    "": CompressionType.NONE,
    "none": CompressionType.NONE,
    "zstd": CompressionType.ZSTD,
    "lz4": CompressionType.LZ4,
}


class Ros2McapWriter:
    """Write a rosbag2-compatible MCAP file from serialized (CDR) messages.

    ``with Ros2McapWriter(path) as w: w.add_topic(...); w.write(...)``.
    ``finish()`` (idempotent, also called on leaving the ``with`` block)
    writes the summary and closes the file.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.mcap`` file to create; an existing file is refused unless
        ``overwrite=True``.  Parent directories are created.
    chunk_size : int
        Chunk bound in bytes of uncompressed records.
    compression : str or None
        ``'zstd'`` (default), ``'lz4'`` or None.
    overwrite : bool
        Replace an existing file.
    fsync : bool
        Also fsync after each chunk (power-loss safety; slower).
    ros_distro : str, optional
        Stored in the rosbag2 metadata record (default: $ROS_DISTRO, else ``jazzy``).
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        chunk_size: int = DEFAULT_CHUNK_SIZE,
        compression: Optional[str] = "zstd",
        overwrite: bool = False,
        fsync: bool = False,
        ros_distro: Optional[str] = None,
    ):
        if int(chunk_size) <= 0:
            raise ValueError("chunk_size must be > 0, got %r" % (chunk_size,))
        key = compression.lower() if isinstance(compression, str) else compression
        if key not in _COMPRESSION:
            raise ValueError("compression must be 'zstd', 'lz4' or None, got %r" % (compression,))
        self._path = Path(path)
        self._path.parent.mkdir(parents=True, exist_ok=True)
        raw = open(self._path, "wb" if overwrite else "xb")  # noqa: SIM115 (closed in finish)
        self._stream = _FlushingStream(raw, fsync)
        self._lock = threading.Lock()
        self._ros_distro = ros_distro or os.environ.get("ROS_DISTRO") or "jazzy"
        try:
            self._writer = Writer(
                self._stream,
                chunk_size=int(chunk_size),
                compression=_COMPRESSION[key],
            )
            self._writer.start(profile=PROFILE, library=LIBRARY)
        except BaseException:
            raw.close()
            self._path.unlink()
            raise
        self._schemas: dict[str, int] = {}             # type name -> schema id
        self._channels: dict[str, int] = {}            # topic -> channel id
        self._topic_info: dict[str, dict[str, Any]] = {}
        self._sequence: dict[str, int] = {}
        self._counts: dict[str, int] = {}
        self._min_log_time: Optional[int] = None
        self._max_log_time: Optional[int] = None
        self._finished = False
        # write_steps: per topic (schema id, Schema record, Channel record); what is in
        # its chunks already
        self._records: dict[str, tuple[int, bytes, bytes]] = {}
        self._schema_text: dict[int, str] = {}
        self._in_own_chunk: set = set()                  # topics and schema ids
        self._metadata: dict[str, dict[str, str]] = {}   # extra metadata records (finish)
        from .batch import ChunkSink     # numpy: only when the writer is used
        self._sink = ChunkSink(self._writer, self._stream, "" if key in (None, "", "none")
                               else key)

    # ----------------------------------------------------------- properties
    @property
    def path(self) -> Path:
        return self._path

    @property
    def finished(self) -> bool:
        return self._finished

    @property
    def message_counts(self) -> dict[str, int]:
        """Messages written per topic (topics added with add_topic)."""
        with self._lock:
            return dict(self._counts)

    @property
    def message_count(self) -> int:
        with self._lock:
            return sum(self._counts.values())

    def has_topic(self, topic: str) -> bool:
        return topic in self._channels

    # -------------------------------------------------------------- writing
    def add_topic(
        self,
        topic: str,
        type_name: str,
        qos_profiles_yaml: str | Sequence[QosDict] | None = None,
        type_hash: Optional[str] = None,
        *,
        definition: Optional[str] = None,
    ) -> int:
        """Register ``topic`` (once) with its type; return the channel id.

        Parameters
        ----------
        topic : str
            The topic name.
        type_name : str
            ``pkg/msg/Type``; a topic added again must have the same type.
        qos_profiles_yaml : str or sequence of mapping, optional
            The offered QoS profiles, as the YAML string rosbag2 writes, or as a list of
            mappings (see teleop_bag.metadata.qos_profiles_yaml); None = ``[]`` (unknown).
        type_hash : str, optional
            ``RIHS01_...``; None = looked up with teleop_bag.definitions.type_hash
            (empty string if it cannot be found).
        definition : str, optional
            The schema text; None = teleop_bag.definitions.message_definition(type_name).

        Returns
        -------
        int
            The channel id.
        """
        with self._lock:
            self._check_open()
            if topic in self._channels:
                if self._topic_info[topic]["type"] != type_name:
                    raise ValueError("topic %r already added with type %r, not %r"
                                     % (topic, self._topic_info[topic]["type"], type_name))
                return self._channels[topic]
            if qos_profiles_yaml is None:
                qos_text = "[]"
            elif isinstance(qos_profiles_yaml, str):
                qos_text = qos_profiles_yaml
            else:
                qos_text = _qos_yaml(qos_profiles_yaml)
            if type_hash is None:
                try:
                    type_hash = _type_hash(type_name)
                except (MessageDefinitionNotFoundError, ValueError):
                    type_hash = ""
            schema_id = self._schemas.get(type_name)
            text = None
            if schema_id is None:
                text = definition if definition is not None else message_definition(type_name)
                schema_id = self._writer.register_schema(
                    name=type_name, encoding=SCHEMA_ENCODING, data=text.encode("utf-8"))
                self._schemas[type_name] = schema_id
                self._schema_text[schema_id] = text
            channel_id = self._writer.register_channel(
                topic=topic,
                message_encoding=MESSAGE_ENCODING,
                schema_id=schema_id,
                metadata={"offered_qos_profiles": qos_text, "topic_type_hash": type_hash},
            )
            self._channels[topic] = channel_id
            from .batch import schema_channel_records
            self._records[topic] = schema_channel_records(
                schema_id, type_name, text or self._schema_text[schema_id], channel_id, topic,
                {"offered_qos_profiles": qos_text, "topic_type_hash": type_hash})
            self._topic_info[topic] = {"type": type_name, "qos": qos_text, "hash": type_hash}
            self._sequence[topic] = 0
            self._counts[topic] = 0
            return channel_id

    def write(
        self,
        topic: str,
        cdr_bytes: bytes,
        log_time_ns: int,
        publish_time_ns: Optional[int] = None,
    ) -> None:
        """Append one serialized message (log_time = receive time, publish_time = source time).

        publish_time_ns None means "unknown": the log time is used.
        """
        with self._lock:
            self._check_open()
            channel_id = self._channels.get(topic)
            if channel_id is None:
                raise KeyError("topic %r was not added (add_topic first)" % topic)
            seq = self._sequence[topic] = (self._sequence[topic] + 1) & 0xFFFFFFFF
            log_time_ns = int(log_time_ns)
            self._writer.add_message(
                channel_id=channel_id,
                log_time=log_time_ns,
                data=bytes(cdr_bytes),
                publish_time=log_time_ns if publish_time_ns is None else int(publish_time_ns),
                sequence=seq,
            )
            self._counts[topic] += 1
            if self._min_log_time is None or log_time_ns < self._min_log_time:
                self._min_log_time = log_time_ns
            if self._max_log_time is None or log_time_ns > self._max_log_time:
                self._max_log_time = log_time_ns

    def write_steps(self, groups) -> None:
        """Write many messages as one chunk of their own (teleop_bag.batch), in step order.

        ``groups``: ``[(stamps_ns, [(topic, template, values), ...]), ...]``: per topic
        (added with add_topic first) one message per stamp, ``template``
        (teleop_bag.cdr.CdrTemplate) with the stamp and ``values`` (slot -> one value per stamp)
        filled in; log time = publish time = the stamp.
        """
        from .batch import build_chunk
        with self._lock:
            self._check_open()
            prefix, steps = [], []
            for stamps, messages in groups:
                channels = []
                for topic, template, values in messages:
                    if topic not in self._in_own_chunk:
                        schema_id, schema, channel = self._records[topic]
                        if schema_id not in self._in_own_chunk:
                            prefix.append(schema)
                        prefix.append(channel)
                        self._in_own_chunk |= {topic, schema_id}
                    n = len(stamps)
                    channels.append((self._channels[topic], self._sequence[topic] + 1,
                                     template, values))
                    self._sequence[topic] = (self._sequence[topic] + n) & 0xFFFFFFFF
                    self._counts[topic] += n
                steps.append((stamps, channels))
            chunk = build_chunk(steps, b"".join(prefix))
            if not chunk.count:
                return
            self._sink.write(chunk)
            lo, hi = chunk.start_ns, chunk.end_ns
            self._min_log_time = lo if self._min_log_time is None else min(self._min_log_time, lo)
            self._max_log_time = hi if self._max_log_time is None else max(self._max_log_time, hi)

    def add_metadata(self, name: str, data: Mapping[str, str]) -> None:
        """A metadata record (string values) written at finish(), before ``rosbag2``'s."""
        with self._lock:
            self._check_open()
            self._metadata[name] = {str(k): str(v) for k, v in data.items()}

    def flush(self) -> None:
        """Close the chunk in progress (if it holds messages) and hand it to the OS."""
        with self._lock:
            self._check_open()
            self._writer.flush()

    def finish(self) -> None:
        """Write the rosbag2 metadata record and the summary, close the file. Idempotent."""
        with self._lock:
            if self._finished:
                return
            self._finished = True
            try:
                try:
                    for name, data in self._metadata.items():
                        self._writer.add_metadata(name, data)
                    self._writer.add_metadata("rosbag2", {
                        "serialized_metadata": dump_yaml(self._bag_metadata()),
                    })
                finally:
                    self._writer.finish()
            finally:
                self._stream.close()

    def abandon(self) -> None:
        """Close the file as it is, without a summary (after a failed write: a full disk);
        what reached the disk stays a readable prefix (teleop_bag.recover)."""
        with self._lock:
            self._finished = True
            try:
                self._stream.close()
            except OSError:      # the buffered rest did not fit either
                pass

    def _bag_metadata(self) -> dict[str, Any]:
        topics = [({"name": topic, "type": info["type"], "serialization_format": MESSAGE_ENCODING,
                    "offered_qos_profiles": _parse_qos_yaml(info["qos"]),
                    "type_description_hash": info["hash"]}, self._counts[topic])
                  for topic, info in self._topic_info.items()]
        return rosbag2_metadata(self._path.name, self._min_log_time, self._max_log_time, topics,
                                ros_distro=self._ros_distro)

    def _check_open(self) -> None:
        if self._finished:
            raise RuntimeError("MCAP writer for %s is already finished" % self._path)

    # ------------------------------------------------------ context manager
    def __enter__(self) -> Ros2McapWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.finish()

    def __del__(self):  # pragma: no cover - best effort if never finished
        try:
            if not self._finished:
                self.finish()
        except Exception:
            pass
