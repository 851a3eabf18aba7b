"""The scenario: config/paper.yaml loaded into typed, validated objects.

The file is the single source of truth; :mod:`.schema` says which keys exist and what
each must satisfy, never values. A controller's parameter section that the file
leaves out takes the controller's defaults (``ControllerSpec.defaults``), so adding a
controller edits no scenario file. ``load_scenario`` reads a file, applies
``--set section.key=value`` overrides, then the named selections ``case`` (Table 2: a scale
on the slave's nominal model) and ``controller``; the result is a :class:`Scenario` whose
``to_flat()`` / ``from_flat()`` carry it, resolved, as ROS parameters to the nodes.

Every error is a :class:`ConfigError` whose message names the key and the bad value.
"""
from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from collections.abc import Mapping

import yaml

from teleop_plants.observer import MASTER_SIGN, SLAVE_SIGN, ObserverParams
from teleop_plants.operator import Excitation, OperatorParams, active_force, multisine
from teleop_plants.path import PathParams
from teleop_plants.plant import PlantParams
from teleop_plants.schema import ConfigError
from teleop_plants.sensing import SensingParams, check_sensing
from teleop_plants.wall import WallParams

from teleop_control import registry

from . import hardware
from .kinds import ARM, KINDS, ONE_DOF, model_kind, resolve_models
from .schema import CASE_SCHEMA, OPTIONAL_SECTIONS, SCHEMA, controller_names, scenario_schema


# The most steps (duration / dt) a scenario may have unless the caller raises the limit
# (--max-steps): 10^7 is 2.8 h at 1 kHz. Memory no longer grows with the run (teleop-sim and
# the nodes stream), but a mistyped duration or dt (1e9 s, dt = 1e-9) would otherwise run for
# days and write a bag the size of the disk.
MAX_STEPS = 10_000_000


def delay_steps(delay: float, dt: float) -> int:
    """T / dt as a whole number of samples; ValueError if it is not whole or is below one."""
    d = delay / dt
    n = round(d)
    if d < 1.0 - 1e-9:
        raise ValueError(f"shorter than one sample (dt = {dt!r} s): a sampled channel "
                         f"delivers one sample late at best")
    if abs(d - n) > 1e-9 * max(1.0, abs(d)):
        raise ValueError(f"not a whole number of samples (dt = {dt!r} s, T/dt = {d:.6g})")
    return int(n)




def _validate(schema: Mapping[str, Any], data: Any, prefix: str) -> dict[str, Any]:
    where = prefix or "the scenario"
    if not isinstance(data, Mapping):
        raise ConfigError(f"{where} = {data!r}: expected a mapping of keys")
    out: dict[str, Any] = {}
    for key in data:
        if key not in schema:
            raise ConfigError(f"{prefix + '.' if prefix else ''}{key}: unknown key "
                              f"(known: {', '.join(schema)})")
    for key, rule in schema.items():
        full = f"{prefix}.{key}" if prefix else key
        if key not in data:
            raise ConfigError(f"{full}: missing key")
        value = data[key]
        if rule == "cases":
            if not isinstance(value, Mapping) or not value:
                raise ConfigError(f"{full} = {value!r}: expected a non-empty mapping of cases")
            out[key] = {str(name): _validate(CASE_SCHEMA, spec, f"{full}.{name}")
                        for name, spec in value.items()}
        elif isinstance(rule, Mapping):
            out[key] = _validate(rule, value, full)
        else:
            out[key] = rule(full, value)
    return out


# ---- YAML ---------------------------------------------------------------------------------
class _Loader(getattr(yaml, "CSafeLoader", yaml.SafeLoader)):
    """PyYAML's safe loader with YAML 1.2's floats: 1e-7 and 1E3 are numbers (YAML 1.1, which
    PyYAML implements, wants a dot in the mantissa and reads them as strings). libyaml's
    parser when PyYAML has it (the same objects, about 10x faster: every node process reads
    the scenario at start-up); the resolvers, and so the floats, stay PyYAML's."""


_Loader.yaml_implicit_resolvers = {k: list(v) for k, v in
                                   yaml.SafeLoader.yaml_implicit_resolvers.items()}
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"))


def yaml_load(text: str) -> Any:
    """YAML as the scenario reads it (files and ``--set`` values alike)."""
    return yaml.load(text, Loader=_Loader)


