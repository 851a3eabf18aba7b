"""The arm metrics read block by block (teleop_runs.metrics.arm): the block-streamed result
equals the whole-array one, whatever the pieces fed, and the accumulator's memory is bounded
by its block, not by the run's length."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from teleop_runs.metrics.arm import ArmMetricsAccumulator, whole_run_arm_metrics
from teleop_runs.kinds import compute_metrics, metrics_accumulator
from teleop_runs.sim import run_reference
from teleop_scenario.config import load_scenario

CONFIG = str(Path(__file__).resolve().parents[1] / "config" / "planar2.yaml")
SHORT = ["path.times=[0.0, 0.3, 1.3, 2.3, 2.8, 3.5]", "path.x=[0.25, 0.25, 0.46, 0.46, 0.30, 0.25]",
         "path.y=[0.15, 0.15, 0.20, 0.20, 0.20, 0.15]",
         "path.phases=[start, contact, hold, release, return]"]


@pytest.fixture(scope="module")
def run():
    sc = load_scenario(CONFIG, controller="smc", duration=4.0, overrides=SHORT)
    return sc, run_reference(sc).trajectory.table()


def _flat(m) -> dict[str, float]:
    d = m.as_dict()
    out = {k: v for k, v in d.items() if k != "phases"}
    for name, p in d["phases"].items():
        out.update({f"{name}.{k}": v for k, v in p.items()})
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
    assert whole.phases["hold"]["contact_share"] > 0.9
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
    return held + (acc._tail.nbytes if acc._tail is not None else 0)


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
    assert peaks[1] <= 8 * width * (block + 300) + 8 * 4 * sc.d1
    assert acc.result().tracking_rms == acc.result().tracking_rms    # a number, not NaN
