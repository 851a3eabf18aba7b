"""The shipped studies: the analysis's bound as a search, the stability-map and sensitivity
documents on tiny specs (2 s runs, a few points), the Dask settings and hand-out order of
the engine, every shipped spec valid, and bad input to the document command."""
from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml
from helpers import assert_spec_refused

from teleop_control import pd
from teleop_scenario.config import load_scenario

from teleop_analysis.study import documents, maps_doc, sensitivity_doc, tuning_doc
from teleop_analysis.study.engine import _Pending, priorities, run_study
from teleop_analysis.study.points import BaseScenario, check_axes, combine
from teleop_analysis.study.spec import load_spec, spec_from_mapping

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "config" / "paper.yaml"
SHORT = ["duration=2", "path.t_rise=0.1", "path.rise_time=0.8", "path.t_fall=1.5",
         "path.fall_time=0.3"]
SEARCH = {"max_round_trip": {"max": 0.1, "resolution": 0.02}, "theory_round_trip": None}


def pd_map_spec():
    """A 2 x 2 map of pd's equal springs and dampers."""
    return spec_from_mapping({
        "scenario": str(CONFIG), "set": ["controller=pd", *SHORT],
        "axes": {"pd.k_m": [20.0, 320.0], "pd.k_s": [20.0, 320.0],
                 "pd.b_m": [0.25, 2.0], "pd.b_s": [0.25, 2.0]},
        "zip": [["pd.k_m", "pd.k_s"], ["pd.b_m", "pd.b_s"]],
        "metrics": ["tracking_rms"], "search": SEARCH})


@pytest.fixture(scope="module")
def pd_map(tmp_path_factory):
    spec = pd_map_spec()
    return spec, run_study(spec, cache=tmp_path_factory.mktemp("map"))


def test_theory_search_is_the_damping_condition_and_passivity(pd_map, tmp_path):
    spec, res = pd_map
    for point, row in zip(combine(spec), res.rows):
        values = load_scenario(CONFIG, overrides=list(point.overrides)).values
        g = values["pd"]
        assert row["theory_round_trip_bound_rt"] == pd.max_round_trip(values)
        assert math.isclose(row["theory_round_trip_bound_rt"],
                            2 * math.sqrt(g["b_m"] * g["b_s"] / (g["k_m"] * g["k_s"])))
    wave = run_study(spec_from_mapping({
        "scenario": str(CONFIG), "set": SHORT, "axes": {"controller": ["wave", "tdpa"]},
        "metrics": [], "search": {"theory_round_trip": None}}), cache=tmp_path)
    assert [r["theory_round_trip_bound_rt"] for r in wave.rows] == [math.inf, math.inf]
    assert all("passiv" in r["theory_round_trip_source"] for r in wave.rows)


def test_map_grid_follows_the_rows(pd_map):
    spec, res = pd_map
    m = maps_doc.grid(spec, res)
    assert m.scheme == "pd" and m.ok.shape == (2, 2)
    assert m.x_label == "pd.k_m = pd.k_s" and m.y_label == "pd.b_m = pd.b_s"
    for row in res.rows:
        i, j = m.y.index(row["pd.b_m"]), m.x.index(row["pd.k_m"])
        assert m.ok[i, j] == (row["max_round_trip_ok_rt"] or 0.0)
        assert m.capped[i, j] == (row["max_round_trip_fail_rt"] is None)
        assert m.theory[i, j] == row["theory_round_trip_bound_rt"]
    # the stiffest, least damped corner fails somewhere below the limit; the softest holds
    assert m.capped[1, 0] == 1 and m.ok[0, 1] < m.limit


def test_map_document_states_the_numbers(pd_map, tmp_path):
    spec, res = pd_map
    text = maps_doc.write([spec], [res], tmp_path / "maps.png")
    assert (tmp_path / "maps.png").stat().st_size > 0
    m = maps_doc.grid(spec, res)
    assert f"{int(m.capped.sum())} of 4 gain pairs pass up to the 100 ms limit" in text
    assert "| pd.b_m = pd.b_s \\ pd.k_m = pd.k_s | 20 | 320 |" in text
    assert f"[{m.theory[0, 0] * 1e3:.0f}]" in text       # the certified bound, in ms


