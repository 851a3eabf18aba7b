"""teleop-report on a shortened scenario: every file is written, every figure is an image;
the verdict logic on synthetic numbers (a diverged run is reported, never dropped)."""
from __future__ import annotations

import csv
import math
from pathlib import Path

import pytest

from teleop_analysis import report
from teleop_bringup.metrics import Metrics
from teleop_scenario.config import load_scenario

# 2 s runs that reach a wall at 0.3 rad and hold against it (hold phase 0.8-1.3 s)
SHORT = ["--duration", "2", "--delays", "10", "50",
         "--set", "path.t_rise=0.2", "--set", "path.rise_time=0.6", "--set", "path.level=0.4",
         "--set", "path.t_fall=1.3", "--set", "path.fall_time=0.5", "--set", "wall.x_w=0.3"]
FIGURES = ["fig3.png", "fig4.png", "fig5.png", "fig6.png", "sweep.png"]
TABLES = ["REPORT.md", "metrics.md", "metrics.csv", "sweep.md", "sweep.csv"]


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    rc = report.main(["--out", str(out)] + SHORT)
    return rc, out


@pytest.mark.slow
def test_report_writes_every_file(generated, capsys):
    rc, out = generated
    assert rc == 0
    for name in TABLES + FIGURES:
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    assert "bags/" in (out / ".gitignore").read_text().split()
    bags = sorted(p.name for p in (out / "bags").glob("*.mcap"))
    # 3 cases x 2 controllers at 50 ms, plus the sweep's 10 ms runs (its 50 ms points reuse
    # the nominal Table 2 runs)
    assert len(bags) == 8, bags
    assert "nominal_smc_T10ms.mcap" in bags and "under_impedance_T50ms.mcap" in bags


@pytest.mark.slow
def test_every_figure_is_a_small_valid_png(generated):
    import matplotlib.image
    _, out = generated
    for name in FIGURES:
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n", name
        assert len(data) < 200_000, (name, len(data))
        img = matplotlib.image.imread(out / name)
        assert img.ndim == 3 and img.shape[0] >= 300 and img.shape[1] >= 500, name
        assert img.std() > 0.01, f"{name} is blank"


@pytest.mark.slow
def test_report_links_figures_and_judges_each_claim(generated):
    _, out = generated
    text = (out / "REPORT.md").read_text()
    for name in FIGURES:
        assert f"]({name})" in text, name
    assert "[metrics.csv](metrics.csv)" in text and "[sweep.csv](sweep.csv)" in text
    claims = text.split("## Claims of the paper", 1)[1].split("## Delay sweep", 1)[0]
    for title in ("Free-motion tracking", "Robustness of the sliding-mode controller",
                  "Stable contact with the hard wall", "Force-estimation accuracy"):
        line = next(ln for ln in claims.splitlines() if f"**{title}" in ln)
        assert any(v in line for v in ("**holds", "**does not hold", "cannot be judged")), line
    for key in ("tracking", "contact_kept", "oscillation", "estimation"):
        assert f"{report.THRESHOLDS[key]:.0%}" in claims
    assert "Total wall time of the report" in text


@pytest.mark.slow
def test_metrics_and_sweep_tables(generated):
    _, out = generated
    rows = list(csv.DictReader(open(out / "metrics.csv")))
    assert {(r["case"], r["controller"]) for r in rows} == {
        (c, k) for c in report.CASES for k in report.CONTROLLERS}
    assert all(r["T1_ms"] == "50" and r["status"] == "ok" for r in rows)
    for r in rows:
        for col in ("tracking_rms_rad", "peak_penetration_rad", "hold_force_std_Nm",
                    "f_h_rms_error_Nm", "f_e_rms_error_Nm", "peak_s_s_radps"):
            assert math.isfinite(float(r[col])), (r["name"], col)
        assert float(r["hold_force_mean_Nm"]) > 0          # the runs held against the wall
    sweep = list(csv.DictReader(open(out / "sweep.csv")))
    assert sorted((r["controller"], r["T1_ms"]) for r in sweep) == [
        ("impedance", "10"), ("impedance", "50"), ("smc", "10"), ("smc", "50")]
    md = (out / "metrics.md").read_text().splitlines()
    assert len([ln for ln in md if ln.startswith("| ") and not ln.startswith("| case")]) == 6


