"""An external robot behind a station, ROS-free: the joint map, every safety rule, the
station's plant seam and the scenario's hardware section (teleop_plants.external,
teleop_scenario.hardware)."""
from __future__ import annotations

import math

import pytest

from teleop_channel.station_core import StationCore
from teleop_master.station import MasterStation
from teleop_plants.external import (INVALID, NO_STATE, STOPPED, TIMEOUT, ExternalPlant,
                                    ExternalRobot, JointMap, SafetyGate)
from teleop_plants.layouts import SlaveSample
from teleop_scenario.config import ConfigError, Scenario, load_scenario
from teleop_scenario.hardware import external_sides
from teleop_scenario.resolve import resolve
from teleop_slave.station import SlaveStation

OURS = ("shoulder", "elbow")
CONTROLLER = ("wrist", "elbow", "shoulder")       # another order, plus a joint not ours


def robot(joints=OURS, controller=CONTROLLER, **limits) -> ExternalRobot:
    n = len(joints)
    lim = {"effort_limit": (2.0,) * n, "velocity_limit": (5.0,) * n,
           "position_min": (-1.0,) * n, "position_max": (1.0,) * n, **limits}
    return ExternalRobot(tuple(joints), tuple(controller), "/joint_states",
                         "/effort_controller/commands", lim["effort_limit"],
                         lim["velocity_limit"], lim["position_min"], lim["position_max"],
                         state_timeout=0.05)


class Clock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


# ---- JointMap ----------------------------------------------------------------------------
def test_joint_map_picks_ours_by_name_and_orders_commands_as_the_controller():
    m = JointMap(OURS, CONTROLLER)
    names = ["elbow", "gripper", "shoulder"]               # shuffled, with an extra joint
    assert m.pick(names, [0.2, 9.0, 0.1]) == (0.1, 0.2)    # ours, in our order
    assert m.order((1.5, -0.5)) == [0.0, -0.5, 1.5]        # wrist, elbow, shoulder
    assert m.pick(["elbow", "wrist"], [0.0, 0.0]) is None  # shoulder missing
    assert m.pick(names, []) is None                       # an empty field
    assert JointMap(("a",)).order((3.0,)) == [3.0]         # controller = ours by default
    with pytest.raises(ValueError, match="not among"):
        JointMap(OURS, ("elbow",))


def test_external_plant_commands_in_the_controllers_order():
    clock = Clock()
    plant = ExternalPlant(robot(), clock)
    plant.actuate_joints((1.0, 1.0))
    assert plant.take_command() is None                    # no command before a state
    assert plant.on_state(["elbow", "gripper", "shoulder"], [0.2, 9.0, 0.1],
                          [0.02, 0.0, 0.01])
    assert plant.sense_joints() == ((0.1, 0.2), (0.01, 0.02)) and not plant.safe
    plant.actuate_joints((1.5, -0.5))
    assert plant.take_command() == [0.0, -0.5, 1.5]
    assert plant.take_command() is None                    # each command once
    assert not plant.on_state(["gripper"], [0.0], [0.0]) and plant.missing_joints == 1


# ---- SafetyGate: each rule ------------------------------------------------------------
def gate_with_state(x=(0.0, 0.0), v=(0.0, 0.0)) -> SafetyGate:
    g = SafetyGate(robot())
    assert g.measure(x, v, now=0.0)
    return g


def test_no_command_before_the_first_valid_state():
    g = SafetyGate(robot())
    assert g.command((1.0, 1.0), now=0.0) is None and g.counts[NO_STATE] == 1
    assert not g.measure((math.nan, 0.0), (0.0, 0.0), now=0.0)
    assert g.command((1.0, 1.0), now=0.0) is None


def test_effort_clamped_per_joint_and_counted():
    g = SafetyGate(robot(effort_limit=(2.0, 0.5)))
    g.measure((0.0, 0.0), (0.0, 0.0), now=0.0)
    assert g.command((3.0, -1.0), now=0.01) == (2.0, -0.5) and g.clamped == 2
    assert g.command((1.0, 0.1), now=0.02) == (1.0, 0.1) and g.clamped == 2
    assert g.command((math.inf, 0.1), now=0.03) == (0.0, 0.1) and g.refused_commands == 1


def test_state_timeout_zero_command_until_states_come_back():
    g = gate_with_state()
    assert g.command((1.0, 1.0), now=0.05) == (1.0, 1.0)
    assert g.command((1.0, 1.0), now=0.051) == (0.0, 0.0) and g.counts[TIMEOUT] == 1
    assert g.reason(0.051) == TIMEOUT
    g.measure((0.0, 0.0), (0.0, 0.0), now=0.06)
    assert g.command((1.0, 1.0), now=0.07) == (1.0, 1.0)   # not latched


@pytest.mark.parametrize("x, v", [((1.2, 0.0), (0.0, 0.0)), ((0.0, -1.01), (0.0, 0.0)),
                                  ((0.0, 0.0), (0.0, 6.0))])
def test_position_or_velocity_limit_stops_latched(x, v):
    g = gate_with_state(x, v)
    assert g.stopped is not None
    assert g.command((1.0, 1.0), now=0.01) == (0.0, 0.0) and g.counts[STOPPED] == 1
    g.measure((0.0, 0.0), (0.0, 0.0), now=0.02)            # back in range: still stopped
    assert g.command((1.0, 1.0), now=0.03) == (0.0, 0.0)
    g.reset()
    assert g.command((1.0, 1.0), now=0.03) == (1.0, 1.0)