def test_sensitivity_document_on_a_tiny_spec(tmp_path):
    spec = spec_from_mapping({
        "scenario": str(CONFIG), "set": SHORT,
        "axes": {"controller": ["pd", "impedance"], "master.nominal.m_hat": [0.1, 0.2]},
        "metrics": ["tracking_rms", "hold_force_mean", "hold_force_std"],
        "search": {"max_round_trip": {"max": 0.06, "resolution": 0.02}}})
    res = run_study(spec, cache=tmp_path / "cache")
    label, cs = sensitivity_doc.curves(spec, res)
    assert label == "master.nominal.m_hat" and [c.scheme for c in cs] == ["pd", "impedance"]
    by = {(r["controller"], r["master.nominal.m_hat"]): r for r in res.rows}
    for c in cs:
        assert c.values == ["0.1", "0.2"]
        assert c.tracking == [by[(c.scheme, v)]["tracking_rms"] for v in (0.1, 0.2)]
    # the impedance law uses the master's model: its tracking changes with it
    assert cs[1].tracking[0] != cs[1].tracking[1]
    text = sensitivity_doc.write([spec], [res], tmp_path / "s.png")
    assert f"{cs[1].tracking[1] * 1e3:.3g} mrad" in text


def test_sensitivity_points_that_share_a_first_value_are_told_apart(tmp_path):
    """The operator models: the paper's hand twice, passive and with a tremor (an active
    hand): labelled by every value of the group, each row at its own point."""
    spec = spec_from_mapping({
        "scenario": str(CONFIG), "set": SHORT,
        "axes": {"controller": ["impedance"], "operator.k_h": [50.0, 50.0],
                 "operator.active.amplitude": [0.0, 1.0]},
        "zip": [["operator.k_h", "operator.active.amplitude"]],
        "metrics": ["tracking_rms", "hold_force_mean", "hold_force_std"],
        "search": {"max_round_trip": {"max": 0.06, "resolution": 0.02}}})
    res = run_study(spec, cache=tmp_path / "cache")
    label, (c,) = sensitivity_doc.curves(spec, res)
    assert label == "operator.k_h = operator.active.amplitude"
    assert c.values == ["50/0", "50/1"]
    by = {r["operator.active.amplitude"]: r for r in res.rows}
    assert c.tracking == [by[0.0]["tracking_rms"], by[1.0]["tracking_rms"]]
    assert c.tracking[0] != c.tracking[1]      # the tremor moves the hand in free motion
    text = sensitivity_doc.write([spec], [res], tmp_path / "s.png")
    assert "| scheme \\ operator.k_h = operator.active.amplitude | 50/0 | 50/1 |" in text


NOISE = {"master.sensing.v_std": [0.1, 0.2], "slave.sensing.v_std": [0.1, 0.2]}
SEEDS = {"master.sensing.seed": [0, 1], "slave.sensing.seed": [0, 1]}
V_STD = list(NOISE)


def noise_spec(axes, zips, pin=()):
    """smc and impedance over two velocity-noise levels (2 s runs)."""
    return spec_from_mapping({
        "scenario": str(CONFIG), "set": [*SHORT, *pin],
        "axes": {"controller": ["smc", "impedance"], **axes}, "zip": zips,
        "metrics": ["tracking_rms", "hold_force_mean", "hold_force_std"],
        "search": {"max_round_trip": {"max": 0.06, "resolution": 0.02}}})


@pytest.fixture(scope="module")
def noise_study(tmp_path_factory):
    """Two realisations (seeds 0 and 1) per point; the cache's folder."""
    spec = noise_spec({**NOISE, **SEEDS}, [V_STD, list(SEEDS)])
    cache = tmp_path_factory.mktemp("noise")
    return spec, run_study(spec, cache=cache), cache


