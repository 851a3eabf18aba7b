"""A station node's link to an external robot: it only subscribes and publishes.

The robot's ``sensor_msgs/JointState`` topic is a private subscription (rclpy_private), taken
by the real-time loop at the start of each step and handed to the station's
:class:`~teleop_plants.external.ExternalPlant` (which picks our joints by name and gates
them); after the step the plant's command, already in the controller's joint order, goes
out as a ``std_msgs/Float64MultiArray`` on the controller's ``commands`` topic, its layout
naming the joints and the run (:func:`command_layout`). Before the
loop starts, :meth:`RobotLink.ready` takes the states too: the run opens only once the
robot sent a valid state (docs/hardware.md).
"""
from __future__ import annotations

from .codec import RUN_PREFIX
from .rclpy_private import private_subscription, take_all
from .topics import teleop_qos

# the commands: reliable and transient-local (teleop_qos), which also serves the volatile
# subscription of a JointGroupEffortController; a history of 2 s at 1 kHz for a recorder
# behind. The states: a volatile reader of the newest (keep-last), as any robot offers.
COMMAND_DEPTH = 2000
STATE_DEPTH = 100
COMMAND_LAYOUT = "effort_command"


def command_layout(joints, run_id: str):
    """The command's layout: one row (``effort_command``) whose fields are the controller's
    joints, and the run id, as every teleop message carries them (codec); the controller
    reads ``data`` alone."""
    from std_msgs.msg import MultiArrayDimension, MultiArrayLayout
    dims = [MultiArrayDimension(label=COMMAND_LAYOUT, size=1, stride=len(joints)),
            MultiArrayDimension(label=",".join(joints), size=len(joints), stride=1)]
    if run_id:
        dims.append(MultiArrayDimension(label=RUN_PREFIX + run_id, size=1, stride=1))
    return MultiArrayLayout(dim=dims, data_offset=0)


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
    run_id : str
        The run's id: the command's layout carries it, as every teleop message's does.
    """

    def __init__(self, node, plant, log, run_id: str = ""):
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64MultiArray
        from rclpy.serialization import deserialize_message
        self.plant, self.robot, self.log = plant, plant.robot, log
        self._stop_logged = False
        self._joint_state, self._deserialize = JointState, deserialize_message
        self._command_type = Float64MultiArray
        self._layout = command_layout(self.robot.controller_joints, run_id)
        self.sub = node.create_subscription(JointState, self.robot.state_topic,
                                            lambda msg: None, STATE_DEPTH, raw=True)
        private_subscription(node, self.sub)
        self.pub = node.create_publisher(Float64MultiArray, self.robot.command_topic,
                                         teleop_qos(COMMAND_DEPTH))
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
        msg.layout = self._layout
        msg.data = cmd
        self.pub.publish(msg)
        self.sent += 1

    def summary(self) -> dict:
        """The link's and the gate's counters."""
        return {"state_topic": self.robot.state_topic,
                "command_topic": self.robot.command_topic, "states": self.states,
                "undecodable": self.undecodable, "commands": self.sent,
                "missing_joints": self.plant.missing_joints, **self.plant.gate.summary()}
