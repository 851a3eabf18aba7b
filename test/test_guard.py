"""Receiver-side guards: every reason on crafted deliveries, and a lock-step system run on an
asynchronous, randomly interleaved schedule (as the nodes run it) with impairments and with
garbage injected into every input: the guards reject exactly the garbage, never a correct
delivery, and the result is bit for bit the reference simulator's."""
from __future__ import annotations

import pytest

from teleop_bringup.faults.pure import control_difference, run_lockstep_async
from teleop_runs.sim import run_reference
from teleop_runs.trajectory import Trajectory, max_column_difference
from teleop_channel.guard import DeliveryGuard, SampleGuard
from teleop_plants.layouts import Delivery, MasterSample
from teleop_scenario.config import load_scenario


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
# the nodes' data path on an asynchronous schedule (shared with the fault matrix)
run_async = run_lockstep_async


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
    # the receivers' counters (rx_stale) count when deliveries arrive, which the schedule
    # decides; every other column is the reference's, and without impairments all are
    assert control_difference(got, ref) == 0.0
    if name == "perfect":
        assert max_column_difference(got.master, ref.master) == 0.0
        assert max_column_difference(got.slave, ref.slave) == 0.0
    for side in (master, slave):   # only what the channel itself made stale or duplicate
        assert side.guard.counts["late"] == side.guard.counts["future"] == 0
        assert side.guard.counts["lag"] == side.guard.counts["order"] == 0
        assert side.guard.counts["mode"] == 0 and not side.decode_errors


@pytest.mark.parametrize("seed", [3, 4])
def test_garbage_into_a_running_system_is_dropped_and_the_result_is_exact(seed):
    sc = load_scenario(duration=0.6, overrides=["channel.T1=0.004", "channel.T2=0.007"]
                       + SCENARIOS["impaired"])
    master, slave, injected = run_async(sc, seed, garbage_rate=0.3)
    assert sum(injected.values()) > 100 and all(injected.values())
    ref = run_reference(sc).trajectory
    got = Trajectory.from_rows(master.rows, slave.rows)
    assert control_difference(got, ref) == 0.0
    # the garbage refused is counted in the telemetry, as the nodes count it
    assert max(got.master["rx_rejected"]) > 0 and max(got.slave["rx_rejected"]) > 0
    by_kind: dict[str, set] = {}
    for (kind, how), n in master.garbage_outcomes.items():
        assert len(how) == 1 and how[0] != "ADMITTED", (kind, how)   # rejected, once
        by_kind.setdefault(kind, set()).add(how[0])
    for kind in ("layout", "nan", "length", "negative"):
        assert by_kind[kind] == {"codec"}
    assert by_kind["future"] == {"future"}
    assert by_kind["late"] <= {"late", "order"}
    assert by_kind["lag"] | by_kind["duplicate"] <= {"lag", "duplicate"}