def test_sensitivity_noise_verdict_holds_over_every_realisation(noise_study, tmp_path):
    spec, res, _ = noise_study
    assert sensitivity_doc.realisations(spec) == [(0, 0), (1, 1)]
    by = {(r["controller"], r["master.sensing.v_std"], r["master.sensing.seed"]): r
          for r in res.rows}
    assert len(by) == 8 and all(r["status"] == "ok" for r in res.rows)
    # the case in point: at σ_v = 0.2 smc fails at seed 0 and passes at seed 1
    assert by[("smc", 0.2, 0)]["failure"] == "contact oscillation"
    assert by[("smc", 0.2, 1)]["failure"] == ""
    label, cs = sensitivity_doc.curves(spec, res)
    assert label == "master.sensing.v_std = slave.sensing.v_std"
    assert [c.scheme for c in cs] == ["smc", "impedance"] and cs[0].values == ["0.1", "0.2"]
    assert cs[0].verdict == ["", "contact oscillation (1 of 2 seeds)"]
    for c in cs:
        assert c.seeds == 2
        for i, v in enumerate((0.1, 0.2)):
            rs = [by[(c.scheme, v, s)] for s in (0, 1)]
            if c.scheme == "impedance":
                assert c.verdict[i] == "" and not any(r["failure"] for r in rs)
            ok = [r["max_round_trip_ok_rt"] or 0.0 for r in rs]
            assert c.ok_rt[i] == min(ok) and c.rt_span[i][:2] == (min(ok), max(ok))
            assert c.capped[i] == all(r["max_round_trip_fail_rt"] is None for r in rs)
            assert c.tracking[i] == max(r["tracking_rms"] for r in rs)
            assert c.hold[i][1] == max(r["hold_force_std"] for r in rs)
            assert c.digests[i] == tuple(r["trajectory_digest"] for r in rs)
    assert all(len(set(d)) == 2 for c in cs for d in c.digests)   # two realisations
    text = sensitivity_doc.write([spec], [res], tmp_path / "s.png")
    assert (tmp_path / "s.png").stat().st_size > 0
    assert "fails at 0.2: contact oscillation (1 of 2 seeds)" in text
    assert "; contact oscillation (1 of 2 seeds); " in text          # the table's cell
    assert sensitivity_doc.tolerance(cs).endswith(
        "limit at every one of the 2 seeds: smc " + ("0.1" if cs[0].capped[0] else "none")
        + ", impedance " + ("every value" if all(cs[1].capped) else "0.1" if cs[1].capped[0]
                            else "none") + ".")
    assert "Per cell, over the 2 seeds:" in text


def test_sensitivity_spec_without_realisations_is_one_run_per_point(noise_study, tmp_path):
    """The same points at seed 1 only, pinned by `set`: one realisation, read as before
    (and smc passes at σ_v = 0.2, which the two seeds above overturn)."""
    spec = noise_spec(NOISE, [V_STD], pin=["master.sensing.seed=1", "slave.sensing.seed=1"])
    assert sensitivity_doc.realisations(spec) == [()]
    res = run_study(spec, cache=noise_study[2])
    assert res.computed == 0            # every point is the seeded study's seed 1
    by = {(r["controller"], r["master.sensing.v_std"]): r for r in res.rows}
    label, cs = sensitivity_doc.curves(spec, res)
    text = sensitivity_doc.write([spec], [res], tmp_path / "s.png")
    assert cs[0].verdict == ["", ""]
    for c in cs:
        assert c.seeds == 1 and c.rt_span is None and c.tracking_span is None
        cells = []
        for i, v in enumerate((0.1, 0.2)):
            r = by[(c.scheme, v)]
            assert c.digests[i] == r["trajectory_digest"]
            ge = "≥ " if r["max_round_trip_fail_rt"] is None else ""
            cells.append(f"{ge}{(r['max_round_trip_ok_rt'] or 0.0) * 1e3:.0f} ms; "
                         f"{r['failure'] or 'ok'}; {r['tracking_rms'] * 1e3:.3g} mrad; "
                         f"{r['hold_force_mean']:.3g} ± {r['hold_force_std']:.2g} N·m")
        assert f"| {c.scheme} | " + " | ".join(cells) + " |" in text
    assert "Per cell: largest stable round trip; verdict at 100 ms; tracking RMS; held " \
           "force:" in text
    assert "seeds" not in text and "seed 0: one realisation per point" in text
    assert sensitivity_doc.tolerance(cs).startswith(
        "Every value from 0 up to this one passes at 100 ms and holds to the search's limit: ")


