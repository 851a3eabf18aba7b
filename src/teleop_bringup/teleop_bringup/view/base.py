"""The view topics' description (:class:`ViewTopic`) and their message templates, shared by
:mod:`view` (the 1-DOF topics, the builder) and :mod:`arm_view` (an arm run's topics)."""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

from teleop_bag import cdr

__all__ = ["CLOCK_TOPIC", "VIEW_PREFIX", "ViewTopic"]

VIEW_PREFIX = "/teleop/view"
CLOCK_TOPIC = "/clock"


@dataclass(frozen=True)
class ViewTopic:
    """One view topic: its ROS type and the telemetry columns it carries.

    ``fields``: JointState (position, velocity, effort) column names (None: NaN, no such
    signal); WrenchStamped (torque_z,) the torque about the joint axis (frame ``frame``,
    whose z axis is the joint axis; the force and the other torques are 0); Clock ().
    An arm's topic (``joints`` not empty) reads its fields as :mod:`arm_view` says: per
    joint quantities named with the joints, the tips, the tip forces (with ``links``, m).
    """

    topic: str
    side: str
    type_name: str
    frame: str
    fields: tuple[str | None, ...]
    what: str
    joints: tuple[str, ...] = ()
    links: tuple[float, ...] = ()

    @property
    def template(self) -> cdr.CdrTemplate:
        return _template(self.type_name, self.frame, self.joints)


@lru_cache(maxsize=None)
def _template(type_name: str, frame: str, joints: tuple[str, ...] = ()) -> cdr.CdrTemplate:
    if type_name == cdr.JOINT_STATE and joints:
        return cdr.joint_states_template(joints, frame)
    if type_name == cdr.JOINT_STATE:
        return cdr.joint_state_template(frame)
    if type_name == cdr.WRENCH_STAMPED:
        return cdr.wrench_template(frame)
    if type_name == cdr.POINT_STAMPED:
        return cdr.point_template(frame)
    return cdr.clock_template()
