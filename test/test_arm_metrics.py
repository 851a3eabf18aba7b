"""The arm metrics read block by block (teleop_runs.metrics.arm): the block-streamed result
equals the whole-array one, whatever the pieces fed, and the accumulator's memory is bounded
by its block and the contact segment, not by the run's length. The arm's windows are the
1-DOF ones (teleop_runs.phases) on the normal tip force: checked on synthetic traces with
analytic answers."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from arm_traces import SYN, follows_path, synthetic_arm_run
from teleop_runs.criteria import CRITERIA
from teleop_runs.metrics.arm import ArmMetricsAccumulator, whole_run_arm_metrics
from teleop_runs.kinds import compute_metrics, metrics_accumulator
from teleop_runs.sim import run_reference
from teleop_scenario.config import load_scenario

CONFIG = str(Path(__file__).resolve().parents[1] / "config" / "planar2.yaml")
SHORT = ["path.times=[0.0, 0.3, 1.3, 2.3, 2.8, 3.5]", "path.x=[0.25, 0.25, 0.46, 0.46, 0.30, 0.25]",
         "path.y=[0.15, 0.15, 0.20, 0.20, 0.20, 0.15]",
         "path.phases=[start, contact, hold, release, return]"]
SHORT_T_FALL = 2.3          # s, the end of SHORT's hold segment


@pytest.fixture(scope="module")
def run():
    sc = load_scenario(CONFIG, controller="smc", duration=4.0, overrides=SHORT)
    return sc, run_reference(sc).trajectory.table()


def _flat(m) -> dict[str, float]:
    d = m.as_dict()
    out = {k: v for k, v in d.items() if k != "phases"}
    for name, p in d["phases"].items():
        out.update({f"{name}.{k}": v for k, v in p.items() if k != "intervals"})
        out.update({f"{name}.intervals.{i}": v for i, iv in enumerate(p["intervals"])
                    for v in iv})
    return out


def _assert_close(a, b) -> None:
    fa, fb = _flat(a), _flat(b)
    assert fa.keys() == fb.keys()
    for k in fa:
        x, y = fa[k], fb[k]
        if x is None or y is None or isinstance(x, bool):
            assert x == y, k
        else:
            assert math.isclose(x, y, rel_tol=1e-12, abs_tol=1e-15), (k, x, y)


def _pieces(cols, sizes):
    n, i, j = len(cols["t"]), 0, 0
    while i < n:
        step = sizes[j % len(sizes)]
        yield {c: v[i:i + step] for c, v in cols.items()}
        i, j = i + step, j + 1


@pytest.mark.parametrize("block, sizes", [(997, [1000]), (1000, [1, 7, 333, 2500]),
                                          (50, [49, 51]), (65536, [123])])
def test_block_streamed_equals_whole_array(run, block, sizes):
    sc, cols = run
    whole = whole_run_arm_metrics(cols, sc)
    assert whole.hold_force_mean > 1.0 and whole.peak_penetration > 0.0   # contact was made
    assert whole.phases["held_contact"]["contact_share"] > 0.9
    assert whole.phases["free_motion"]["duration"] > 0.5
    acc = ArmMetricsAccumulator(sc, block=block)
    for piece in _pieces(cols, sizes):
        acc.add(piece)
    _assert_close(acc.result(), whole)
    assert acc.steps == len(cols["t"])


def test_compute_and_the_kind_table_accumulator_are_the_streamed_one(run):
    sc, cols = run
    acc = metrics_accumulator(sc)
    assert isinstance(acc, ArmMetricsAccumulator)
    for piece in _pieces(cols, [700]):
        acc.add(piece)
    # one block: bit for bit (as_dict: NaN as None, so that it compares equal)
    assert acc.result().as_dict() == compute_metrics(cols, sc).as_dict()


def _held_bytes(acc: ArmMetricsAccumulator) -> int:
    held = sum(v.nbytes for p in acc._queue.pieces for v in p.values())
    seg = acc._windows._segment or []
    held += sum(v.nbytes for p in seg for v in p.values())
    return held + sum(d.tail.nbytes for d in (acc._late, acc._wall) if d.tail is not None)


def test_memory_does_not_grow_with_the_run_length(run):
    sc, cols = run
    block = 500
    peaks = []
    for repeats in (2, 20):               # 8 s and 80 s of telemetry, the same rows again
        acc = ArmMetricsAccumulator(sc, block=block)
        peak = 0
        for _ in range(repeats):
            for piece in _pieces(cols, [300]):
                acc.add(piece)
                peak = max(peak, _held_bytes(acc))
        assert acc.steps == repeats * len(cols["t"])
        peaks.append(peak)
    assert peaks[0] == peaks[1]
    width = 5 + 8 * 2          # columns kept: t, both tips, 8 per-joint quantities (2 joints)
    segment = 5 * round(SHORT_T_FALL / sc.dt)     # five columns over [contact, t_fall)
    assert peaks[1] <= 8 * (width * (block + 300) + 4 * sc.d1 + sc.d2 + segment)
    assert acc.result().tracking_rms == acc.result().tracking_rms    # a number, not NaN


# ---- synthetic traces: the windows against analytic answers ----------------------------------
def test_a_force_that_follows_the_path_has_zero_held_std():
    from teleop_runs.phases import PathTimes
    sc = load_scenario(CONFIG, controller="smc", overrides=SYN)
    path = PathTimes.of(sc)
    assert (path.t_rise, path.plateau, path.t_fall) == (2.0, 13.0, 30.0)
    for m in (whole_run_arm_metrics(synthetic_arm_run(sc, follows_path), sc),
              compute_metrics(synthetic_arm_run(sc, follows_path), sc)):
        assert m.phases["held_contact"]["intervals"] == [[13.0, 30.0]]
        assert m.hold_force_mean == pytest.approx(5.0, abs=1e-12)
        assert m.hold_force_std == pytest.approx(0.0, abs=1e-12)
        assert m.hold_contact_fraction == 1.0 and m.bounces == 0 and m.contact_onsets == 1
        assert m.first_contact == pytest.approx(10.001)
        assert m.settling_time == pytest.approx(12.85 - 10.001, abs=2e-3)  # within 5 % of 5 N
        assert m.force_ratio == pytest.approx(1.0, abs=1e-12)   # the hand: the wall T2 later
        assert m.force_rms == pytest.approx(0.0, abs=1e-12)
        assert m.f_e_error_onset == 0.0 and m.f_e_error_held == 0.0
        assert m.sustained_contact and not m.contact_oscillation


def test_free_motion_excludes_the_release_transient():
    """A 2 mm tracking error during the 0.5 s after the release must not count; the same
    error in free motion proper does (RMS over the window, analytic)."""
    sc = load_scenario(CONFIG, controller="smc", overrides=SYN)
    release = 34.0                       # the force of follows_path is zero from here on
    base = compute_metrics(synthetic_arm_run(sc, follows_path), sc)
    transient = compute_metrics(synthetic_arm_run(
        sc, follows_path, lambda t: 0.002 * ((t >= release) & (t < release + 0.5))), sc)
    margin = max(CRITERIA.min_margin, CRITERIA.margin_factor * base.settling_time)
    assert margin > 0.5                  # the transient lies inside the settling margin
    assert base.task_tracking_rms == 0.0 and transient.task_tracking_rms == 0.0
    def bump(t):
        return 0.002 * ((t >= 38.0) & (t < 39.0))
    late = compute_metrics(synthetic_arm_run(sc, follows_path, bump), sc)
    t = np.arange(sc.steps) * sc.dt
    free = np.zeros(sc.steps, bool)
    for a, b in late.phases["free_motion"]["intervals"]:
        free |= (t >= a) & (t < b)
    assert late.phases["free_motion"]["intervals"][1][0] == pytest.approx(release + margin)
    expected = 0.002 * np.sqrt(np.count_nonzero(bump(t) > 0) / np.count_nonzero(free))
    assert late.task_tracking_rms == pytest.approx(expected, rel=1e-12)


def test_an_impact_bounce_is_counted_not_lost_contact():
    sc = load_scenario(CONFIG, controller="smc", overrides=SYN)

    def bounce(t):
        f = follows_path(t)
        return np.where((t >= 10.2) & (t < 10.25), 0.0, f)    # 50 ms off the wall at impact
    for m in (whole_run_arm_metrics(synthetic_arm_run(sc, bounce), sc),
              compute_metrics(synthetic_arm_run(sc, bounce), sc)):
        assert m.bounces == 1 and m.contact_onsets == 2
        assert m.hold_contact_fraction == 1.0 and m.sustained_contact


def test_no_contact_says_so():
    sc = load_scenario(CONFIG, controller="smc", overrides=SYN)
    m = compute_metrics(synthetic_arm_run(sc, lambda t: np.zeros_like(t)), sc)
    assert not m.contact and "no contact" in m.summary() and "nan" not in m.summary()


def test_path_times_of_a_task_path():
    """The first move (the first segment whose waypoints differ), the hold segment's start
    and end; without a hold segment no held window (plateau = withdrawal = the path's end)."""
    from teleop_plants.task_path import TaskPath
    from teleop_runs.phases import PathTimes
    p = TaskPath((0.0, 1.0, 3.0, 5.0, 8.0), (0.2, 0.2, 0.3, 0.3, 0.2), (0.1, 0.1, 0.1, 0.1, 0.1),
                 ("wait", "reach", "hold", "back"))
    assert PathTimes.of_task_path(p) == PathTimes(1.0, 3.0, 5.0)
    q = TaskPath((0.0, 2.0, 4.0), (0.2, 0.3, 0.3), (0.1, 0.1, 0.1), ("reach", "stay"))
    assert PathTimes.of_task_path(q) == PathTimes(0.0, 4.0, 4.0)