def test_sensitivity_realisations_are_both_seeds_zipped():
    spec = noise_spec({**NOISE, **SEEDS}, [V_STD])          # the seeds crossed, not zipped
    with pytest.raises(ValueError, match="one axis group"):
        sensitivity_doc.curves(spec, None)
    spec = noise_spec({**NOISE, "master.sensing.seed": [0, 1]}, [V_STD])
    with pytest.raises(ValueError, match="both or neither"):
        sensitivity_doc.realisations(spec)
    spec = noise_spec({**NOISE, "master.sensing.seed": [1, 1], "slave.sensing.seed": [1, 1]},
                      [V_STD, list(SEEDS)])
    with pytest.raises(ValueError, match="a realisation twice"):
        sensitivity_doc.realisations(spec)


def _curve(scheme, capped, verdict):
    n = len(capped)
    return sensitivity_doc.Curve(scheme, ["0", "0.1", "1"][:n], [1.0 if c else 0.0 for c in capped],
                                 list(capped), list(verdict), [1e-3] * n, [(7.0, 0.1)] * n,
                                 [str(i) for i in range(n)], {})


def test_sensitivity_tolerance_and_a_failure_that_passes_at_the_limit():
    cs = [_curve("a", [True, True, True], ["", "", ""]),
          _curve("b", [True, True, False], ["", "", "contact oscillation"]),
          _curve("c", [True, True, True], ["", "contact oscillation", ""]),
          _curve("d", [False, True, True], ["", "", ""])]
    assert sensitivity_doc.tolerance(cs) == (
        "Every value from 0 up to this one passes at 100 ms and holds to the search's limit: "
        "a every value, b 0.1, c 0, d none.")
    text = sensitivity_doc.findings("q", cs[2])
    assert "at 0.1 it fails at 100 ms but passes at the search's limit" in text


def test_longest_points_are_handed_out_first():
    jobs = [_Pending(None, str(i), {}, cost) for i, cost in enumerate([5.0, 9.0, 5.0, 1.0])]
    prio = priorities(jobs)
    assert sorted(range(4), key=lambda i: -prio[i]) == [1, 0, 2, 3]


def test_local_cluster_settings_and_batches():
    import operator

    import dask
    from distributed import Client
    from teleop_analysis.study.cluster import LOCAL_CONFIG, DaskExecutor, local_cluster
    with local_cluster(1) as c:
        with Client(c) as client:
            got = client.run(lambda: {k: dask.config.get(k) for k in LOCAL_CONFIG})
            assert list(got.values()) == [LOCAL_CONFIG]
            assert c.scheduler.WORKER_SATURATION == 1.0
        with DaskExecutor(c.scheduler_address) as ex:
            assert ex.batch_size(10) == 2 and ex.batch_size(3) == 1
            assert ex.batch_size(1000) == 8
            out = list(ex.map_unordered(operator.neg, list(range(10)), list(range(10))))
        assert sorted(out) == [(i, -i) for i in range(10)]


GAINS = REPO / "studies" / "tuned_gains.yaml"      # an output of the tuning, not a spec


@pytest.mark.parametrize("name", sorted(p.name for p in (REPO / "studies").glob("*.yaml")
                                        if p != GAINS))
def test_every_shipped_spec_is_valid(name):
    spec = load_spec(REPO / "studies" / name)
    check_axes(spec, BaseScenario(spec.scenario))      # every axis value on the scenario
    assert combine(spec)


