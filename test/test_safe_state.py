"""The safe state of each station (what the watchdog switches on) and the watchdog itself."""
from __future__ import annotations

import math

import numpy as np
import pytest

from teleop_plants.layouts import MasterSample, SlaveSample
from teleop_channel.watchdog import Transition, Watchdog
from teleop_master.station import MasterStation, master_params
from teleop_scenario.config import load_scenario
from teleop_slave.station import SlaveStation, slave_params

SC = load_scenario(overrides=["channel.T1=0.01", "channel.T2=0.01"])
DT = SC.dt


# ---- master: no force feedback -----------------------------------------------------------
def slave_sample(k: int, f: float) -> SlaveSample:
    return SlaveSample(k=float(k), t=k * DT, x_s=0.3, v_s=0.1, f_e_hat=f)


@pytest.mark.parametrize("controller", ["impedance", "smc"])
def test_master_in_safe_state_feels_no_force(controller):
    sc = load_scenario(controller=controller)
    safe, free = MasterStation(master_params(sc)), MasterStation(master_params(sc))
    for k in range(3000):
        s_safe, t_safe = safe.step(k, slave_sample(max(k - 10, 0), 5.0), safe=True)
        s_free, t_free = free.step(k, slave_sample(max(k - 10, 0), 0.0))
        assert s_safe.f_e_hat_T == 0.0 and t_safe.f_e_hat_T == 0.0     # echo 0 too
        assert t_safe.safe == 1.0 and t_free.safe == 0.0
        assert s_safe == s_free and t_safe._replace(safe=0.0) == t_free   # = no force at all
    assert safe.state == free.state
    # and the force is felt again at the first step that is not safe
    _, tel = safe.step(3000, slave_sample(2990, 5.0))
    assert tel.f_e_hat_T == 5.0


# ---- slave: holds its position -----------------------------------------------------------
def moving_master(k: int, delay: int = 10) -> MasterSample:
    """The master as the slave receives it: a 0.5 rad, 1 Hz sinusoid, delayed."""
    j = max(k - delay, 0)
    t = j * DT
    w = 2 * math.pi
    return MasterSample(k=float(j), t=t, x_m=0.5 * math.sin(w * t), v_m=0.5 * w * math.cos(w * t),
                        f_h_hat=0.2 * math.sin(w * t), f_e_hat_T=0.0)


def run_slave(controller: str, n: int, safe_from: int, safe_to: int | None = None):
    """A slave in free space (the wall moved away) fed by the moving master; safe in
    safe_from .. safe_to - 1."""
    sc = load_scenario(controller=controller, overrides=["wall.x_w=5.0"])
    st = SlaveStation(slave_params(sc))
    rows, integrals = [], []
    for k in range(n):
        safe = safe_from <= k < (safe_to if safe_to is not None else n)
        _, tel = st.step(k, moving_master(k), safe=safe)
        rows.append(tel)
        integrals.append(st.law.integral)
    return st, rows, integrals


@pytest.mark.parametrize("controller", ["impedance", "smc"])
def test_slave_in_safe_state_holds_its_position_while_the_master_moves(controller):
    entry = 1200                     # moving at about 1.6 rad/s then
    st, rows, integrals = run_slave(controller, 4000, entry)
    x = np.array([r.x_s for r in rows])
    hold = x[entry]
    assert abs(rows[entry].v_s) > 0.5                            # it was moving
    assert st.law.hold == hold
    assert np.max(np.abs(x[entry:] - hold)) < 0.05               # stops within 0.05 rad
    assert np.max(np.abs(x[entry + 500:] - hold)) < 1e-3         # and settles on x_hold
    assert abs(rows[-1].v_s) < 1e-3
    master = np.array([moving_master(k).x_m for k in range(4000)])
    assert np.ptp(master[entry:]) > 0.9                          # while the master moved
    for r in rows[entry:]:
        assert r.a_m_T == r.f_h_hat_T == r.f_e_hat_TT == r.switching == 0.0
        assert r.x_m_T == hold / SC.kp and r.v_m_T == 0.0
        assert r.x_tilde == r.x_s - hold
    assert len(set(integrals[entry:])) == 1                       # the integral is frozen


