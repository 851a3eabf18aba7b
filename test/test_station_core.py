"""StationCore, the one data path of a plant station (ROS-free): fed serialized messages on
another schedule than the reference simulator's, it computes the reference rows bit for bit;
what it refuses it counts, in its summary and in the telemetry rows."""
from __future__ import annotations

import math
from collections import namedtuple

import pytest

from teleop_runs.sim import run_reference
from teleop_runs.trajectory import Trajectory, max_column_difference
from teleop_channel.relay_core import RelayCore
from teleop_channel.station_core import Station, StationCore
from teleop_channel.wire import wire_encode_rows
from teleop_master.arm_station import make_master_station
from teleop_plants.layouts import Delivery
from teleop_scenario.config import load_scenario
from teleop_slave.arm_station import make_slave_station

SETS = ["channel.T1=0.004", "channel.T2=0.007"]


@pytest.fixture(scope="module")
def sc():
    return load_scenario(duration=0.3, overrides=SETS)


def slave_core(sc, **kw) -> StationCore:
    return StationCore(make_slave_station(sc), sc, "slave", **kw)


def test_the_stations_satisfy_the_protocol(sc):
    for station in (make_master_station(sc), make_slave_station(sc)):
        assert isinstance(station, Station)
        assert station.joints == () and len(station.watched) == 3
        assert callable(station.step) and station.layouts is not None
    assert make_master_station(sc).watched == ("x_m", "v_m", "tau_m")
    assert make_slave_station(sc).watched == ("x_s", "v_s", "tau_s")


def test_whole_batches_of_messages_give_the_reference_rows(sc):
    """Each side computes everything its inbox covers before the other one runs (the
    reference alternates step by step); the messages are the nodes' bytes."""
    master = StationCore(make_master_station(sc), sc, "master", run_id="r1")
    slave = slave_core(sc, run_id="r1")
    to_slave = RelayCore(sc, 0, lockstep=True, run_id="r1")
    to_master = RelayCore(sc, 1, lockstep=True, run_id="r1")
    assert slave.admit(to_slave.opening()) == 1 and master.admit(to_master.opening()) == 1
    rows = {"master": [], "slave": []}
    while not (master.finished and slave.finished):
        for core, line, peer in ((master, to_slave, slave), (slave, to_master, master)):
            samples, tel = core.advance()
            rows[core.side] += tel
            if samples:
                out, n = line.forward(core.encode_samples(samples))
                assert n == len(samples) and peer.admit(out) == n
    ref = run_reference(sc).trajectory
    got = Trajectory.from_rows(rows["master"], rows["slave"], sc.controller)
    assert len(got) == sc.steps
    assert max_column_difference(got.master, ref.master) == 0.0
    assert max_column_difference(got.slave, ref.slave) == 0.0
    assert master.rejected == slave.rejected == 0 and master.stale == slave.stale == 0


def test_a_repeated_message_is_refused_and_counted_in_the_rows(sc):
    core = slave_core(sc)
    lay, d = core.layouts, sc.d1
    rest = lay.rest_master_sample()
    opening = wire_encode_rows(core.delivery_layout, [Delivery(d - 1, False, rest)])
    batch = wire_encode_rows(core.delivery_layout, [
        Delivery(d + k, True, rest._replace(k=float(k))) for k in range(3)])
    assert core.admit(opening) == 1 and core.admit(batch) == 3
    assert core.admit(batch) == 0           # the same message again
    assert core.guard.counts["order"] == 2 and core.guard.counts["duplicate"] == 1
    assert core.rejected == 3 and core.stale == 1
    _, tel = core.advance()
    assert len(tel) == d + 3                # steps 0 .. D + 2 are covered
    assert {(row.rx_rejected, row.rx_stale) for row in tel} == {(2.0, 1.0)}
    summary = core.summary()
    assert summary["rejected"] == 3 and summary["guard"]["duplicate"] == 1
    assert summary["steps"] == d + 3


def test_malformed_and_foreign_messages_are_refused(sc):
    core = slave_core(sc, run_id="mine")
    rest = core.layouts.rest_master_sample()
    nan = wire_encode_rows(core.delivery_layout,
                           [Delivery(sc.d1, True, rest._replace(k=0.0, x_m=math.nan))], "mine")
    assert core.admit(nan) == 0 and core.decode_errors == 1 and core.rejected == 1
    assert core.admit(b"\x00\x01\x00\x00garbage") == 0 and core.decode_errors == 2
    theirs = wire_encode_rows(core.delivery_layout,
                              [Delivery(sc.d1 - 1, False, rest)], "theirs")
    assert core.admit(theirs) == 0 and core.foreign == 1 and core.rejected == 2
    assert not core.inbox.ready(0)          # nothing reached the inbox


Tel = namedtuple("Tel", "k t x_m v_m tau_m rx_rejected rx_stale")


class Exploding:
    """A Station (the protocol: step, layouts, watched, joints) whose torque blows up at
    step 3."""

    watched = ("x_m", "v_m", "tau_m")
    joints: tuple[str, ...] = ()

    def __init__(self, layouts):
        self.layouts = layouts

    def step(self, k, remote, safe=False):
        tau = 1e6 if k == 3 else 0.0
        return (self.layouts.rest_master_sample()._replace(k=float(k)),
                Tel(float(k), k * 1e-3, 0.0, 0.0, tau, 0.0, 0.0))


def test_a_diverging_step_stops_the_run(sc):
    layouts = make_master_station(sc).layouts
    core = StationCore(Exploding(layouts), sc, "master")
    assert core.deliver([Delivery(5, False, layouts.rest_slave_sample())]) == 1  # 0 .. 5
    samples, tel = core.advance(cap=2)
    assert len(samples) == 2 and core.diverged_at is None
    samples, tel = core.advance()
    assert [row.k for row in tel] == [2.0, 3.0]      # the diverging step is the last
    assert core.diverged_at == 3e-3 and core.finished and core.k == 4
    assert core.advance() == ([], [])


def test_real_time_holds_the_newest_sample_and_measures_its_delay(sc):
    stamps = iter([100.5, 100.6])
    core = slave_core(sc, mode="realtime", clock=lambda: next(stamps))
    rest = core.layouts.rest_master_sample()
    msg = wire_encode_rows(core.delivery_layout, [
        Delivery(-1, True, rest._replace(k=float(k), stamp=100.0 + k * 1e-3))
        for k in range(2)])
    assert core.admit(msg, arrival=100.010) == 2
    core.start(t0=50.0)
    sample, tel = core.tick(0, now=50.0, lateness=2e-5)
    assert sample.stamp == 100.5 and sample.k == 0.0 and core.k == 1
    assert tel.remote_k == 1.0 and tel.lateness == 2e-5
    assert tel.remote_delay == pytest.approx(0.009)
    assert core.admit(msg, arrival=100.02) == 0           # the same message again
    assert core.guard.counts["stale"] == core.guard.counts["duplicate"] == 1
    _, tel = core.tick(1, now=50.001, lateness=0.0)
    assert (tel.rx_rejected, tel.rx_stale) == (0.0, 2.0)   # both refused as not newer
