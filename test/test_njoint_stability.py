"""Stability for n joints: the linearised 2-DOF loop does not decouple at the held push (so
the two-port criterion does not apply), a one-joint arm does (and its per-joint two-port is
the 1-DOF loop with m = M(q*)), and the time-domain bisection finds the stability edge."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest

from teleop_analysis import njoint_stability as ns
from teleop_analysis.hybrid import LoopModel, SideModel
from teleop_analysis.llewellyn import check
from teleop_plants.arm import inertia_matrix
from teleop_scenario.config import load_scenario, read_yaml, scenario_from_values

CONFIG = Path(__file__).resolve().parents[1] / "config" / "planar2.yaml"


def test_two_link_loop_does_not_decouple_at_the_held_push():
    sc = load_scenario(CONFIG)
    q = ns.operating_point(sc)
    from teleop_plants.arm import tip_position
    from teleop_scenario.arm import arm_params, wall_spec
    wall = wall_spec(sc)
    assert np.allclose(tip_position(arm_params(sc, "slave"), q)[0], wall.x_w - wall.radius)
    c = ns.coupling(sc)
    M = inertia_matrix(arm_params(sc, "slave"), q)
    expected = abs(M[0, 1]) / np.sqrt(M[0, 0] * M[1, 1])
    assert c.sides["slave"]["M_coupling"] == pytest.approx(expected)
    assert not c.decoupled and "M(q*) is not diagonal" in c.reason
    r = ns.report(sc)
    assert r["criterion"].startswith("the two-port criterion does not apply")
    assert [row["joint"] for row in r["ideal_per_joint"]] == ["shoulder", "elbow"]


def _one_joint(gravity: float = 0.0):
    data = read_yaml(CONFIG)
    first = lambda v: [v[0]] if isinstance(v, list) else v   # noqa: E731

    def shrink(node):
        for k, v in node.items():
            if isinstance(v, dict):
                shrink(v)
            elif isinstance(v, list) and k not in ("times", "x", "y", "phases", "solref",
                                                    "solimp"):
                node[k] = first(v)
    for sec in ("master", "slave", "pd", "wave", "tdpa", "robots"):
        shrink(data[sec])
    data["robots"]["joints"] = ["hinge"]
    data["robots"]["q0"] = [0.3]
    data["robots"]["gravity"] = gravity
    return scenario_from_values(copy.deepcopy(data))


def test_one_joint_loop_decouples_and_is_the_1dof_two_port():
    sc = _one_joint()
    q_star = np.array([0.3])
    c = ns.coupling(sc, q_star)
    assert c.decoupled
    model = ns.joint_loop(sc, 0, q_star)
    v = sc.values
    def side(name):
        a, s = v[name]["arm"], v[name]
        m = a["inertia"][0] + a["mass"][0] * a["com"][0] ** 2      # about the joint
        return SideModel(m=m, c=a["damping"][0], m_hat=m, c_hat=a["damping"][0], obs_m_hat=m,
                         obs_c_hat=a["damping"][0], L=s["observer"]["gain"][0],
                         m_bar=s["impedance"]["m_bar"][0], c_bar=s["impedance"]["c_bar"][0],
                         k_bar=s["impedance"]["k_bar"][0], k_g=s["sliding"]["k_g"][0],
                         phi=s["sliding"]["phi"][0])
    by_hand = LoopModel(side("master"), side("slave"), kp=1.0, kf=1.0, T1=0.05, T2=0.05,
                        controller="smc", dt=0.001)
    assert model.master.m == pytest.approx(by_hand.master.m, rel=1e-12)
    assert model.slave.m == pytest.approx(by_hand.slave.m, rel=1e-12)
    got = ns.per_joint_llewellyn(sc, "derived", q_star=q_star, points=400)
    ref = check(by_hand, "derived", points=400)
    assert got[0]["absolutely_stable"] == bool(ref.absolutely_stable)
    assert got[0]["eta_min"] == pytest.approx(float(ref.eta_min), rel=1e-9)
    # with gravity and a scaled model the gravity stiffness stays, but a 1 × 1 matrix is diagonal
    assert ns.coupling(_one_joint(9.81), q_star).decoupled


def test_time_domain_bisection_finds_the_edge(monkeypatch):
    sc = load_scenario(CONFIG)
    calls = []

    def fake(scenario, d):
        calls.append(d)
        return d <= 137, "stable" if d <= 137 else "lost contact"
    monkeypatch.setattr(ns, "bounded_run", fake)
    r = ns.max_delay_time_domain(sc, lo=0.001, hi=0.5, tol=0.002)
    assert r.bracket[0] <= 0.137 < r.bracket[1] and r.bracket[1] - r.bracket[0] <= 0.002 + 1e-12
    assert r.max_delay == pytest.approx(r.bracket[0])
    assert len(calls) <= 12
    assert ns.max_delay_time_domain(sc, lo=0.2, hi=0.5).max_delay is None


def test_time_domain_judge_uses_the_held_window_and_the_criteria():
    """The bisection's judge accepts a run that holds the push, and rejects one that loses
    contact in the held window, one that oscillates there, and one that never touches; an
    impact bounce alone is not a loss of contact (synthetic traces, teleop_runs.phases)."""
    from arm_traces import SYN, follows_path, synthetic_arm_run
    from teleop_runs.kinds import compute_metrics
    sc = load_scenario(CONFIG, overrides=SYN)

    def judge(f):
        cols = synthetic_arm_run(sc, f)
        mode, why = ns.verdict(compute_metrics(cols, sc), cols, sc)
        return mode == "", why

    def bounce(t):
        return np.where((t >= 10.2) & (t < 10.25), 0.0, follows_path(t))

    def lost(t):       # off the wall for 50 ms of every second from 20 s: never settles
        return np.where((t >= 20.0) & (t % 1.0 < 0.05), 0.0, follows_path(t))

    def oscillates(t):
        return follows_path(t) * (1.0 + 0.5 * np.sin(2 * np.pi * 3.0 * t))
    assert judge(follows_path)[0] and judge(bounce)[0]
    ok, why = judge(lost)
    assert not ok and "sustained contact" in why
    ok, why = judge(oscillates)
    assert not ok and "oscillation" in why
    assert judge(lambda t: np.zeros_like(t)) == (False, "no contact")
