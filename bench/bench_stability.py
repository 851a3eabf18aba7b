"""Benchmark of the absolute-stability analysis (teleop_analysis.llewellyn).

* ``stability_check_s``: one Llewellyn check of the derived hybrid matrix over 10^5
  log-spaced frequencies (1e-3 rad/s to π/dt), pole count included, for config/paper.yaml;
* ``max_delay_bisection_s``: one max-delay bisection (derived form, default 2000 points per
  evaluation, relative width 1e-3) for a configuration where it really bisects (impedance
  law, L_h = L_e = 2 /s, k̄s = 2: the criterion holds up to about 0.176 s).

Each figure is the median of ``repeats`` runs of time.perf_counter().  Run:
``PYTHONPATH=... python bench/bench_stability.py``.
"""
from __future__ import annotations

import statistics
import time


def _median_time(fn, repeats: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def run(repeats: int = 3) -> dict:
    from teleop_analysis.llewellyn import check, max_round_trip_delay
    from teleop_analysis.stability_cli import ScenarioSource

    paper = ScenarioSource().model()
    tuned = ScenarioSource(controller="impedance").model(
        {"master.observer.gain": 2.0, "slave.observer.gain": 2.0, "slave.impedance.k_bar": 2.0})
    check(paper, "derived", points=1000)                      # warm-up (imports, caches)
    t_check, r = _median_time(lambda: check(paper, "derived", points=100_000), repeats)
    t_bisect, md = _median_time(lambda: max_round_trip_delay(tuned, "derived"), repeats)
    return {"stability_check_s": t_check, "max_delay_bisection_s": t_bisect,
            "check_points": 100_000, "check_absolutely_stable": r.absolutely_stable,
            "bisection_evaluations": md.evaluations,
            "bisection_max_round_trip_delay_s": md.max_round_trip_delay}


if __name__ == "__main__":
    for key, value in run().items():
        print(f"{key}: {value:.4g}" if isinstance(value, float) else f"{key}: {value}")
