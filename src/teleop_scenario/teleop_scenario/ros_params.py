"""The scenario as ROS parameters: declared once, defaults from the scenario file.

Every node that needs the scenario declares all of its flat dotted keys (``master.plant.m``,
``channel.T1``, ...) with the default file's values, reads them back and rebuilds the
:class:`Scenario` through the same validation as the command-line tools, so a bad value in a
params file is refused by the node with the same one-line message.

The robots come first: ``robots.model`` (default ``mass_damper``, the paper's 1-DOF system,
whose defaults are config/paper.yaml's) selects which keys exist; for ``planar_arm``
(teleop_scenario.arm) the keys and their defaults are config/planar2.yaml's. Lists are
array parameters. A 1-DOF scenario's node also declares the optional ``hardware`` section's
keys (teleop_scenario.hardware, defaults: both robots internal, the section then dropped).
"""
from __future__ import annotations

from typing import Any

from . import hardware
from .config import ConfigError, Scenario, load_scenario
from .kinds import ARM, KINDS, MODELS, ONE_DOF

MODEL_KEY = "robots.model"


def declare_scenario(node: Any) -> Scenario:
    """Declare the scenario parameters on ``node``; ConfigError if they do not validate."""
    one_dof = KINDS[ONE_DOF].model
    model = node.declare_parameter(MODEL_KEY, one_dof).value
    if model == one_dof:
        defaults = load_scenario().to_flat()
    else:
        if model != KINDS[ARM].model:
            raise ConfigError(f"{MODEL_KEY} = {model!r}: must be one of {', '.join(MODELS)}")
        from .config import default_config_path
        defaults = load_scenario(default_config_path(KINDS[ARM].default_file)).to_flat()
        defaults.pop(MODEL_KEY)
    if model == one_dof:        # the optional hardware section: dropped if both internal
        defaults.update(hardware.flat_defaults())
    values = {}
    for key, default in defaults.items():
        value = node.declare_parameter(key, default).value
        values[key] = value
    if model != one_dof:
        values[MODEL_KEY] = model
    return Scenario.from_flat(values)


__all__ = ["ConfigError", "declare_scenario"]
