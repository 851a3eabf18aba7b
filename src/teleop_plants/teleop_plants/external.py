"""An external robot behind a station, ROS-free: joint mapping and the safety gate.

The contract of a real robot (docs/hardware.md) is ros2_control's: its state arrives as a
``sensor_msgs/JointState`` (names, position, velocity, effort; the joints in any order,
possibly more joints than ours) and it takes an effort command as a
``std_msgs/Float64MultiArray`` of a ``JointGroupEffortController``, the values in the
controller's ``joints`` order. Everything between those messages and the station's law is
here; the node only subscribes and publishes.

* :class:`JointMap` picks our joints by name out of a state's name list (the index map is
  cached per name list) and lays a command out in the controller's joint order (a joint of
  the controller that is not ours gets 0).
* :class:`SafetyGate` stands between the law and the robot: no command before the first
  valid state; a state with a non-finite position or velocity is refused and the robot is
  held safe (zero command) until a valid one arrives; no valid state for ``state_timeout``
  gives a zero command (safe state) until states come back; a position outside
  [position_min, position_max] or a speed above velocity_limit stops the robot (zero command,
  latched until :meth:`SafetyGate.reset`); every other command is clamped per joint to
  ±effort_limit (each clamped value counted), a non-finite torque replaced by 0 (counted).
* :class:`ExternalPlant` is the station's plant for such a robot: ``sense()`` returns the
  newest measured state, ``actuate()`` passes the law's torque through the gate and keeps the
  command for the node to publish (:meth:`ExternalPlant.take_command`).
"""
from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

ROBOTS = ("internal", "external")

# why a command is zero (SafetyGate.reason): the counters of SafetyGate.counts
NO_STATE, INVALID, TIMEOUT, STOPPED = "no_state", "invalid_state", "state_timeout", "stopped"


@dataclass(frozen=True)
class ExternalRobot:
    """One side's external robot (the scenario's ``hardware.<side>``, docs/hardware.md).

    Attributes
    ----------
    joints : tuple of str
        Our joints, by name, in the station's order.
    controller_joints : tuple of str
        The effort controller's ``joints`` parameter, in its order (our joints among them).
    state_topic, command_topic : str
        The JointState topic and the controller's ``<controller>/commands`` topic.
    effort_limit, velocity_limit : tuple of float
        Per joint (ours): |tau| is clamped to effort_limit (N·m); |v| above velocity_limit
        (rad/s) stops the robot.
    position_min, position_max : tuple of float
        Per joint (ours): a position outside [min, max] (rad) stops the robot.
    state_timeout : float
        s without a valid state after which the command is zero.
    """

    joints: tuple[str, ...]
    controller_joints: tuple[str, ...]
    state_topic: str
    command_topic: str
    effort_limit: tuple[float, ...]
    velocity_limit: tuple[float, ...]
    position_min: tuple[float, ...]
    position_max: tuple[float, ...]
    state_timeout: float


class JointMap:
    """Our joints in a JointState's name list, and a command in the controller's order.

    Parameters
    ----------
    joints : sequence of str
        Our joints, in the station's order.
    controller_joints : sequence of str, optional
        The controller's joints, in its order (default: ours); must hold all of ours.
    """

    def __init__(self, joints: Sequence[str], controller_joints: Sequence[str] | None = None):
        self.joints = tuple(joints)
        self.controller_joints = tuple(controller_joints or joints)
        missing = [j for j in self.joints if j not in self.controller_joints]
        if missing:
            raise ValueError(f"joints {missing} are not among the controller's joints "
                             f"{list(self.controller_joints)}")
        ours = {j: i for i, j in enumerate(self.joints)}
        # command slot -> our joint index (None: not ours, commanded 0)
        self._slots = tuple(ours.get(j) for j in self.controller_joints)
        self._names: tuple[str, ...] | None = None
        self._index: tuple[int, ...] | None = None

    def indices(self, names: Sequence[str]) -> tuple[int, ...] | None:
        """The index of each of our joints in ``names`` (None if one is missing)."""
        names = tuple(names)
        if names != self._names:
            where = {n: i for i, n in enumerate(names)}
            found = [where.get(j) for j in self.joints]
            self._names = names
            self._index = None if None in found else tuple(found)
        return self._index

    def pick(self, names: Sequence[str], values: Sequence[float]) -> tuple[float, ...] | None:
        """Our joints' entries of ``values`` (a JointState field in ``names``' order); None
        if a joint is missing or ``values`` is too short (ROS allows an empty field)."""
        index = self.indices(names)
        if index is None or len(values) < len(names):
            return None
        return tuple(float(values[i]) for i in index)

    def order(self, command: Sequence[float]) -> list[float]:
        """Our joints' ``command`` laid out in the controller's joint order."""
        return [0.0 if i is None else float(command[i]) for i in self._slots]


def _finite(values: Sequence[float]) -> bool:
    return all(math.isfinite(v) for v in values)


