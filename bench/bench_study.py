"""teleop-study: the engine's overhead per point and the 2-worker efficiency.

A study of N points (controllers × round trips, DURATION s each, every metric) against N
direct ``run_reference`` calls (the scenario loaded, the run, its metrics): in process
(the engine alone: resolution, hashes, cache writes, the table), on a warmed-up 1-worker
``LocalCluster`` and on a 2-worker one (the clusters started, and their workers' imports
done, before the clock starts; the start-up is reported apart). Efficiency = T(1 worker) /
(2 T(2 workers)).

    .venv/bin/python bench/bench_study.py [--points 8] [--duration 5]
"""
from __future__ import annotations

import argparse
import json
import tempfile
import time

from _common import ROOT

CONTROLLERS = ["smc", "impedance", "pd", "tdpa"]


def make_spec(points: int, duration: float):
    from teleop_analysis.study.spec import spec_from_mapping
    per = max(1, points // len(CONTROLLERS))
    rts = [round(0.02 * (i + 1), 3) for i in range(per)]
    return spec_from_mapping({"scenario": str(ROOT / "config" / "paper.yaml"),
                              "set": [f"duration={duration:g}"],
                              "axes": {"controller": CONTROLLERS, "round_trip": rts}})


def direct(spec) -> float:
    from teleop_analysis.study.points import combine
    from teleop_runs.metrics.one_dof import compute_metrics
    from teleop_runs.sim import run_reference
    from teleop_scenario.config import load_scenario
    t0 = time.perf_counter()
    for p in combine(spec):
        sc = load_scenario(spec.scenario, overrides=list(p.overrides))
        run = run_reference(sc)
        compute_metrics(run.trajectory.table(), sc, run.diverged)
    return time.perf_counter() - t0


def study(spec, executor) -> float:
    from teleop_analysis.study.engine import run_study
    with tempfile.TemporaryDirectory(prefix="bench-study-") as cache:
        t0 = time.perf_counter()
        res = run_study(spec, cache=cache, executor=executor)
        wall = time.perf_counter() - t0
    assert res.computed == len(res.points), res.summary()
    return wall


def on_cluster(spec, workers: int) -> tuple[float, float]:
    """(start-up s, study s) on a LocalCluster of ``workers``, warmed up."""
    from teleop_analysis.study.cluster import DaskExecutor, local_cluster
    t0 = time.perf_counter()
    cluster = local_cluster(workers)
    try:
        warm = make_spec(len(CONTROLLERS), 0.1)
        study(warm, DaskExecutor(cluster.scheduler_address))   # imports on every worker
        startup = time.perf_counter() - t0
        return startup, study(spec, DaskExecutor(cluster.scheduler_address))
    finally:
        cluster.close()


def run(points: int = 8, duration: float = 5.0) -> dict:
    from teleop_analysis.study.cluster import Serial
    spec = make_spec(points, duration)
    n = len(make_points(spec))
    study(make_spec(len(CONTROLLERS), 0.1), Serial())          # warm-up in process
    t_direct = direct(spec)
    t_serial = study(spec, Serial())
    start1, t_one = on_cluster(spec, 1)
    start2, t_two = on_cluster(spec, 2)
    return {"points": n, "duration_s": duration, "direct_s": t_direct,
            "serial_study_s": t_serial, "serial_ratio": t_serial / t_direct,
            "serial_overhead_per_point_s": (t_serial - t_direct) / n,
            "one_worker_s": t_one, "one_worker_ratio": t_one / t_direct,
            "one_worker_overhead_per_point_s": (t_one - t_direct) / n,
            "two_workers_s": t_two, "efficiency_2_vs_1": t_one / (2 * t_two),
            "startup_1_worker_s": start1, "startup_2_workers_s": start2}


def make_points(spec):
    from teleop_analysis.study.points import combine
    return combine(spec)


if __name__ == "__main__":
    p = argparse.ArgumentParser()
    p.add_argument("--points", type=int, default=8)
    p.add_argument("--duration", type=float, default=5.0)
    a = p.parse_args()
    print(json.dumps(run(a.points, a.duration), indent=2))
