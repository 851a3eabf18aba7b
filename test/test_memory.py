"""Bounded memory: what streams (teleop-sim's chunks, the metrics, the bag read-back, the CSV
export) gives exactly what the whole-run computations give; what is capped stays capped.
(The memory figures themselves are measured by bench/bench_memory.py in `make bench`.)"""
from __future__ import annotations

import math

import numpy as np
import pytest

from teleop_runs import sim as sim_module
from teleop_runs.bag.arrays import TrajectoryStream, iter_trajectory, read_trajectory
from teleop_runs.bag.files import BagError
from teleop_runs.kinds import compute_metrics, metrics_accumulator
from teleop_bringup.launch.readback import read_back
from teleop_runs.sim import run_reference
from teleop_runs.trajectory import CsvWriter, max_column_difference
from teleop_channel import topics
from teleop_scenario.config import load_scenario


def _same(a: dict, b: dict) -> bool:
    return all(a[k] == b[k] or (isinstance(a[k], float) and math.isnan(a[k])
                                and math.isnan(b[k])) for k in a)


@pytest.fixture(scope="module")
def scenario():
    return load_scenario(duration=3.0, case="over", overrides=[
        "path.t_rise=0.1", "path.rise_time=0.8", "path.level=0.4", "path.t_fall=2.0",
        "path.fall_time=0.5", "wall.x_w=0.3"])


@pytest.fixture(scope="module")
def bag(tmp_path_factory, scenario):
    from teleop_bringup.launch.inprocess import run_inprocess
    path = tmp_path_factory.mktemp("mem") / "run.mcap"
    run = run_inprocess(scenario, path, run_id="00aa")
    assert run.received == run.sent
    return path


def test_streamed_simulation_equals_the_kept_one(scenario, tmp_path, monkeypatch):
    monkeypatch.setattr(sim_module, "CHUNK", 700)          # many chunks, a ragged last one
    kept = run_reference(scenario)
    acc, n = metrics_accumulator(scenario), []
    with CsvWriter(tmp_path / "s.csv", scenario.controller) as w:
        streamed = run_reference(scenario, keep=False, sinks=[
            lambda c: acc.add(c.table()), w.write, lambda c: n.append(len(c))])
    assert streamed.trajectory is None and sum(n) == len(kept.trajectory) == 3000
    assert max(n) == 700
    kept.trajectory.write_csv(tmp_path / "k.csv")
    assert (tmp_path / "s.csv").read_bytes() == (tmp_path / "k.csv").read_bytes()
    whole = compute_metrics(kept.trajectory.table(), scenario).as_dict()
    assert _same(acc.result().as_dict(), whole)
    assert whole["hold_force_mean"] > 0                      # the hold-phase sums were used


@pytest.mark.parametrize("block", [64, 1000, 65536])
def test_metrics_do_not_depend_on_the_pieces(scenario, monkeypatch, block):
    import teleop_runs.metrics.one_dof as metrics
    traj = run_reference(scenario).trajectory
    monkeypatch.setattr(metrics, "BLOCK", block)
    cols = traj.table()
    ref = compute_metrics(cols, scenario).as_dict()
    for size in (1, 333, 2999, 5000):
        acc = metrics_accumulator(scenario)
        for a in range(0, len(traj), size):
            acc.add({k: v[a:a + size] for k, v in cols.items()})
        assert acc.result().as_dict() == ref or _same(acc.result().as_dict(), ref)


def test_metrics_in_blocks_agree_with_the_whole_run_formulas(scenario):
    """Blocks much smaller than the run: the same numbers as numpy over the whole arrays
    (to rounding), including the tracking error that needs the delayed master."""
    import teleop_runs.metrics.one_dof as metrics
    traj = run_reference(scenario).trajectory
    cols = traj.table()
    old_block = metrics.BLOCK
    try:
        metrics.BLOCK = 100
        m = compute_metrics(cols, scenario)
    finally:
        metrics.BLOCK = old_block
    from teleop_runs.phases import PathTimes, phase_windows
    d1, x_m, x_s, f_e, t = scenario.d1, cols["x_m"], cols["x_s"], cols["f_e"], cols["t"]
    w = phase_windows(t, f_e, PathTimes.of(scenario))
    free = w.mask("free_motion", t) & (np.arange(len(x_s)) >= d1)
    delayed = np.concatenate([np.full(d1, np.nan), x_m[:-d1]])
    assert m.tracking_rms == pytest.approx(np.sqrt(np.mean((x_s - delayed)[free] ** 2)),
                                           rel=1e-12)
    hold = f_e[w.mask("held_contact", t)]
    assert hold.size and m.hold_force_mean == pytest.approx(np.mean(hold), rel=1e-12)
    assert m.hold_force_std == pytest.approx(np.std(hold), rel=1e-9)
    assert m.settling_time == pytest.approx(w.settling_time, nan_ok=True)
    assert m.first_contact == w.first_contact


def test_the_bag_streams_in_pieces_equal_to_the_whole(bag):
    stream = TrajectoryStream()
    pieces = list(iter_trajectory(bag, stream=stream, run_id="00aa"))
    whole = read_trajectory(bag)
    assert stream.ordered and stream.steps == len(whole) == 3000 and not stream.foreign
    assert len(pieces) > 1
    for side in ("master", "slave"):
        joined = {k: np.concatenate([getattr(p, side)[k] for p in pieces])
                  for k in getattr(whole, side)}
        assert max_column_difference(joined, getattr(whole, side)) == 0.0
    other = TrajectoryStream()
    with pytest.raises(BagError, match=r"no telemetry .* of run ffff \(\d+ message\(s\) of "
                                       r"other runs\)"):
        list(iter_trajectory(bag, stream=other, run_id="ffff"))
    assert other.foreign[topics.MASTER_TELEMETRY] > 0        # counted, not read


def test_read_back_equals_the_whole_run_metrics(bag, scenario):
    back = read_back(bag, scenario, "lockstep", "00aa")
    ref = compute_metrics(read_trajectory(bag).table(), scenario).as_dict()
    assert back.steps == 3000 and back.foreign == {}
    assert _same(back.metrics.as_dict(), ref)


def test_publisher_history_is_capped_by_bytes():
    assert topics.history_depth(200) == topics.QOS_DEPTH
    big = topics.message_bytes(1000, 21)                     # a lock-step telemetry batch
    depth = topics.history_depth(big)
    assert depth * big <= topics.HISTORY_BYTES < (depth + 1) * big
    assert topics.history_depth(10 ** 9) == topics.MIN_DEPTH