# ---- overrides ---------------------------------------------------------------------------
def parse_set(item: str) -> tuple[str, Any]:
    """``section.key=value`` with the value parsed as YAML (so 0.1, 1e-7, true, smc, null
    work)."""
    if "=" not in item:
        raise ConfigError(f"--set {item!r}: expected section.key=value")
    key, text = item.split("=", 1)
    key = key.strip()
    if not key:
        raise ConfigError(f"--set {item!r}: expected section.key=value")
    try:
        value = yaml_load(text)
    except yaml.YAMLError:
        raise ConfigError(f"--set {key} = {text!r}: not a valid value") from None
    if isinstance(value, str) and value.strip().lower() in ("nan", ".nan", "inf", "-inf"):
        value = float(value.strip().lstrip("."))
    return key, value


def apply_override(data: dict[str, Any], key: str, value: Any) -> None:
    node: Any = data
    parts = key.split(".")
    for i, part in enumerate(parts[:-1]):
        if not isinstance(node, dict) or part not in node:
            raise ConfigError(f"--set {key}: unknown key {'.'.join(parts[:i + 1])!r}")
        node = node[part]
    if not isinstance(node, dict) or parts[-1] not in node:
        raise ConfigError(f"--set {key}: unknown key")
    if isinstance(node[parts[-1]], dict):
        raise ConfigError(f"--set {key}: is a section, set one of its keys")
    node[parts[-1]] = value


# ---- the typed scenario ------------------------------------------------------------------
@dataclass(frozen=True)
class Scenario:
    """A resolved, validated scenario: the selections applied, every model filled in."""

    values: dict[str, Any] = field(repr=False)   # validated nested values, resolved

    @property
    def dt(self) -> float:
        return self.values["dt"]

    @property
    def duration(self) -> float:
        return self.values["duration"]

    @property
    def steps(self) -> int:
        return int(round(self.duration / self.dt))

    @property
    def controller(self) -> str:
        return self.values["controller"]

    @property
    def case(self) -> str:
        return self.values["case"]

    @property
    def d1(self) -> int:
        """Master-to-slave delay in samples."""
        return delay_steps(self.values["channel"]["T1"], self.dt)

    @property
    def d2(self) -> int:
        """Slave-to-master delay in samples."""
        return delay_steps(self.values["channel"]["T2"], self.dt)

    def plant(self, side: str) -> PlantParams:
        return PlantParams(**self.values[side]["plant"])

    def observer(self, side: str) -> ObserverParams:
        obs = self.values[side]["observer"]
        return ObserverParams(gain=obs["gain"], m_hat=obs["m_hat"], c_hat=obs["c_hat"],
                              sign=MASTER_SIGN if side == "master" else SLAVE_SIGN)

    def section(self, side: str, name: str) -> dict[str, float]:
        """One sub-section of a side, e.g. section("slave", "impedance")."""
        return dict(self.values[side][name])

    @property
    def watchdog_timeout(self) -> float:
        """Seconds without a new remote sample after which a side enters its safe state."""
        return self.values["watchdog"]["timeout"]

    @property
    def watchdog_in_lockstep(self) -> bool:
        """Whether lock-step runs apply the watchdog too, on simulated time (k dt)."""
        return self.values["watchdog"]["in_lockstep"]

    @property
    def kp(self) -> float:
        return self.values["scale"]["kp"]

    @property
    def kf(self) -> float:
        return self.values["scale"]["kf"]

    @property
    def operator(self) -> OperatorParams:
        o = self.values["operator"]
        return OperatorParams(o["k_h"], o["b_h"], excitation=self.excitation,
                              active=active_force(**o["active"]))

    def sensing(self, side: str) -> SensingParams:
        """What ``side``'s station measures of its robot (teleop_plants.sensing)."""
        return SensingParams(**self.values[side]["sensing"])

    @property
    def excitation(self) -> Excitation | None:
        """The transparency experiment's multisine, None unless ``excitation.enabled``."""
        e = self.values["excitation"]
        if not e["enabled"]:
            return None
        return multisine(e["quantity"], e["rms"], e["omega_min"], e["omega_max"], e["lines"],
                         e["t_start"], e["periods"], self.dt)

    @property
    def path(self) -> PathParams:
        return PathParams(**self.values["path"])

    @property
    def wall(self) -> WallParams:
        return WallParams(**self.values["wall"])

    # flat dotted keys <-> values: how the launcher hands a scenario to the nodes
    def to_flat(self) -> dict[str, Any]:
        flat: dict[str, Any] = {}

        def walk(d: Mapping[str, Any], prefix: str) -> None:
            for k, v in d.items():
                if k == "cases" and not prefix:
                    continue
                key = f"{prefix}{k}"
                if isinstance(v, Mapping):
                    walk(v, key + ".")
                else:
                    flat[key] = v
        walk(self.values, "")
        return flat

    @classmethod
    def from_flat(cls, flat: Mapping[str, Any]) -> Scenario:
        """Rebuild a resolved scenario from ``to_flat()`` output (validated again)."""
        nested: dict[str, Any] = {}
        for key, value in flat.items():
            node = nested
            parts = key.split(".")
            for part in parts[:-1]:
                node = node.setdefault(part, {})
            node[parts[-1]] = value
        case = nested.get("case", "nominal")
        nested["cases"] = {case: {"m_hat_scale": 1.0, "c_hat_scale": 1.0}}  # already applied
        with_optional_sections(nested)
        hw = hardware.validate(nested, model_kind(nested) == ONE_DOF)
        if _arm_model(nested):
            from . import arm
            return cls(arm.validate(nested, scenario_schema(), _validate, delay_steps))
        return cls(_with_hardware(_finish(_validate(scenario_schema(), nested, "")), hw))


