"""The controller registry: every ``CONTROLLERS`` spec of the modules of this package.

Adding a controller is adding a module (teleop_control/<family>.py) with a ``CONTROLLERS``
tuple; nothing else lists the names. Modules are read in name order, specs in their order.
"""
from __future__ import annotations

import importlib
import pkgutil
from functools import lru_cache
from typing import Any
from collections.abc import Mapping

import teleop_control

from .base import ControllerSpec

_NOT_FAMILIES = {"base", "registry"}


@lru_cache(maxsize=None)
def _specs() -> dict[str, ControllerSpec]:
    specs: dict[str, ControllerSpec] = {}
    for info in sorted(pkgutil.iter_modules(teleop_control.__path__), key=lambda m: m.name):
        if info.name in _NOT_FAMILIES or info.name.startswith("_"):
            continue
        module = importlib.import_module(f"teleop_control.{info.name}")
        for spec in getattr(module, "CONTROLLERS", ()):
            if spec.name in specs:
                raise RuntimeError(f"controller {spec.name!r} defined twice "
                                   f"(teleop_control.{info.name})")
            specs[spec.name] = spec
    return specs


def names() -> tuple[str, ...]:
    """Every registered controller's name."""
    return tuple(_specs())


def get(name: str) -> ControllerSpec:
    """The spec of ``name``; KeyError naming the known ones otherwise."""
    try:
        return _specs()[name]
    except KeyError:
        raise KeyError(f"unknown controller {name!r} (known: {', '.join(names())})") from None


def schema_sections() -> dict[str, Mapping[str, Any]]:
    """Every controller's parameter sections, dotted path -> {key: check} (shared once)."""
    out: dict[str, Mapping[str, Any]] = {}
    for spec in _specs().values():
        for path, section in spec.schema.items():
            if path in out and out[path] is not section:
                raise RuntimeError(f"section {path!r} declared by two controller families")
            out[path] = section
    return out


def section_defaults() -> dict[str, Mapping[str, Any]]:
    """Every controller's parameter sections' defaults, dotted path -> {key: value}: what a
    scenario file that leaves the section out gets (RuntimeError if a spec's defaults do
    not give exactly its schema's keys)."""
    out: dict[str, Mapping[str, Any]] = {}
    for spec in _specs().values():
        for path, section in spec.schema.items():
            default = spec.defaults.get(path)
            if default is None or set(default) != set(section):
                raise RuntimeError(f"controller {spec.name!r}: defaults of section {path!r} "
                                   f"must give exactly its keys ({', '.join(section)})")
            out[path] = default
    return out