def test_non_finite_state_refused_and_safe():
    g = gate_with_state((0.3, 0.3))
    assert not g.measure((math.nan, 0.0), (0.0, 0.0), now=0.01)
    assert not g.measure((0.0, 0.0), (0.0, -math.inf), now=0.01)
    assert g.refused_states == 2 and g.position == (0.3, 0.3)     # the last valid kept
    assert g.command((1.0, 1.0), now=0.02) == (0.0, 0.0) and g.counts[INVALID] == 1
    g.measure((0.0, 0.0), (0.0, 0.0), now=0.03)
    assert g.command((1.0, 1.0), now=0.03) == (1.0, 1.0)


# ---- the stations' plant seam ---------------------------------------------------------
def external_scenario(*sides: str, **kw) -> Scenario:
    sets = [f"hardware.{s}.robot=external" for s in sides]
    sets += [f"hardware.{k.replace('__', '.')}={v}" for k, v in kw.items()]
    return load_scenario(overrides=sets)


def test_no_hardware_section_leaves_the_scenario_as_it_was():
    plain = load_scenario()
    assert "hardware" not in plain.values
    assert plain.to_flat() == load_scenario(overrides=["hardware.master.robot=internal"]
                                            ).to_flat()
    assert resolve(plain).master.robot is None and resolve(plain).slave.robot is None


def test_hardware_section_round_trips_through_flat_parameters():
    sc = external_scenario("slave", slave__joints="[j]", slave__effort_limit=3)
    assert external_sides(sc) == ("slave",)
    again = Scenario.from_flat(sc.to_flat())
    assert again.values["hardware"] == sc.values["hardware"]
    r = resolve(again).slave.robot
    assert r.joints == ("j",) and r.controller_joints == ("j",) and r.effort_limit == (3.0,)


@pytest.mark.parametrize("key, value, match", [
    ("slave.robot", "real", "must be one of"), ("slave.joints", "[]", "at least one"),
    ("slave.joints", "[a, b]", "one joint"), ("slave.state_topic", "js", "absolute"),
    ("slave.effort_limit", "[1, 2]", "expected 1 values"),
    ("slave.position_min", "5", "below position_max"), ("slave.state_timeout", "0", "> 0")])
def test_bad_hardware_values_refused(key, value, match):
    with pytest.raises(ConfigError, match=match):
        external_scenario("slave", **{key.replace(".", "__"): value})


def test_lockstep_with_an_external_robot_is_refused():
    sc = external_scenario("master")
    station = MasterStation(resolve(sc).master)
    with pytest.raises(ConfigError, match="real time only"):
        StationCore(station, sc, "master", mode="lockstep")
    StationCore(station, sc, "master", mode="realtime")


def test_external_slave_steps_on_the_measured_state_and_sends_the_gated_torque():
    sc = external_scenario("slave", slave__effort_limit=0.5)
    station = SlaveStation(resolve(sc).slave)
    clock = Clock()
    plant = station.plant = ExternalPlant(resolve(sc).slave.robot, clock)
    station.external = True
    remote = resolve(sc).slave.layouts.master_sample.row(
        *[0.0] * len(resolve(sc).slave.layouts.master_sample.fields))
    remote = remote._replace(k=-1.0)
    _, tel = station.step(0, remote)
    assert plant.take_command() is None and tel.safe == 1.0     # no state yet: safe
    plant.on_state(["joint1"], [0.7], [0.0])
    _, tel = station.step(1, remote._replace(k=0.0, x_m=1.0))
    assert tel.x_s == 0.7 and math.isnan(tel.f_e) and tel.safe == 0.0
    cmd = plant.take_command()
    assert len(cmd) == 1 and abs(cmd[0]) <= 0.5
    clock.t += 0.06                                             # the state goes stale
    _, tel = station.step(2, remote._replace(k=1.0, x_m=1.0))
    assert plant.take_command() == [0.0] and tel.safe == 1.0


def test_external_master_has_no_operator_model():
    sc = external_scenario("master")
    station = MasterStation(resolve(sc).master)
    station.plant.on_state(["joint1"], [0.1], [0.0])
    remote = SlaveSample(k=-1.0, t=0.0, x_s=0.0, v_s=0.0, f_e_hat=0.0)
    _, tel = station.step(0, remote)
    assert math.isnan(tel.f_h) and tel.x_m == 0.1
    assert station.plant.take_command() is not None


# ---- the simulated robot's pace (teleop_plants.robot_sim) --------------------------------
@pytest.mark.parametrize("now, k, want", [
    (0.0061, 5, 1),         # on time: the one period that ended
    (0.0203, 5, 15),        # 14.3 periods late: every period that has passed
    (0.0045, 5, 1),         # woke early (before its deadline): still one period
    (1.0, 5, 100),          # 995 periods behind: at most MAX_CATCH_UP at once
])
def test_a_late_robot_loop_takes_every_period_that_passed(now, k, want):
    from teleop_plants.robot_sim import MAX_CATCH_UP, periods_due
    assert MAX_CATCH_UP == 100
    assert periods_due(now, 0.0, 1e-3, k) == want


def test_a_late_robot_loop_ends_where_an_on_time_one_does():
    """Ten periods taken at once with the command held equal ten on-time steps, bit for bit."""
    from teleop_plants.plant import PlantParams
    from teleop_plants.robot_sim import HeldCommandRobot, periods_due, wall_environment
    from teleop_plants.wall import WallParams
    make = lambda: HeldCommandRobot(PlantParams(1.0, 0.5), 1e-3, wall_environment(WallParams()),  # noqa: E731
                                    command_timeout=0.05)
    on_time, late = make(), make()
    on_time.command(0.7, 0.0)
    late.command(0.7, 0.0)
    for i in range(10):
        on_time.step(0.001 * (i + 1))
    for _ in range(periods_due(0.0101, 0.0, 1e-3, 0)):
        late.step(0.0101)
    assert late.k == on_time.k == 10
    assert (late.state.x, late.state.v) == (on_time.state.x, on_time.state.v)
