"""The study spec: a YAML file naming a base scenario, axes, metrics and searches.

::

    scenario: ../config/paper.yaml    # the base scenario file (relative to the spec;
                                      # default: config/paper.yaml)
    set: [duration=50]                # overrides of the base, as --set section.key=value
    axes:                             # each: a list of values
      controller: [impedance, smc, pd]
      case: [nominal, over, under]    # Table 2
      round_trip: [0.02, 0.1]         # s: channel.T1 = channel.T2 = half of it
      slave.impedance.k_bar: [10, 20] # any section.key of the scenario
    zip: [[case, round_trip]]         # groups of axes taken together (equal lengths);
                                      # every other axis is crossed (combine: zip zips all)
    metrics: [tracking_rms, peak_penetration]   # fields of the Metrics of teleop_runs
    search:                           # per point, optional
      max_round_trip: {max: 1.0, resolution: 0.01}
      theory_round_trip:              # what the analysis certifies (no parameters)
      max_wall_stiffness: {min: 100, max: 1.0e6, resolution: 0.1}  # N·m/rad; decades
      free_space_impedance:           # the transparency Bode with the wall moved away
      wall_impedance:                 # the transparency Bode in held contact
    slurm: {cores: 1, memory: 2GB, walltime: "01:00:00", jobs: 4}   # --cluster slurm

Everything is checked here, in one line naming what is wrong (:class:`BadInput`, exit 2):
an unknown key, an axis with no values, a metric the Metrics have no field for, a search
that fights an axis. The axes' keys and values are checked against the scenario by
:func:`teleop_analysis.study.points.check_axes`.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from collections.abc import Mapping

import yaml

from teleop_scenario.cli import BadInput
from teleop_scenario.config import ConfigError, default_config_path, parse_set, yaml_load

from teleop_runs.metrics.arm import ArmMetrics
from teleop_runs.metrics.one_dof import Metrics

ROUND_TRIP = "round_trip"           # the axis that sets T1 = T2 = round_trip / 2
TOP_KEYS = ("scenario", "set", "axes", "zip", "combine", "metrics", "search", "slurm")
COMBINE = ("cross", "zip")
# name -> its parameters' defaults (s)
SEARCHES = {"max_round_trip": {"max": 2.0, "resolution": 0.01}, "theory_round_trip": {},
            # N·m/rad; resolution in decades of k_w
            "max_wall_stiffness": {"min": 100.0, "max": 1.0e6, "resolution": 0.1},
            "free_space_impedance": {}, "wall_impedance": {}}
DELAY_AXES = (ROUND_TRIP, "channel.T1", "channel.T2")
# what each search sets itself (in words) and the axes that would fight it
SEARCH_SETS = {"max_round_trip": ("channel.T1 and channel.T2", DELAY_AXES),
               "theory_round_trip": ("channel.T1 and channel.T2", DELAY_AXES),
               "max_wall_stiffness": ("wall.k_w", ("wall.k_w",)),
               "free_space_impedance": ("wall.x_w", ("wall.x_w",)),
               "wall_impedance": ("", ())}


def metric_names() -> tuple[str, ...]:
    """The metrics a study may ask for: the float fields of the 1-DOF and the n-joint
    Metrics (a point of the other kind has NaN for those its Metrics lack; ``diverged`` is a
    column of every row anyway)."""
    return tuple(dict.fromkeys(f.name for cls in (Metrics, ArmMetrics)
                               for f in dataclasses.fields(cls) if f.type in ("float", float)))


@dataclass(frozen=True)
class Search:
    """A search per point: ``name`` (a key of :data:`SEARCHES`) with its parameters."""

    name: str
    params: dict[str, float]


@dataclass(frozen=True)
class StudySpec:
    """A checked study spec (:func:`load_spec`, :func:`spec_from_mapping`)."""

    scenario: Path                              # the base scenario file
    overrides: tuple[str, ...] = ()             # the base's --set items
    axes: dict[str, list] = field(default_factory=dict)
    groups: tuple[tuple[str, ...], ...] = ()    # every axis in exactly one; zipped within
    metrics: tuple[str, ...] = ()
    searches: tuple[Search, ...] = ()
    slurm: dict[str, Any] = field(default_factory=dict)


def load_spec(path: str | Path) -> StudySpec:
    """Read and check a spec file (BadInput naming the problem)."""
    p = Path(path)
    try:
        data = yaml_load(p.read_text(encoding="utf-8"))
    except OSError as err:
        raise BadInput(f"spec {str(p)!r}: cannot read ({err.strerror})") from None
    except (yaml.YAMLError, UnicodeDecodeError) as err:
        raise BadInput(f"spec {str(p)!r}: not valid YAML ({str(err).splitlines()[0]})") \
            from None
    if not isinstance(data, Mapping):
        raise BadInput(f"spec {str(p)!r}: expected a mapping at the top level")
    return spec_from_mapping(data, p.resolve().parent)


def _list(value: Any, what: str) -> list:
    if not isinstance(value, list):
        raise BadInput(f"{what} = {value!r}: expected a list")
    return value


def _scenario_path(data: Mapping[str, Any], base_dir: Path) -> Path:
    if data.get("scenario") is None:
        try:
            return default_config_path()
        except ConfigError as err:
            raise BadInput(str(err)) from None
    if not isinstance(data["scenario"], str):
        raise BadInput(f"scenario = {data['scenario']!r}: expected a file name")
    p = Path(data["scenario"])
    p = p if p.is_absolute() else base_dir / p
    if not p.is_file():
        raise BadInput(f"scenario {str(p)!r}: no such file")
    return p.resolve()


def _axes(data: Mapping[str, Any]) -> dict[str, list]:
    axes = data.get("axes") or {}
    if not isinstance(axes, Mapping):
        raise BadInput(f"axes = {axes!r}: expected a mapping of key: [values]")
    out = {}
    for key, values in axes.items():
        if not isinstance(key, str) or not key:
            raise BadInput(f"axes: {key!r} is not a scenario key")
        values = _list(values, f"axis {key}")
        if not values:
            raise BadInput(f"axis {key}: no values")
        out[key] = list(values)
    return out


def _groups(data: Mapping[str, Any], axes: Mapping[str, list]) -> tuple[tuple[str, ...], ...]:
    combine = data.get("combine", "cross")
    if combine not in COMBINE:
        raise BadInput(f"combine = {combine!r}: expected one of {', '.join(COMBINE)}")
    zipped = [list(axes)] if combine == "zip" and axes else []
    if data.get("zip") is not None:
        if combine == "zip":
            raise BadInput("zip: not with combine: zip (which zips every axis)")
        zipped = [_list(g, "zip group") for g in _list(data["zip"], "zip")]
    seen: set[str] = set()
    for group in zipped:
        for key in group:
            if key not in axes:
                raise BadInput(f"zip: {key!r} is not an axis (axes: {', '.join(axes)})")
            if key in seen:
                raise BadInput(f"zip: axis {key} is in two groups")
            seen.add(key)
        lengths = {key: len(axes[key]) for key in group}
        if len(set(lengths.values())) > 1:
            raise BadInput(f"zip: the axes {', '.join(group)} have different numbers of "
                           f"values ({', '.join(f'{k}: {n}' for k, n in lengths.items())})")
    crossed = [(key,) for key in axes if key not in seen]
    return tuple(tuple(g) for g in zipped) + tuple(crossed)


def _metrics(data: Mapping[str, Any]) -> tuple[str, ...]:
    known = metric_names()
    if "metrics" not in data:
        return known
    metrics = data["metrics"]
    metrics = [] if metrics is None else _list(metrics, "metrics")
    for name in metrics:
        if name not in known:
            raise BadInput(f"metrics: {name!r} is not a field of the Metrics "
                           f"(known: {', '.join(known)})")
    return tuple(dict.fromkeys(metrics))


def _searches(data: Mapping[str, Any], axes: Mapping[str, list]) -> tuple[Search, ...]:
    search = data.get("search") or {}
    if not isinstance(search, Mapping):
        raise BadInput(f"search = {search!r}: expected a mapping of name: parameters")
    out = []
    for name, params in search.items():
        if name not in SEARCHES:
            raise BadInput(f"search: unknown search {name!r} (known: {', '.join(SEARCHES)})")
        params = {} if params is None else params
        if not isinstance(params, Mapping):
            raise BadInput(f"search {name} = {params!r}: expected a mapping of parameters")
        merged = dict(SEARCHES[name])
        for key, value in params.items():
            if key not in merged:
                raise BadInput(f"search {name}.{key}: unknown parameter (known: "
                               f"{', '.join(merged)})" if merged else
                               f"search {name}.{key}: {name} takes no parameters")
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not value > 0 or value == float("inf"):
                raise BadInput(f"search {name}.{key} = {value!r}: expected a number > 0")
            merged[key] = float(value)
        if "min" in merged and not merged["min"] < merged["max"]:
            raise BadInput(f"search {name}: min = {merged['min']:g} is not below max = "
                           f"{merged['max']:g}")
        words, fighting = SEARCH_SETS[name]
        fights = [a for a in fighting if a in axes]
        if fights:
            raise BadInput(f"search {name} sets {words} itself: drop the axis {fights[0]}")
        out.append(Search(name, merged))
    return tuple(out)


def spec_from_mapping(data: Mapping[str, Any], base_dir: str | Path = ".") -> StudySpec:
    """Check a spec given as a mapping (``base_dir``: where a relative ``scenario`` is)."""
    unknown = [k for k in data if k not in TOP_KEYS]
    if unknown:
        raise BadInput(f"spec: unknown key {unknown[0]!r} (known: {', '.join(TOP_KEYS)})")
    overrides = []
    for item in _list(data.get("set") or [], "set"):
        try:
            parse_set(str(item))
        except ConfigError as err:
            raise BadInput(f"set: {err}") from None
        overrides.append(str(item))
    axes = _axes(data)
    slurm = data.get("slurm") or {}
    if not isinstance(slurm, Mapping):
        raise BadInput(f"slurm = {slurm!r}: expected a mapping of SLURMCluster options")
    return StudySpec(scenario=_scenario_path(data, Path(base_dir)),
                     overrides=tuple(overrides), axes=axes, groups=_groups(data, axes),
                     metrics=_metrics(data), searches=_searches(data, axes),
                     slurm=dict(slurm))
