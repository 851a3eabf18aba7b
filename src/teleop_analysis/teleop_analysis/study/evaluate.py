"""One point of a study, computed where it lands (a worker, or in process): the function
every executor maps over the points.

A task is a plain mapping, so that any Dask worker with this package can run it:
``data`` (the point's raw scenario mapping, every ``--set`` item applied), ``scenario_hash``
(what the driver resolved it to), ``run`` (run the reference simulator once and compute
the metrics) and ``searches``. The worker resolves ``data`` again and refuses to compute
if it gets another scenario than the driver did.

- the run: every scalar field of the scenario kind's Metrics, ``diverged``, ``diverged_at``,
  ``failure`` (the max-delay criterion: ``teleop_analysis.compare.measures.failure_mode``
  on 1-DOF scenarios, ``teleop_analysis.njoint_stability.verdict``'s mode on arms; ""
  when it passes) and the trajectory's digest;
- ``max_round_trip``: ``teleop_analysis.compare.maxdelay.max_delay`` (the comparison's
  bisection on T1 = T2), the point's own delays replaced, judged by the same criterion as
  ``failure`` (on arms ``njoint_stability.run_failure``: also at rest at the end);
- ``theory_round_trip``: the largest round trip the analysis certifies at the point's
  parameters and which analysis it is: ``teleop_analysis.compare.maxdelay.theory`` on
  1-DOF scenarios (Llewellyn for the linear laws, the damping condition for pd,
  passivity for wave and tdpa: inf), ``teleop_analysis.njoint_stability.theory`` on arms
  (None where no analysis applies to the arm, e.g. Llewellyn on a loop that does not
  decouple per joint);
- ``max_wall_stiffness``, ``free_space_impedance``, ``wall_impedance``: the Z-width
  searches of :mod:`.impedance` (the stiffest wall held by bisection on log k_w; the
  transparency Bode in free space and against the wall);
- ``compare_run``, ``compare_bisection``, ``compare_bode``: the comparison's run, max-delay
  bisection and transparency Bode (:mod:`teleop_analysis.compare.points`; teleop-compare's
  points, not offered to a spec).

Any exception becomes ``status: failed`` with its reason; the result always carries where
and how long it ran (host, pid, wall and CPU seconds) and the worker's code version.
"""
from __future__ import annotations

import copy
import dataclasses
import os
import socket
import time
from typing import Any
from collections.abc import Mapping

from teleop_scenario.cli import one_line
from teleop_scenario.config import apply_override, scenario_from_values
from teleop_scenario.kinds import ARM, ONE_DOF, kind, model_kind

from teleop_runs.kinds import compute_metrics
from teleop_runs.sim import run_reference

from teleop_analysis import njoint_stability
from teleop_analysis.compare import points as compare_points
from teleop_analysis.compare.maxdelay import max_delay, theory
from teleop_analysis.compare.measures import failure_mode

from . import impedance
from .cache import code_version, scenario_hash, trajectory_digest

MAX_DELAY_FIELDS = ("ok_rt", "fail_rt", "fail_mode", "bounded_rt", "bounded_fail_rt", "runs")
THEORY_FIELDS = ("bound_rt", "source")


def scalar_metrics(metrics) -> dict[str, float]:
    """The float fields of a Metrics result (1-DOF or n-joint) by name."""
    return {f.name: float(getattr(metrics, f.name)) for f in dataclasses.fields(metrics)
            if f.type in ("float", float)}


def run_point(scenario) -> dict[str, Any]:
    """The reference run of ``scenario``: its metrics, verdicts and trajectory digest;
    ``compute_s``: the CPU seconds of the run and its metrics alone (this thread's), what
    a direct ``run_reference`` call costs, for the engine's overhead (bench/bench_study.py)."""
    t0 = time.thread_time()
    run = run_reference(scenario)
    table = run.trajectory.table()
    metrics = compute_metrics(table, scenario, diverged=run.diverged)
    compute_s = time.thread_time() - t0
    return {"metrics": scalar_metrics(metrics), "diverged": bool(run.diverged),
            "compute_s": compute_s,
            "diverged_at": run.diverged_at,
            "failure": (failure_mode(table, scenario, run.diverged, metrics)
                        if kind(scenario) == ONE_DOF else
                        "diverged" if run.diverged else
                        njoint_stability.verdict(metrics, table, scenario)[0]),
            "trajectory_digest": trajectory_digest(run.trajectory)}


