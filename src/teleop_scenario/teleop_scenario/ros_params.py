"""The scenario as ROS parameters: declared once, defaults from the scenario file.

Every node that needs the scenario declares all of its flat dotted keys (``master.plant.m``,
``channel.T1``, ...) with the default file's values, reads them back and rebuilds the
:class:`Scenario` through the same validation as the command-line tools, so a bad value in a
params file is refused by the node with the same one-line message.

The robots come first: ``robots.model`` (default ``mass_damper``, the paper's 1-DOF system,
whose defaults are config/paper.yaml's) selects which keys exist; for ``planar_arm``
(teleop_scenario.arm) the keys and their defaults are config/planar2.yaml's. Lists are
array parameters.
"""
from __future__ import annotations

from typing import Any

from .config import ConfigError, Scenario, load_scenario

MODEL_KEY = "robots.model"


def declare_scenario(node: Any) -> Scenario:
    """Declare the scenario parameters on ``node``; ConfigError if they do not validate."""
    model = node.declare_parameter(MODEL_KEY, "mass_damper").value
    if model == "mass_damper":
        defaults = load_scenario().to_flat()
    else:
        from . import arm
        if model != arm.ARM_MODEL:
            raise ConfigError(f"{MODEL_KEY} = {model!r}: must be one of "
                              f"{', '.join(arm.MODELS)}")
        from .config import default_config_path
        defaults = load_scenario(default_config_path(arm.DEFAULT_FILE)).to_flat()
        defaults.pop(MODEL_KEY)
    values = {}
    for key, default in defaults.items():
        value = node.declare_parameter(key, default).value
        values[key] = value
    if model != "mass_damper":
        values[MODEL_KEY] = model
    return Scenario.from_flat(values)


__all__ = ["ConfigError", "declare_scenario"]
