"""Which target a browser's operator drives, ROS-free: the 1-DOF hand's joint or an arm's
task-space point, and the Twist fields that drive each axis (teleop_master.operator_input
takes the Twists; the target is teleop_plants.operator_target's).
"""
from __future__ import annotations

from teleop_plants.operator_target import OperatorTarget, TargetLimits

from .station import MasterStation

AXES = ("linear.x",)                # the Twist's field per axis: the 1-DOF hand's joint
ARM_AXES = ("linear.x", "angular.z")    # an arm's target: x and y in its plane

# an arm's task-space target: rate and range (m/s, m); the range keeps the target within
# the planar arm's reach (0.55 m for config/planar2.yaml's links) and lets it go behind the
# wall (x_w = 0.42 m) as the scripted path does
ARM_LIMITS = dict(rate_limit=0.1, low=(0.1, 0.0), high=(0.46, 0.3))


def browser_target(station, dt: float):
    """(OperatorTarget, the Twist's field per axis) of ``station``'s hand: the 1-DOF
    joint from x_m's start (rad), or an arm's task-space target from its path's start (m)."""
    if isinstance(station, MasterStation):
        return OperatorTarget((station.state.x,), dt), AXES
    x0, y0, _, _ = station.path.target(0.0)
    return OperatorTarget((x0, y0), dt, TargetLimits(**ARM_LIMITS)), ARM_AXES
