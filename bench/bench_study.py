"""teleop-study: the engine's overhead per point and the 2-worker efficiency.

A study of N points (controllers × round trips, DURATION s each, every metric) against N
direct ``run_reference`` calls (the scenario loaded, the run, its metrics): in process
(the engine alone: resolution, hashes, cache writes, the table), on a warmed-up 1-worker
``LocalCluster`` and on a 2-worker one (the clusters started, and their workers' imports
done, before the clock starts; the start-up is reported apart). Efficiency = T(1 worker) /
(2 T(2 workers)). CPU seconds too (this process, which holds the local scheduler, plus
the workers' CPU inside each point's evaluation): less sensitive to a loaded machine than
the wall clock. Medians of interleaved repeats: on a shared machine single runs vary by
a factor of several.

    .venv/bin/python bench/bench_study.py [--points 8] [--duration 5]
"""
from __future__ import annotations

import argparse
import json
import os
import tempfile
import time

from _common import ROOT, median

CONTROLLERS = ["smc", "impedance", "pd", "tdpa"]


def make_spec(points: int, duration: float):
    from teleop_analysis.study.spec import spec_from_mapping
    per = max(1, points // len(CONTROLLERS))
    rts = [round(0.02 * (i + 1), 3) for i in range(per)]
    return spec_from_mapping({"scenario": str(ROOT / "config" / "paper.yaml"),
                              "set": [f"duration={duration:g}"],
                              "axes": {"controller": CONTROLLERS, "round_trip": rts}})


def direct(spec) -> tuple[float, float]:
    """(wall s, CPU s) of the points as direct calls."""
    from teleop_analysis.study.points import combine
    from teleop_runs.kinds import compute_metrics
    from teleop_runs.sim import run_reference
    from teleop_scenario.config import load_scenario
    t0, c0 = time.perf_counter(), time.process_time()
    for p in combine(spec):
        sc = load_scenario(spec.scenario, overrides=list(p.overrides))
        run = run_reference(sc)
        compute_metrics(run.trajectory.table(), sc, run.diverged)
    return time.perf_counter() - t0, time.process_time() - c0


def study(spec, executor) -> tuple[float, float]:
    """(wall s, CPU s) of the study on ``executor``, from an empty cache."""
    from teleop_analysis.study.engine import run_study
    from teleop_analysis.study.cluster import Serial
    with tempfile.TemporaryDirectory(prefix="bench-study-") as cache:
        t0, c0 = time.perf_counter(), time.process_time()
        res = run_study(spec, cache=cache, executor=executor)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    assert res.computed == len(res.points), res.summary()
    if not isinstance(executor, Serial):     # the workers' CPU in evaluate, per point
        cpu += sum(r["cpu_s"] for r in res.rows)
    return wall, cpu


def run(points: int = 8, duration: float = 5.0, repeats: int = 3) -> dict:
    """Medians over ``repeats``, the variants interleaved (the machine's load is shared)."""
    from teleop_analysis.study.cluster import DaskExecutor, Serial, local_cluster
    spec = make_spec(points, duration)
    from teleop_analysis.study.points import combine
    n = len(combine(spec))
    warm = make_spec(len(CONTROLLERS), 0.1)
    study(warm, Serial())                                      # imports in process
    clusters, startup = {}, {}
    try:
        for workers in (1, 2):
            t0 = time.perf_counter()
            clusters[workers] = local_cluster(workers)
            study(warm, DaskExecutor(clusters[workers].scheduler_address))  # workers' imports
            startup[workers] = time.perf_counter() - t0
        times: dict[str, list[float]] = {k: [] for k in ("direct", "serial", "one", "two")}
        for _ in range(repeats):
            times["direct"].append(direct(spec))
            times["serial"].append(study(spec, Serial()))
            times["one"].append(study(spec, DaskExecutor(clusters[1].scheduler_address)))
            times["two"].append(study(spec, DaskExecutor(clusters[2].scheduler_address)))
    finally:
        for c in clusters.values():
            c.close()
    t = {k: median([w for w, _ in v]) for k, v in times.items()}
    c = {k: median([u for _, u in v]) for k, v in times.items()}
    return {"points": n, "duration_s": duration, "repeats": repeats,
            "load_average": os.getloadavg()[0],
            "cpu_direct_s": c["direct"], "cpu_serial_ratio": c["serial"] / c["direct"],
            "cpu_one_worker_ratio": c["one"] / c["direct"],
            "cpu_one_worker_overhead_per_point_s": (c["one"] - c["direct"]) / n,
            "cpu_two_workers_ratio": c["two"] / c["direct"],
            "direct_s": t["direct"], "serial_study_s": t["serial"],
            "serial_ratio": t["serial"] / t["direct"],
            "serial_overhead_per_point_s": (t["serial"] - t["direct"]) / n,
            "one_worker_s": t["one"], "one_worker_ratio": t["one"] / t["direct"],
            "one_worker_overhead_per_point_s": (t["one"] - t["direct"]) / n,
            "two_workers_s": t["two"], "efficiency_2_vs_1": t["one"] / (2 * t["two"]),
            "startup_1_worker_s": startup[1], "startup_2_workers_s": startup[2],
            "all_s": times}


if __name__ == "__main__":
    p = argparse.ArgumentParser()
    p.add_argument("--points", type=int, default=8)
    p.add_argument("--duration", type=float, default=5.0)
    p.add_argument("--repeats", type=int, default=3)
    a = p.parse_args()
    print(json.dumps(run(a.points, a.duration, a.repeats), indent=2))
