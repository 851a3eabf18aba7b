"""The points of a study: the axes combined, each point as ``--set`` items on the base
scenario, resolved as :func:`teleop_scenario.config.load_scenario` would.

A point is the base scenario file with the spec's ``set`` items, then one item per axis
(``round_trip`` is two: ``channel.T1`` and ``channel.T2``, each half of it), applied in axis
order; the same items on the command line of ``teleop-sim`` or ``teleop-launch`` make the
same run. :func:`check_axes` tries every axis value alone on the base before any point runs:
an unknown key or a value the scenario refuses is bad input; a point whose values are each
fine but not together (e.g. ``wave`` with ``scale.kp`` != 1) is *refused*, a row of the
table with its reason.
"""
from __future__ import annotations

import itertools
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from teleop_scenario.cli import BadInput, one_line
from teleop_scenario.config import (MAX_STEPS, ConfigError, Scenario, apply_override,
                                    check_steps, parse_set, read_yaml, scenario_from_values,
                                    with_controller_defaults, with_optional_sections)

from .spec import ROUND_TRIP, StudySpec


def value_text(value: Any) -> str:
    """A Python value as the YAML text of a ``--set`` item that reads back to it exactly."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if value is None:
        return "null"
    if isinstance(value, float):
        return repr(value)          # shortest round trip; 'nan' and 'inf' as parse_set reads
    if isinstance(value, (int, str, list, dict)):
        return json.dumps(value)
    raise BadInput(f"value {value!r}: not a number, string, boolean, null or list")


def axis_items(key: str, value: Any) -> list[str]:
    """The ``--set`` items of one axis value."""
    if key == ROUND_TRIP:
        if isinstance(value, bool) or not isinstance(value, (int, float)) \
                or not math.isfinite(value) or value <= 0:
            raise BadInput(f"axis {ROUND_TRIP} = {value!r}: expected a round trip in s > 0")
        half = value_text(float(value) / 2)
        return [f"channel.T1={half}", f"channel.T2={half}"]
    return [f"{key}={value_text(value)}"]


@dataclass(frozen=True)
class Point:
    """One point: its axis values and the ``--set`` items that make its scenario."""

    index: int
    values: dict[str, Any]
    overrides: tuple[str, ...]        # the spec's set items, then the axes'


def combine(spec: StudySpec) -> list[Point]:
    """Every point of the spec: the groups crossed, the axes of a group zipped."""
    per_group = [list(zip(*(spec.axes[k] for k in group))) for group in spec.groups]
    points = []
    for i, combo in enumerate(itertools.product(*per_group)):
        values: dict[str, Any] = {}
        for group, vals in zip(spec.groups, combo):
            values.update(zip(group, vals))
        ordered = {k: values[k] for k in spec.axes}
        items = [item for k, v in ordered.items() for item in axis_items(k, v)]
        points.append(Point(i, ordered, spec.overrides + tuple(items)))
    return points


class BaseScenario:
    """The base file read once; :meth:`data` applies items to a copy (the raw, unvalidated
    mapping a worker resolves again), :meth:`resolve` validates it."""

    def __init__(self, path: Path, max_steps: int | None = MAX_STEPS):
        self.path = path
        self.max_steps = max_steps
        self._raw = read_yaml(path)
        with_controller_defaults(self._raw)
        with_optional_sections(self._raw)

    def data(self, items: tuple[str, ...] | list[str]) -> dict[str, Any]:
        data = plain_copy(self._raw)
        for item in items:
            key, value = parse_set(item)
            apply_override(data, key, value)
        return data

    def resolve(self, items: tuple[str, ...] | list[str]) -> tuple[dict[str, Any], Scenario]:
        """(raw data, scenario) of the base with ``items``; ConfigError if it must not run."""
        data = self.data(items)
        scenario = scenario_from_values(data)
        check_steps(scenario.values, self.max_steps)
        return data, scenario


def plain_copy(value: Any) -> Any:
    """A copy of YAML data (mappings, lists, scalars), several times faster than
    ``copy.deepcopy``, which a study pays once per point."""
    if isinstance(value, dict):
        return {k: plain_copy(v) for k, v in value.items()}
    if isinstance(value, list):
        return [plain_copy(v) for v in value]
    return value


def _why(err: ConfigError) -> str:
    return one_line(err).removeprefix("--set ")


def check_axes(spec: StudySpec, base: BaseScenario) -> None:
    """BadInput naming the first axis value that is wrong on its own (an unknown key, a
    value of the wrong type or range), or a base scenario that does not load."""
    try:
        base.resolve(spec.overrides)
    except ConfigError as err:
        raise BadInput(f"scenario {str(spec.scenario)!r} with set {list(spec.overrides)}: "
                       f"{_why(err)}") from None
    for key, values in spec.axes.items():
        for value in values:
            try:
                base.resolve(spec.overrides + tuple(axis_items(key, value)))
            except ConfigError as err:
                raise BadInput(f"axis {key} = {value!r}: {_why(err)}") from None

