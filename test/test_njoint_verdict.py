"""The 2-DOF experiment's criterion and its sentences (teleop_analysis.njoint): it accepts a
run that holds the push and rejects runs that plainly fail one item, Table 2's cases and the
φ sweep are stated by it in computed sentences, and the documents (NJOINT.md and its CSVs)
are written from the runs with their provenance. Synthetic arm traces, no ROS."""
from __future__ import annotations

import csv
import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from arm_traces import SYN, follows_path, synthetic_arm_run
from teleop_analysis import njoint_report
from teleop_analysis.njoint import phi_sweep, verdict
from teleop_analysis.provenance import scenario_sha256
from teleop_runs.kinds import compute_metrics
from teleop_runs.metrics.arm import COLUMNS
from teleop_scenario.config import load_scenario

CONFIG = Path(__file__).resolve().parents[1] / "config" / "planar2.yaml"


@pytest.fixture(scope="module")
def sc():
    return load_scenario(CONFIG, controller="smc", overrides=SYN)


@pytest.fixture(scope="module")
def good(sc):
    return compute_metrics(synthetic_arm_run(sc, follows_path), sc)


@pytest.fixture(scope="module")
def late_estimate(sc):
    """The observer's estimate 1 s late: 1.67 N off during the push's ramp (a third of the
    held force), exact again within a second of the plateau."""
    return compute_metrics(synthetic_arm_run(sc, follows_path,
                                             f_hat=lambda t: follows_path(t - 1.0)), sc)


def test_the_criterion_accepts_a_held_push(good):
    assert verdict.passes(good, bit_exact=True) and verdict.passes(good)
    assert verdict.outcome("smc", good, None, True) == "smc meets the criterion"


def test_the_criterion_rejects_runs_that_plainly_fail(sc, good, late_estimate):
    m = late_estimate
    onset = m.f_e_error_onset / m.hold_force_mean
    # the ramp's last second, then 5/3 N for 2 s, over the 3 s onset: RMS (5/3) sqrt(7/9) N
    assert onset == pytest.approx(np.sqrt(7 / 9) / 3, rel=2e-3)
    assert m.f_e_error_held / m.hold_force_mean < verdict.FORCE_LIMIT
    assert [c.label for c in verdict.missed(m)] == ["onset force error ≤ 10%"]
    text = verdict.outcome("smc", m, None)
    assert text == ("smc stays bounded but misses onset force error ≤ 10% "
                    f"(onset force error {verdict.pct(onset)})")
    off = compute_metrics(synthetic_arm_run(sc, follows_path, p_err=lambda t: np.full_like(t, 0.01)), sc)
    assert [c.label for c in verdict.missed(off)] == ["free tracking ≤ 5 mm"]

    def chatter(t):
        return np.where((t >= 20.0) & (t % 1.0 < 0.05), 0.0, follows_path(t))
    lost = compute_metrics(synthetic_arm_run(sc, chatter), sc)
    assert "sustained contact" in [c.label for c in verdict.missed(lost)]
    assert not verdict.passes(good, bit_exact=False)
    assert verdict.outcome("smc", None, 0.757) == "smc diverges at 0.757 s"


def _run(controller, case, m, sc, bit_exact=True):
    r = njoint_report.Run(controller, case, sc, status=0, metrics=m, bit_exact=bit_exact)
    return r


def test_table2_cases_are_stated_by_the_criterion(sc, good, late_estimate):
    runs = [_run("smc", "nominal", good, sc), _run("impedance", "nominal", good, sc),
            _run("smc", "under", late_estimate, sc), _run("impedance", "under", good, sc),
            njoint_report.Run("smc", "over", sc, status=1, diverged_at=0.757)]
    word, rows = njoint_report.verdict(runs)
    assert word == "**holds** for both of the paper's controllers" and len(rows) == 2
    text = njoint_report._cases_sentence(runs)
    onset = late_estimate.f_e_error_onset / late_estimate.hold_force_mean
    assert (f"in the under case smc stays bounded but misses onset force error ≤ 10% "
            f"(onset force error {verdict.pct(onset)}), impedance meets the criterion") in text
    assert "in the over case smc diverges at 0.757 s" in text
    assert "stays bounded." not in text