_CHECK_TEXT = {"positive": "> 0", "nonnegative": ">= 0", "finite": "a finite number",
               "optional_positive": "> 0 or null", "optional_nonnegative": ">= 0 or null",
               "probability": "a probability in [0, 1]", "boolean": "true or false"}


def describe_key(key: str) -> str:
    """One line on a scenario key: where it comes from and what it must satisfy."""
    def walk(schema: Any) -> Any:
        rule = schema
        for part in key.split("."):
            rule = rule.get(part) if isinstance(rule, Mapping) else None
        return rule
    rule, source = walk(SCHEMA), "config/paper.yaml"
    if rule is None:                       # a key of the n-joint arms' schema
        from . import arm
        rule, source = walk(arm.arm_schema(2, SCHEMA)), f"config/{KINDS[ARM].default_file}"
    name = getattr(rule, "__name__", "")
    what = _CHECK_TEXT.get(name, "")
    if name.startswith("per_joint_"):
        what = "one value per joint" + (f", each {_CHECK_TEXT[name[10:]]}"
                                        if name[10:] in _CHECK_TEXT else "")
    if key == "controller":
        what = "one of " + ", ".join(controller_names())
    if key.startswith(hardware.SECTION + "."):
        return (f"scenario value {key} (the optional section {hardware.SECTION}: internal or "
                f"external robots, docs/hardware.md; default "
                f"{hardware.DEFAULTS.get(key.rsplit('.', 1)[-1])!r}); fixed at start")
    if key == "robots.model":
        return ("scenario value robots.model: mass_damper (the 1-DOF plants of "
                "config/paper.yaml, also when absent) or planar_arm (n-joint arms, "
                "config/planar2.yaml); fixed at start")
    return (f"scenario value {key} ({source}; units there)"
            + (f": {what}" if what else "") + "; fixed at start")


def one_dof_keys() -> list[str]:
    """The dotted keys of a resolved 1-DOF scenario, from the schema alone (no file read)."""
    return list(Scenario(_example_values()).to_flat())


def flat_keys() -> list[str]:
    """Every dotted key a resolved scenario carries (the nodes' parameter names): the
    1-DOF scenario's, ``robots.model``, and those of the n-joint arms' default scenario
    (read and validated from its file: numpy and the arm modules load with it)."""
    keys = one_dof_keys()
    try:
        arm_keys = list(load_scenario(default_config_path(KINDS[ARM].default_file))
                        .to_flat())
    except ConfigError:                  # no arm scenario file installed
        arm_keys = []
    return keys + [k for k in ["robots.model"] + arm_keys if k not in keys]


def _example_values() -> dict[str, Any]:
    def fill(schema):
        return {k: (fill(v) if isinstance(v, Mapping) else 0.0)
                for k, v in schema.items() if k != "cases"}
    return fill(SCHEMA)


