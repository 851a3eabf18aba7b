"""teleop-robot: the project's 1-DOF robot behind the ros2_control contract (docs/hardware.md).

A stand-in for a real robot: it publishes ``sensor_msgs/JointState`` on the scenario's
``hardware.<side>.state_topic`` and takes ``std_msgs/Float64MultiArray`` effort commands on
``hardware.<side>.command_topic`` (the values in ``controller_joints`` order, as a
``JointGroupEffortController`` takes them), stepping the plant at 1/dt against the monotonic
clock with the last command held, like a ros2_control hardware loop, and zero torque once the
commands are older than ``command_timeout`` (teleop_plants.robot_sim). Its physics keeps the
wall clock's pace: a loop that wakes late takes every period that has passed (at most 100 at
once, ``robot_sim.periods_due``) with the held command, and publishes the newest state. ``side`` master is
"device + hand": the master's plant with the simulated operator's spring-damper on it; slave
is the slave's plant against the wall. Each JointState's header stamp is the time of the
state it holds (the system clock); its effort is the torque applied over the period that led
to it. ``extra_joints`` publishes joints besides ours, first (at rest), so that a station
must pick its joint by name. It runs until interrupted (SIGINT: exit 0 after the summary).
"""
from __future__ import annotations

import math
import sys
import threading
import time

from teleop_channel.joint_state_wire import encode_joint_state
from teleop_channel.node_params import ROBOT_PARAMS, declare
from teleop_channel.parameters import DescribedNode
from teleop_channel.rclpy_private import destroy_private, private_subscription, take_all
from teleop_channel.proc_stats import cpu_seconds, write_summary
from teleop_channel.run_loop import run_node, wait_acked
from teleop_channel.station_node import create_tap
from teleop_channel.scheduling import (DEMOTE_AFTER, RECORDER_PRIORITY, demote_thread,
                                       realtime_thread, sleep_until)
from teleop_channel.codec import DecodeError
from teleop_channel.topics import RECORDER_SLACK_S, teleop_qos
from teleop_channel.wire import wire_parse
from teleop_plants.robot_sim import (HeldCommandRobot, hand_environment, periods_due,
                                     wall_environment)
from teleop_scenario.cli import Exit, command
from teleop_scenario.config import ConfigError
from teleop_scenario.hardware import SIDES, external_robot, side_defaults
from teleop_scenario.ros_params import declare_scenario

PROG = "teleop-robot"
STATE_DEPTH = 2000
COMMAND_DEPTH = 1000
ROBOT_PRIORITY = RECORDER_PRIORITY      # the lowest real-time priority of a run's threads


