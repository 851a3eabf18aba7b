"""The per-sample view of an n-joint arm run (``robots.model: planar_arm``): its topics and
their values (ROS-free, numpy). :mod:`view` builds the messages; this module says what they
carry for arms.

Per side, with the joints named as the scenario names them (``robots.joints``):

* ``sensor_msgs/JointState`` with every joint by name, base to tip: the side's state and
  applied torque (``joint_states``: position q, velocity q', effort tau), the other side's
  as it holds it (``master_delayed`` / ``slave_delayed``: position, velocity; effort NaN),
  and each joint torque signal as the effort array (position and velocity NaN:
  ``operator_torque``, ``environment_torque``, their estimates, the delayed and echoed
  ones);
* ``geometry_msgs/PointStamped``: the tips (``tip``, m, in the arm's plane: x, y; z = 0) and
  the operator's target (``target``);
* ``geometry_msgs/WrenchStamped``: the tip forces (force.x, force.y, N) f = J(q)^-T tau of the
  joint torques (``teleop_plants.arm.task_forces``): the hand's force on the master
  (``operator_force``, estimate ``operator_force_estimate``), the contact force at the
  slave's tip (``environment_force``, ``environment_force_estimate``; the sign of the
  metrics' normal force: force.x > 0 pushes into the wall). They need the link lengths
  (:class:`ArmView`); without them (a bag viewed without its scenario) they are left out.

Frames: ``master_base`` / ``slave_base``, the arm's base with x, y its plane (y up).
"""
from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from teleop_plants.arm import ArmParams, task_forces
from teleop_plants.joint_layouts import joint_field

from teleop_bag import cdr
from teleop_bringup.view.base import CLOCK_TOPIC, VIEW_PREFIX, ViewTopic

__all__ = ["ArmView", "arm_view_topics", "arm_values", "ARM_TOPIC_NAMES"]

Column = Callable[[str | None], np.ndarray]


@dataclass(frozen=True)
class ArmView:
    """What the view of an arm run needs beyond the telemetry: the joints and, for the tip
    forces, each side's link lengths (m; () leaves that side's tip forces out).

    Parameters
    ----------
    joints : tuple of str
        The joint names, base to tip.
    master_links, slave_links : tuple of float
        m, the link lengths of each arm.
    """

    joints: tuple[str, ...]
    master_links: tuple[float, ...] = ()
    slave_links: tuple[float, ...] = ()

    def links(self, side: str) -> tuple[float, ...]:
        return self.master_links if side == "master" else self.slave_links

    def to_json(self) -> str:
        return json.dumps({"joints": list(self.joints), "master_links": list(self.master_links),
                           "slave_links": list(self.slave_links)})

    @staticmethod
    def from_json(text: str) -> ArmView | None:
        """The view of ``to_json``'s text ('' -> None); ValueError (one line) if malformed."""
        if not str(text).strip():
            return None
        try:
            d = json.loads(text)
            joints = tuple(str(j) for j in d["joints"])
            links = {s: tuple(float(x) for x in d.get(f"{s}_links", ()))
                     for s in ("master", "slave")}
        except (ValueError, KeyError, TypeError) as err:
            raise ValueError(f"not an arm view description ({type(err).__name__}: {err}): "
                             f"{text!r}") from None
        if not joints or any(v and len(v) != len(joints) for v in links.values()):
            raise ValueError(f"arm view {text!r}: needs the joints and one link length per "
                             f"joint")
        return ArmView(joints, links["master"], links["slave"])

    @staticmethod
    def of_scenario(scenario) -> ArmView | None:
        """The view of an arm scenario (None for the 1-DOF one)."""
        from teleop_scenario import arm as arm_scenario
        from teleop_scenario.kinds import ARM, kind
        if kind(scenario) != ARM:
            return None
        return ArmView(arm_scenario.joints(scenario),
                       tuple(arm_scenario.arm_params(scenario, "master").length),
                       tuple(arm_scenario.arm_params(scenario, "slave").length))


