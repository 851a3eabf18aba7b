"""teleop-study: the engine's overhead per point and the 2-worker efficiency.

A study of N points (controllers × round trips, DURATION s each, every metric; default the
paper's 50 s run, the point of the shipped studies and the comparison) against N
direct ``run_reference`` calls (the scenario loaded, the run, its metrics): in process
(the engine alone: resolution, hashes, cache writes, the table), on a warmed-up 1-worker
``LocalCluster`` and on a 2-worker one (the clusters started, and their workers' imports
done, before the clock starts; the start-up is reported apart; one cluster alive at a time,
started anew for each measurement). Efficiency = T(1 worker) /
(2 T(2 workers)); ``bare_efficiency_2_vs_1`` is the same of the direct calls on two plain
processes against one (:func:`bare`: the machine's own scaling, whose two vCPUs may share a
host core), and ``efficiency_vs_bare`` the clusters' against it, repeat by repeat.
``scaling``: the same three from ``--scaling-rounds`` rounds on clusters and a process pool
kept alive, the four variants of a round seconds apart (the CPU one second of compute
costs on this shared machine drifts over tens of seconds, and a round's ratios see the
same drift on both sides); the scaling figure the documents quote.

CPU seconds too: this process (the driver, which holds the local scheduler and, on a
LocalCluster, the nannies) plus every worker process (and nanny
process elsewhere) whole over the study (``Client.run`` of
``time.process_time`` before and after: their event loops, heartbeats and result transfers
count, not only the points' own compute), against the direct calls' CPU. Less sensitive to
a loaded machine than the wall clock, but not immune: the clusters' idle CPU (a few % of a
core per process) grows with the wall time a loaded machine stretches the study to. Medians
of interleaved repeats: on a shared machine single runs vary by a factor of several. The
clusters are made by ``teleop_analysis.study.cluster.local_cluster`` (its Dask settings,
``LOCAL_CONFIG``), as ``teleop-study`` makes them; ``--defaults`` adds clusters with Dask's
defaults (``dask_defaults``: the before of LOCAL_CONFIG).

``engine_fixed_s`` and ``engine_per_point_s`` fit the 1-worker study's CPU as a + b N on
studies of 8 and 32 points of 10 steps (the compute next to nothing): a is paid once per
study (the client, the first task), b per point; ``engine_per_point_ratio`` is b against
a point's own compute here (the target: <= 0.05).

The ``in_run_*`` ratios divide all the CPU of a study (driver and cluster) by its points'
own compute measured in the same run (``compute_s``: the run and metrics' thread CPU on the
worker), so the same minute of a loaded machine is on both sides; ``busy_fraction_*`` is
the share of the workers' wall time spent inside a point (1: no worker ever idle).
``compute_vs_direct`` closes the chain to the direct calls: each point's ``compute_s``
against a direct call of the same point right before or after it (thread CPU, in this
process; the order alternating from pair to pair, 3 pairs per point; the median ratio), so
that ``overhead_one_worker`` =
``in_run_cpu_ratio_one`` × ``compute_vs_direct`` - 1 is the one-worker study's CPU beyond N
direct calls with no minute of the shared machine on one side only. The whole-study ratios
against the direct calls (``cpu_*_ratio``) are kept, but on a shared machine the CPU one
second of compute costs drifts by 10-40 % from one variant's seconds to the next's (SMT
siblings, other tenants) and swamps a few % of overhead. ``dask_floor_one_worker``: Dask
alone on the 1-worker cluster, bare spinning tasks as many and as long as the study's
batches (:func:`dask_floor`), the part of the overhead no engine code can remove.

    .venv/bin/python bench/bench_study.py [--points 8] [--duration 50]
"""
from __future__ import annotations

import argparse
import json
import os
import tempfile
import time

from _common import ROOT, median

CONTROLLERS = ["smc", "impedance", "pd", "tdpa"]
FIT_POINTS = (8, 32)        # the engine-cost fit's study sizes
FIT_DURATION = 0.01         # s: its points' scenario (10 steps)


