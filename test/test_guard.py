"""Receiver-side guards: every reason on crafted deliveries, and a lock-step system run on an
asynchronous, randomly interleaved schedule (as the nodes run it) with impairments and with
garbage injected into every input: the guards reject exactly the garbage, never a correct
delivery, and the result is bit for bit the reference simulator's."""
from __future__ import annotations

import math
import random
from collections import deque

import pytest

from teleop_bringup.sim import run_reference
from teleop_bringup.trajectory import Trajectory, columns_equal
from teleop_channel import codec, layouts
from teleop_channel.delay import Inbox
from teleop_channel.guard import DeliveryGuard, SampleGuard, lockstep_guard
from teleop_channel.impairments import ImpairedLine
from teleop_channel.layouts import Delivery, MasterSample
from teleop_master.station import MasterStation
from teleop_scenario.config import load_scenario
from teleop_slave.station import SlaveStation


def ms(k: float) -> MasterSample:
    return MasterSample(k=float(k), t=k * 1e-3, x_m=0.0, v_m=0.0, f_h_hat=0.0, f_e_hat_T=0.0)


def dl(dk: int, k: float, valid: bool = True) -> Delivery:
    return Delivery(dk, valid, ms(k))


# ---- reasons, one by one -----------------------------------------------------------------
def test_lockstep_reasons():
    g = DeliveryGuard(5, max_ahead=10, max_extra_steps=2)
    assert g.admit(dl(4, -1, valid=False), 0)                 # the opening tick
    assert g.admit(dl(5, 0), 0)
    assert g.check(dl(6, 1), 3) is None
    assert g.check(dl(2, -1, valid=False), 3) == "order"
    assert g.admit(dl(6, 1), 3)
    assert g.check(dl(6, 1), 7) == "late"                     # step 6 already computed
    assert g.check(dl(30, 25), 7) == "future"                  # beyond 7 + 10
    assert g.check(dl(10, 1), 7) == "lag"                      # 9 > D + 2
    assert g.check(dl(9, 5), 7) == "lag"                       # 4 < D
    assert g.check(dl(8, 1), 7) == "duplicate"
    assert g.check(dl(7, 0), 7) == "stale"
    assert g.check(Delivery(-1, True, ms(3)), 7) == "mode"
    assert g.check(dl(17, -1, valid=False), 7) is None         # ticks: no index checks
    assert g.filter([dl(8, 3), dl(8, 2), dl(9, 4), dl(1, 0)], 7) == [dl(8, 3), dl(9, 4)]
    assert g.last_reasons == ["stale", "order"]
    assert g.counts["stale"] == g.counts["order"] == 1 and g.rejected == 2
    assert g.accepted == 5 and g.newest == 4.0


def test_realtime_reasons():
    g = DeliveryGuard(50, max_ahead=1000, max_extra_steps=3, mode="realtime")
    rt = lambda k: Delivery(-1, True, ms(k))  # noqa: E731
    assert g.admit(rt(10), 60)
    assert g.check(rt(10), 61) == "duplicate"
    assert g.check(rt(9), 61) == "stale"
    assert g.check(rt(5000), 61) == "future"
    assert g.check(rt(11), 5000) == "late"                     # the backlog after an outage
    assert g.check(Delivery(70, True, ms(11)), 61) == "mode"
    assert g.check(Delivery(-1, False, ms(11)), 61) == "mode"
    assert g.admit(rt(11), 62)


def test_sample_guard():
    g = SampleGuard(sequential=True)
    assert [g.admit(ms(k)) for k in (0, 1, 1, 0, 3, 2)] == [True, True, False, False, False,
                                                               True]
    assert g.counts == {"stale": 1, "duplicate": 1, "future": 1}
    r = SampleGuard(sequential=False, max_ahead=100)
    assert [r.admit(ms(k)) for k in (0, 5, 5, 4, 1e9, 6)] == [True, True, False, False, False,
                                                               True]


# ---- the asynchronous schedule -----------------------------------------------------------
GARBAGE_KINDS = ("layout", "nan", "length", "late", "future", "lag", "duplicate", "negative")


