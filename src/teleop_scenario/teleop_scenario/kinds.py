"""The robot kinds a scenario can declare: the one table of them.

A scenario's ``robots.model`` names its robots: absent or ``mass_damper`` is the paper's
1-DOF system (kind ``one_dof``, config/paper.yaml), ``planar_arm`` a pair of n-link planar
arms (kind ``arm``, teleop_scenario.arm, config/planar2.yaml). Everything that differs by
kind asks :func:`kind` (or :func:`model_kind` for a scenario's nested values before they are
validated) and looks the facts up in :data:`KINDS`.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any
from collections.abc import Mapping

from teleop_plants.schema import ConfigError, one_of

ONE_DOF = "one_dof"
ARM = "arm"


@dataclass(frozen=True)
class Kind:
    """The facts of one robot kind that the scenario layer owns.

    Attributes
    ----------
    name : str
        ``one_dof`` or ``arm``.
    model : str
        Its ``robots.model`` value.
    default_file : str
        The scenario file (under config/) whose values the nodes declare as defaults.
    model_keys : tuple of str
        The keys of a side's ``nominal`` and ``observer`` models: the inertia's and the
        damping's (values for 1-DOF, scales of the true arm's for arms).
    """

    name: str
    model: str
    default_file: str
    model_keys: tuple[str, str]


KINDS: dict[str, Kind] = {
    ONE_DOF: Kind(ONE_DOF, "mass_damper", "paper.yaml", ("m_hat", "c_hat")),
    ARM: Kind(ARM, "planar_arm", "planar2.yaml", ("m_scale", "c_scale")),
}
MODELS = tuple(k.model for k in KINDS.values())
_BY_MODEL = {k.model: k.name for k in KINDS.values()}


def robot_model(data: Mapping[str, Any]) -> str:
    """The ``robots.model`` a scenario's nested values declare (``mass_damper`` when absent);
    ConfigError for anything else than a known model."""
    robots = data.get("robots") if isinstance(data, Mapping) else None
    if robots is None:
        return KINDS[ONE_DOF].model
    if not isinstance(robots, Mapping):
        raise ConfigError(f"robots = {robots!r}: expected a mapping of keys")
    return one_of(*MODELS)("robots.model", robots.get("model", KINDS[ONE_DOF].model))


def model_kind(data: Mapping[str, Any]) -> str:
    """The kind (``one_dof`` or ``arm``) of a scenario's nested values."""
    return _BY_MODEL[robot_model(data)]


def kind(scenario) -> str:
    """The kind (``one_dof`` or ``arm``) of a resolved
    :class:`~teleop_scenario.config.Scenario`."""
    return model_kind(scenario.values)


def resolve_models(values: dict[str, Any], kind_name: str) -> dict[str, Any]:
    """Apply the case (Table 2: ``m_hat_scale``, ``c_hat_scale`` on the slave's nominal
    model) and fill each side's observer model left null with its nominal one, in place on
    validated nested values of the kind ``kind_name``; returns them."""
    case = values["case"]
    if case not in values["cases"]:
        raise ConfigError(f"case = {case!r}: must be one of {', '.join(values['cases'])}")
    scale = values["cases"][case]
    m_key, c_key = KINDS[kind_name].model_keys
    nominal = values["slave"]["nominal"]
    nominal[m_key] *= scale["m_hat_scale"]
    nominal[c_key] *= scale["c_hat_scale"]
    for side in ("master", "slave"):
        obs, nom = values[side]["observer"], values[side]["nominal"]
        if obs[m_key] is None:
            obs[m_key] = nom[m_key]
        if obs[c_key] is None:
            obs[c_key] = nom[c_key]
    return values
