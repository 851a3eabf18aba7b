"""Channel impairments: a perfect channel is exactly a DelayLine; seeded jitter, reordering,
loss (Bernoulli, Gilbert-Elliott) and duplicates keep the lock-step protocol's invariants;
the real-time counterpart makes the same decisions; the scenario schema validates them."""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from teleop_runs.sim import run_reference
from teleop_runs.trajectory import Trajectory, max_column_difference
from teleop_channel.delay import DelayLine, Inbox
from teleop_channel.impairments import (ImpairedLine, ImpairmentParams, ImpairmentProcess,
                                        LossParams, RealtimeImpairer, stream_seed)
from teleop_channel.impairments import impairment_params as scenario_impairments
from teleop_plants.layouts import MasterSample, rest_master_sample, rest_slave_sample
from teleop_master.station import MasterStation, master_params
from teleop_scenario.config import ConfigError, Scenario, load_scenario
from teleop_slave.station import SlaveStation, slave_params


def sample(k: int) -> MasterSample:
    return MasterSample(k=float(k), t=k * 1e-3, x_m=0.01 * k, v_m=1.0, f_h_hat=0.5,
                        f_e_hat_T=0.25, stamp=100.0 + k * 1e-3)


def params(**kw) -> ImpairmentParams:
    loss = kw.pop("loss", None)
    return ImpairmentParams(loss=loss or LossParams(), **kw)


def run_line(line: ImpairedLine, n: int) -> list[list]:
    """The deliveries returned by each call: [opening, send(0), send(1), ...]."""
    calls = [line.opening(rest_master_sample())]
    for k in range(n):
        calls.append(line.send(sample(k)))
    return calls


# ---- a perfect channel is the DelayLine ---------------------------------------------------
@pytest.mark.parametrize("d", [1, 2, 7, 50])
def test_all_off_is_exactly_the_delay_line(d):
    line, ref = ImpairedLine(d, ImpairmentParams(), 0), DelayLine(d)
    assert not line.enabled
    assert line.opening(rest_master_sample()) == [ref.opening(rest_master_sample())]
    for k in range(300):
        assert line.send(sample(k)) == [ref.send(sample(k))]
    assert line.counts.as_dict() == dict(sent=300, lost=0, jittered=0, reordered=0,
                                         duplicated=0, ticks=0)


def test_zero_probabilities_are_off():
    p = params(loss=LossParams(model="bernoulli", p=0.0), duplicate_p=0.0)
    assert not p.enabled
    ge = LossParams(model="gilbert_elliott", p_good_to_bad=0.0, loss_good=0.0)
    assert not params(loss=ge).enabled


def reference_with_delay_lines(sc, n):
    """The simulator as it was before impairments: DelayLine + Inbox, no safe state."""
    master, slave = MasterStation(master_params(sc)), SlaveStation(slave_params(sc))
    to_slave, to_master = DelayLine(sc.d1), DelayLine(sc.d2)
    si, mi = Inbox(rest_master_sample()), Inbox(rest_slave_sample())
    si.add(to_slave.opening(rest_master_sample()))
    mi.add(to_master.opening(rest_slave_sample()))
    m_rows, s_rows = [], []
    for k in range(n):
        m, mt = master.step(k, mi.take(k))
        si.add(to_slave.send(m))
        s, st_ = slave.step(k, si.take(k))
        mi.add(to_master.send(s))
        m_rows.append(mt)
        s_rows.append(st_)
    return Trajectory.from_rows(m_rows, s_rows)


@pytest.mark.parametrize("controller", ["impedance", "smc"])
def test_simulator_unchanged_when_impairments_are_off(controller):
    sc = load_scenario(controller=controller, duration=3.0,
                       overrides=["channel.T1=0.004", "channel.T2=0.007"])
    got = run_reference(sc).trajectory
    ref = reference_with_delay_lines(sc, sc.steps)
    assert max_column_difference(got.master, ref.master) == 0.0
    assert max_column_difference(got.slave, ref.slave) == 0.0


# ---- the protocol's invariants under every impairment ----------------------------------
loss_models = st.one_of(
    st.just(LossParams()),
    st.builds(LossParams, model=st.just("bernoulli"), p=st.floats(0, 1)),
    st.builds(LossParams, model=st.just("gilbert_elliott"), p_good_to_bad=st.floats(0, 1),
              p_bad_to_good=st.floats(0, 1), loss_good=st.floats(0, 1),
              loss_bad=st.floats(0, 1)))
