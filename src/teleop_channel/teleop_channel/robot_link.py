"""A station node's link to an external robot: it only subscribes and publishes.

The robot's ``sensor_msgs/JointState`` topic is a private subscription (rclpy_private), taken
by the real-time loop at the start of each step and handed to the station's
:class:`~teleop_plants.external.ExternalPlant` (which picks our joints by name and gates
them); after the step the plant's command, already in the controller's joint order, goes
out as a ``std_msgs/Float64MultiArray`` on the controller's ``commands`` topic. Before the
loop starts, :meth:`RobotLink.ready` takes the states too: the run opens only once the
robot sent a valid state (docs/hardware.md).
"""
from __future__ import annotations

from .rclpy_private import private_subscription, take_all

# the effort controller's commands and the robot's states: reliable is what
# JointGroupEffortController subscribes with (rclcpp's default), keep-last
COMMAND_DEPTH = 10
STATE_DEPTH = 100


class RobotLink:
    """The subscription and the publisher of one external robot.

    Parameters
    ----------
    node : rclpy.node.Node
        The station node.
    plant : teleop_plants.external.ExternalPlant
        The station's plant.
    log : logger
        Where the gate's latched stop is reported (once).
    """

    def __init__(self, node, plant, log):
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64MultiArray
        from rclpy.serialization import deserialize_message
        self.plant, self.robot, self.log = plant, plant.robot, log
        self._stop_logged = False
        self._joint_state, self._deserialize = JointState, deserialize_message
        self._command_type = Float64MultiArray
        self.sub = node.create_subscription(JointState, self.robot.state_topic,
                                            lambda msg: None, STATE_DEPTH, raw=True)
        private_subscription(node, self.sub)
        self.pub = node.create_publisher(Float64MultiArray, self.robot.command_topic,
                                         COMMAND_DEPTH)
        self.states = 0                 # JointState messages taken
        self.undecodable = 0
        self.sent = 0                   # commands published

    def take(self) -> int:
        """Hand every queued JointState to the plant; returns how many were taken."""
        n = 0
        for raw, _ in take_all(self.sub):
            n += 1
            try:
                msg = self._deserialize(raw, self._joint_state)
            except Exception:   # not a JointState: refused like a bad state
                self.undecodable += 1
                continue
            self.plant.on_state(msg.name, msg.position, msg.velocity)
        self.states += n
        return n

    def ready(self) -> bool:
        """Whether the robot sent a valid state (the run may start)."""
        self.take()
        return self.plant.gate.received_at is not None

    def publish(self) -> None:
        """The last step's command, if the gate gave one."""
        cmd = self.plant.take_command()
        stopped = self.plant.gate.stopped
        if stopped is not None and not self._stop_logged:
            self._stop_logged = True
            self.log.error(f"{self.robot.command_topic}: safe stop ({stopped}): zero "
                           f"effort from now on")
        if cmd is None:
            return
        msg = self._command_type()
        msg.data = cmd
        self.pub.publish(msg)
        self.sent += 1

    def summary(self) -> dict:
        """The link's and the gate's counters."""
        return {"state_topic": self.robot.state_topic,
                "command_topic": self.robot.command_topic, "states": self.states,
                "undecodable": self.undecodable, "commands": self.sent,
                "missing_joints": self.plant.missing_joints, **self.plant.gate.summary()}