def _finish(values: dict[str, Any]) -> dict[str, Any]:
    """Cross-key checks: the case exists, delays are whole samples of at least one."""
    if values["case"] not in values["cases"]:
        raise ConfigError(f"case = {values['case']!r}: must be one of "
                          f"{', '.join(values['cases'])}")
    dt = values["dt"]
    for name in ("T1", "T2"):
        try:
            delay_steps(values["channel"][name], dt)
        except ValueError as err:
            raise ConfigError(f"channel.{name} = {values['channel'][name]!r}: "
                              f"{err}") from None
    steps = values["duration"] / dt
    if abs(steps - round(steps)) > 1e-6 * max(1.0, steps):
        raise ConfigError(f"duration = {values['duration']!r}: not a whole number of samples "
                          f"of dt = {dt!r}")
    for side in ("master", "slave"):
        obs = values[side]["observer"]
        if obs["m_hat"] is None or obs["c_hat"] is None:
            raise ConfigError(f"{side}.observer: model unresolved")
    _check_excitation(values["excitation"], dt)
    for side in ("master", "slave"):
        check_sensing(values[side]["sensing"], f"{side}.sensing")
    nyquist = 0.5 / dt
    if values["operator"]["active"]["frequency"] >= nyquist:
        raise ConfigError(f"operator.active.frequency = "
                          f"{values['operator']['active']['frequency']!r}: must be below the "
                          f"Nyquist frequency 1/(2 dt) = {nyquist:.6g} Hz")
    check = registry.get(values["controller"]).check
    if check is not None:
        check(values)
    return values


def _check_excitation(e: Mapping[str, Any], dt: float) -> None:
    """The multisine's band: omega_min < omega_max below the Nyquist frequency π/dt."""
    if e["omega_max"] <= e["omega_min"]:
        raise ConfigError(f"excitation.omega_max = {e['omega_max']!r}: must be > "
                          f"excitation.omega_min = {e['omega_min']!r}")
    if e["omega_max"] >= math.pi / dt:
        raise ConfigError(f"excitation.omega_max = {e['omega_max']!r}: must be below the "
                          f"Nyquist frequency π/dt = {math.pi / dt:.6g} rad/s")


def default_config_path(name: str = "paper.yaml") -> Path:
    """config/paper.yaml (or config/``name``) of the source tree, else the installed copy
    that the teleop_bringup package ships in its share/ folder (colcon) or under
    sys.prefix/share (pip)."""
    here = Path(__file__).resolve()
    candidates = [here.parents[3] / "config" / name] if len(here.parents) > 3 else []
    try:
        from ament_index_python.packages import get_package_share_directory
        candidates.append(Path(get_package_share_directory("teleop_bringup")) / "config"
                          / name)
    except Exception:   # not a colcon install: no share/ entry for the package
        pass
    import sys
    candidates.append(Path(sys.prefix) / "share" / "teleop_bringup" / "config" / name)
    for c in candidates:
        if c.is_file():
            return c
    raise ConfigError("no scenario file found: pass --config FILE")


def read_yaml(path: str | os.PathLike) -> dict[str, Any]:
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as err:
        raise ConfigError(f"--config {str(p)!r}: cannot read ({err.strerror})") from None
    except UnicodeDecodeError as err:
        raise ConfigError(f"--config {str(p)!r}: not a text file (byte {err.start} is not "
                          f"UTF-8)") from None
    try:
        data = yaml_load(text)
    except yaml.YAMLError as err:
        raise ConfigError(f"--config {str(p)!r}: not valid YAML ({str(err).splitlines()[0]})") \
            from None
    if not isinstance(data, dict):
        raise ConfigError(f"--config {str(p)!r}: expected a mapping at the top level")
    return data


def check_steps(values: Mapping[str, Any], max_steps: int | None) -> None:
    """ConfigError if the scenario has more than ``max_steps`` steps (None: no limit)."""
    steps = values["duration"] / values["dt"]
    if max_steps is not None and steps > max_steps:
        raise ConfigError(
            f"duration = {values['duration']!r} s at dt = {values['dt']!r} s is {steps:.3g} "
            f"steps, above the limit of {max_steps:,} ({max_steps * values['dt']:.6g} s at "
            f"this dt); pass --max-steps N to raise it")