class SafetyGate:
    """The per-joint safety rules between a law and a robot (module doc).

    Parameters
    ----------
    robot : ExternalRobot
        The limits and the state timeout.
    """

    def __init__(self, robot: ExternalRobot):
        n = len(robot.joints)
        for name in ("effort_limit", "velocity_limit", "position_min", "position_max"):
            if len(getattr(robot, name)) != n:
                raise ValueError(f"{name}: {n} values expected, one per joint")
        self.robot = robot
        self.position: tuple[float, ...] = (0.0,) * n
        self.velocity: tuple[float, ...] = (0.0,) * n
        self.received_at: float | None = None   # the last valid state's arrival (s)
        self.invalid = False            # the last state was refused
        self.stopped: str | None = None  # latched: why the robot was stopped
        self.states = 0                 # valid states taken
        self.refused_states = 0         # states with a NaN or inf position or velocity
        self.clamped = 0                # command values clamped to ±effort_limit
        self.refused_commands = 0       # non-finite torques replaced by 0
        self.counts = {NO_STATE: 0, INVALID: 0, TIMEOUT: 0, STOPPED: 0}   # zero commands

    def measure(self, position: Sequence[float], velocity: Sequence[float],
                now: float) -> bool:
        """Take a state (our joints) that arrived at ``now`` (s); False if it is refused."""
        if not (_finite(position) and _finite(velocity)):
            self.refused_states += 1
            self.invalid = True
            return False
        self.invalid = False
        self.position, self.velocity = tuple(position), tuple(velocity)
        self.received_at = now
        self.states += 1
        if self.stopped is None:
            self.stopped = self._limit_violated()
        return True

    def _limit_violated(self) -> str | None:
        r = self.robot
        for j, name in enumerate(r.joints):
            x, v = self.position[j], self.velocity[j]
            if not r.position_min[j] <= x <= r.position_max[j]:
                return (f"{name}: position {x:.6g} rad outside "
                        f"[{r.position_min[j]:g}, {r.position_max[j]:g}]")
            if abs(v) > r.velocity_limit[j]:
                return f"{name}: velocity {v:.6g} rad/s above {r.velocity_limit[j]:g}"
        return None

    def reason(self, now: float) -> str | None:
        """Why the command is zero at ``now`` (one of the counters' names), None if not."""
        if self.received_at is None:
            return NO_STATE
        if self.stopped is not None:
            return STOPPED
        if self.invalid:
            return INVALID
        if now - self.received_at > self.robot.state_timeout:
            return TIMEOUT
        return None

    def command(self, tau: Sequence[float], now: float) -> tuple[float, ...] | None:
        """The command to send for the law's ``tau`` (our joints) at ``now``: None before
        the first valid state, zeros in the safe state, else ``tau`` clamped."""
        why = self.reason(now)
        if why is not None:
            self.counts[why] += 1
            return None if why == NO_STATE else (0.0,) * len(tau)
        out = []
        for j, t in enumerate(tau):
            limit = self.robot.effort_limit[j]
            if not math.isfinite(t):
                self.refused_commands += 1
                t = 0.0
            elif abs(t) > limit:
                self.clamped += 1
                t = math.copysign(limit, t)
            out.append(float(t))
        return tuple(out)

    def reset(self) -> None:
        """Release a latched stop (an operator's decision, never automatic)."""
        self.stopped = None

    def summary(self) -> dict:
        """The gate's counters (a node's summary)."""
        return {"states": self.states, "refused_states": self.refused_states,
                "clamped": self.clamped, "refused_commands": self.refused_commands,
                "zero_commands": dict(self.counts), "stopped": self.stopped}


class ExternalPlant:
    """A station's plant that is a real robot: the newest measured state in, the gated
    command out (module doc).

    Parameters
    ----------
    robot : ExternalRobot
        The robot's joints, topics, limits and timeout.
    clock : callable
        The clock of arrivals and of the timeout (s; the real-time loop's monotonic clock).

    Notes
    -----
    :meth:`on_state` may run in another thread than the station's step: the state it takes
    is swapped in under a lock.
    """

    external = True

    def __init__(self, robot: ExternalRobot, clock: Callable[[], float] = time.monotonic):
        self.robot, self.clock = robot, clock
        self.map = JointMap(robot.joints, robot.controller_joints)
        self.gate = SafetyGate(robot)
        self.safe = False
        self.missing_joints = 0         # states without one of our joints
        self._pending: list[float] | None = None
        self._lock = threading.Lock()

    def on_state(self, names: Sequence[str], position: Sequence[float],
                 velocity: Sequence[float], now: float | None = None) -> bool:
        """Take a JointState's fields (any joint order, extra joints ignored); False if it
        lacks one of our joints or is refused by the gate."""
        now = self.clock() if now is None else now
        x, v = self.map.pick(names, position), self.map.pick(names, velocity)
        if x is None or v is None:
            self.missing_joints += 1
            return False
        with self._lock:
            return self.gate.measure(x, v, now)

    def sense_joints(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """The newest valid state (positions, velocities; zeros before the first) and, in
        :attr:`safe`, whether the gate holds the robot safe now."""
        with self._lock:
            self.safe = self.gate.reason(self.clock()) is not None
            return self.gate.position, self.gate.velocity

    def actuate_joints(self, tau: Sequence[float]) -> None:
        """The law's torques (our joints) through the gate; the command, in the
        controller's order, waits for :meth:`take_command`."""
        with self._lock:
            cmd = self.gate.command(tau, self.clock())
        self._pending = None if cmd is None else self.map.order(cmd)

    def sense(self) -> tuple[float, float]:
        """A 1-DOF station's view: the one joint's (x, v)."""
        x, v = self.sense_joints()
        return x[0], v[0]

    def actuate(self, t: float, tau: float) -> None:
        """A 1-DOF station's torque for the period from ``t`` (s)."""
        self.actuate_joints((tau,))

    def take_command(self) -> list[float] | None:
        """The command of the last step, in the controller's order (None: nothing to send,
        no valid state yet), once."""
        cmd, self._pending = self._pending, None
        return cmd
