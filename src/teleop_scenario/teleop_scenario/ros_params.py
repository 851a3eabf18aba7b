"""The scenario as ROS parameters: declared once, defaults from the scenario file.

Every node that needs the scenario declares all of its flat dotted keys (``master.plant.m``,
``channel.T1``, ...) with the default file's values, reads them back and rebuilds the
:class:`Scenario` through the same validation as the command-line tools, so a bad value in a
params file is refused by the node with the same one-line message.
"""
from __future__ import annotations

from typing import Any

from .config import ConfigError, Scenario, load_scenario


def declare_scenario(node: Any) -> Scenario:
    """Declare the scenario parameters on ``node``; ConfigError if they do not validate."""
    defaults = load_scenario().to_flat()
    values = {}
    for key, default in defaults.items():
        value = node.declare_parameter(key, default).value
        values[key] = value
    return Scenario.from_flat(values)


__all__ = ["ConfigError", "declare_scenario"]
