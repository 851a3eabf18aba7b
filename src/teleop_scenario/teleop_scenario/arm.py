"""Scenarios of n-joint arms (``robots.model: planar_arm``, e.g. config/planar2.yaml).

A scenario declares its robots in ``robots``: absent (or ``model: mass_damper``) is the
1-DOF mass-damper system of the paper, validated by teleop_scenario.config as before;
``planar_arm`` is this module's: both robots are n-link planar arms (teleop_plants.arm)
with the joints named in ``robots.joints``, the slave and its wall stepped by MuJoCo.

What differs from the 1-DOF schema (everything else — dt, duration, controller, case,
scale, channel, watchdog, cases — is the same and means the same):

* ``robots``: model, joint names, gravity (m/s², along -y of the arm's plane), the master's
  initial joint angles q0 (rad; the slave starts at kp q0);
* ``<side>.arm``: per link length, mass, com, inertia, damping (lists, one per joint);
* ``<side>.nominal``: the controller's model as scales of the true one, M̂(q) = m_scale M(q),
  n̂ = m_scale n (every inertial parameter scaled alike), D̂ = c_scale D; Table 2's cases
  scale the slave's (m_hat_scale on m_scale, c_hat_scale on c_scale);
* ``<side>.observer``: per-joint gains L_i and the observer's model scales (null: nominal);
* every controller parameter (``<side>.impedance``, ``<side>.sliding``, ``pd``, ...) is a
  list, one value per joint (diagonal target impedances and gains);
* ``operator``: the task-space hand K_h (N/m), B_h (N·s/m);
* ``wall``: the plane x = x_w (m), the tip sphere's radius (m), MuJoCo's solref, solimp;
* ``path``: the target's waypoints (times s, x m, y m) and one phase name per segment.

Lists travel to the nodes as ROS array parameters (flat keys, as every scenario value).
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Any
from collections.abc import Mapping

from teleop_control import registry
from teleop_plants.joint_layouts import arm_layout_set
from teleop_plants.layouts import LayoutSet
from teleop_plants.schema import (ConfigError, finite, nonnegative, one_of,
                                  optional_nonnegative, optional_positive, positive)

from .kinds import ARM, KINDS, kind, resolve_models

if TYPE_CHECKING:
    from teleop_plants.arm import ArmParams, WallSpec
    from teleop_plants.task_path import TaskOperator, TaskPath
# The arm's models (numpy, MuJoCo) are imported where an arm scenario needs them: every
# scenario is loaded through this module (config._arm_model), teleop-launch's before it
# starts the nodes, and a 1-DOF run never needs them.

# ---- checks of lists ------------------------------------------------------------------------
def _list(key: str, value: Any, n: int | None) -> list:
    if not isinstance(value, (list, tuple)):
        raise ConfigError(f"{key} = {value!r}: expected a list"
                          + (f" of {n} values (one per joint)" if n else ""))
    if n is not None and len(value) != n:
        raise ConfigError(f"{key} = {value!r}: expected {n} values (one per joint)")
    return list(value)


def per_joint(check, n: int):
    """A check of a list of n values (one per joint), each by ``check``."""
    def run(key: str, value: Any) -> list:
        return [check(f"{key}[{i}]", v) for i, v in enumerate(_list(key, value, n))]
    run.__name__ = f"per_joint_{getattr(check, '__name__', 'value')}"
    return run


def numbers(check, size: int | None = None):
    def run(key: str, value: Any) -> list:
        items = _list(key, value, None)
        if size is not None and len(items) != size:
            raise ConfigError(f"{key} = {value!r}: expected {size} values")
        return [check(f"{key}[{i}]", v) for i, v in enumerate(items)]
    return run


def _names(key: str, value: Any) -> list[str]:
    items = _list(key, value, None)
    for i, v in enumerate(items):
        if not isinstance(v, str) or not v.isidentifier() or "__" in v or v.startswith("_"):
            raise ConfigError(f"{key}[{i}] = {v!r}: expected a name (letters, digits, "
                              f"single underscores)")
    return items


def _joint_names(key: str, value: Any) -> list[str]:
    items = _names(key, value)
    if not items:
        raise ConfigError(f"{key} = {value!r}: expected at least one joint")
    if len(set(items)) != len(items):
        raise ConfigError(f"{key} = {value!r}: joint names must differ")
    return items


# ---- the schema -----------------------------------------------------------------------------
SHARED = ("dt", "duration", "controller", "case", "scale", "channel", "watchdog", "cases")


def arm_schema(n: int, base: Mapping[str, Any]) -> dict[str, Any]:
    """The schema of an n-joint arm scenario (module doc); ``base`` is the 1-DOF schema
    (teleop_scenario.schema.SCHEMA), whose shared sections are taken as they are."""
    def side() -> dict[str, Any]:
        return {
            "arm": {k: per_joint(c, n) for k, c in (
                ("length", positive), ("mass", positive), ("com", nonnegative),
                ("inertia", positive), ("damping", nonnegative))},
            "nominal": {"m_scale": positive, "c_scale": nonnegative},
            "observer": {"gain": per_joint(positive, n), "m_scale": optional_positive,
                         "c_scale": optional_nonnegative},
        }
    schema: dict[str, Any] = {key: base[key] for key in SHARED}
    schema.update({
        "robots": {"model": one_of(KINDS[ARM].model), "joints": _joint_names, "gravity": finite,
                   "q0": per_joint(finite, n)},
        "master": side(), "slave": side(),
        "operator": {"k_h": nonnegative, "b_h": nonnegative},
        "wall": {"x_w": finite, "radius": positive, "solref": numbers(positive, 2),
                 "solimp": numbers(finite, 5)},
        "path": {"times": numbers(nonnegative), "x": numbers(finite), "y": numbers(finite),
                 "phases": _names},
    })
    for path, section in arm_sections().items():
        node = schema
        *parents, last = path.split(".")
        for part in parents:
            node = node.setdefault(part, {})
        node[last] = {k: per_joint(c, n) if _numeric(c) else c for k, c in section.items()}
    return schema


def arm_sections() -> dict[str, Mapping[str, Any]]:
    """The parameter sections of the controllers with an n-joint form (the others' are not
    part of an arm scenario: those controllers are refused there)."""
    out: dict[str, Mapping[str, Any]] = {}
    for name in registry.names():
        spec = registry.get(name)
        if spec.make_master_arm is not None:
            out.update(spec.schema)
    return out


def _numeric(check) -> bool:
    """Whether a section's check takes a number (then an arm scenario gives one per joint);
    a choice or a flag (``one_of``, ``boolean``) stays one value."""
    try:
        check("probe", 1.0)
    except ConfigError:
        return False
    return True


def validate(data: Mapping[str, Any], base: Mapping[str, Any], validate_tree,
             delay_steps) -> dict[str, Any]:
    """Validated, resolved values of an arm scenario's nested mapping (ConfigError), with
    teleop_scenario.config's schema, tree validation and delay check."""
    robots = data.get("robots")
    if not isinstance(robots, Mapping) or "joints" not in robots:
        raise ConfigError("robots.joints: missing key")
    n = len(_joint_names("robots.joints", robots["joints"]))
    values = validate_tree(arm_schema(n, base), data, "")
    return _finish(resolve_models(values, ARM), delay_steps)


