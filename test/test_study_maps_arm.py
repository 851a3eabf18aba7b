"""The stability maps on the 2-DOF arms: the study's round-trip search judges an arm point by
the arms' criterion (njoint_stability.verdict), the analysis is the arms' (none where none
applies), per-joint gains go through the table, and the arms' section of the document states
the numbers of its rows (a tiny 2 x 2 map of short arm runs)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from teleop_scenario.config import load_scenario

from teleop_analysis import njoint_stability
from teleop_analysis.study import documents, maps_arm_doc, maps_doc
from teleop_analysis.study.engine import run_study
from teleop_analysis.study.points import combine
from teleop_analysis.study.spec import spec_from_mapping

REPO = Path(__file__).resolve().parents[1]
ARM = REPO / "config" / "planar2.yaml"
PAPER = REPO / "config" / "paper.yaml"
# planar2's path compressed to 5 s: at 5.5 s the arms still move in the last 3 s (the rest
# window of the arms' criterion), at 8 s they have stopped
PATH = "path.times=[0.0, 0.2, 1.0, 1.2, 2.0, 3.5, 4.3, 5.0]"
SEARCH = {"max_round_trip": {"max": 0.1, "resolution": 0.02}, "theory_round_trip": None}


def arm_map_spec():
    """A 2 x 2 arm map: the run's length (s) against the slave's target damping."""
    return spec_from_mapping({
        "scenario": str(ARM), "set": ["controller=impedance", PATH],
        "axes": {"duration": [5.5, 8.0], "slave.impedance.c_bar": [[1.4, 0.7], [5.6, 2.8]]},
        "metrics": ["tracking_rms"], "search": SEARCH})


@pytest.fixture(scope="module")
def arm_map(tmp_path_factory):
    spec = arm_map_spec()
    return spec, run_study(spec, cache=tmp_path_factory.mktemp("armmap"))


def _scenario(point, rt: float):
    half = rt / 2
    return load_scenario(ARM, overrides=[*point.overrides, f"channel.T1={half!r}",
                                         f"channel.T2={half!r}"])


def test_arm_search_uses_the_arms_criterion(arm_map):
    spec, res = arm_map
    assert all(r["status"] == "ok" for r in res.rows), [r["reason"] for r in res.rows]
    for point, row in zip(combine(spec), res.rows):
        # the point's own run (T = 50 ms each way) is judged by the arms' criterion too
        assert row["failure"] == njoint_stability.run_failure(_scenario(point, 0.1))
        if row["duration"] == 5.5:
            # the arms still move in the rest window: fails at one sample each way, by
            # a condition only the arms' criterion has
            assert row["max_round_trip_ok_rt"] is None
            assert row["max_round_trip_fail_rt"] == pytest.approx(0.002)
            assert row["max_round_trip_fail_mode"] == "not at rest"
        else:
            ok, fail = row["max_round_trip_ok_rt"], row["max_round_trip_fail_rt"]
            assert 0 < ok < fail <= 0.1
            # the bisection's edges, judged again by the arms' criterion
            assert njoint_stability.run_failure(_scenario(point, ok)) == ""
            assert (njoint_stability.run_failure(_scenario(point, fail))
                    == row["max_round_trip_fail_mode"] != "")
        # bounded throughout: the failures are not divergence
        assert row["max_round_trip_bounded_rt"] == pytest.approx(0.1)


def test_arm_analysis_per_scheme(tmp_path):
    spec = spec_from_mapping({
        "scenario": str(ARM), "set": [PATH, "duration=8"],
        "axes": {"controller": ["impedance", "smc", "pd", "wave", "tdpa"],
                 "case": ["nominal", "over"]},
        "metrics": [], "search": {"theory_round_trip": None}})
    res = run_study(spec, cache=tmp_path)
    for point, row in zip(combine(spec), res.rows):
        assert row["status"] == "ok", row["reason"]
        c, case = point.values["controller"], point.values["case"]
        bound, source = row["theory_round_trip_bound_rt"], row["theory_round_trip_source"]
        if c in ("impedance", "smc"):        # M(q*) of the 2-link arms is not diagonal
            assert bound is None and "not diagonal" in source
        elif c == "pd":                      # the smallest joint's 2 sqrt(b_m b_s / (k_m k_s))
            g = load_scenario(ARM, overrides=list(point.overrides)).values["pd"]
            assert bound == min(2 * math.sqrt(bm * bs / (km * ks)) for bm, bs, km, ks in
                                zip(g["b_m"], g["b_s"], g["k_m"], g["k_s"]))
            assert bound == pytest.approx(0.1)      # planar2's elbow: 2 sqrt(0.1 / 40)
        elif case == "nominal":
            assert bound == math.inf and "passiv" in source
        else:                                # the gravity model scaled: no passivity claim
            assert bound is None and "m_scale" in source


def test_per_joint_axes_reach_the_csv(arm_map, tmp_path):
    spec, res = arm_map
    documents.write_csv(res.table, tmp_path / "t.csv")
    text = (tmp_path / "t.csv").read_text()
    assert '"[1.4, 0.7]"' in text and '"[5.6, 2.8]"' in text


def test_arm_section_states_the_numbers_of_its_rows(arm_map, tmp_path):
    spec, res = arm_map
    one = spec_from_mapping({
        "scenario": str(PAPER), "set": ["controller=impedance", "duration=2",
                                        "path.t_rise=0.1", "path.rise_time=0.8",
                                        "path.t_fall=1.5", "path.fall_time=0.3"],
        "axes": {"slave.impedance.k_bar": [2.0, 20.0], "slave.impedance.c_bar": [0.2, 2.0]},
        "metrics": ["tracking_rms"], "search": SEARCH})
    one_res = run_study(one, cache=tmp_path / "one")
    text = maps_arm_doc.write([one, spec], [one_res, res], tmp_path / "maps.png")
    assert (tmp_path / "maps_arm.png").stat().st_size > 0
    assert "## The same maps on the 2-DOF arms" in text
    ok = [0.0 if r["max_round_trip_ok_rt"] is None else r["max_round_trip_ok_rt"]
          for r in res.rows]
    one_ok = [0.0 if r["max_round_trip_ok_rt"] is None else r["max_round_trip_ok_rt"]
              for r in one_res.rows]
    at_limit = sum(r["max_round_trip_fail_rt"] is None for r in res.rows)
    one_at_limit = sum(r["max_round_trip_fail_rt"] is None for r in one_res.rows)
    assert (f"On the arms {at_limit} of 4 gain pairs pass up to the limit (median "
            f"{np.median(ok) * 1e3:.0f} ms, lowest {min(ok) * 1e3:.0f} ms") in text
    assert (f"against {one_at_limit} of 4 on the 1-DOF map (median "
            f"{np.median(one_ok) * 1e3:.0f} ms") in text
    lines = text.splitlines()
    for r in res.rows:                     # each cell: its round trips, no certified bound
        ok_ms = (r["max_round_trip_ok_rt"] or 0.0) * 1e3
        bounded_ms = r["max_round_trip_bounded_rt"] * 1e3
        cell = (("≥ " if r["max_round_trip_fail_rt"] is None else "") + f"{ok_ms:.0f}"
                + ("" if bounded_ms == ok_ms else f", bounded {bounded_ms:.0f}") + " [—]")
        label = "/".join(f"{v:g}" for v in r["slave.impedance.c_bar"])
        row = [line for line in lines if line.startswith(f"| {label} |")][-1]
        assert row.split(" | ")[1 + [5.5, 8.0].index(r["duration"])].rstrip(" |") == cell
    assert "| slave.impedance.c_bar \\ duration | 5.5 | 8 |" in text
    assert "| 1.4/0.7 |" in text                         # a per-joint gain, shoulder/elbow
    assert "not at rest: " in text and "No analysis bounds the round trip here" in text
    # the 1-DOF part is the 1-DOF document's own text
    (tmp_path / "one").mkdir(exist_ok=True)
    alone = maps_doc.write([one], [one_res], tmp_path / "one" / "maps.png")
    assert text.startswith(alone.rstrip())


def test_the_shipped_document_has_an_arm_map_per_arm_scheme():
    specs = documents.DOCUMENTS["stability_maps"].specs
    for scheme in maps_arm_doc.arm_schemes():
        assert f"stability_map_arm_{scheme}.yaml" in specs


def test_findings_count_a_divergence_as_a_divergence():
    """A pair whose first failure is a divergence is not counted among the failures that
    are not, and a divergence below a run bounded at the limit is named (a 1 x 3 map)."""
    def row(*v):
        return np.array([v], dtype=float)
    m = maps_doc.MapGrid(
        "pd", "k", "b", [1.0, 2.0, 3.0], [1.0], ok=row(0.002, 0.3, 1.0),
        capped=row(0, 0, 1), bounded=row(1.0, 1.0, 1.0), bounded_capped=row(1, 1, 1),
        fail_mode=np.array([["diverged", "not at rest", ""]], dtype=object),
        theory=row(0.1, 0.1, 0.1), source="damping condition", limit=1.0)
    text = " ".join(maps_doc.findings(m))
    assert ("At 1 of the 2 failing pairs the first failure is not divergence "
            "(not at rest: 1).") in text
    assert "every run stays bounded" not in text
    assert "**At 1 pairs the first failure is a divergence, yet the run at the limit" in text
    assert "(e.g. k = 1, b = 1: passes to 2 ms" in text

    m.theory = row(math.inf, math.inf, math.inf)
    m.bounded, m.bounded_capped = row(0.0, 1.0, 1.0), row(0, 1, 1)
    m.ok = row(0.0, 0.3, 1.0)
    text = " ".join(maps_doc.findings(m))
    assert "certifies any delay at every pair; the runs stay bounded up to the limit at 2 of 3" in text
    assert ("**At 1 pairs a run diverges although the analysis certifies any delay** "
            "(e.g. k = 1, b = 1: bounded to 0 ms)") in text
