"""The Z-width searches of a study (the stiffest wall held, the impedance felt in free
space and against the wall) on tiny specs, their bad input, and the Z-width and
stiffness-discrimination documents on rows with known answers."""
from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from helpers import assert_spec_refused

from teleop_scenario.config import load_scenario
from teleop_runs.sim import run_reference

from teleop_analysis.compare.measures import failure_mode
from teleop_analysis.h1 import COHERENCE_MIN
from teleop_analysis.report.transparency import AGREEMENT, analytic_for
from teleop_analysis.study import discrimination_doc, impedance, zwidth_doc
from teleop_analysis.study.engine import StudyResult, run_study
from teleop_analysis.study.spec import spec_from_mapping

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "config" / "paper.yaml"
SHORT = ["duration=2", "path.t_rise=0.1", "path.rise_time=0.8", "path.t_fall=1.5",
         "path.fall_time=0.3"]


def test_wall_bisection_brackets_a_known_limit(monkeypatch):
    """A criterion that passes up to k_w = 2000 N·m/rad: the search brackets it to its
    resolution, with the limit and the floor tried first."""
    tried = []

    def fake_run(sc):
        tried.append(sc.wall.k_w)
        return SimpleNamespace(trajectory=SimpleNamespace(table=lambda: None),
                               diverged=False, scenario=sc)
    monkeypatch.setattr(impedance, "run_reference", fake_run)
    monkeypatch.setattr(impedance, "failure_mode",
                        lambda table, sc, diverged: "" if sc.wall.k_w <= 2000 else "osc")
    data = load_scenario(CONFIG).values
    r = impedance.max_wall_stiffness(data, {"min": 100.0, "max": 1e6, "resolution": 0.1})
    assert tried[:2] == [1e6, 100.0]
    assert r["ok_kw"] <= 2000 < r["fail_kw"] and r["fail_mode"] == "osc"
    assert math.log10(r["fail_kw"] / r["ok_kw"]) <= 0.1 + 0.01     # three figures
    assert r["runs"] == len(tried) == len(set(tried))
    every = impedance.max_wall_stiffness(data, {"min": 100.0, "max": 1500.0,
                                                "resolution": 0.1})
    assert every["ok_kw"] == 1500.0 and every["fail_kw"] is None
    monkeypatch.setattr(impedance, "failure_mode", lambda table, sc, diverged: "lost")
    none = impedance.max_wall_stiffness(data, {"min": 100.0, "max": 1e6, "resolution": 0.1})
    assert none["ok_kw"] is None and none["fail_kw"] == 100.0 and none["fail_mode"] == "lost"


def test_wall_search_on_the_simulator_is_the_criterion(tmp_path):
    spec = spec_from_mapping({
        "scenario": str(CONFIG), "set": ["controller=pd", *SHORT],
        "axes": {"round_trip": [0.02, 0.1]}, "metrics": [],
        "search": {"max_wall_stiffness": {"min": 100, "max": 1e6, "resolution": 0.5}}})
    res = run_study(spec, cache=tmp_path)
    for rt, row in zip((0.02, 0.1), res.rows):
        assert row["status"] == "ok", row["reason"]
        ok, fail = row["max_wall_stiffness_ok_kw"], row["max_wall_stiffness_fail_kw"]
        for k, passes in ((ok, True), (fail, False)):
            if k is None:
                continue
            sc = load_scenario(CONFIG, overrides=[
                "controller=pd", *SHORT, f"channel.T1={rt / 2!r}", f"channel.T2={rt / 2!r}",
                f"wall.k_w={k!r}"])
            run = run_reference(sc)
            got = failure_mode(run.trajectory.table(), sc, run.diverged)
            assert (got == "") is passes, (rt, k, got)
            if not passes:
                assert got == row["max_wall_stiffness_fail_mode"]


def test_free_space_impedance_is_h11_and_differs_from_the_wall(tmp_path):
    """impedance in free space: the measured Z_t is the analytic h11 at every coherent tone;
    against the wall the same point feels another, larger impedance at 0.25 Hz."""
    spec = spec_from_mapping({
        "scenario": str(CONFIG), "set": ["controller=impedance", *SHORT],
        "axes": {"wall.k_w": [1000.0]}, "metrics": [],
        "search": {"free_space_impedance": None, "wall_impedance": None}})
    row = run_study(spec, cache=tmp_path).rows[0]
    assert row["status"] == "ok", row["reason"]
    fs, wz = "free_space_impedance_", "wall_impedance_"
    assert row[fs + "in_contact"] is False and row[wz + "in_contact"] is True
    assert row[fs + "coherent"] == len(impedance.TONES_HZ)
    sc = load_scenario(CONFIG, overrides=["controller=impedance", *SHORT])
    for hz in impedance.TONES_HZ:
        h11 = abs(analytic_for(sc, "free_space", np.array([2 * math.pi * hz]))[0])
        assert abs(row[f"{fs}abs_{hz:g}hz"] - h11) <= AGREEMENT * h11, hz
    assert row[fs + "h11_abs_low"] == pytest.approx(
        abs(analytic_for(sc, "free_space", np.array([2 * math.pi * 0.25]))[0]))
    coherent = [row[f"{fs}abs_{hz:g}hz"] for hz in impedance.TONES_HZ
                if row[f"{fs}coh_{hz:g}hz"] >= COHERENCE_MIN]
    assert row[fs + "abs_min"] == min(coherent)
    assert row[wz + "abs_0.25hz"] > 5 * row[fs + "abs_0.25hz"]
    assert row[wz + "ze_abs_low"] == pytest.approx(abs(1.0 + 1000.0 / (2j * math.pi * 0.25)))