impairment_params = st.builds(
    ImpairmentParams, seed=st.integers(0, 2 ** 32), jitter_steps=st.integers(0, 6),
    reorder=st.booleans(), loss=loss_models, duplicate_p=st.floats(0, 1),
    duplicate_max_lag=st.integers(1, 4))


@settings(max_examples=150, deadline=None)
@given(p=impairment_params, d=st.integers(1, 6), direction=st.integers(0, 1))
def test_deliveries_keep_the_lockstep_invariants(p, d, direction):
    n = 120
    line = ImpairedLine(d, p, direction)
    calls = run_line(line, n)
    flat = [x for c in calls for x in c]
    # nondecreasing deliver_k over the whole stream
    assert all(a.deliver_k <= b.deliver_k for a, b in zip(flat, flat[1:]))
    # after sample k everything up to k + D is out and something is stamped k + D exactly
    for k, c in enumerate(calls[1:]):
        assert c and c[-1].deliver_k == k + d
        assert all(x.deliver_k <= k + d for x in c)
    valid = [x for x in flat if x.valid]
    for x in valid:
        assert d <= x.deliver_k - x.sample.k <= d + p.max_extra_steps
    held_back = line.flush()
    delivered = valid + held_back
    counts = line.counts
    originals = {}
    for x in delivered:
        originals.setdefault(int(x.sample.k), []).append(x.deliver_k)
    assert counts.sent == n
    assert len(originals) == n - counts.lost
    assert len(delivered) == n - counts.lost + counts.duplicated
    if not p.reorder:
        firsts = [min(v) for _, v in sorted(originals.items())]
        assert firsts == sorted(firsts)
        assert counts.reordered == 0
    if not p.enabled:
        assert len(flat) == n + 1 and not held_back


@settings(max_examples=60, deadline=None)
@given(p=impairment_params, d=st.integers(1, 5))
def test_receiver_uses_the_newest_delivered_sample(p, d):
    """The Inbox fed by an ImpairedLine: at step k it holds the newest sample stamped <= k,
    and it may compute exactly the steps the perfect channel allows."""
    n = 80
    line = ImpairedLine(d, p, 0)
    inbox = Inbox(rest_master_sample())
    inbox.extend(line.opening(rest_master_sample()))
    stamped = []
    for k in range(n):
        out = line.send(sample(k))
        inbox.extend(out)
        stamped += [x for x in out if x.valid]
        assert inbox.horizon == k + d
        j = k - d + 1          # a step the receiver could compute now (lock-step lookahead)
        if j >= 0:
            newest = max((x.sample.k for x in stamped if x.deliver_k <= j), default=-1.0)
            assert inbox.take(j).k == newest


def test_loss_becomes_a_tick_and_the_receiver_holds():
    p = params(loss=LossParams(model="bernoulli", p=0.5), seed=3)
    line = ImpairedLine(2, p, 0)
    inbox = Inbox(rest_master_sample())
    inbox.extend(line.opening(rest_master_sample()))
    lost = []
    for k in range(200):
        out = line.send(sample(k))
        assert len(out) == 1 and out[0].deliver_k == k + 2
        if not out[0].valid:
            lost.append(k)
            assert out[0].sample == rest_master_sample()
        inbox.extend(out)
    assert len(lost) == line.counts.lost == line.counts.ticks
    assert 70 < len(lost) < 130
    for k in lost:
        if k - 1 not in lost and k >= 1:    # held: the previous sample
            assert inbox.take(k + 2).k == k - 1


# ---- statistics ------------------------------------------------------------------------
def lost_pattern(p: ImpairmentParams, n: int, direction: int = 0) -> np.ndarray:
    proc = ImpairmentProcess(p, direction)
    return np.array([proc.draw().lost for _ in range(n)])


def test_bernoulli_loss_rate():
    lost = lost_pattern(params(loss=LossParams(model="bernoulli", p=0.1)), 40000)
    assert abs(lost.mean() - 0.1) < 0.01


def bursts(lost: np.ndarray) -> list[int]:
    out, run = [], 0
    for x in lost:
        if x:
            run += 1
        elif run:
            out.append(run)
            run = 0
    return out


def test_gilbert_elliott_is_bursty():
    ge = LossParams(model="gilbert_elliott", p_good_to_bad=0.01, p_bad_to_good=0.2,
                    loss_good=0.0, loss_bad=1.0)
    lost = lost_pattern(params(loss=ge), 60000)
    assert abs(lost.mean() - ge.stationary_loss()) < 0.015       # 0.0476
    b = bursts(lost)
    assert abs(np.mean(b) - 1 / 0.2) < 0.8                       # geometric, mean 5
    # the same loss rate independently: bursts of mean ~1
    indep = lost_pattern(params(loss=LossParams(model="bernoulli",
                                                p=ge.stationary_loss())), 60000)
    assert np.mean(bursts(indep)) < 1.2