def _finish(values: dict[str, Any], delay_steps) -> dict[str, Any]:
    """Cross-key checks: whole-sample delays and duration, the path, the wall, a controller
    with an n-joint form and its arm checks (``ControllerSpec.check_arm``)."""
    from teleop_plants.task_path import TaskPath
    dt = values["dt"]
    for name in ("T1", "T2"):
        try:
            delay_steps(values["channel"][name], dt)
        except ValueError as err:
            raise ConfigError(f"channel.{name} = {values['channel'][name]!r}: {err}") from None
    steps = values["duration"] / dt
    if abs(steps - round(steps)) > 1e-6 * max(1.0, steps):
        raise ConfigError(f"duration = {values['duration']!r}: not a whole number of samples "
                          f"of dt = {dt!r}")
    path = values["path"]
    try:
        TaskPath(tuple(path["times"]), tuple(path["x"]), tuple(path["y"]),
                 tuple(path["phases"]))
    except ValueError as err:
        raise ConfigError(f"path: {err}") from None
    for side in ("master", "slave"):
        obs = values[side]["observer"]
        if obs["m_scale"] is None or obs["c_scale"] is None:
            raise ConfigError(f"{side}.observer: model unresolved")
    import numpy as np
    from teleop_plants.arm import tip_position
    q0 = np.asarray(values["robots"]["q0"]) * values["scale"]["kp"]
    tip = tip_position(_arm(values, "slave"), q0)
    wall = values["wall"]
    if tip[0] + wall["radius"] >= wall["x_w"]:
        raise ConfigError(f"robots.q0 = {values['robots']['q0']!r}: the slave starts inside "
                          f"the wall (tip x = {tip[0]:.4g} m, wall.x_w = {wall['x_w']!r} m)")
    spec = registry.get(values["controller"])
    if spec.make_master_arm is None or spec.make_slave_arm is None:
        raise ConfigError(f"controller = {values['controller']!r}: has no n-joint form "
                          f"(for arms: {', '.join(arm_controllers())})")
    if spec.check_arm is not None:
        spec.check_arm(values)
    return values