class Side:
    """A plant node's data path: decode, guard, inbox, step as far as ready, publish."""

    def __init__(self, station, rest, layout, guard):
        self.station, self.inbox, self.layout, self.guard = station, Inbox(rest), layout, guard
        self.k, self.rows, self.decode_errors = 0, [], {}

    def receive(self, msg) -> None:
        try:
            deliveries = codec.decode(self.layout, msg)
        except codec.DecodeError as err:
            self.decode_errors[str(err)] = self.decode_errors.get(str(err), 0) + 1
            return
        self.inbox.extend(self.guard.filter(deliveries, self.k))

    def advance(self, n: int, cap: int) -> list:
        out = []
        while self.k < n and self.inbox.ready(self.k) and len(out) < cap:
            sample, tel = self.station.step(self.k, self.inbox.take(self.k))
            out.append(sample)
            self.rows.append(tel)
            self.k += 1
        return out


def garbage(kind: str, layout, side: Side):
    """A message of one kind of garbage for ``side``'s input (encoded like the relay's), or
    None where that kind cannot be made yet (too early in the run)."""
    d_in, g = side.guard.delay, side.guard
    k = side.k
    top = max(g.last_deliver, k)      # a delivery step the guard would still take
    row = layouts.rest_master_sample() if layout is layouts.MASTER_DELIVERY \
        else layouts.rest_slave_sample()

    def one(dk, sample_k, **kw):
        return codec.encode(layout, [Delivery(dk, True, row._replace(k=float(sample_k), **kw))])
    if kind == "layout":
        other = layouts.SLAVE_DELIVERY if layout is layouts.MASTER_DELIVERY \
            else layouts.MASTER_DELIVERY
        other_row = layouts.rest_slave_sample() if other is layouts.SLAVE_DELIVERY \
            else layouts.rest_master_sample()
        return codec.encode(other, [Delivery(top, True, other_row._replace(k=0.0))])
    if kind == "nan":
        return one(top, 0, t=math.nan)
    if kind == "length":
        msg = one(top, 0)
        msg.data = msg.data[:-1]
        return msg
    if kind == "negative":
        return one(top, -7)
    if kind == "future":
        return one(10 ** 9 + d_in, 1e9)
    if kind == "late":          # consistent lag, for a step already computed
        return one(k - 1, k - 1 - d_in) if k - 1 - d_in >= 0 else None
    if kind == "lag":           # stamped far later than its sample allows
        j = top - (d_in + g.max_extra + 1)
        return one(top, j) if j >= 0 else None
    if kind == "duplicate":     # a valid-looking copy of the newest admitted sample
        return one(top, g.newest) if g.newest >= 0 else None
    raise AssertionError(kind)


def run_async(sc, seed: int, garbage_rate: float = 0.0):
    rng = random.Random(seed)
    n = sc.steps
    p = sc.impairments
    to_slave = ImpairedLine(sc.d1, p, 0, layouts.rest_master_sample())
    to_master = ImpairedLine(sc.d2, p, 1, layouts.rest_slave_sample())
    master = Side(MasterStation(sc.master_params()), layouts.rest_slave_sample(),
                  layouts.SLAVE_DELIVERY, lockstep_guard(sc.d2, sc.d1, p.max_extra_steps))
    slave = Side(SlaveStation(sc.slave_params()), layouts.rest_master_sample(),
                 layouts.MASTER_DELIVERY, lockstep_guard(sc.d1, sc.d2, p.max_extra_steps))
    relay_in = {"m": SampleGuard(sequential=True), "s": SampleGuard(sequential=True)}
    q_to_master, q_to_slave = deque(), deque()   # in-order transport (reliable QoS)
    q_to_slave.append(codec.encode(layouts.MASTER_DELIVERY,
                                   to_slave.opening(layouts.rest_master_sample())))
    q_to_master.append(codec.encode(layouts.SLAVE_DELIVERY,
                                    to_master.opening(layouts.rest_slave_sample())))
    injected = {kind: 0 for kind in GARBAGE_KINDS}

    def relay(side_key, samples, line, queue, layout):
        # samples go out encoded and come back decoded, as through a topic
        msg = codec.encode(layouts.MASTER_SAMPLE if side_key == "m" else layouts.SLAVE_SAMPLE,
                           samples)
        got = codec.decode(layouts.MASTER_SAMPLE if side_key == "m" else layouts.SLAVE_SAMPLE,
                           msg)
        out = []
        for s in got:
            if relay_in[side_key].admit(s):
                out += line.send(s)
        if out:
            queue.append(codec.encode(layout, out))

    while master.k < n or slave.k < n:
        choices = []
        if q_to_master:
            choices.append("to_master")
        if q_to_slave:
            choices.append("to_slave")
        if master.inbox.ready(master.k) and master.k < n:
            choices.append("master")
        if slave.inbox.ready(slave.k) and slave.k < n:
            choices.append("slave")
        assert choices, "deadlock"
        what = rng.choice(choices)
        if rng.random() < garbage_rate:
            target = master if rng.random() < 0.5 else slave
            kind = rng.choice(GARBAGE_KINDS)
            msg = garbage(kind, target.layout, target)
            if msg is not None:
                injected[kind] += 1
                target.receive(msg)
        if what == "to_master":
            master.receive(q_to_master.popleft())
        elif what == "to_slave":
            slave.receive(q_to_slave.popleft())
        elif what == "master":
            out = master.advance(n, rng.randint(1, 2 * sc.d2))
            relay("m", out, to_slave, q_to_slave, layouts.MASTER_DELIVERY)
        else:
            out = slave.advance(n, rng.randint(1, 2 * sc.d1))
            relay("s", out, to_master, q_to_master, layouts.SLAVE_DELIVERY)
    return master, slave, injected


