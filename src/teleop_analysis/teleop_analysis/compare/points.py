"""The comparison's evaluations of one study point, and their JSON-able results read back.

A point of ``teleop-compare`` is a task of :func:`teleop_analysis.study.evaluate.evaluate`
(the raw scenario ``data``, its hash, ``run`` and ``searches``), so any executor of
:mod:`teleop_analysis.study.cluster` computes it and :class:`~teleop_analysis.study.cache.
ResultCache` keeps it. The searches defined here (registered in
:data:`teleop_analysis.study.evaluate.SEARCH_FUNCTIONS`; not offered to study specs):

- ``compare_run``: one reference run (:func:`teleop_runs.sim.run_reference`, bit-exact
  against the lock-step launch) and what the comparison reports of it: the measures
  (:func:`.measures.measure` on the trajectory table), the figures' downsampled columns
  (:func:`overlay`), ``diverged_at`` (s) and the trajectory's digest
  (:func:`teleop_analysis.study.cache.trajectory_digest`, what the spot check compares);
- ``compare_bisection``: :func:`.maxdelay.max_delay` with its every point;
- ``compare_bode``: :func:`.bode.measure_bode`, every array as lists (complex as re, im).

The stiff-hand grid's points are the study's plain run (``run: true``: its ``failure``).
:func:`measures_from`, :func:`overlay_from`, :func:`bode_from` and :func:`maxdelay_from`
make the objects the document is written from out of those results again; a float goes
through JSON to the same bits (Python writes the shortest text that reads back to it).
"""
from __future__ import annotations

import contextlib
import copy
import dataclasses
import io
from typing import Any
from collections.abc import Mapping

import numpy as np

from teleop_scenario.config import apply_override, scenario_from_values
from teleop_runs.metrics.one_dof import Metrics
from teleop_runs.sim import run_reference

from ..study.cache import trajectory_digest
from .bode import Bode, measure_bode
from .maxdelay import MaxDelay, max_delay
from .measures import RunMeasures, displayed_force, measure, network_energy

OVERLAY_EVERY = 20          # keep every 20th sample (50 Hz) for the figures
OVERLAY_COLUMNS = ("t", "x_m", "x_s", "f_e", "f_h", "f_disp", "energy")


def plain(value: Any) -> Any:
    """``value`` with numpy scalars as Python ones (JSON-able; the same bits)."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value)
    if isinstance(value, Mapping):
        return {k: plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    return value


def overlay(cols: Mapping[str, np.ndarray], scenario) -> dict[str, np.ndarray]:
    """The figures' columns of a run (every :data:`OVERLAY_EVERY` th sample): t (s), x_m,
    x_s (rad), f_e, f_h, the displayed force (N·m) and the network energy (J)."""
    keep = slice(None, None, OVERLAY_EVERY)
    out = {c: np.asarray(cols[c])[keep].copy() for c in ("t", "x_m", "x_s", "f_e", "f_h")}
    out["f_disp"] = displayed_force(cols, scenario)[keep].copy()
    out["energy"] = network_energy(cols)[keep].copy()
    return out


def _scenario(data: Mapping[str, Any], **items: Any):
    d = copy.deepcopy(dict(data))
    for key, value in items.items():
        apply_override(d, key.replace("__", "."), value)
    with contextlib.redirect_stderr(io.StringIO()):     # pd's load-time warning
        return scenario_from_values(d)


def search_compare_run(data: Mapping[str, Any], controller: str,
                       params: Mapping[str, float]) -> dict[str, Any]:
    """The comparison's run of the point: measures, overlay columns, divergence, digest."""
    scenario = _scenario(data)
    run = run_reference(scenario)
    cols = run.trajectory.table()
    m = measure(cols, scenario, controller, diverged=run.diverged)
    return {"measures": plain(dataclasses.asdict(m)),
            "overlay": {k: v.tolist() for k, v in overlay(cols, scenario).items()},
            "diverged_at": plain(run.diverged_at),
            "trajectory_digest": trajectory_digest(run.trajectory)}


def search_compare_bisection(data: Mapping[str, Any], controller: str,
                             params: Mapping[str, float]) -> dict[str, Any]:
    """:func:`.maxdelay.max_delay` on the point (its own delays replaced), every point
    kept: ``params`` ``max`` and ``resolution`` (round trips, s)."""
    r = max_delay(lambda t1, t2: _scenario(data, channel__T1=t1, channel__T2=t2), controller,
                  max_rt=params["max"], resolution_rt=params["resolution"],
                  dt=float(data["dt"]))
    out = plain({f.name: getattr(r, f.name) for f in dataclasses.fields(r)
                 if f.name != "points"})
    out["points"] = [[float(rt), f] for rt, f in r.points.items()]
    return out


def search_compare_bode(data: Mapping[str, Any], controller: str,
                        params: Mapping[str, float]) -> dict[str, Any]:
    """:func:`.bode.measure_bode` of the point."""
    b = measure_bode(_scenario(data))
    out = {}
    for f in dataclasses.fields(b):
        v = getattr(b, f.name)
        if isinstance(v, np.ndarray) and np.iscomplexobj(v):
            out[f.name] = [v.real.tolist(), v.imag.tolist()]
        elif isinstance(v, np.ndarray):
            out[f.name] = v.tolist()
        else:
            out[f.name] = plain(v)
    return out


SEARCHES = {"compare_run": search_compare_run, "compare_bisection": search_compare_bisection,
            "compare_bode": search_compare_bode}


# ---- the results read back (driver side) ------------------------------------------------------
def measures_from(d: Mapping[str, Any]) -> RunMeasures:
    """The :class:`.measures.RunMeasures` of a ``compare_run`` result's ``measures``."""
    values = dict(d)
    values["metrics"] = Metrics(**values["metrics"])
    return RunMeasures(**values)


def overlay_from(d: Mapping[str, Any]) -> dict[str, np.ndarray]:
    return {k: np.asarray(d[k], dtype=float) for k in OVERLAY_COLUMNS}


def bode_from(d: Mapping[str, Any]) -> Bode:
    values = dict(d)
    for name in ("z_t", "z_e"):
        re, im = values[name]
        z = np.empty(len(re), dtype=complex)      # the parts set, not summed: the same bits
        z.real, z.imag = re, im
        values[name] = z
    for name in ("hz", "coherence"):
        values[name] = np.asarray(values[name], dtype=float)
    return Bode(**values)


def maxdelay_from(d: Mapping[str, Any]) -> MaxDelay:
    values = dict(d)
    values["points"] = {rt: f for rt, f in values["points"]}
    return MaxDelay(**values)