def load_scenario(path: str | os.PathLike | None = None, *, case: str | None = None,
                  controller: str | None = None, duration: float | None = None,
                  overrides: list[str] | tuple[str, ...] = (),
                  max_steps: int | None = MAX_STEPS) -> Scenario:
    """Read, override, select and validate; raise ConfigError on anything that must not run
    (including more than ``max_steps`` steps; None: no limit)."""
    data = read_yaml(path if path is not None else default_config_path())
    with_controller_defaults(data)
    with_optional_sections(data)
    # the optional hardware section, so that --set can name its keys (dropped again below
    # if both robots stay internal)
    data.setdefault(hardware.SECTION, {side: {} for side in hardware.SIDES})
    for side in hardware.SIDES:
        if isinstance(data[hardware.SECTION], dict):
            data[hardware.SECTION].setdefault(side, {})
            if isinstance(data[hardware.SECTION][side], dict):
                for k, v in hardware.DEFAULTS.items():
                    data[hardware.SECTION][side].setdefault(k, v)
    for item in overrides:
        key, value = parse_set(item)
        apply_override(data, key, value)
    if case is not None:
        data["case"] = case
    if controller is not None:
        data["controller"] = controller
    if duration is not None:
        data["duration"] = duration
    hw = hardware.validate(data, model_kind(data) == ONE_DOF)
    if _arm_model(data):
        from . import arm
        return Scenario(arm.validate(data, scenario_schema(), _validate, delay_steps))
    values = _validate(scenario_schema(), data, "")
    check_steps(values, max_steps)
    return Scenario(_with_hardware(_finish(resolve_models(values, ONE_DOF)), hw))


def scenario_from_values(values: Mapping[str, Any]) -> Scenario:
    """Validate an in-memory nested mapping as if it had been read from a file."""
    import copy
    data = copy.deepcopy(dict(values))
    with_controller_defaults(data)
    with_optional_sections(data)
    hw = hardware.validate(data, model_kind(data) == ONE_DOF)
    if _arm_model(data):
        from . import arm
        return Scenario(arm.validate(data, scenario_schema(), _validate, delay_steps))
    values = _validate(scenario_schema(), data, "")
    return Scenario(_with_hardware(_finish(resolve_models(values, ONE_DOF)), hw))


def _with_hardware(values: dict[str, Any], hw: dict[str, Any] | None) -> dict[str, Any]:
    """The validated values with the hardware section (teleop_scenario.hardware) if a robot
    is external; without it otherwise, as before the section existed."""
    if hw is not None:
        values[hardware.SECTION] = hw
    return values


def with_controller_defaults(data: dict[str, Any]) -> None:
    """Add each controller section that a scenario's nested values leave out, with the
    controller's defaults (``ControllerSpec.defaults``), in place; on an arm scenario the
    sections of the controllers with an n-joint form, each number once per joint."""
    defaults = registry.section_defaults()
    paths: Any = defaults
    joints = None
    if model_kind(data) == ARM:
        from . import arm
        paths = arm.arm_sections()
        given = data["robots"].get("joints")
        joints = len(given) if isinstance(given, list) else None

    def fill(value: Any) -> Any:
        number = isinstance(value, (int, float)) and not isinstance(value, bool)
        return [value] * joints if joints is not None and number else value
    for path in paths:
        *parents, last = path.split(".")
        node: Any = data
        for part in parents:
            node = node.get(part) if isinstance(node, dict) else None
        if isinstance(node, dict) and last not in node:
            node[last] = {k: fill(v) for k, v in defaults[path].items()}


def with_optional_sections(data: dict[str, Any]) -> None:
    """Fill :data:`OPTIONAL_SECTIONS` that a 1-DOF scenario's nested values leave out (the
    whole section, or some of its keys) with their defaults, in place; an arm scenario and
    values that are not mappings where a section belongs are left for validation to refuse."""
    if not isinstance(data, dict) or model_kind(data) != ONE_DOF:
        return
    for path, defaults in OPTIONAL_SECTIONS.items():
        parent, last = path.split(".")
        node = data.get(parent)
        if not isinstance(node, dict):
            continue
        given = node.setdefault(last, {})
        if isinstance(given, dict):
            for k, v in defaults.items():
                given.setdefault(k, v)


def _arm_model(data: dict[str, Any]) -> bool:
    """True for a scenario of n-joint arms (teleop_scenario.arm); a ``robots`` section of the
    1-DOF model (``model: mass_damper``, nothing else) is dropped: the paper's system."""
    if model_kind(data) != ONE_DOF:
        return True
    robots = data.pop("robots", None)
    if robots is not None and set(robots) - {"model"}:
        raise ConfigError(f"robots.{sorted(set(robots) - {'model'})[0]}: unknown key for "
                          f"model mass_damper (known: model)")
    return False