def make_spec(points: int, duration: float):
    from teleop_analysis.study.spec import spec_from_mapping
    per = max(1, points // len(CONTROLLERS))
    rts = [round(0.02 * (i + 1), 3) for i in range(per)]
    return spec_from_mapping({"scenario": str(ROOT / "config" / "paper.yaml"),
                              "set": [f"duration={duration:g}"],
                              "axes": {"controller": CONTROLLERS, "round_trip": rts}})


def direct_call(scenario, items) -> None:
    """One point as a direct call: the scenario file loaded with its ``--set`` items, the
    reference run, its metrics."""
    from teleop_runs.kinds import compute_metrics
    from teleop_runs.sim import run_reference
    from teleop_scenario.config import load_scenario
    sc = load_scenario(scenario, overrides=list(items))
    run = run_reference(sc)
    compute_metrics(run.trajectory.table(), sc, run.diverged)


def direct(spec) -> tuple[float, float, float, float]:
    """(wall s, CPU s, CPU s, wall s) of the points as direct calls (the study's shape)."""
    from teleop_analysis.study.points import combine
    t0, c0 = time.perf_counter(), time.process_time()
    for p in combine(spec):
        direct_call(spec.scenario, p.overrides)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return wall, cpu, cpu, wall


def direct_calls(scenario: str, overrides: list[list[str]]) -> float:
    """The direct calls of the points given by their ``--set`` items (a process pool's
    task); returns their CPU seconds."""
    c0 = time.process_time()
    for items in overrides:
        direct_call(scenario, items)
    return time.process_time() - c0


def bare(spec, workers: int) -> tuple[float, float, float, float]:
    """(wall s, CPU s, CPU s, wall s) of the direct calls on ``workers`` plain processes
    (``concurrent.futures``, spawned and warmed up before the clock starts; point i to
    process i mod workers): the machine's own scaling, no Dask, the baseline of the
    clusters' efficiency."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor
    from teleop_analysis.study.points import combine
    items = [list(p.overrides) for p in combine(spec)]
    chunks = [items[i::workers] for i in range(workers)]
    warm = [items[:1] for _ in range(workers)]
    with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as ex:
        list(ex.map(_warm_direct, [str(spec.scenario)] * workers, warm))
        t0 = time.perf_counter()
        cpu = sum(ex.map(direct_calls, [str(spec.scenario)] * workers, chunks))
        wall = time.perf_counter() - t0
    return wall, cpu, cpu, wall


def _warm_direct(scenario: str, overrides: list[list[str]]) -> None:
    """The imports and one scenario load in a pool's process (a short run)."""
    from teleop_scenario.config import load_scenario
    from teleop_runs.sim import run_reference
    run_reference(load_scenario(scenario, overrides=[*overrides[0], "duration=0.1"]))
    time.sleep(0.2)           # each process takes one warm-up task


def spin(seconds: float) -> float:
    """Pure-Python work for ``seconds`` of this thread's CPU; returns the CPU it took."""
    t0, x = time.thread_time(), 0
    while time.thread_time() - t0 < seconds:
        for i in range(10000):
            x += i
    return time.thread_time() - t0


def dask_floor(address: str, seconds: float, tasks: int) -> float:
    """All CPU of the driver and the cluster at ``address`` beyond the tasks' own, for
    ``tasks`` bare spinning tasks of ``seconds`` each (no engine, no simulator: what Dask
    alone costs beside a point of that length), as a fraction of the tasks' CPU."""
    from distributed import Client
    with Client(address, timeout="10s") as client:
        client.submit(spin, 0.01, pure=False).result()
        w0, c0 = _cluster_cpu(address), time.process_time()
        own = sum(client.gather([client.submit(spin, seconds, pure=False)
                                 for _ in range(tasks)]))
        w1, c1 = _cluster_cpu(address), time.process_time()
    return (w1 - w0 + c1 - c0) / own - 1


def compute_vs_direct(spec, repeats: int = 3) -> float:
    """Median over the points (and ``repeats``) of a point's ``compute_s`` in
    :func:`~teleop_analysis.study.evaluate.evaluate` against a direct call of the same
    point (the thread CPU of load, run and metrics) right before or after it (the order
    alternating from pair to pair), in this process."""
    from teleop_analysis.study.cache import scenario_hash
    from teleop_analysis.study.evaluate import evaluate
    from teleop_analysis.study.points import BaseScenario, combine
    base, ratios = BaseScenario(spec.scenario), []

    def one_direct(p) -> float:
        t0 = time.thread_time()
        direct_call(spec.scenario, p.overrides)
        return time.thread_time() - t0

    def in_engine(p) -> float:
        data, resolved = base.resolve(p.overrides)
        return evaluate({"data": data, "scenario_hash": scenario_hash(resolved.values),
                         "run": True, "searches": []})["compute_s"]
    pairs = [p for _ in range(repeats) for p in combine(spec)]
    for i, p in enumerate(pairs):
        if i % 2:
            engine_s = in_engine(p)
            direct_s = one_direct(p)
        else:
            direct_s = one_direct(p)
            engine_s = in_engine(p)
        ratios.append(engine_s / direct_s)
    return median(ratios)


_CLIENTS: dict = {}     # address -> the measuring client, kept open for the cluster's life


def _cluster_cpu(address: str) -> float:
    """CPU s so far of every worker and nanny process of the cluster at ``address`` (through
    one client kept open: no connection of its own inside a measured interval); a nanny in
    this process (a LocalCluster's) is in this process's CPU already."""
    from distributed import Client
    if address not in _CLIENTS:
        _CLIENTS[address] = Client(address, timeout="10s")
    c = _CLIENTS[address]
    # a LocalCluster's nannies live in this process, whose CPU is counted already
    elsewhere = any(pid != os.getpid() for pid in c.run(os.getpid, nanny=True).values())
    return (sum(c.run(time.process_time).values())
            + (sum(c.run(time.process_time, nanny=True).values()) if elsewhere else 0.0))


def _close_client(address: str) -> None:
    client = _CLIENTS.pop(address, None)
    if client is not None:
        client.close()


def study(spec, executor) -> tuple[float, float, float, float]:
    """(wall s, CPU s, compute s, busy s) of the study on ``executor``, from an empty cache:
    CPU of this process and the cluster's; compute: the points' run and metrics alone
    (``compute_s``, the CPU of what a direct call does, measured in the same run); busy:
    the sum of the points' evaluation wall times (a worker busy with a point)."""
    from teleop_analysis.study.engine import run_study
    from teleop_analysis.study.cluster import Serial
    remote = None if isinstance(executor, Serial) else executor.target
    with tempfile.TemporaryDirectory(prefix="bench-study-") as cache:
        w0 = _cluster_cpu(remote) if remote else 0.0
        t0, c0 = time.perf_counter(), time.process_time()
        res = run_study(spec, cache=cache, executor=executor)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        w1 = _cluster_cpu(remote) if remote else 0.0
    assert res.computed == len(res.points), res.summary()
    return (wall, cpu + (w1 - w0), sum(r["compute_s"] for r in res.rows),
            sum(r["wall_s"] for r in res.rows))


def run(points: int = 8, duration: float = 50.0, repeats: int = 3,
        defaults: bool = False) -> dict:
    """Medians over ``repeats``, the variants interleaved (the machine's load is shared);
    ``defaults``: also on clusters with Dask's default settings (``one_default``,
    ``two_default``: what LOCAL_CONFIG changes)."""
    from teleop_analysis.study.cluster import (BATCHES_PER_THREAD, MAX_BATCH, DaskExecutor,
                                               Serial, local_cluster)
    spec = make_spec(points, duration)
    from teleop_analysis.study.points import combine
    n = len(combine(spec))
    warm = make_spec(len(CONTROLLERS), 0.1)
    study(warm, Serial())                                      # imports in process
    startup: dict[str, list[float]] = {}
    variants = {"one": (1, None), "two": (2, None)}
    if defaults:
        variants.update(one_default=(1, {}), two_default=(2, {}))
    times: dict[str, list] = {k: [] for k in ("direct", "serial", "bare_one", "bare_two",
                                              *variants)}
    fit: dict[int, list[float]] = {}
    floor: list[float] = []
    def on_cluster(name: str, workers: int, config) -> None:
        # one cluster at a time, started for this measurement: the scheduler lives in
        # this process, and another cluster's idle scheduler would count in its CPU
        t0 = time.perf_counter()
        with local_cluster(workers, config) as cluster:
            address = cluster.scheduler_address
            _cluster_cpu(address)                                 # its client, now
            study(warm, DaskExecutor(address))                    # workers' imports
            startup.setdefault(name, []).append(time.perf_counter() - t0)
            times[name].append(study(spec, DaskExecutor(address)))
            if name == "one":                 # the engine's own cost: fixed and per point
                for m in FIT_POINTS:
                    fit.setdefault(m, []).append(
                        study(make_spec(m, FIT_DURATION), DaskExecutor(address))[1])
                # Dask's own: bare tasks as many and as long as the study's batches
                size = max(1, min(MAX_BATCH, n // BATCHES_PER_THREAD))   # one thread
                batches = -(-n // size)
                floor.append(dask_floor(address, times["one"][-1][2] / batches, batches))
            _close_client(address)

    steps = [lambda: times["direct"].append(direct(spec)),
             lambda: times["serial"].append(study(spec, Serial())),
             lambda: times["bare_one"].append(bare(spec, 1)),
             lambda: times["bare_two"].append(bare(spec, 2))]
    steps += [lambda name=name, w=w, c=c: on_cluster(name, w, c)
              for name, (w, c) in variants.items()]
    for r in range(repeats):
        # the order rotates from repeat to repeat: no variant always first after a pause
        for step in steps[r % len(steps):] + steps[:r % len(steps)]:
            step()
    startup = {k: median(v) for k, v in startup.items()}
    out = summarise(times, n, duration, repeats, startup)
    out["compute_vs_direct"] = compute_vs_direct(spec)
    out["dask_floor_one_worker"] = median(floor)
    out["overhead_one_worker"] = out["in_run_cpu_ratio_one"] * out["compute_vs_direct"] - 1
    # the 1-worker study's CPU against its number of points, at FIT_DURATION (the compute
    # next to nothing): a + b N, a the cost per study, b per point
    (n1, c1), (n2, c2) = ((m, median(v)) for m, v in sorted(fit.items()))
    per_point = (c2 - c1) / (n2 - n1)
    out.update(engine_fixed_s=c1 - per_point * n1, engine_per_point_s=per_point,
               engine_per_point_ratio=per_point / (out["cpu_direct_s"] / n))
    return out


def scaling(spec, rounds: int) -> dict:
    """2-vs-1 efficiency measured in ``rounds`` rounds, each a 1-worker and a 2-worker
    study on clusters kept alive and the same direct calls on one and on two plain
    processes (a pool kept alive), the four in a rotating order: each round's ratios from
    studies seconds apart, the median over the rounds."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor
    from teleop_analysis.study.cluster import DaskExecutor, local_cluster
    from teleop_analysis.study.points import combine
    items = [list(p.overrides) for p in combine(spec)]
    scenario = str(spec.scenario)
    warm = make_spec(len(CONTROLLERS), 0.1)
    wall: dict[str, list[float]] = {"one": [], "two": [], "bare_one": [], "bare_two": []}
    with local_cluster(1) as c1, local_cluster(2) as c2, ProcessPoolExecutor(
            2, mp_context=multiprocessing.get_context("spawn")) as pool:
        for c in (c1, c2):
            study(warm, DaskExecutor(c.scheduler_address))
        list(pool.map(_warm_direct, [scenario] * 2, [items[:1]] * 2))

        def on_pool(chunks: list) -> float:
            t0 = time.perf_counter()
            list(pool.map(direct_calls, [scenario] * len(chunks), chunks))
            return time.perf_counter() - t0
        steps = {"one": lambda: study(spec, DaskExecutor(c1.scheduler_address))[0],
                 "two": lambda: study(spec, DaskExecutor(c2.scheduler_address))[0],
                 "bare_one": lambda: on_pool([items]),
                 "bare_two": lambda: on_pool([items[0::2], items[1::2]])}
        names = list(steps)
        for r in range(rounds):
            for name in names[r % 4:] + names[:r % 4]:
                wall[name].append(steps[name]())
    eff = [a / (2 * b) for a, b in zip(wall["one"], wall["two"])]
    bare_eff = [a / (2 * b) for a, b in zip(wall["bare_one"], wall["bare_two"])]
    return {"rounds": rounds, "efficiency_2_vs_1": median(eff),
            "bare_efficiency_2_vs_1": median(bare_eff),
            "efficiency_vs_bare": median([a / b for a, b in zip(eff, bare_eff)]),
            "per_round": {"efficiency": eff, "bare_efficiency": bare_eff}, "wall_s": wall}


def _paired(times: dict, num: str, den: str, i: int, factor: float = 1.0) -> float:
    """median over the repeats of times[num] / (factor times[den]), entry i (0 wall, 1 CPU)
    of the same repeat: a slow minute of the shared machine slows both alike."""
    return median([a[i] / (factor * b[i]) for a, b in zip(times[num], times[den])])


def _busy(times: list, workers: int) -> float:
    return median([v[3] / (workers * v[0]) for v in times])


def summarise(times: dict, n: int, duration: float, repeats: int, startup: dict) -> dict:
    """The ratios, each the median of the per-repeat ratios, and the medians of the times."""
    t = {k: median([v_[0] for v_ in v]) for k, v in times.items()}
    c = {k: median([v_[1] for v_ in v]) for k, v in times.items()}
    inrun = {k: median([v_[1] / v_[2] for v_ in v]) for k, v in times.items()}
    busy = {"one": _busy(times["one"], 1), "two": _busy(times["two"], 2)}
    out = {"points": n, "duration_s": duration, "repeats": repeats,
           "load_average": os.getloadavg()[0],
           "cpu_direct_s": c["direct"],
           "cpu_serial_ratio": _paired(times, "serial", "direct", 1),
           "cpu_one_worker_ratio": _paired(times, "one", "direct", 1),
           "cpu_one_worker_overhead_per_point_s": (c["one"] - c["direct"]) / n,
           "cpu_two_workers_ratio": _paired(times, "two", "direct", 1),
           "direct_s": t["direct"], "serial_study_s": t["serial"],
           "serial_ratio": _paired(times, "serial", "direct", 0),
           "one_worker_s": t["one"], "one_worker_ratio": _paired(times, "one", "direct", 0),
           "two_workers_s": t["two"],
           "efficiency_2_vs_1": _paired(times, "one", "two", 0, 2.0),
           # the machine's own: two plain processes against one, no Dask
           "bare_efficiency_2_vs_1": _paired(times, "bare_one", "bare_two", 0, 2.0),
           # the clusters' efficiency against the machine's, repeat by repeat
           "efficiency_vs_bare": median([(o[0] / (2 * t[0])) / (bo[0] / (2 * bt[0]))
                                         for o, t, bo, bt in zip(times["one"], times["two"],
                                                                 times["bare_one"],
                                                                 times["bare_two"])]),
           "cpu_efficiency_2_vs_1": _paired(times, "one", "two", 1),
           "startup_1_worker_s": startup["one"], "startup_2_workers_s": startup["two"],
           # in the same run: all CPU (driver and cluster) / the points' own compute
           "in_run_cpu_ratio_serial": inrun["serial"], "in_run_cpu_ratio_one": inrun["one"],
           "in_run_cpu_ratio_two": inrun["two"],
           # the share of the workers' time spent in a point (1: none idle)
           "busy_fraction_one": busy["one"], "busy_fraction_two": busy["two"]}
    if "one_default" in times:
        out["dask_defaults"] = {
            "cpu_one_worker_ratio": _paired(times, "one_default", "direct", 1),
            "cpu_two_workers_ratio": _paired(times, "two_default", "direct", 1),
            "one_worker_s": t["one_default"], "two_workers_s": t["two_default"],
            "efficiency_2_vs_1": _paired(times, "one_default", "two_default", 0, 2.0),
            "in_run_cpu_ratio_one": inrun["one_default"],
            "in_run_cpu_ratio_two": inrun["two_default"]}
    out["all_s"] = times
    return out


if __name__ == "__main__":
    p = argparse.ArgumentParser()
    p.add_argument("--points", type=int, default=8)
    p.add_argument("--duration", type=float, default=50.0)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--scaling-rounds", type=int, default=8,
                   help="rounds of the 2-vs-1 scaling measure on clusters kept alive "
                        "(0: leave it out)")
    p.add_argument("--defaults", action="store_true",
                   help="also on clusters with Dask's default settings (before/after)")
    a = p.parse_args()
    result = run(a.points, a.duration, a.repeats, a.defaults)
    if a.scaling_rounds:
        result["scaling"] = scaling(make_spec(a.points, a.duration), a.scaling_rounds)
    print(json.dumps(result, indent=2))
