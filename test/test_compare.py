"""teleop-compare: its measures on synthetic columns, its bisection, its errors, and one
small study end to end (two launches on a compressed path)."""
from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from teleop_analysis.compare import cli, maxdelay, measures
from teleop_scenario.config import load_scenario

COMPRESSED = ["--set", "path.t_rise=0.5", "--set", "path.rise_time=2", "--set",
              "path.t_fall=5", "--set", "path.fall_time=2", "--duration", "8"]


def test_network_energy_is_the_work_of_the_held_torques():
    cols = {"tau_m": np.array([1.0, -2.0, 0.5, 9.0]), "tau_s": np.array([0.0, 1.0, 1.0, 9.0]),
            "x_m": np.array([0.0, 0.1, 0.3, 0.2]), "x_s": np.array([0.0, 0.0, -0.1, 0.4])}
    e = measures.network_energy(cols)
    # -(1*0.1 + 0*0), -(-2*0.2 + 1*-0.1), -(0.5*-0.1 + 1*0.5): the last torque never acts
    np.testing.assert_allclose(e, np.cumsum([0.0, -0.1, 0.5, -0.45]))


def test_failure_modes():
    sc = load_scenario(controller="pd")
    t = np.arange(sc.steps) * sc.dt
    x = np.zeros_like(t)
    late = (t >= 28.0) & (t <= 34.0)
    base = {"t": t, "x_m": x, "x_s": x, "f_h": x, "f_h_hat": x, "f_e_hat": x}
    steady = np.where(late, 7.0, 0.0)
    assert measures.failure_mode(dict(base, f_e=steady), sc, False) == ""
    assert measures.failure_mode(dict(base, f_e=steady), sc, True) == "diverged"
    wobble = steady * (1.0 + 0.3 * np.sin(2 * np.pi * 3 * t))
    assert measures.failure_mode(dict(base, f_e=wobble), sc, False) == "contact oscillation"
    bounce = np.where(late & (np.sin(2 * np.pi * t) > 0.5), 7.0, 0.0)
    assert measures.failure_mode(dict(base, f_e=bounce), sc, False) == "contact lost"
    assert measures.failure_mode(dict(base, f_e=0 * t), sc, False) == "no contact"
    far = dict(base, x_s=np.where(t > 40, 11.0, 0.0), f_e=steady)
    assert measures.failure_mode(far, sc, False) == "diverged"


def test_displayed_force_per_controller():
    sc = load_scenario(controller="pd", overrides=["scale.kf=0.5"])
    one = np.ones(3)
    assert measures.displayed_force({"f_disp": 2 * one}, sc)[0] == 2.0
    assert measures.displayed_force({"coupling_m": -3 * one}, sc)[0] == 3.0
    assert measures.displayed_force({"f_e_hat_T": 4 * one}, sc)[0] == 2.0


