"""Live view: a Foxglove WebSocket server streaming the view messages as they are made.

Part of the recorder (``teleop-launch --foxglove [HOST:]PORT``, recorder parameter
``foxglove``): the recorder builds the view from the telemetry it receives anyway
(:mod:`view_recording`) and hands each batch here. The server (foxglove-sdk, Rust, its
own threads) advertises one channel per view topic with its ROS 2 schema (``ros2msg``,
the same text the bag holds) and message encoding ``cdr``, so the Foxglove app decodes
them as it decodes the bag; each message goes out with its stamp as the receive time.
Nothing is serialized for a channel no client subscribed to (``Channel.has_sinks``), so
without a client the server costs the run nothing but one check per topic and batch.

The server speaks the Foxglove WebSocket protocol under the subprotocol name
``foxglove.sdk.v1`` (the SDK's name for ``foxglove.websocket.v1``, the same messages),
binds 127.0.0.1 unless asked otherwise, and stops with the recorder. A client slower than
the run loses the oldest messages (the SDK's per-client backlog of 1024).

Clients may publish only with an ``operator`` (teleop-launch ``--operator foxglove``): the
server then advertises the ``clientPublish`` capability and the encodings ``cdr`` and
``json``, and the operator's listener (teleop_bringup.view.operator_inlet) accepts one topic
and schema and refuses, counts and reports everything else. Without one the server offers no
capability at all, and the SDK refuses every client advertisement.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from teleop_bringup.view.builder import ViewBatch, ViewTopic
    from teleop_bringup.view.operator_inlet import OperatorInlet

__all__ = ["DEFAULT_ADDRESS", "LiveView", "parse_address"]

DEFAULT_HOST, DEFAULT_PORT = "127.0.0.1", 8765
DEFAULT_ADDRESS = f"{DEFAULT_HOST}:{DEFAULT_PORT}"


def parse_address(text: str) -> tuple[str, int]:
    """``[HOST:]PORT`` -> (host, port); host defaults to 127.0.0.1. ValueError if bad."""
    host, sep, port = str(text).strip().rpartition(":")
    if not sep:
        host = DEFAULT_HOST
    host = host.strip("[]") or DEFAULT_HOST
    try:
        number = int(port)
    except ValueError:
        raise ValueError(f"{text!r}: expected [HOST:]PORT, PORT a number") from None
    if not 0 <= number <= 65535:
        raise ValueError(f"{text!r}: port {number} is not in 0..65535")
    return host, number


class LiveView:
    """A running Foxglove WebSocket server with the view's channels.

    Parameters
    ----------
    host, port : str, int
        Where to listen (port 0: any free port, see :attr:`port`).
    name : str
        The server name clients show.
    topics : tuple of ViewTopic, optional
        The channels advertised from the start (the run's view topics: the 1-DOF ones,
        ``view.VIEW_TOPICS``, by default, an arm run's from teleop_bringup.view.arm); a
        batch of another topic advertises its channel when it comes.
    operator : OperatorInlet, optional
        Clients may publish the operator's input (module doc); None: they may not.
    """

    def __init__(self, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT,
                 name: str = "teleop", topics: tuple[ViewTopic, ...] | None = None,
                 operator: OperatorInlet | None = None):
        import foxglove

        # here, not at the top: teleop-launch imports this module for parse_address
        # before it starts the nodes, and the view's module imports numpy
        from teleop_bag.definitions import message_definition
        from teleop_bringup.view.builder import VIEW_TOPICS
        self._foxglove, self._definition = foxglove, message_definition
        topics = VIEW_TOPICS if topics is None else topics
        self._context = foxglove.Context()
        publish = {}
        if operator is not None:
            from foxglove.websocket import Capability
            from teleop_bringup.view.operator_inlet import ENCODINGS
            publish = dict(capabilities=[Capability.ClientPublish],
                           supported_encodings=list(ENCODINGS), server_listener=operator)
        self._server = foxglove.start_server(name=name, host=host, port=port,
                                             context=self._context, **publish)
        if operator is not None:
            operator.notify = self._warn
        self.host, self._port = host, self._server.port
        self.published = 0
        self._channels = {}
        for vt in topics:
            self._channel(vt)

    def _channel(self, vt: ViewTopic):
        """The channel of ``vt`` (advertised now if it is new)."""
        channel = self._channels.get(vt.topic)
        if channel is None:
            fg = self._foxglove
            schema = fg.Schema(name=vt.type_name, encoding="ros2msg",
                               data=self._definition(vt.type_name).encode())
            channel = self._channels[vt.topic] = fg.Channel(
                vt.topic, schema=schema, message_encoding="cdr", context=self._context)
        return channel

    def _warn(self, text: str) -> None:
        """A warning status to the clients (the operator's refusals)."""
        server = self._server
        if server is not None:
            server.publish_status(text, self._foxglove.StatusLevel.Warning)

    @property
    def port(self) -> int:
        return self._port

    @property
    def url(self) -> str:
        return f"ws://{self.host}:{self.port}"

    def publish(self, batch: ViewBatch) -> None:
        """Send the batch's messages on the channels someone subscribed to."""
        for vt, values in batch.values:
            channel = self._channel(vt)
            if not channel.has_sinks():
                continue
            data = vt.template.encode(batch.stamps_ns, **values)
            for stamp, row in zip(batch.stamps_ns.tolist(), data):
                channel.log(row.tobytes(), log_time=stamp)
            self.published += len(data)

    def stop(self) -> None:
        """Close the connections and the listening socket (idempotent)."""
        server, self._server = self._server, None
        if server is not None:
            for channel in self._channels.values():
                channel.close()
            server.stop()