def test_bad_configuration_is_refused_before_any_run(tmp_path, capsys):
    rc = report.main(["--out", str(tmp_path / "r"), "--delays", "2.5"])
    assert rc == 2
    err = capsys.readouterr().err
    assert "channel.T1" in err and "not a whole number of samples" in err
    assert not (tmp_path / "r" / "bags").exists()


# ---- the verdicts on synthetic numbers ----------------------------------------------------
def test_describe_delays():
    assert report.describe_delays({1: True, 10: True, 50: False}) == "T1 = T2 ≤ 10 ms"
    assert report.describe_delays({1: False, 10: True, 50: True}) == "T1 = T2 ≥ 10 ms"
    assert report.describe_delays({1: True, 10: False, 50: True}) == "T1 = T2 ∈ {1, 50} ms"
    assert report.describe_delays({1: False, 10: None}) == ""


def _outcome(case, controller, delay, *, tracking=0.01, hold=(5.0, 0.1), err=(0.05, 0.05),
             dev=0.0, kept=1.0, diverged_at=None):
    sc = load_scenario(case=case, controller=controller,
                       overrides=[f"channel.T1={delay / 1e3}", f"channel.T2={delay / 1e3}"])
    m = Metrics(tracking, 0.01, hold[0], hold[1], err[0], err[1], 0.1, 0.1,
                diverged_at is not None)
    r = report.RunOutcome(report.RunSpec(case, controller, delay), f"{case}_{controller}_"
                          f"T{delay:g}ms", sc, Path(f"{case}_{controller}.mcap"), status=0,
                          metrics=m, diverged_at=diverged_at)
    r.derived = {"f_h_rms": 1.0, "f_e_rms": 1.0, "f_h_rel_error": err[0],
                 "f_e_rel_error": err[1], "hold_contact_fraction": kept, "x_s_deviation": dev}
    return r


def test_verdicts_follow_the_thresholds():
    matrix = {(c, k): _outcome(c, k, 50) for c in report.CASES for k in report.CONTROLLERS}
    matrix[("over", "impedance")] = _outcome("over", "impedance", 50, dev=0.2)
    sweep = {("smc", 50.0): matrix[("nominal", "smc")],
             ("impedance", 50.0): matrix[("nominal", "impedance")],
             ("smc", 10.0): _outcome("nominal", "smc", 10),
             ("smc", 200.0): _outcome("nominal", "smc", 200, tracking=0.5, hold=(5, 3),
                                      diverged_at=12.5),
             ("impedance", 200.0): _outcome("nominal", "impedance", 200)}
    claims = report.judge(matrix, sweep, 1.5, "T1 = T2 = 50 ms")
    v = [c.verdict for c in claims]
    assert v[0].startswith("**holds only when T1 = T2 ≤ 50 ms**") and "fails at 200" in v[0]
    assert v[1].startswith("**holds**")            # smc robust, impedance degraded (over)
    assert v[2].startswith("**holds only when T1 = T2 ≤ 50 ms**")
    assert v[3].startswith("**holds only when")
    assert any("diverged at 12.50 s" in line for line in claims[0].numbers)
    # a diverged run is in the tables, marked, not dropped
    table = report.markdown_table(sorted(sweep.values(), key=lambda r: r.name), False)
    assert "**yes** (t = 12.50 s)" in table
    row = report.csv_row(sweep[("smc", 200.0)])
    assert row["status"] == "diverged" and row["diverged_at_s"] == "12.5"


def test_verdict_when_the_claim_fails_at_the_default_delay():
    matrix = {(c, k): _outcome(c, k, 50, hold=(5.0, 2.0)) for c in report.CASES
              for k in report.CONTROLLERS}
    sweep = {("smc", 1.0): _outcome("nominal", "smc", 1, hold=(5.0, 0.2)),
             ("smc", 50.0): matrix[("nominal", "smc")]}
    claims = report.judge(matrix, sweep, 1.5, "T1 = T2 = 50 ms")
    assert claims[2].verdict.startswith("**does not hold** at the default delay")
    assert "holds only when T1 = T2 ≤ 1 ms" in claims[2].verdict
    # robustness: smc passes, impedance too: the contrast of Fig. 4 is not reproduced
    assert claims[1].verdict.startswith("**holds only in part**")