@pytest.mark.parametrize("limit", [1, 7, 333, 1000])
def test_bisection_finds_the_boundary(limit):
    seen = []

    def passes(n):
        seen.append(n)
        return n <= limit
    lo, hi = maxdelay._bisect(passes, 1000, 5)
    if limit >= 1000:
        assert (lo, hi) == (1000, None)
    else:
        assert lo <= limit < hi and hi - lo <= max(5, lo // 50)
    assert len(seen) < 15


@pytest.mark.parametrize("argv,message", [
    (["--controllers", "nope"], "--controllers 'nope': unknown controller"),
    (["--delays", "-5"], "--delays -5.0: must be a finite round trip >= 0 ms"),
    (["--set", "wave.b=0"], "wave.b = 0: must be > 0"),
    (["--set", "scale.kp=2", "--controllers", "tdpa"], "scale.kp = 2.0: the tdpa controller"),
    (["--launch-all", "--spot-check", "1"], "--spot-check: not with --launch-all"),
    (["--spot-check", "-1"], "--spot-check -1: expected a number >= 0"),
])
def test_bad_arguments_exit_2_with_one_line(argv, message, capsys, tmp_path):
    assert cli.main([*argv, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.splitlines()) == 1
    assert not (tmp_path / "COMPARISON.md").exists()


SMALL = ["--controllers", "pd", "wave", "--delays", "20", "--no-cases", "--no-impaired",
         "--no-harsh", "--max-delay", "0.1", "--bode-delays", "20", "--quiet", *COMPRESSED]


def _compare(tmp_path, name: str, *argv: str) -> tuple[int, Path]:
    out = tmp_path / name
    status = cli.main(["--out", str(out), "--bags", str(tmp_path / "bags"),
                       "--cache", str(tmp_path / "cache"), *SMALL, *argv])
    return status, out


@pytest.mark.slow
def test_the_engine_and_the_launches_give_the_same_comparison(tmp_path, capsys):
    """A small comparison on the reference simulator through the engine (one run
    spot-checked through the nodes) and with every run launched: the same runs.csv,
    max_delay.csv and bode.csv byte for byte, the same tables in COMPARISON.md; each
    scheme is judged on its tuned gains, the defaults kept for reference."""
    status, engine = _compare(tmp_path, "engine", "--serial", "--spot-check", "1",
                              "--seed", "3")
    assert status == 0
    err = capsys.readouterr().err
    assert "equal bit for bit" in err
    status, launched = _compare(tmp_path, "launched", "--launch-all")
    assert status == 0
    for name in ("runs.csv", "max_delay.csv", "bode.csv"):
        assert (engine / "comparison" / name).read_bytes() == \
            (launched / "comparison" / name).read_bytes(), name
    with open(engine / "comparison" / "runs.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [(r["controller"], r["run"].endswith("_tuned")) for r in rows] == [
        ("pd", True), ("wave", True), ("pd", False), ("wave", False)]
    assert all(r["failure"] == "" and r["status"] == "0" for r in rows)
    assert "wall_time_s" not in rows[0]
    docs = [(d / "COMPARISON.md").read_text() for d in (engine, launched)]
    tables = [[ln for ln in doc.splitlines() if ln.startswith("| ")] for doc in docs]
    assert tables[0] == tables[1]
    doc = docs[0]
    for text in ("## Summary", "| pd | tuned |", "| wave | tuned |", "survives up to",
                 "## Tuned gains (the fair tuning)", "`pd.k_m=80.0`",
                 "## Delay matrix with the textbook defaults (reference)",
                 "comparison/overlay_rt20ms.png", "Transparency Bode", "**Spot check.** 1 ",
                 "points computed"):
        assert text in doc, text
    assert "lock-step launches of the distributed system" in docs[1]
    for name in ("overlay_rt20ms.png", "energy.png", "bode.png"):
        assert (engine / "comparison" / name).stat().st_size > 0, name
    assert not list((tmp_path / "bags").glob("*.mcap")), "bags are deleted unless kept"
    assert not list(engine.glob(".comparison-*")), "the staging folder is removed"


@pytest.mark.slow
def test_spot_check_fails_on_a_corrupted_cached_reference(tmp_path, capsys):
    """A cached reference result whose measure was changed: the spot check's launch names
    the run and the field, the command exits 1 and writes nothing."""
    status, _ = _compare(tmp_path, "first", "--serial", "--spot-check", "0")
    assert status == 0
    changed = 0
    for f in (tmp_path / "cache").glob("??/*.json"):
        data = json.loads(f.read_text())
        run = (data.get("search") or {}).get("compare_run")
        if run is not None:
            run["measures"]["tracking_rms"] *= 1.0 + 1e-12
            f.write_text(json.dumps(data))
            changed += 1
    assert changed == 4
    capsys.readouterr()
    status, out = _compare(tmp_path, "second", "--serial", "--spot-check", "1")
    err = capsys.readouterr().err
    assert status == 1
    assert "tracking_rms" in err and "from the launch" in err and "_rt20ms" in err, err
    assert "nothing written" in err
    assert not (out / "COMPARISON.md").exists()
    assert not list(out.glob(".comparison-*"))


def test_a_rerun_computes_only_what_is_missing(tmp_path):
    """The engine's points are cached by scenario and code: a second compute reads every
    one, and a new point is the only one computed."""
    from teleop_analysis.compare import compute, plan
    from teleop_analysis.study.cache import canonical_json
    argv = [*SMALL, "--duration", "3", "--bode-delays"]
    args = cli.build_parser().parse_args(argv)
    first = plan.make_plan(args)
    done = compute.compute(first.points, tmp_path, progress=False)
    assert (done.computed, done.cached, done.failed) == (len(first.points), 0, 0)
    again = compute.compute(first.points, tmp_path, progress=False)
    assert (again.computed, again.cached) == (0, len(first.points))
    same = [canonical_json(a) == canonical_json(b) for a, b in zip(again.results,
                                                                   done.results)]
    assert all(same)         # (as text: NaN is not equal to itself)
    more = plan.make_plan(cli.build_parser().parse_args([*argv, "--delays", "20", "40"]))
    third = compute.compute(more.points, tmp_path, progress=False)
    assert third.computed == 4 and third.cached == len(more.points) - 4


def test_the_cases_are_the_scenario_files(tmp_path):
    """Renamed Table 2 cases are planned by their names in the file, the exact model first."""
    text = (cli.Path(__file__).parents[1] / "config" / "paper.yaml").read_text()
    renamed = (text.replace("  nominal: {m_hat_scale: 1.0", "  exact: {m_hat_scale: 1.0")
               .replace("case: nominal ", "case: exact ")
               .replace("  over: {m_hat", "  heavy: {m_hat").replace("  under: {m_hat", "  light: {m_hat"))
    assert renamed != text
    cfg = tmp_path / "renamed.yaml"
    cfg.write_text(renamed)
    args = cli.build_parser().parse_args(["--config", str(cfg), "--controllers", "pd",
                                          "--delays", "20", "--no-impaired", "--no-tuned"])
    from teleop_analysis.compare import plan as planning
    ref, others = planning.file_cases(args)
    assert (ref, others) == ("exact", ("heavy", "light"))
    plan = planning.make_plan(args)
    assert [(p.spec.case, p.spec.round_trip_ms) for p in plan.runs] == [
        ("exact", 20.0), ("heavy", 100.0), ("light", 100.0)]
    assert all('case="' in " ".join(p.items) for p in plan.runs)


def test_tdpa_force_match_is_stated_beside_its_passivity_controllers():
    """The sentence reads the two runs' measures (no number typed in) and states a
    co-occurrence, not a cause; without TDPA telemetry it says nothing."""
    from types import SimpleNamespace as NS
    from teleop_analysis.compare import document

    def run(ratio, e_m, act_m, term):
        return NS(measures=NS(force_ratio=ratio, pc_energy_held_m=e_m, pc_energy_held_s=8.9,
                              pc_active_held_m=act_m, pc_active_held_s=1.0,
                              pc_force_held_m=term, pc_received_held_m=6.3))
    lines = document.tdpa_lines({("tdpa", 200.0): run(0.517, 0.147, 0.48, -3.04)},
                                {"tdpa": run(1.0, 0.0, 0.0, 0.0)}, 200.0)
    assert len(lines) == 1
    text = lines[0]
    assert "constant delay: f_h/f_e 0.517" in text and "jitter + loss: f_h/f_e 1" in text
    assert "48 %" in text and "-3.04 N·m" in text and "not shown" in text
    same = document.tdpa_lines({("tdpa", 200.0): run(1.0, 0.0, 0.0, 0.0)},
                               {"tdpa": run(0.995, 0.0, 0.0, 0.0)}, 200.0)
    assert "is the same under both channels" in same[0] and "accounts for" not in same[0]
    nan = float("nan")
    assert document.tdpa_lines({("tdpa", 200.0): run(0.5, nan, nan, nan)},
                               {"tdpa": run(1.0, nan, nan, nan)}, 200.0) == []


def test_no_headline_calls_a_static_force_match_transparency():
    from teleop_analysis.compare import document
    labels = [label for _, label, *_ in document.LOWER_IS_BETTER]
    assert not any("transparency" in label and "static" not in label for label in labels)
    assert any(label.startswith("static force match") for label in labels)


def test_tuned_gains_are_read_with_their_budget_and_refused_when_malformed(tmp_path):
    """The shipped tuned gains carry their budget (rows of the tuning tables) and tuning
    scenario; a malformed file is one ConfigError; a plan runs every delay again tuned."""
    from teleop_analysis.compare import tuned
    root = cli.Path(__file__).parents[1]
    gains = tuned.load(root / "studies" / "tuned_gains.yaml", ["pd", "wave"])
    assert set(gains) == {"pd", "wave"} and gains["pd"].evaluations == 25
    assert "wall.k_w=3000" in gains["pd"].tuning_set
    assert not any(s.startswith("controller=") for s in gains["pd"].tuning_set)
    bad = tmp_path / "gains.yaml"
    for text in ("- just a list\n", "pd: [not an override]\n", "pd: 3\n"):
        bad.write_text(text)
        with pytest.raises(cli.ConfigError, match="--tuned"):
            tuned.load(bad, ["pd"])
    from teleop_analysis.compare import plan as planning
    args = cli.build_parser().parse_args(["--controllers", "pd", "impedance", "--delays",
                                          "20", "100", "--no-cases", "--no-impaired",
                                          "--tuned", str(bad.parent / "one.yaml")])
    (bad.parent / "one.yaml").write_text("pd: [pd.k_m=80.0]\n")
    plan = planning.make_plan(args)
    # pd is judged on its tuned gains everywhere, its defaults' matrix kept; impedance has
    # no tuned gains: its file gains are its evaluation, not repeated
    assert [(p.controller, p.spec.round_trip_ms, p.role, bool(p.spec.tuned))
            for p in plan.runs] == [
        ("pd", 20.0, "sweep", True), ("impedance", 20.0, "sweep", False),
        ("pd", 100.0, "sweep", True), ("impedance", 100.0, "sweep", False),
        ("pd", 20.0, "defaults", False), ("pd", 100.0, "defaults", False)]
    assert plan.runs[0].name == "nominal_pd_rt20ms_tuned"
    assert plan.runs[0].scenario.values["pd"]["k_m"] == 80.0
    assert plan.runs[4].scenario.values["pd"]["k_m"] == 20.0
    for p in plan.bisection + plan.harsh + plan.bode:
        assert (p.scenario.values["pd"]["k_m"] == 80.0) == (p.controller == "pd")
    assert {p.kind for p in plan.points} == {"run", "bisection", "harsh", "bode"}