def test_jitter_is_uniform_in_whole_samples():
    p = params(jitter_steps=3, reorder=True, seed=11)
    line = ImpairedLine(5, p, 1)
    run_line(line, 20000)
    proc = ImpairmentProcess(p, 1)
    extra = np.array([proc.draw().jitter for _ in range(20000)])
    counts = np.bincount(extra, minlength=4)
    assert set(np.unique(extra)) == {0, 1, 2, 3}
    assert np.all(np.abs(counts / 20000 - 0.25) < 0.02)
    assert line.counts.jittered == int((extra > 0).sum())
    assert line.counts.reordered > 1000


def test_duplicates_come_later_and_are_counted():
    p = params(duplicate_p=0.2, duplicate_max_lag=3, seed=5)
    line = ImpairedLine(4, p, 0)
    flat = [x for c in run_line(line, 5000) for x in c if x.valid] + line.flush()
    by_k: dict[float, list[int]] = {}
    for x in flat:
        by_k.setdefault(x.sample.k, []).append(x.deliver_k)
    copies = {k: v for k, v in by_k.items() if len(v) > 1}
    assert len(copies) == line.counts.duplicated
    assert abs(len(copies) / 5000 - 0.2) < 0.02
    assert all(len(v) == 2 and 1 <= v[1] - v[0] <= 3 for v in copies.values())
    assert {v[1] - v[0] for v in copies.values()} == {1, 2, 3}


# ---- seeds -------------------------------------------------------------------------------
def test_seeded_streams_are_reproducible_and_independent():
    ge = LossParams(model="gilbert_elliott", p_good_to_bad=0.05, p_bad_to_good=0.3)
    base = params(loss=ge, seed=42)
    a = lost_pattern(base, 5000)
    assert np.array_equal(a, lost_pattern(base, 5000))
    assert not np.array_equal(a, lost_pattern(base, 5000, direction=1))
    assert not np.array_equal(a, lost_pattern(replace(base, seed=43), 5000))
    # switching other impairments on does not change which samples are lost
    assert np.array_equal(a, lost_pattern(replace(base, jitter_steps=4, duplicate_p=0.5),
                                          5000))
    assert stream_seed(42, 0, "loss") == stream_seed(42, 0, "loss") != stream_seed(42, 1, "loss")


# ---- the real-time counterpart ----------------------------------------------------------
def test_realtime_impairer_makes_the_same_decisions():
    p = params(loss=LossParams(model="bernoulli", p=0.2), jitter_steps=3, duplicate_p=0.1,
               seed=9)
    dt, delay = 1e-3, 0.05
    rt = RealtimeImpairer(p, 0, dt, delay)
    proc = ImpairmentProcess(p, 0)
    last_release = -math.inf
    lost = 0
    for k in range(3000):
        s = sample(k)
        fate, decision = proc.draw(), rt.decide(s)
        assert decision.drop == fate.lost
        if fate.lost:
            lost += 1
            assert decision.extra_delays == ()
            continue
        release = s.stamp + delay + decision.extra_delays[0]
        assert release >= last_release - 1e-12       # monotone without reordering
        assert decision.extra_delays[0] >= fate.jitter * dt - 1e-12
        last_release = release
        assert len(decision.extra_delays) == 1 + len(fate.duplicate_lags)
        for lag, extra in zip(fate.duplicate_lags, decision.extra_delays[1:]):
            assert extra == pytest.approx(decision.extra_delays[0] + lag * dt)
    assert rt.counts.lost == lost and rt.counts.sent == 3000
    assert 450 < lost < 750


def test_realtime_impairer_off_and_reorder_counting():
    rt = RealtimeImpairer(ImpairmentParams(), 0, 1e-3, 0.05)
    assert rt.decide(sample(0)) == (False, (0.0,))
    rt2 = RealtimeImpairer(params(jitter_steps=2, reorder=True), 0, 1e-3, 0.05)
    for k in (0, 2, 1, 1, 3):
        rt2.released(float(k))
    assert rt2.counts.reordered == 1      # 1 after 2; the second 1 is a copy


