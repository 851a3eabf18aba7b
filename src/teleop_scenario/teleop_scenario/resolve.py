"""A scenario resolved once into what each station needs: :func:`resolve`.

The stations (teleop_master, teleop_slave) take these typed, frozen parameters and never
read the scenario or the controller registry: :func:`resolve` is the one place that does,
for the 1-DOF system and the n-joint arms alike (teleop_scenario.kinds). Each side gets its
plant, its observer, its controller's law (a factory: a station builds its own, with the
law's initial state), its wire layouts and its environment: the operator and the path at
the master, the wall at the slave.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import partial
from typing import TYPE_CHECKING, Any
from collections.abc import Callable

from teleop_control import registry
from teleop_plants.external import ExternalRobot
from teleop_plants.layouts import LayoutSet
from teleop_plants.observer import MASTER_SIGN, SLAVE_SIGN, ObserverParams
from teleop_plants.operator import OperatorParams
from teleop_plants.path import PathParams
from teleop_plants.plant import PlantParams
from teleop_plants.sensing import SensingParams
from teleop_plants.wall import WallParams

from . import arm as arm_scenario
from .hardware import external_robot
from .kinds import ARM, ONE_DOF, kind

if TYPE_CHECKING:
    from teleop_plants.arm import ArmParams, WallSpec
    from teleop_plants.task_path import TaskOperator, TaskPath


@dataclass(frozen=True)
class Law:
    """One side's controller law, ready to build.

    Attributes
    ----------
    controller : str
        The controller's name.
    make : callable
        ``make()`` builds a new law in its initial state (teleop_control.base).
    sample_fields, telemetry_fields : tuple of str
        The fields the law adds to the side's sample and telemetry (per joint on arms).
    """

    controller: str
    make: Callable[[], Any]
    sample_fields: tuple[str, ...]
    telemetry_fields: tuple[str, ...]


@dataclass(frozen=True)
class MasterParams:
    """Everything the 1-DOF master station needs."""

    plant: PlantParams
    observer: ObserverParams
    operator: OperatorParams
    path: PathParams
    dt: float
    law: Law
    layouts: LayoutSet
    robot: ExternalRobot | None = None     # None: the internal robot (the model above)
    sensing: SensingParams = SensingParams()   # what the station measures (default: truth)


@dataclass(frozen=True)
class SlaveParams:
    """Everything the 1-DOF slave station needs."""

    plant: PlantParams
    observer: ObserverParams
    wall: WallParams
    dt: float
    law: Law
    layouts: LayoutSet
    robot: ExternalRobot | None = None     # None: the internal robot (the model above)
    sensing: SensingParams = SensingParams()   # what the station measures (default: truth)


@dataclass(frozen=True)
class ArmPlant:
    """One side's arm: the true links, gravity (m/s²), q(0) (rad) and the controller's
    model as scales (m_scale, c_scale) of the true one."""

    arm: ArmParams
    gravity: float
    q0: tuple[float, ...]
    nominal: tuple[float, float]


@dataclass(frozen=True)
class ArmObserver:
    """One side's momentum observer: per-joint gains (1/s), its model as scales
    (m_scale, c_scale) and its sign sigma (teleop_plants.momentum)."""

    gain: tuple[float, ...]
    model: tuple[float, float]
    sign: float


@dataclass(frozen=True)
class ArmMasterParams:
    """Everything the arm master station needs."""

    joints: tuple[str, ...]
    plant: ArmPlant
    observer: ArmObserver
    operator: TaskOperator
    path: TaskPath
    dt: float
    law: Law
    layouts: LayoutSet


@dataclass(frozen=True)
class ArmSlaveParams:
    """Everything the arm slave station needs."""

    joints: tuple[str, ...]
    plant: ArmPlant
    observer: ArmObserver
    wall: WallSpec
    dt: float
    law: Law
    layouts: LayoutSet


@dataclass(frozen=True)
class Resolved:
    """A scenario's stations' parameters; ``kind`` from teleop_scenario.kinds."""

    kind: str
    master: MasterParams | ArmMasterParams
    slave: SlaveParams | ArmSlaveParams


def resolve(scenario) -> Resolved:
    """Each station's parameters of a :class:`~teleop_scenario.config.Scenario`.

    Parameters
    ----------
    scenario : Scenario
        A loaded, validated scenario of any kind.

    Returns
    -------
    Resolved
        The kind and the master's and the slave's parameters.
    """
    spec = registry.get(scenario.controller)
    values, dt = scenario.values, scenario.dt
    one_dof = kind(scenario) == ONE_DOF
    make_master, make_slave = ((spec.make_master, spec.make_slave) if one_dof else
                               (spec.make_master_arm, spec.make_slave_arm))
    master_law = Law(spec.name, partial(make_master, values, dt),
                     spec.master_sample_fields, spec.master_telemetry_fields)
    slave_law = Law(spec.name, partial(make_slave, values, dt),
                    spec.slave_sample_fields, spec.slave_telemetry_fields)
    if one_dof:
        layouts = spec.layouts
        master = MasterParams(scenario.plant("master"), scenario.observer("master"),
                              scenario.operator, scenario.path, dt, master_law, layouts,
                              external_robot(values, "master"), scenario.sensing("master"))
        slave = SlaveParams(scenario.plant("slave"), scenario.observer("slave"),
                            scenario.wall, dt, slave_law, layouts,
                            external_robot(values, "slave"), scenario.sensing("slave"))
        return Resolved(ONE_DOF, master, slave)
    joints = arm_scenario.joints(scenario)
    layouts = arm_scenario.arm_layouts(scenario, spec)
    master = ArmMasterParams(joints, _arm_plant(scenario, "master"),
                             _arm_observer(scenario, "master", MASTER_SIGN),
                             arm_scenario.task_operator(scenario),
                             arm_scenario.task_path(scenario), dt, master_law, layouts)
    slave = ArmSlaveParams(joints, _arm_plant(scenario, "slave"),
                           _arm_observer(scenario, "slave", SLAVE_SIGN),
                           arm_scenario.wall_spec(scenario), dt, slave_law, layouts)
    return Resolved(ARM, master, slave)


def _arm_plant(scenario, side: str) -> ArmPlant:
    nom = scenario.values[side]["nominal"]
    return ArmPlant(arm_scenario.arm_params(scenario, side), arm_scenario.gravity(scenario),
                    arm_scenario.initial_angles(scenario, side),
                    (nom["m_scale"], nom["c_scale"]))


def _arm_observer(scenario, side: str, sign: float) -> ArmObserver:
    obs = scenario.values[side]["observer"]
    return ArmObserver(tuple(obs["gain"]), (obs["m_scale"], obs["c_scale"]), sign)