def search_max_round_trip(data: Mapping[str, Any], controller: str,
                          params: Mapping[str, float]) -> dict[str, Any]:
    """The largest round trip that passes the criterion of the point's robot kind (the
    comparison's on 1-DOF scenarios, the arms' on arms), by the comparison's bisection."""
    dt = float(data["dt"])
    arm = model_kind(data) == ARM

    def make_scenario(t1: float, t2: float):
        d = copy.deepcopy(dict(data))
        apply_override(d, "channel.T1", t1)
        apply_override(d, "channel.T2", t2)
        return scenario_from_values(d)
    r = max_delay(make_scenario, controller, max_rt=params["max"],
                  resolution_rt=params["resolution"], dt=dt,
                  failure=njoint_stability.run_failure if arm else None)
    return {name: getattr(r, name) for name in MAX_DELAY_FIELDS}


def search_theory_round_trip(data: Mapping[str, Any], controller: str,
                             params: Mapping[str, float]) -> dict[str, Any]:
    """What the analysis certifies: the largest round trip (s; inf: any; None: no
    analysis) and its source, on the point's parameters (its own delays aside)."""
    scenario = scenario_from_values(copy.deepcopy(dict(data)))
    t = (njoint_stability.theory if kind(scenario) == ARM else theory)(scenario, controller)
    return {"bound_rt": t.bound_rt, "source": t.source}


def search_max_wall_stiffness(data: Mapping[str, Any], controller: str,
                              params: Mapping[str, float]) -> dict[str, Any]:
    """The stiffest wall k_w (N·m/rad) held by the criterion, by bisection on log k_w."""
    return impedance.max_wall_stiffness(data, params)


def search_free_space_impedance(data: Mapping[str, Any], controller: str,
                                params: Mapping[str, float]) -> dict[str, Any]:
    """Z_t felt in free space (measured, beside the analytic h11 where there is one)."""
    return impedance.free_space_impedance(data)


def search_wall_impedance(data: Mapping[str, Any], controller: str,
                          params: Mapping[str, float]) -> dict[str, Any]:
    """Z_t felt against the point's wall, in held contact."""
    return impedance.wall_impedance(data)


SEARCH_FUNCTIONS = {"max_round_trip": search_max_round_trip,
                    "theory_round_trip": search_theory_round_trip,
                    "max_wall_stiffness": search_max_wall_stiffness,
                    "free_space_impedance": search_free_space_impedance,
                    "wall_impedance": search_wall_impedance,
                    **compare_points.SEARCHES}


def _compute(task: Mapping[str, Any]) -> dict[str, Any]:
    scenario = scenario_from_values(task["data"])
    got = scenario_hash(scenario.values)
    if got != task["scenario_hash"]:
        raise RuntimeError(f"this worker resolves the point to scenario {got[:12]}, the "
                           f"driver to {task['scenario_hash'][:12]}: another version of "
                           f"the scenario code")
    out: dict[str, Any] = run_point(scenario) if task["run"] else {}
    out["search"] = {s["name"]: SEARCH_FUNCTIONS[s["name"]](task["data"], scenario.controller,
                                                             s["params"])
                     for s in task["searches"]}
    return out


def evaluate(task: Mapping[str, Any]) -> dict[str, Any]:
    """The result of one point (never raises for the point's own failure)."""
    wall0, cpu0 = time.perf_counter(), time.process_time()
    try:
        out = _compute(task)
        out.update(status="ok", reason="")
    except Exception as err:          # the point's failure is its row, not the study's end
        out = {"status": "failed", "reason": f"{type(err).__name__}: {one_line(err)}"}
    out.update(scenario_hash=task["scenario_hash"], code_version=code_version(),
               host=socket.gethostname(), pid=os.getpid(),
               wall_s=time.perf_counter() - wall0, cpu_s=time.process_time() - cpu0)
    return out
