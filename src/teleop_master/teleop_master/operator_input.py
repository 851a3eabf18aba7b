"""The master station's link to the operator in the browser: it only subscribes.

With ``operator_input = foxglove`` (teleop-launch ``--operator foxglove``, real time) the
master's simulated hand follows a :class:`~teleop_plants.operator_target.OperatorTarget`
instead of the scripted path. The rate commands come as ``geometry_msgs/msg/Twist`` on
``teleop_channel.topics.OPERATOR_TOPIC`` (the live view's server publishes what a Foxglove
client sends, teleop_bringup.view.operator_inlet): a private subscription, taken by the
real-time loop at the start of each step (:meth:`OperatorInput.take`), of which only the
newest is used. The 1-DOF hand's joint takes :data:`~teleop_master.hand_target.AXES` of
the Twist (the Teleop panel's up and down buttons: ``linear.x``, rad/s); an arm's
task-space target :data:`~teleop_master.hand_target.ARM_AXES` (x from up and down, y from
left and right: the panel's default ``linear.x`` and ``angular.z``, m/s).
"""
from __future__ import annotations

from teleop_channel.rclpy_private import private_subscription, take_all
from teleop_channel.topics import OPERATOR_TOPIC
from teleop_channel.twist_wire import TWIST_FIELDS, TwistDecodeError, decode_twist

from .hand_target import AXES

SOURCES = ("scripted", "foxglove")
DEPTH = 100


class OperatorInput:
    """The subscription to the operator's Twists (module doc).

    Parameters
    ----------
    node : rclpy.node.Node
        The master station's node.
    axes : tuple of str
        The Twist's field of each axis of the target (``hand_target.AXES``, ``hand_target.ARM_AXES``).
    """

    def __init__(self, node, axes: tuple[str, ...] = AXES):
        from geometry_msgs.msg import Twist
        self.sub = node.create_subscription(Twist, OPERATOR_TOPIC, lambda msg: None, DEPTH,
                                            raw=True)
        private_subscription(node, self.sub)
        self._slots = tuple(TWIST_FIELDS.index(a) for a in axes)
        self.received = 0           # Twists taken
        self.superseded = 0         # a newer one came in the same step
        self.undecodable = 0

    def take(self) -> tuple[float, ...] | None:
        """The newest queued Twist's rate command per axis (rad/s or m/s), or None."""
        queued = [raw for raw, _ in take_all(self.sub)]
        self.received += len(queued)
        while queued:
            try:
                values = decode_twist(queued.pop())
            except TwistDecodeError:
                self.undecodable += 1
                continue
            self.superseded += len(queued)
            return tuple(values[i] for i in self._slots)
        return None

    def summary(self) -> dict:
        return {"topic": OPERATOR_TOPIC, "received": self.received,
                "superseded": self.superseded, "undecodable": self.undecodable}
