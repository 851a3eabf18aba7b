"""The project's own 1-DOF robot as a hardware loop, ROS-free: what ``teleop-robot`` serves.

:class:`HeldCommandRobot` steps a plant at 1/dt the way a ros2_control hardware loop does:
each period it applies the last command it received, held (zero-order hold, RK4 with the
environment's force in every stage), and zero torque once the last command is older than
``command_timeout`` (or before the first). Its environment is the scenario's: the slave's
wall, or, for the master ("device + hand"), the simulated operator's spring-damper toward
the scenario's path, whose time starts at the first command (the hand takes the device when
the teleoperation starts).

:func:`periods_due` keeps the plant on the wall clock's pace, as a hardware loop's physics
is: a loop that wakes late takes every period that has passed since its last step (with the
command held over them), at most :data:`MAX_CATCH_UP` at once.
"""
from __future__ import annotations

import math

from .operator import OperatorParams, operator_force_at
from .path import PathParams, desired
from .plant import ExternalForce, PlantParams, PlantState, rk4_step
from .wall import WallParams, wall_force

MAX_CATCH_UP = 100      # periods a late loop takes at once, at most


def periods_due(now: float, t0: float, dt: float, k: int,
                limit: int = MAX_CATCH_UP) -> int:
    """How many periods a loop that has taken ``k`` steps since ``t0`` takes at ``now``.

    Parameters
    ----------
    now, t0 : float
        The loop's clock now and at step 0 (s).
    dt : float
        The period (s).
    k : int
        Steps taken so far.
    limit : int
        At most this many at once.

    Returns
    -------
    int
        ``floor((now - t0) / dt) - k`` (every period whose end has passed), at least 1 (the
        loop wakes at the end of a period) and at most ``limit``.
    """
    due = math.floor((now - t0) / dt) - k
    return max(1, min(limit, due))


def wall_environment(wall: WallParams) -> ExternalForce:
    """The slave's environment: -f_e of the wall (eq. 2's sign)."""
    return lambda t, x, v: -wall_force(wall, x, v)


def hand_environment(op: OperatorParams, path: PathParams) -> ExternalForce:
    """The master's environment: the operator's f_h toward x_d(t) (eq. 1's sign)."""
    def force(t: float, x: float, v: float) -> float:
        x_d, v_d = desired(path, t)
        return operator_force_at(op, x_d, v_d, t, x, v)
    return force


class HeldCommandRobot:
    """A simulated robot behind a command interface (module doc).

    Parameters
    ----------
    plant : PlantParams
        The true m and c.
    dt : float
        The period (s).
    environment : ExternalForce
        The force of the world on the plant, at time since the first command.
    command_timeout : float
        s after which the held command is dropped (zero torque).
    effort_limit : float
        |tau| is clamped to this (N·m), as a ros2_control hardware interface's limits do.
    """

    def __init__(self, plant: PlantParams, dt: float, environment: ExternalForce,
                 command_timeout: float, effort_limit: float = math.inf):
        self.plant, self.dt, self.environment = plant, dt, environment
        self.command_timeout, self.effort_limit = command_timeout, effort_limit
        self.state = PlantState()
        self.k = 0                      # steps taken
        self.tau = 0.0                  # the torque applied over the last period
        self._command: float | None = None
        self._received_at = -math.inf
        self._engaged_at: float | None = None   # robot time of the first command
        self.commands = 0
        self.refused = 0                # non-finite commands
        self.stale_steps = 0            # steps at zero torque for want of a fresh command

    @property
    def t(self) -> float:
        """The robot's time (s): k dt."""
        return self.k * self.dt

    def command(self, tau: float, now: float) -> None:
        """A command received at ``now`` (s, the loop's clock); a non-finite one is
        refused."""
        if not math.isfinite(tau):
            self.refused += 1
            return
        self._command, self._received_at = tau, now
        self.commands += 1
        if self._engaged_at is None:
            self._engaged_at = self.t

    def step(self, now: float) -> PlantState:
        """One period from t with the held command (zero if stale at ``now``); the state
        at t + dt."""
        fresh = self._command is not None and now - self._received_at <= self.command_timeout
        if not fresh:
            self.stale_steps += 1
        tau = self._command if fresh else 0.0
        self.tau = max(-self.effort_limit, min(self.effort_limit, tau))
        offset = self._engaged_at if self._engaged_at is not None else self.t
        self.state = rk4_step(self.plant, self.state, self.t - offset, self.dt, self.tau,
                              self.environment)
        self.k += 1
        return self.state