def arm_controllers() -> tuple[str, ...]:
    """The registered controllers that have an n-joint form."""
    return tuple(n for n in registry.names() if registry.get(n).make_master_arm is not None)


# ---- typed views ----------------------------------------------------------------------------
def _arm(values: Mapping[str, Any], side: str) -> ArmParams:
    from teleop_plants.arm import ArmParams
    a = values[side]["arm"]
    return ArmParams(*(tuple(float(x) for x in a[k])
                       for k in ("length", "mass", "com", "inertia", "damping")))


def joints(scenario) -> tuple[str, ...]:
    return tuple(scenario.values["robots"]["joints"])


def scenario_joints(scenario) -> tuple[str, ...]:
    """The joints of an arm scenario, () for the 1-DOF one (the per-joint columns' names)."""
    return joints(scenario) if kind(scenario) == ARM else ()


def arm_params(scenario, side: str) -> ArmParams:
    """The true arm of ``side`` ("master" or "slave")."""
    return _arm(scenario.values, side)


def gravity(scenario) -> float:
    return float(scenario.values["robots"]["gravity"])


def initial_angles(scenario, side: str) -> tuple[float, ...]:
    """q(0): the master's robots.q0, the slave's kp q0 (rad)."""
    q0 = [float(x) for x in scenario.values["robots"]["q0"]]
    if side == "master":
        return tuple(q0)
    kp = scenario.values["scale"]["kp"]
    return tuple(kp * x for x in q0)


def wall_spec(scenario) -> WallSpec:
    from teleop_plants.arm import WallSpec
    w = scenario.values["wall"]
    return WallSpec(x_w=float(w["x_w"]), radius=float(w["radius"]),
                    solref=tuple(float(x) for x in w["solref"]),
                    solimp=tuple(float(x) for x in w["solimp"]))


def task_path(scenario) -> TaskPath:
    from teleop_plants.task_path import TaskPath
    p = scenario.values["path"]
    return TaskPath(tuple(float(x) for x in p["times"]), tuple(float(x) for x in p["x"]),
                    tuple(float(x) for x in p["y"]), tuple(p["phases"]))


def task_operator(scenario) -> TaskOperator:
    from teleop_plants.task_path import TaskOperator
    o = scenario.values["operator"]
    return TaskOperator(k_h=float(o["k_h"]), b_h=float(o["b_h"]))


def layouts_for(scenario) -> LayoutSet:
    """The wire layouts of a scenario: its controller's, per joint for arms."""
    spec = registry.get(scenario.controller)
    if kind(scenario) != ARM:
        return spec.layouts
    return arm_layouts(scenario, spec)


def arm_layouts(scenario, spec) -> LayoutSet:
    """The per-joint wire layouts of an arm scenario with the controller ``spec``."""
    return arm_layout_set(joints(scenario), initial_angles(scenario, "master"),
                          initial_angles(scenario, "slave"), spec.master_sample_fields,
                          spec.slave_sample_fields, spec.master_telemetry_fields,
                          spec.slave_telemetry_fields)
