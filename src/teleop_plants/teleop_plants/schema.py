"""The scenario's value checks: each takes (dotted key, value) and returns the value or raises
:class:`ConfigError` with one line naming the key and the bad value.

Here, in the ROS-free core, so that a controller module declares its own parameter section
with the same checks as the rest of the scenario (teleop_scenario assembles the schema).
"""
from __future__ import annotations

import math
from typing import Any
from collections.abc import Callable


class ConfigError(ValueError):
    """A configuration that must not run; the message is one line naming key and value."""


Check = Callable[[str, Any], Any]


def _number(key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{key} = {value!r}: expected a number")
    v = float(value)
    if not math.isfinite(v):
        raise ConfigError(f"{key} = {value!r}: must be finite (NaN and Inf are refused)")
    return v


def positive(key: str, value: Any) -> float:
    v = _number(key, value)
    if v <= 0.0:
        raise ConfigError(f"{key} = {value!r}: must be > 0")
    return v


def nonnegative(key: str, value: Any) -> float:
    v = _number(key, value)
    if v < 0.0:
        raise ConfigError(f"{key} = {value!r}: must be >= 0")
    return v


def finite(key: str, value: Any) -> float:
    return _number(key, value)


def optional_positive(key: str, value: Any) -> float | None:
    return None if value is None else positive(key, value)


def optional_nonnegative(key: str, value: Any) -> float | None:
    return None if value is None else nonnegative(key, value)


def probability(key: str, value: Any) -> float:
    v = _number(key, value)
    if not 0.0 <= v <= 1.0:
        raise ConfigError(f"{key} = {value!r}: must be a probability in [0, 1]")
    return v


def _integer(key: str, value: Any, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{key} = {value!r}: expected an integer")
    if isinstance(value, float) and not (math.isfinite(value) and value.is_integer()):
        raise ConfigError(f"{key} = {value!r}: expected an integer")
    v = int(value)
    if v < minimum:
        raise ConfigError(f"{key} = {value!r}: must be >= {minimum}")
    if v >= 2 ** 63:   # a ROS integer parameter is int64
        raise ConfigError(f"{key} = {value!r}: must be < 2**63")
    return v


def integer_at_least(minimum: int) -> Check:
    def check(key: str, value: Any) -> int:
        return _integer(key, value, minimum)
    return check


def boolean(key: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise ConfigError(f"{key} = {value!r}: expected true or false")
    return value


def one_of(*choices: str) -> Check:
    def check(key: str, value: Any) -> str:
        if value not in choices:
            raise ConfigError(f"{key} = {value!r}: must be one of {', '.join(choices)}")
        return value
    return check