def test_phi_sweep_sentence_is_computed_from_the_sweep(good, late_estimate):
    phis = [0.05, 0.1, 0.2, 0.5, 1.0, 2.0]
    rows = [phi_sweep.PhiRow(p, good if p in (0.2, 0.5) else late_estimate) for p in phis]
    text = phi_sweep.sentence(rows, 0.5, 0.5)
    assert "the criterion holds for φ ∈ {0.2, 0.5} rad/s (not for φ ∈ {0.05, 0.1, 1, 2} rad/s)" in text
    onset = late_estimate.f_e_error_onset / late_estimate.hold_force_mean
    assert f"{onset:.1%}" in text and "onset force error ≤ 10%" in text
    assert "turns on that threshold" not in text          # 0 % and 29 %: far apart
    near = [phi_sweep.PhiRow(p, dataclasses.replace(
        good, f_e_error_onset=x * good.hold_force_mean)) for p, x in ((0.2, 0.087), (0.5, 0.108))]
    assert ("The onset force error is 8.7–10.8% of the held force across the sweep, against "
            "a 10% limit, within 1.3 points of it on both sides: the verdict turns on that "
            "threshold more than on φ.") in phi_sweep.sentence(near, 0.5, 0.5)
    assert text.endswith("The default φ = 0.5 rad/s is the 1-DOF paper scenario's "
                         "(config/paper.yaml), so both robots run one boundary layer and "
                         "the criterion holds there.")
    assert "does not hold there" in phi_sweep.sentence(rows, 2.0, 2.0)
    every = [phi_sweep.PhiRow(p, good) for p in phis]
    assert "holds for every φ ∈ {0.05, 0.1, 0.2, 0.5, 1, 2} rad/s" in phi_sweep.sentence(
        every, 0.5, 0.5)
    none = [phi_sweep.PhiRow(p, late_estimate) for p in phis]
    assert "holds for no φ" in phi_sweep.sentence(none, 0.5, 0.5)
    diverged = [phi_sweep.PhiRow(0.05, good, diverged_at=1.0)] + every[1:]
    assert "holds for φ ∈ {0.1, 0.2, 0.5, 1, 2} rad/s (not for φ ∈ {0.05} rad/s)" in (
        phi_sweep.sentence(diverged, 0.5, 0.5))


def test_phi_overrides_set_both_arms_every_joint():
    sc = load_scenario(CONFIG, overrides=phi_sweep.phi_overrides(0.2, 2))
    assert phi_sweep.scenario_phi(sc) == 0.2
    assert phi_sweep.scenario_phi(load_scenario(CONFIG)) == 0.5


def test_documents_are_written_from_the_runs_with_provenance(tmp_path, sc, good, late_estimate):
    runs = [_run("smc", "nominal", good, sc), _run("smc", "under", late_estimate, sc),
            njoint_report.Run("smc", "over", sc, status=1, diverged_at=0.757, note="diverged")]
    rows = [phi_sweep.PhiRow(0.5, good, wall=1.0), phi_sweep.PhiRow(2.0, late_estimate)]
    section = njoint_report.Section("## The 2-DOF experiment\n\ntext", [], runs, rows)
    names = njoint_report.write_documents(tmp_path, section, "test")
    assert names == ["NJOINT.md", "njoint_metrics.csv", "njoint_phi_sweep.csv"]
    assert (tmp_path / "NJOINT.md").read_text().startswith("# The 2-DOF experiment\n")
    with open(tmp_path / "njoint_metrics.csv") as fh:
        table = list(csv.DictReader(fh))
    assert [r["name"] for r in table] == [r.name for r in runs]
    assert set(COLUMNS.values()) <= set(table[0])
    assert float(table[0]["held_force_mean_N"]) == good.hold_force_mean     # repr: exact
    assert float(table[0]["task_tracking_rms_free_motion_m"]) == good.task_tracking_rms
    assert [r["meets_criterion"] for r in table] == ["True", "False", "False"]
    assert table[2]["held_force_mean_N"] == "" and table[2]["diverged_at_s"] == "0.757"
    with open(tmp_path / "njoint_phi_sweep.csv") as fh:
        sweep = list(csv.DictReader(fh))
    assert [(r["phi_radps"], r["meets_criterion"]) for r in sweep] == [("0.5", "True"),
                                                                       ("2.0", "False")]
    assert sweep[1]["misses"] == "onset force error ≤ 10%"
    record = json.loads((tmp_path / "provenance.json").read_text())
    assert set(record) == set(names)
    assert record["NJOINT.md"]["command"] == "test"
    assert record["njoint_metrics.csv"]["scenarios"] == {"config/planar2.yaml":
                                                         scenario_sha256(CONFIG)}