def test_slave_leaves_the_safe_state_and_tracks_again():
    st, rows, _ = run_slave("smc", 5000, 1000, 2000)
    assert st.law.hold is None
    err = np.array([r.x_s - SC.kp * moving_master(k).x_m for k, r in enumerate(rows)])
    assert np.max(np.abs(err[1000:2000])) > 0.3       # left behind while safe
    assert np.max(np.abs(err[3000:])) < 0.02           # tracking again afterwards
    assert all(r.x_m_T == moving_master(k).x_m for k, r in enumerate(rows) if k >= 2000)


def test_slave_in_safe_state_against_the_wall_stays_bounded():
    sc = load_scenario(controller="smc", overrides=["wall.x_w=0.2"])
    st = SlaveStation(slave_params(sc))
    push = MasterSample(k=0.0, t=0.0, x_m=0.4, v_m=0.0, f_h_hat=0.0, f_e_hat_T=0.0)
    for k in range(2000):                              # pushed into the wall, then safe
        _, tel = st.step(k, push._replace(k=float(k)), safe=k >= 1000)
    assert tel.x_s > 0.2 and tel.f_e > 0.0             # still in contact, at rest
    assert abs(tel.v_s) < 1e-3 and abs(tel.x_s - st.law.hold) < 0.01
    assert abs(tel.f_e) < 5.0


# ---- the watchdog ------------------------------------------------------------------------
def test_watchdog_enters_after_the_timeout_and_leaves_on_new_data():
    wd = Watchdog(0.1, start=0.0)
    assert not wd.observe(0.05, -1.0)          # the rest sample is not news
    assert not wd.observe(0.1, -1.0)
    assert wd.observe(0.1001, -1.0)            # nothing for more than 0.1 s
    assert not wd.observe(0.2, 5.0)            # the link is back
    assert not wd.observe(0.29, 5.0)
    assert wd.observe(0.31, 5.0)               # the same sample again is no news
    assert wd.observe(0.35, 4.0)               # nor an older one
    assert not wd.observe(0.4, 6.0)
    assert wd.entries == 2
    assert [t.safe for t in wd.transitions] == [True, False, True, False]
    assert wd.transitions[0] == Transition(0.1001, True, pytest.approx(0.1001))
    assert wd.transitions[1].silence == pytest.approx(0.2 - 0.1001)
    assert wd.safe_steps == 3


def test_lockstep_watchdog_counts_whole_steps_from_the_first_possible_delivery():
    wd = Watchdog.for_lockstep(0.1, 0.001, delay_steps=20)
    assert wd.timeout == 100
    states = [wd.observe(k, -1.0) for k in range(125)]
    assert states.index(True) == 121            # armed at step 20, silent for > 100 steps
    assert not wd.observe(125, 0.0)
    with pytest.raises(ValueError):
        Watchdog(0.0)


def test_simulator_applies_the_watchdog_in_lockstep_when_asked():
    sets = ["channel.T1=0.01", "channel.T2=0.01", "watchdog.in_lockstep=true",
            "channel.impairments.loss.model=gilbert_elliott",
            "channel.impairments.loss.p_good_to_bad=0.0005",
            "channel.impairments.loss.p_bad_to_good=0.002",
            "channel.impairments.seed=4"]
    from teleop_runs.sim import run_reference
    res = run_reference(load_scenario(duration=20.0, overrides=sets))
    f = res.faults
    assert f["slave_watchdog"]["entries"] >= 1 and f["master_watchdog"]["entries"] >= 1
    assert int(res.trajectory.slave["safe"].sum()) == f["slave_watchdog"]["safe_steps"] > 0
    tr = f["slave_watchdog"]["transitions"]
    assert tr[0][1] is True and tr[-1][1] is False         # entered and recovered
    s = res.trajectory.slave
    k0, k1 = tr[0][0], tr[1][0]
    assert np.max(np.abs(s["x_s"][k0:k1] - s["x_s"][k0])) < 0.05
    m = res.trajectory.master
    assert np.all(m["f_e_hat_T"][res.trajectory.master["safe"] == 1.0] == 0.0)
    assert not res.diverged
    # off (the default): the same losses, no safe state
    off = run_reference(load_scenario(duration=20.0, overrides=sets[:2] + sets[3:]))
    assert "slave_watchdog" not in off.faults and not off.trajectory.slave["safe"].any()