SCENARIOS = {
    "perfect": [],
    "impaired": ["channel.impairments.jitter_steps=3", "channel.impairments.reorder=true",
                 "channel.impairments.duplicate_p=0.1", "channel.impairments.duplicate_max_lag=2",
                 "channel.impairments.loss.model=gilbert_elliott",
                 "channel.impairments.loss.p_good_to_bad=0.05",
                 "channel.impairments.loss.p_bad_to_good=0.3", "channel.impairments.seed=2"],
}


@pytest.mark.parametrize("name", list(SCENARIOS))
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_async_lockstep_with_guards_reproduces_the_reference(name, seed):
    sc = load_scenario(duration=0.6, overrides=["channel.T1=0.004", "channel.T2=0.007"]
                       + SCENARIOS[name])
    master, slave, _ = run_async(sc, seed)
    ref = run_reference(sc).trajectory
    got = Trajectory.from_rows(master.rows, slave.rows)
    assert columns_equal(got.master, ref.master) == 0.0
    assert columns_equal(got.slave, ref.slave) == 0.0
    for side in (master, slave):   # only what the channel itself made stale or duplicate
        assert side.guard.counts["late"] == side.guard.counts["future"] == 0
        assert side.guard.counts["lag"] == side.guard.counts["order"] == 0
        assert side.guard.counts["mode"] == 0 and not side.decode_errors


@pytest.mark.parametrize("seed", [3, 4])
def test_garbage_into_a_running_system_is_dropped_and_the_result_is_exact(seed):
    sc = load_scenario(duration=0.6, overrides=["channel.T1=0.004", "channel.T2=0.007"]
                       + SCENARIOS["impaired"])
    clean_m, clean_s, _ = run_async(sc, seed)
    master, slave, injected = run_async(sc, seed, garbage_rate=0.3)
    assert sum(injected.values()) > 100 and all(injected.values())
    ref = run_reference(sc).trajectory
    got = Trajectory.from_rows(master.rows, slave.rows)
    assert columns_equal(got.master, ref.master) == 0.0
    assert columns_equal(got.slave, ref.slave) == 0.0
    decode = sum(sum(s.decode_errors.values()) for s in (master, slave))
    assert decode == injected["layout"] + injected["nan"] + injected["length"] + \
        injected["negative"]
    extra = {r: master.guard.counts[r] + slave.guard.counts[r]
             - clean_m.guard.counts[r] - clean_s.guard.counts[r]
             for r in master.guard.counts}
    assert extra["future"] == injected["future"]
    assert extra["late"] + extra["order"] == injected["late"]
    assert extra["lag"] + extra["duplicate"] == injected["lag"] + injected["duplicate"]
    assert extra["stale"] == extra["mode"] == 0
