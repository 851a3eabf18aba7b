"""The scenario: config/paper.yaml loaded into typed, validated objects.

The file is the single source of truth; this module holds only its schema (which keys
exist, what each must satisfy), never values. ``load_scenario`` reads a file, applies
``--set section.key=value`` overrides, then the named selections ``case`` (Table 2: a scale
on the slave's nominal model) and ``controller``; the result is a :class:`Scenario` whose
``to_flat()`` / ``from_flat()`` carry it, resolved, as ROS parameters to the nodes.

Every error is a :class:`ConfigError` whose message names the key and the bad value.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

import yaml

from teleop_plants.observer import MASTER_SIGN, SLAVE_SIGN, ObserverParams
from teleop_plants.operator import OperatorParams
from teleop_plants.path import PathParams
from teleop_plants.plant import PlantParams
from teleop_plants.wall import WallParams

from teleop_control import registry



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


from teleop_plants.schema import (Check, ConfigError, boolean, finite,  # noqa: F401
                                  integer_at_least, nonnegative, one_of, optional_nonnegative,
                                  optional_positive, positive, probability)


def _plant():
    return {"m": positive, "c": nonnegative}


def _side():
    return {
        "plant": _plant(),
        "nominal": {"m_hat": positive, "c_hat": nonnegative},
        "observer": {"gain": positive, "m_hat": optional_positive, "c_hat": optional_nonnegative},
    }


CASE_SCHEMA = {"m_hat_scale": positive, "c_hat_scale": positive}

LOSS_MODELS = ("none", "bernoulli", "gilbert_elliott")

# channel.impairments: what the relay does to each direction (teleop_channel.impairments);
# every probability in [0, 1], counts in whole samples. All zero / none: a perfect channel.
IMPAIRMENTS_SCHEMA = {
    "seed": integer_at_least(0),            # with the direction index: the RNG streams
    "jitter_steps": integer_at_least(0),    # J: 0..J extra samples of delay, uniform
    "reorder": boolean,                     # false: deliveries kept in sample order
    "loss": {
        "model": one_of(*LOSS_MODELS),
        "p": probability,                   # bernoulli: P(loss) per sample
        "p_good_to_bad": probability,       # gilbert_elliott: state transitions per sample
        "p_bad_to_good": probability,
        "loss_good": probability,           # ... and P(loss) in each state
        "loss_bad": probability,
    },
    "duplicate_p": probability,             # P(a delivered sample is delivered twice)
    "duplicate_max_lag": integer_at_least(1),   # the copy comes 1..this many samples later
}

SCHEMA: dict[str, Any] = {
    "dt": positive,
    "duration": positive,
    "controller": lambda key, value: one_of(*controller_names())(key, value),
    "case": lambda key, value: value,      # checked against `cases` once those are known
    "scale": {"kp": positive, "kf": nonnegative},
    "channel": {"T1": positive, "T2": positive, "impairments": IMPAIRMENTS_SCHEMA},
    "watchdog": {"timeout": positive, "in_lockstep": boolean},
    "master": _side(),
    "slave": _side(),
    "operator": {"k_h": nonnegative, "b_h": nonnegative},
    "wall": {"x_w": finite, "k_w": nonnegative, "b_w": nonnegative},
    "path": {"t_rise": nonnegative, "rise_time": positive, "level": finite,
             "t_fall": nonnegative, "fall_time": positive},
    "cases": "cases",                      # a mapping name -> CASE_SCHEMA
}


def controller_names() -> tuple[str, ...]:
    """The registered controllers (teleop_control.registry): the one list of names."""
    return registry.names()


def _add_controller_sections(schema: dict[str, Any]) -> None:
    """Each controller family's parameter sections, at their dotted paths."""
    for path, section in registry.schema_sections().items():
        node = schema
        *parents, last = path.split(".")
        for part in parents:
            node = node.setdefault(part, {})
        node[last] = dict(section)


_add_controller_sections(SCHEMA)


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