class RobotNode(DescribedNode):
    """The simulated robot of one side (module doc)."""

    def __init__(self, **kwargs):
        super().__init__("teleop_robot", **kwargs)
        sc = self.scenario = declare_scenario(self)
        self.side = declare(self, ROBOT_PARAMS, "side")
        if self.side not in SIDES:
            raise ConfigError(f"side = {self.side!r}: must be one of {', '.join(SIDES)}")
        self.command_timeout = declare(self, ROBOT_PARAMS, "command_timeout")
        if not self.command_timeout > 0.0:
            raise ConfigError(f"command_timeout = {self.command_timeout!r}: must be > 0")
        extra = [j for j in declare(self, ROBOT_PARAMS, "extra_joints").split(",") if j]
        self.summary_path = declare(self, ROBOT_PARAMS, "summary_path")
        run_id = declare(self, ROBOT_PARAMS, "run_id")
        tapped = declare(self, ROBOT_PARAMS, "record_tap")
        self.arrivals_kept = declare(self, ROBOT_PARAMS, "arrivals_kept")
        self.arrivals: list[float] = []     # of the first arrivals_kept commands (s, epoch)
        hw = external_robot(sc.values, self.side) or side_defaults()
        self.hw = hw
        env = (hand_environment(sc.operator, sc.path) if self.side == "master"
               else wall_environment(sc.wall))
        self.robot = HeldCommandRobot(sc.plant(self.side), sc.dt, env, self.command_timeout,
                                      hw.effort_limit[0])
        self.joint = hw.joints[0]
        self.names = [*extra, self.joint]
        self._slot = hw.controller_joints.index(self.joint)     # ours in a command
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64MultiArray
        self._rest = [0.0] * len(extra)     # the extra joints, at rest
        # reliable, transient-local, 2 s at 1 kHz: a recorder behind loses nothing (a
        # joint_state_broadcaster's is volatile: docs/hardware.md)
        self.pub = self.create_publisher(JointState, hw.state_topic, teleop_qos(STATE_DEPTH))
        # record_tap: the recorder takes the states from batched copies (record_tap), so
        # that the 1 kHz state topic has one reader, the station
        self.pub_tap = self.tap = None
        if tapped:
            self.pub_tap, self.tap = create_tap(self, hw.state_topic,
                                                len(self._state_bytes(0.0)), 1.0 / sc.dt,
                                                run_id)
        # a history of 1 s of commands: a loop stalled for a while takes them all (only the
        # newest is applied, the others counted as superseded) instead of the reader's
        # history dropping the oldest unseen (at depth 10, 2 % of a loaded run's commands)
        self.sub = self.create_subscription(Float64MultiArray, hw.command_topic,
                                            lambda msg: None, COMMAND_DEPTH, raw=True)
        private_subscription(self, self.sub)
        self.published = 0
        self.bad_commands = 0           # not a command of the controller's joints
        self.superseded = 0             # commands a newer one of the same period replaced
        self.catch_up_steps = 0         # periods taken by a late loop beyond one per wake-up
        self.done = False
        self.exit_code = Exit.OK
        self._finished = False
        self._thread = threading.Thread(target=self._loop, daemon=True, name="teleop_robot")
        self._thread.start()

    def _take_commands(self, now: float) -> None:
        """The newest command queued (the robot holds the last one; the older ones of the
        period are superseded, counted as commands), parsed from its bytes (wire)."""
        queued = []
        for raw, arrival in take_all(self.sub):
            queued.append(raw)
            if len(self.arrivals) < self.arrivals_kept:
                self.arrivals.append(arrival)
        while queued:
            try:
                data = wire_parse(queued.pop()).data
                value = float(data[self._slot])
            except (DecodeError, IndexError):   # not this controller's command
                self.bad_commands += 1
                continue
            self.robot.command(value, now)
            break
        self.superseded += len(queued)

    def _state_bytes(self, stamp: float) -> bytes:
        """The serialized JointState of the state now, stamped ``stamp`` (s, epoch)."""
        r, rest = self.robot, self._rest
        sec = math.floor(stamp)
        return encode_joint_state(int(sec), int((stamp - sec) * 1e9), self.names,
                                  rest + [r.state.x], rest + [r.state.v], rest + [r.tau])

    def _publish(self, stamp: float) -> None:
        data = self._state_bytes(stamp)
        self.pub.publish(data)
        self.published += 1
        if self.tap is not None:
            self.tap.add(data)

    def _loop(self) -> None:
        # SCHED_FIFO at ROBOT_PRIORITY where permitted: below the stations' loops (20), the
        # relay's release thread (19), the Fast DDS threads (15) and the nodes' other
        # threads (10), so it never delays them; above all normal load, which beside the
        # stations' real-time threads left it a few steps a second. At priority 19 (above
        # the stations' Fast DDS threads) the stations' loops stalled for seconds. Late:
        # it rests as long as the step took (at most half a core), and DEMOTE_AFTER behind
        # it goes to nice -10, as the stations' loops do (teleop_channel.scheduling)
        self.scheduling = realtime_thread(ROBOT_PRIORITY)
        sys.setswitchinterval(0.0005)   # the loop gets the GIL back within 0.5 ms
        dt = self.scenario.dt
        t0 = time.monotonic()
        k, not_before = 0, 0.0
        try:
            while not self.done:
                self._publish(time.time())          # the state at k dt
                deadline = t0 + (k + 1) * dt
                sleep_until(max(deadline, not_before))
                started = time.monotonic()
                if (started - deadline > DEMOTE_AFTER
                        and self.scheduling.startswith("SCHED")):
                    self.scheduling = demote_thread(k, started - deadline)
                self._take_commands(started)
                due = periods_due(started, t0, dt, k)
                for _ in range(due):
                    self.robot.step(started)
                self.catch_up_steps += due - 1
                k += due
                now = time.monotonic()
                not_before = now + (now - started)
                if not all(map(math.isfinite, (self.robot.state.x, self.robot.state.v))):
                    self.get_logger().error("the plant diverged; stopping")
                    self.exit_code = Exit.DIVERGED
                    self.done = True
        except Exception as err:    # a dead loop must say so (not a publish after shutdown)
            if self.done or not rclpy_ok():
                return
            self.get_logger().error(f"the robot loop failed: {type(err).__name__}: {err}")
            self.exit_code = Exit.FAILED
            self.done = True

    def finish(self) -> None:
        """Stop the loop and write the summary (once)."""
        if self._finished:
            return
        self._finished = True
        self.done = True
        self._thread.join(timeout=5.0)
        if self.tap is not None:
            try:
                self.tap.flush()
                wait_acked([self.pub_tap], RECORDER_SLACK_S)
            except Exception:   # interrupted: the context may be gone, nothing to wait for
                pass
        write_summary(self.summary_path, self.summary())

    def summary(self) -> dict:
        """The robot's counters."""
        r = self.robot
        return {"node": self.get_name(), "side": self.side, "steps": r.k,
                "sent": {self.hw.state_topic: self.published},
                "commands": r.commands, "refused_commands": r.refused,
                "bad_commands": self.bad_commands, "superseded": self.superseded,
                "stale_steps": r.stale_steps, "catch_up_steps": self.catch_up_steps,
                "tap": None if self.tap is None else {
                    "messages": self.tap.messages, "batches": self.tap.batches},
                "x": r.state.x, "v": r.state.v, "exit_code": self.exit_code,
                "cpu_s": cpu_seconds(),
                **({"command_arrivals": self.arrivals} if self.arrivals_kept else {}),
                "scheduling": getattr(self, "scheduling", "")}

    def destroy_node(self):
        destroy_private(self)
        return super().destroy_node()


def rclpy_ok() -> bool:
    """Whether rclpy's context is still up (a SIGINT shuts it down under the loop)."""
    import rclpy
    return rclpy.ok()


@command(PROG)
def main(args: list[str] | None = None) -> int:
    return run_node(RobotNode, args, usage=(
        PROG, "The project's 1-DOF robot (plant and wall, or device and hand) behind "
              "/joint_states and an effort controller's commands (docs/hardware.md).",
        dict(ROBOT_PARAMS)))


if __name__ == "__main__":
    sys.exit(main())