# name, type, fields, what; JointState fields: (position, velocity, effort) quantities (None:
# NaN); PointStamped: (x, y) columns; WrenchStamped: (torque, angles) quantities
_J, _P, _W = cdr.JOINT_STATE, cdr.POINT_STAMPED, cdr.WRENCH_STAMPED
_TABLE = {
    "master": (
        ("joint_states", _J, ("x_m", "v_m", "tau_m"),
         "master q (rad), q' (rad/s), applied torque tau_m (N·m), per joint"),
        ("slave_delayed", _J, ("x_s_T", "v_s_T", None),
         "the slave's q, q' as the master holds them (delayed by T2)"),
        ("operator_torque", _J, (None, None, "f_h"), "true operator torque J_m^T f_h (N·m)"),
        ("operator_torque_estimate", _J, (None, None, "f_h_hat"),
         "master observer's estimate of the operator torque (N·m)"),
        ("environment_torque_estimate_delayed", _J, (None, None, "f_e_hat_T"),
         "the slave's estimated contact torque as the master holds it (delayed by T2)"),
        ("tip", _P, ("p_m_x", "p_m_y"), "the master's tip in its plane (m)"),
        ("target", _P, ("p_d_x", "p_d_y"), "the operator's target point (m)"),
        ("operator_force", _W, ("f_h", "x_m"), "the hand's force on the master's tip (N)"),
        ("operator_force_estimate", _W, ("f_h_hat", "x_m"),
         "the hand's force from the observer's torque estimate (N)"),
    ),
    "slave": (
        ("joint_states", _J, ("x_s", "v_s", "tau_s"),
         "slave q (rad), q' (rad/s), applied torque tau_s (N·m), per joint"),
        ("master_delayed", _J, ("x_m_T", "v_m_T", None),
         "the master's q, q' as the slave holds them (delayed by T1)"),
        ("environment_torque", _J, (None, None, "f_e"),
         "true contact torque (MuJoCo's -qfrc_constraint, N·m)"),
        ("environment_torque_estimate", _J, (None, None, "f_e_hat"),
         "slave observer's estimate of the contact torque (N·m)"),
        ("operator_torque_estimate_delayed", _J, (None, None, "f_h_hat_T"),
         "the master's estimated operator torque as the slave holds it (delayed by T1)"),
        ("environment_torque_estimate_echo", _J, (None, None, "f_e_hat_TT"),
         "the estimated contact torque echoed back by the master (delayed by T1 + T2)"),
        ("tip", _P, ("p_s_x", "p_s_y"), "the slave's tip in its plane (m)"),
        ("environment_force", _W, ("f_e", "x_s"),
         "the contact force at the slave's tip, J_s^-T tau_e (N; force.x > 0 into the wall)"),
        ("environment_force_estimate", _W, ("f_e_hat", "x_s"),
         "the contact force from the observer's torque estimate (N)"),
    ),
}


@lru_cache(maxsize=None)
def arm_view_topics(arm: ArmView) -> tuple:
    """The view topics of an arm run (:class:`~teleop_bringup.view.base.ViewTopic`), the clock
    last; the tip forces of a side only with its link lengths."""
    out = []
    for side, rows in _TABLE.items():
        links = arm.links(side)
        for name, type_name, fields, what in rows:
            if type_name == _W and not links:
                continue
            out.append(ViewTopic(f"{VIEW_PREFIX}/{side}/{name}", side, type_name,
                                 f"{side}_base", fields, what, joints=arm.joints,
                                 links=links if type_name == _W else ()))
    out.append(ViewTopic(CLOCK_TOPIC, "master", cdr.CLOCK, "", (),
                         "the sample's time (the view's stamps), once per master step"))
    return tuple(out)


ARM_TOPIC_NAMES = frozenset(vt.topic for vt in arm_view_topics(ArmView(("j",), (1.0,), (1.0,))))


def needed_columns(vt) -> set[str]:
    """The telemetry columns an arm view topic reads."""
    if vt.type_name == _P:
        return set(vt.fields)
    return {joint_field(f, j) for f in vt.fields if f is not None for j in vt.joints}


def arm_values(vt, col: Column) -> dict[str, np.ndarray]:
    """The template slots of arm view topic ``vt`` from the telemetry columns (``col``)."""
    if vt.type_name == _P:
        return {"x": col(vt.fields[0]), "y": col(vt.fields[1])}
    if vt.type_name == _J:        # a signal the topic does not carry: NaN (col(None))
        return {f"{kind}_{i}": col(None if name is None else joint_field(name, j))
                for kind, name in zip(("position", "velocity", "effort"), vt.fields)
                for i, j in enumerate(vt.joints)}
    torque, angle = vt.fields
    tau = np.stack([col(joint_field(torque, j)) for j in vt.joints], axis=1)
    q = np.stack([col(joint_field(angle, j)) for j in vt.joints], axis=1)
    force = np.full((len(q), 2), np.nan)
    ok = np.isfinite(q).all(axis=1) & np.isfinite(tau).all(axis=1)   # a diverged row: NaN
    if ok.any():
        n = len(vt.joints)
        arm = ArmParams(tuple(vt.links), (0.0,) * n, (0.0,) * n, (0.0,) * n, (0.0,) * n)
        force[ok] = task_forces(arm, q[ok], tau[ok])
    return {"force_x": force[:, 0], "force_y": force[:, 1]}