# ---- the scenario ------------------------------------------------------------------------
def test_scenario_defaults_are_off_and_typed():
    sc = load_scenario()
    assert scenario_impairments(sc) == ImpairmentParams()
    assert not scenario_impairments(sc).enabled
    assert sc.watchdog_timeout == 0.1 and sc.watchdog_in_lockstep is False
    flat = sc.to_flat()
    assert isinstance(flat["channel.impairments.seed"], int)
    assert isinstance(flat["channel.impairments.jitter_steps"], int)
    assert flat["channel.impairments.reorder"] is False
    assert flat["channel.impairments.loss.model"] == "none"
    assert isinstance(flat["channel.impairments.loss.p"], float)
    assert Scenario.from_flat(flat).to_flat() == flat


def test_scenario_overrides():
    sc = load_scenario(overrides=[
        "channel.impairments.loss.model=gilbert_elliott", "channel.impairments.loss.loss_bad=1",
        "channel.impairments.loss.p_good_to_bad=0.01", "channel.impairments.jitter_steps=2.0",
        "channel.impairments.reorder=true", "channel.impairments.seed=7",
        "watchdog.in_lockstep=true", "watchdog.timeout=0.05"])
    p = scenario_impairments(sc)
    assert p.loss.model == "gilbert_elliott" and p.loss.loss_bad == 1.0
    assert isinstance(p.loss.loss_bad, float)
    assert p.jitter_steps == 2 and isinstance(sc.values["channel"]["impairments"]
                                              ["jitter_steps"], int)
    assert p.reorder and p.seed == 7 and p.enabled
    assert sc.watchdog_in_lockstep and sc.watchdog_timeout == 0.05
    assert scenario_impairments(Scenario.from_flat(sc.to_flat())) == p


@pytest.mark.parametrize("item,message", [
    ("channel.impairments.loss.p=1.5",
     "channel.impairments.loss.p = 1.5: must be a probability in [0, 1]"),
    ("channel.impairments.duplicate_p=-0.1",
     "channel.impairments.duplicate_p = -0.1: must be a probability in [0, 1]"),
    ("channel.impairments.jitter_steps=1.5",
     "channel.impairments.jitter_steps = 1.5: expected an integer"),
    ("channel.impairments.jitter_steps=-1", "channel.impairments.jitter_steps = -1: must be >= 0"),
    ("channel.impairments.seed=true", "channel.impairments.seed = True: expected an integer"),
    ("channel.impairments.reorder=1", "channel.impairments.reorder = 1: expected true or false"),
    ("channel.impairments.loss.model=bursty",
     "channel.impairments.loss.model = 'bursty': must be one of none, bernoulli, "
     "gilbert_elliott"),
    ("channel.impairments.duplicate_max_lag=0",
     "channel.impairments.duplicate_max_lag = 0: must be >= 1"),
    ("watchdog.timeout=0", "watchdog.timeout = 0: must be > 0"),
    ("channel.impairments.loss.p=nan", "channel.impairments.loss.p = nan: must be finite"),
])
def test_scenario_refuses_bad_impairments(item, message):
    with pytest.raises(ConfigError) as err:
        load_scenario(overrides=[item])
    assert str(err.value).startswith(message)


# ---- the simulator with impairments ------------------------------------------------------
def impaired(duration=2.0, **sets) -> Scenario:
    over = ["channel.T1=0.01", "channel.T2=0.01"] + [
        f"channel.impairments.{k}={v}" for k, v in sets.items()]
    return load_scenario(duration=duration, overrides=over)


def test_impaired_simulation_is_deterministic_and_counted():
    sc = impaired(**{"jitter_steps": 3, "reorder": "true", "duplicate_p": 0.1,
                     "loss.model": "bernoulli", "loss.p": 0.05, "seed": 1})
    a, b = run_reference(sc), run_reference(sc)
    assert max_column_difference(a.trajectory.master, b.trajectory.master) == 0.0
    assert max_column_difference(a.trajectory.slave, b.trajectory.slave) == 0.0
    f = a.faults["master_to_slave"]
    assert f["sent"] == sc.steps
    assert 0.03 * sc.steps < f["lost"] < 0.07 * sc.steps
    assert f["duplicated"] > 0 and f["reordered"] > 0 and f["jittered"] > 0
    assert f["rx_stale"] >= f["reordered"]
    assert not a.diverged
    perfect = run_reference(load_scenario(duration=2.0, overrides=[
        "channel.T1=0.01", "channel.T2=0.01"]))
    assert max_column_difference(a.trajectory.slave, perfect.trajectory.slave) > 0.0