@pytest.mark.parametrize("body, message", [
    ({"search": {"max_wall_stiffness": {"min": 1e4, "max": 100}}},
     "search max_wall_stiffness: min = 10000 is not below max = 100"),
    ({"search": {"max_wall_stiffness": {"resolution": 0}}},
     "search max_wall_stiffness.resolution = 0: expected a number > 0"),
    ({"search": {"max_wall_stiffness": {"step": 2}}},
     "search max_wall_stiffness.step: unknown parameter"),
    ({"axes": {"wall.k_w": [300.0]}, "search": {"max_wall_stiffness": None}},
     "search max_wall_stiffness sets wall.k_w itself: drop the axis wall.k_w"),
    ({"axes": {"wall.x_w": [1.0]}, "search": {"free_space_impedance": None}},
     "search free_space_impedance sets wall.x_w itself: drop the axis wall.x_w"),
    ({"search": {"wall_impedance": {"max": 1}}}, "wall_impedance takes no parameters"),
])
def test_bad_input_to_the_zwidth_searches(tmp_path, capsys, body, message):
    assert_spec_refused({"scenario": str(CONFIG), "set": SHORT, **body}, tmp_path, capsys,
                        message)


def _result(rows) -> StudyResult:
    return StudyResult(table=None, rows=rows, points=[])


def test_discrimination_slope_and_words(tmp_path):
    """|Z_t| = 3 k_w^0.5 for pd: slope 0.5; smc: the same |Z_t| at every wall: slope 0;
    tdpa: not coherent at one wall: not read."""
    walls = [300.0, 1000.0, 3000.0, 10000.0]
    spec = spec_from_mapping({"scenario": str(CONFIG), "set": SHORT,
                              "axes": {"controller": ["pd", "smc", "tdpa"],
                                       "wall.k_w": walls}, "metrics": [],
                              "search": {"wall_impedance": None}})
    rows = []
    for scheme in ("pd", "smc", "tdpa"):
        for k in walls:
            z = {"pd": 3 * k ** 0.5, "smc": 12.0, "tdpa": 40.0}[scheme]
            row = {"controller": scheme, "wall.k_w": k, "status": "ok", "reason": "",
                   "wall_impedance_in_contact": True}
            for hz in impedance.TONES_HZ:
                row[f"wall_impedance_abs_{hz:g}hz"] = z
                row[f"wall_impedance_coh_{hz:g}hz"] = (0.5 if scheme == "tdpa" and
                                                       k == 1000.0 else 1.0)
            rows.append(row)
    ss = discrimination_doc.series(spec, _result(rows))
    assert [s.slope for s in ss[:2]] == [pytest.approx(0.5), pytest.approx(0.0, abs=1e-12)]
    assert math.isnan(ss[2].slope) and math.isnan(ss[2].hz)
    assert ss[0].ideal_slope == pytest.approx(1.0, abs=1e-3)
    text = discrimination_doc.write([spec], [_result(rows)], tmp_path / "d.png")
    assert "**pd**: slope 0.500 at 0.25 Hz" in text and "attenuated" in text
    assert "**smc**: slope 0.000" in text and "does not feel" in text
    assert "**tdpa**: no tone has γ² ≥ 0.99 at every wall" in text
    assert (tmp_path / "d.png").stat().st_size > 0


def test_zwidth_document_states_the_numbers(tmp_path):
    spec = spec_from_mapping({"scenario": str(CONFIG), "set": SHORT,
                              "axes": {"controller": ["pd"], "round_trip": [0.02, 0.2]},
                              "metrics": [],
                              "search": {"max_wall_stiffness": None,
                                         "free_space_impedance": None}})
    rows = []
    for rt, ok, fail in ((0.02, 1e6, None), (0.2, 5620.0, 7500.0)):
        rows.append({"controller": "pd", "round_trip": rt, "status": "ok", "reason": "",
                     "free_space_impedance_abs_low": 4.0, "free_space_impedance_low_hz": 0.25,
                     "free_space_impedance_abs_min": 3.5,
                     "free_space_impedance_abs_min_hz": 2.5,
                     "free_space_impedance_h11_abs_low": math.nan,
                     "free_space_impedance_coherent": 6,
                     "max_wall_stiffness_ok_kw": ok, "max_wall_stiffness_fail_kw": fail,
                     "max_wall_stiffness_fail_mode": "" if fail is None else "contact lost",
                     "max_wall_stiffness_runs": 7})
    text = zwidth_doc.write([spec], [_result(rows)], tmp_path / "z.png")
    width = 20 * math.log10(5620.0 / (2 * math.pi * 0.25) / 4.0)
    assert f"{width:.0f} dB at 200 ms" in text
    assert "20 ms: ≥ 1e+06 (the limit); 200 ms: 5620 (contact lost at 7500)" in text
    assert "smallest over the coherent tones 3.5 N·m·s/rad (2.5 Hz" in text
    assert "no analytic h11" in text
