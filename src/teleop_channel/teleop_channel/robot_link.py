"""A station node's link to an external robot: it only subscribes and publishes.

The robot's ``sensor_msgs/JointState`` topic is a private subscription (rclpy_private), taken
by the real-time loop at the start of each step: of the states queued since the last step
only the newest is decoded (teleop_channel.joint_state_wire) and handed to the station's
:class:`~teleop_plants.external.ExternalPlant` (which picks our joints by name and gates
them), the older ones are superseded (counted): a loop behind its schedule would otherwise
decode a queue of states per step, each step longer than the last. After the step the
plant's command, already in the controller's joint order, goes out as a serialized
``std_msgs/Float64MultiArray`` (teleop_channel.wire) on the controller's ``commands`` topic,
its layout naming the joints and the run (:class:`CommandLayout`). Before the loop starts,
:meth:`RobotLink.ready` takes the states too: the run opens only once the robot sent a
valid state (docs/hardware.md).
"""
from __future__ import annotations

from dataclasses import dataclass

from .joint_state_wire import JointStateDecodeError, decode_joint_state
from .rclpy_private import private_subscription, take_all
from .topics import teleop_qos
from .wire import wire_encode

# the commands: reliable and transient-local (teleop_qos), which also serves the volatile
# subscription of a JointGroupEffortController; a history of 2 s at 1 kHz for a recorder
# behind. The states: a volatile reader of the newest (keep-last), as any robot offers.
COMMAND_DEPTH = 2000
STATE_DEPTH = 100
COMMAND_LAYOUT = "effort_command"


@dataclass(frozen=True)
class CommandLayout:
    """The command's layout as teleop_channel.wire encodes it: one row named
    ``effort_command`` whose fields are the controller's joints (and the run id, as every
    teleop message carries it); the controller reads ``data`` alone."""

    fields: tuple[str, ...]
    name: str = COMMAND_LAYOUT

    @property
    def width(self) -> int:
        return len(self.fields)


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
    tap : teleop_channel.record_tap.TapWriter, optional
        The commands' record tap (real time under teleop-launch): a copy of each command
        sent, for the recorder in batches.
    """

    def __init__(self, node, plant, log, run_id: str = "", tap=None):
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64MultiArray
        self.plant, self.robot, self.log, self.tap = plant, plant.robot, log, tap
        self._stop_logged = False
        self._layout, self._run_id = CommandLayout(tuple(self.robot.controller_joints)), run_id
        self.sub = node.create_subscription(JointState, self.robot.state_topic,
                                            lambda msg: None, STATE_DEPTH, raw=True)
        private_subscription(node, self.sub)
        self.pub = node.create_publisher(Float64MultiArray, self.robot.command_topic,
                                         teleop_qos(COMMAND_DEPTH))
        self.states = 0                 # JointState messages taken
        self.superseded = 0             # taken, but a newer one came in the same step
        self.undecodable = 0
        self.sent = 0                   # commands published

    def take(self) -> int:
        """Hand the newest queued JointState to the plant (an undecodable one: the one
        before it); returns how many were taken."""
        queued = [raw for raw, _ in take_all(self.sub)]
        n = len(queued)
        self.states += n
        while queued:
            raw = queued.pop()
            try:
                names, position, velocity = decode_joint_state(raw)
            except JointStateDecodeError:   # not a JointState: refused like a bad state
                self.undecodable += 1
                continue
            self.plant.on_state(names, position, velocity)
            break
        self.superseded += len(queued)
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
        data = wire_encode(self._layout, cmd, 1, self._run_id)
        self.pub.publish(data)
        self.sent += 1
        if self.tap is not None:
            self.tap.add(data)

    def flush_tap(self) -> None:
        """The commands' record tap's last batch out (the run's end)."""
        if self.tap is not None:
            self.tap.flush()

    def summary(self) -> dict:
        """The link's and the gate's counters."""
        return {"state_topic": self.robot.state_topic,
                "command_topic": self.robot.command_topic, "states": self.states,
                "undecodable": self.undecodable, "superseded": self.superseded,
                "commands": self.sent,
                "missing_joints": self.plant.missing_joints, **self.plant.gate.summary()}