def test_every_document_names_shipped_specs():
    for doc in documents.DOCUMENTS.values():
        for f in doc.specs:
            assert (documents.STUDIES / f).is_file(), f


@pytest.mark.parametrize("body, message", [
    ({"axes": {"pd.k_m": [True]}}, "axis pd.k_m = True: pd.k_m = True: expected a number"),
    ({"axes": {"controller": [3]}}, "axis controller = 3"),
    ({"axes": {"wall.k_w": "1000"}}, "axis wall.k_w = '1000': expected a list"),
    ({"axes": {"wall": [1]}}, "axis wall = 1: wall: is a section"),
    ({"search": {"theory_round_trip": {"max": 1}}}, "theory_round_trip takes no parameters"),
])
def test_more_bad_input_before_any_point(tmp_path, capsys, body, message):
    assert_spec_refused({"scenario": str(CONFIG), "set": SHORT, **body}, tmp_path, capsys,
                        message)


def test_documents_command_bad_input(capsys, tmp_path):
    assert documents.main(["nosuch", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "'nosuch': not a shipped document" in err
    assert documents.main(["--workers", "0", "--out", str(tmp_path)]) == 2


def test_tuning_picks_the_best_passing_point_and_writes_its_gains(tmp_path):
    spec = spec_from_mapping({
        "scenario": str(CONFIG), "set": ["controller=pd", *SHORT],
        "axes": {"pd.k_m": [20.0, 80.0], "pd.k_s": [20.0, 80.0],
                 "pd.b_m": [2.0, 0.25], "pd.b_s": [1.0, 0.125]},
        "zip": [["pd.k_m", "pd.k_s"], ["pd.b_m", "pd.b_s"]], "metrics": ["tracking_rms"]})
    res = run_study(spec, cache=tmp_path / "cache")
    passing = [r for r in res.rows if r["failure"] == ""]
    assert passing                                          # the defaults pass at least
    best = min(passing, key=lambda r: r["tracking_rms"])
    c = tuning_doc.choose(spec, res)
    assert c.default == (0, 0) and c.evaluations == 4
    assert c.gains == {k: best[k] for k in spec.axes}
    text = tuning_doc.write([spec], [res], tmp_path / "t.png", tmp_path / "gains.yaml")
    items = yaml.safe_load((tmp_path / "gains.yaml").read_text())["pd"]
    assert items == [f"{k}={best[k]!r}" for k in spec.axes]
    assert f"{best['tracking_rms'] * 1e3:.3g}" in text and "| pd | 4 |" in text


def test_committed_study_documents_match_their_scenario_and_spec_files():
    from teleop_analysis import provenance
    folder = REPO / "docs" / "studies"
    assert provenance.stale(folder, REPO) == [], "regenerate with `make studies`"


def test_tuned_gains_are_set_items_of_the_scenario():
    gains = yaml.safe_load(GAINS.read_text())
    assert sorted(gains) == sorted(maps_doc.SCHEMES)
    for controller, items in gains.items():
        sc = load_scenario(CONFIG, overrides=[f"controller={controller}", *items])
        for item in items:
            key, value = item.split("=")
            section, name = key.rsplit(".", 1)
            got = sc.values
            for part in section.split("."):
                got = got[part]
            assert got[name] == float(value)


def test_round_trip_search_at_a_sample_time_above_1_ms(tmp_path):
    spec = spec_from_mapping({
        "scenario": str(CONFIG), "set": ["controller=pd", "dt=0.002", *SHORT],
        "axes": {"pd.b_s": [1.0]}, "metrics": ["tracking_rms"],
        "search": {"max_round_trip": {"max": 0.04, "resolution": 0.02}}})
    row = run_study(spec, cache=tmp_path).rows[0]
    assert row["status"] == "ok", row["reason"]
    n = row["max_round_trip_ok_rt"] / (2 * 0.002)          # whole samples each way
    assert n >= 1 and abs(n - round(n)) < 1e-9