# ---- overrides ---------------------------------------------------------------------------
def parse_set(item: str) -> tuple[str, Any]:
    """``section.key=value`` with the value parsed as YAML (so 0.1, true, smc, null work)."""
    if "=" not in item:
        raise ConfigError(f"--set {item!r}: expected section.key=value")
    key, text = item.split("=", 1)
    key = key.strip()
    try:
        value = yaml.safe_load(text)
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
def _nested_get(data: Mapping[str, Any], key: str) -> Any:
    for part in key.split("."):
        data = data[part]
    return data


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
    def impairment_seed(self) -> int:
        return self.values["channel"]["impairments"]["seed"]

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
        return OperatorParams(**self.values["operator"])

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
    def from_flat(cls, flat: Mapping[str, Any]) -> "Scenario":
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
        return cls(_finish(_validate(SCHEMA, nested, "")))


def flat_keys() -> list[str]:
    """Every dotted key a resolved scenario carries (the nodes' parameter names)."""
    return list(Scenario(_example_values()).to_flat())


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
    check = registry.get(values["controller"]).check
    if check is not None:
        check(values)
    return values


def _resolve(values: dict[str, Any]) -> dict[str, Any]:
    """Apply the case (Table 2) to the slave's nominal model; fill observer models."""
    case = values["case"]
    if case not in values["cases"]:
        raise ConfigError(f"case = {case!r}: must be one of {', '.join(values['cases'])}")
    scale = values["cases"][case]
    nominal = values["slave"]["nominal"]
    nominal["m_hat"] *= scale["m_hat_scale"]
    nominal["c_hat"] *= scale["c_hat_scale"]
    for side in ("master", "slave"):
        obs, nom = values[side]["observer"], values[side]["nominal"]
        if obs["m_hat"] is None:
            obs["m_hat"] = nom["m_hat"]
        if obs["c_hat"] is None:
            obs["c_hat"] = nom["c_hat"]
    return values


def default_config_path() -> Path:
    """config/paper.yaml of the source tree, else the installed copy that the teleop_bringup
    package ships in its share/ folder (colcon) or under sys.prefix/share (pip)."""
    here = Path(__file__).resolve()
    candidates = [here.parents[3] / "config" / "paper.yaml"] if len(here.parents) > 3 else []
    try:
        from ament_index_python.packages import get_package_share_directory
        candidates.append(Path(get_package_share_directory("teleop_bringup")) / "config"
                          / "paper.yaml")
    except Exception:   # not a colcon install: no share/ entry for the package
        pass
    import sys
    candidates.append(Path(sys.prefix) / "share" / "teleop_bringup" / "config" / "paper.yaml")
    for c in candidates:
        if c.is_file():
            return c
    raise ConfigError("no scenario file found: pass --config FILE")


def read_yaml(path: str | os.PathLike) -> dict[str, Any]:
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as err:
        raise ConfigError(f"--config {str(p)!r}: cannot read ({err.strerror})") from None
    try:
        # libyaml's parser when PyYAML has it: the same objects, 10x faster (every node
        # process reads this file at start-up)
        data = yaml.load(text, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
    except yaml.YAMLError as err:
        raise ConfigError(f"--config {str(p)!r}: not valid YAML ({str(err).splitlines()[0]})") \
            from None
    if not isinstance(data, dict):
        raise ConfigError(f"--config {str(p)!r}: expected a mapping at the top level")
    return data


def load_scenario(path: str | os.PathLike | None = None, *, case: str | None = None,
                  controller: str | None = None, duration: float | None = None,
                  overrides: list[str] | tuple[str, ...] = ()) -> Scenario:
    """Read, override, select and validate; raise ConfigError on anything that must not run."""
    data = read_yaml(path if path is not None else default_config_path())
    for item in overrides:
        key, value = parse_set(item)
        apply_override(data, key, value)
    if case is not None:
        data["case"] = case
    if controller is not None:
        data["controller"] = controller
    if duration is not None:
        data["duration"] = duration
    values = _validate(SCHEMA, data, "")
    return Scenario(_finish(_resolve(values)))


def scenario_from_values(values: Mapping[str, Any]) -> Scenario:
    """Validate an in-memory nested mapping as if it had been read from a file."""
    import copy
    return Scenario(_finish(_resolve(_validate(SCHEMA, copy.deepcopy(dict(values)), ""))))
