"""The scenario's optional ``hardware`` section: which robot each side drives.

``hardware.<side>.robot`` is ``internal`` (the simulated plant, the default and the only robot
of a lock-step run) or ``external`` (a ros2_control robot, real time only; docs/hardware.md).
An external side names its joints, topics, per-joint limits and state timeout; every key
but ``robot`` has a default (:data:`DEFAULTS`), and each per-joint limit may be one number
for every joint. A section whose sides are both internal is dropped when it is validated, so
a scenario without external robots has exactly the values (and the node parameters) it had
before the section existed.
"""
from __future__ import annotations

from typing import Any
from collections.abc import Mapping

from teleop_plants.external import ROBOTS, ExternalRobot
from teleop_plants.schema import ConfigError, finite, one_of, positive

SECTION = "hardware"
SIDES = ("master", "slave")
LIMITS = ("effort_limit", "velocity_limit", "position_min", "position_max")

# every key of a side, with its default; limits are per joint (a number: every joint)
DEFAULTS: dict[str, Any] = {
    "robot": "internal",
    "joints": ["joint1"],
    "controller_joints": [],            # empty: our joints, in our order
    "state_topic": "/joint_states",
    "command_topic": "/effort_controller/commands",
    "effort_limit": 5.0,                # N·m
    "velocity_limit": 20.0,             # rad/s
    "position_min": -3.0,               # rad
    "position_max": 3.0,                # rad
    "state_timeout": 0.05,              # s
}


def _names(key: str, value: Any, empty: bool = False) -> list[str]:
    if not isinstance(value, list) or not all(isinstance(v, str) and v for v in value):
        raise ConfigError(f"{key} = {value!r}: expected a list of joint names")
    if not value and not empty:
        raise ConfigError(f"{key} = {value!r}: expected at least one joint")
    if len(set(value)) != len(value):
        raise ConfigError(f"{key} = {value!r}: a joint is named twice")
    return list(value)


def _topic(key: str, value: Any) -> str:
    if not isinstance(value, str) or not value.startswith("/") or " " in value:
        raise ConfigError(f"{key} = {value!r}: expected an absolute topic name")
    return value


def _per_joint(key: str, value: Any, n: int) -> list[float]:
    if isinstance(value, list):
        if len(value) != n:
            raise ConfigError(f"{key} = {value!r}: expected {n} values, one per joint")
        return [finite(f"{key}[{i}]", v) for i, v in enumerate(value)]
    return [finite(key, value)] * n


def _side(key: str, given: Any) -> dict[str, Any]:
    if not isinstance(given, Mapping):
        raise ConfigError(f"{key} = {given!r}: expected a mapping of keys")
    for k in given:
        if k not in DEFAULTS:
            raise ConfigError(f"{key}.{k}: unknown key (known: {', '.join(DEFAULTS)})")
    side = {**DEFAULTS, **given}
    out: dict[str, Any] = {"robot": one_of(*ROBOTS)(f"{key}.robot", side["robot"])}
    joints = out["joints"] = _names(f"{key}.joints", side["joints"])
    ctrl = _names(f"{key}.controller_joints", side["controller_joints"], empty=True) or joints
    missing = [j for j in joints if j not in ctrl]
    if missing:
        raise ConfigError(f"{key}.controller_joints = {ctrl!r}: lacks {missing[0]!r}")
    out["controller_joints"] = ctrl
    out["state_topic"] = _topic(f"{key}.state_topic", side["state_topic"])
    out["command_topic"] = _topic(f"{key}.command_topic", side["command_topic"])
    for name in LIMITS:
        out[name] = _per_joint(f"{key}.{name}", side[name], len(joints))
    for j, (lo, hi) in enumerate(zip(out["position_min"], out["position_max"])):
        if lo >= hi:
            raise ConfigError(f"{key}.position_min = {lo!r}: must be below position_max "
                              f"= {hi!r} (joint {joints[j]!r})")
    for name in ("effort_limit", "velocity_limit"):
        for v in out[name]:
            positive(f"{key}.{name}", v)
    out["state_timeout"] = positive(f"{key}.state_timeout", side["state_timeout"])
    return out


def validate(data: dict[str, Any], one_dof: bool) -> dict[str, Any] | None:
    """Pop the ``hardware`` section from a scenario's nested values and validate it; returns
    it (every key of both sides) if a side is external, else None (the section dropped).
    ConfigError on a bad key or value, or an external robot on a scenario of arms."""
    given = data.pop(SECTION, None)
    if given is None:
        return None
    if not isinstance(given, Mapping):
        raise ConfigError(f"{SECTION} = {given!r}: expected a mapping of keys")
    for k in given:
        if k not in SIDES:
            raise ConfigError(f"{SECTION}.{k}: unknown key (known: {', '.join(SIDES)})")
    out = {side: _side(f"{SECTION}.{side}", given.get(side, {})) for side in SIDES}
    if all(out[s]["robot"] == "internal" for s in SIDES):
        return None
    if not one_dof:
        raise ConfigError(f"{SECTION}: external robots drive the 1-DOF stations only "
                          f"(robots.model mass_damper)")
    for side in SIDES:
        if out[side]["robot"] == "external" and len(out[side]["joints"]) != 1:
            raise ConfigError(f"{SECTION}.{side}.joints = {out[side]['joints']!r}: a 1-DOF "
                              f"station drives one joint")
    return out


def external_robot(values: Mapping[str, Any], side: str) -> ExternalRobot | None:
    """The external robot of ``side`` in a resolved scenario's values (None: internal)."""
    hw = values.get(SECTION)
    if hw is None or hw[side]["robot"] != "external":
        return None
    s = hw[side]
    return ExternalRobot(tuple(s["joints"]), tuple(s["controller_joints"]), s["state_topic"],
                         s["command_topic"], *(tuple(s[n]) for n in LIMITS),
                         s["state_timeout"])


def side_defaults() -> ExternalRobot:
    """The robot of a side left at :data:`DEFAULTS` (what teleop-robot serves for a side
    the scenario keeps internal)."""
    return external_robot({SECTION: {"master": _side("", {"robot": "external"})}}, "master")


def external_sides(scenario) -> tuple[str, ...]:
    """The sides of a scenario whose robot is external."""
    return tuple(s for s in SIDES if external_robot(scenario.values, s) is not None)


def check_mode(scenario, mode: str) -> None:
    """ConfigError if ``mode`` cannot drive the scenario's robots (external: real time)."""
    sides = external_sides(scenario)
    if sides and mode != "realtime":
        raise ConfigError(f"{SECTION}.{sides[0]}.robot = 'external': an external robot runs "
                          f"in real time only (--mode realtime), not in {mode}")


def flat_defaults() -> dict[str, Any]:
    """The section's dotted keys with their defaults (the nodes declare them as
    parameters); the per-joint limits as one-element lists, as the validated values are."""
    flat = {}
    for side in SIDES:
        for k, v in DEFAULTS.items():
            if k == "controller_joints":
                v = list(DEFAULTS["joints"])
            flat[f"{SECTION}.{side}.{k}"] = [v] if k in LIMITS else v
    return flat
