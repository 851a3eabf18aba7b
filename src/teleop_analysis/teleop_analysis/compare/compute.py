"""The comparison's points computed through the study engine's parts: the result cache
(:class:`teleop_analysis.study.cache.ResultCache`, keyed by the point's resolved scenario,
the code version and what it computes, as a study's points are) and an executor of
:mod:`teleop_analysis.study.cluster` (a local Dask cluster, a scheduler, Slurm jobs or this
process), every point a task of :func:`teleop_analysis.study.evaluate.evaluate`.

The comparison's points are not a grid of axes: runs, bisections, grid points and Bodes
each compute something else, so they are handed to one executor together
(:func:`teleop_analysis.study.engine.map_stored`: longest first, checked, cached) rather
than through :func:`~teleop_analysis.study.engine.run_study`'s spec. A point already in the cache is
read, not computed; a point that fails is not cached (a rerun tries it again).
"""
from __future__ import annotations

import contextlib
import io
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from collections.abc import Sequence

from ..study.cache import ResultCache, code_version, point_key
from ..study.engine import map_stored
from ..study.evaluate import evaluate


def evaluate_quietly(task: dict[str, Any]) -> dict[str, Any]:
    """:func:`~teleop_analysis.study.evaluate.evaluate` with what resolving the scenario
    prints (pd's damping condition, already reported by the driver) kept off stderr."""
    with contextlib.redirect_stderr(io.StringIO()):
        return evaluate(task)


@dataclass
class Computed:
    """Every point's result (``evaluate``'s mapping, in the points' order) and this run's
    account of them."""

    results: list[dict[str, Any]]
    computed: int = 0           # points computed by this run
    cached: int = 0             # read from the cache
    failed: int = 0
    wall_s: float = 0.0         # this run's wall time for them
    cpu_s: dict = field(default_factory=dict)   # kind -> CPU s the points took (cached too)


@dataclass
class _Pending:
    index: int
    key: str
    task: dict
    cost: float


def compute(points: Sequence, cache: str | Path, executor: Any = None,
            progress: bool = True) -> Computed:
    """The result of every point of :mod:`.plan` (``executor``: default in process)."""
    start = time.perf_counter()
    code = code_version()
    store = ResultCache(cache)
    out = Computed(results=[{}] * len(points))
    pending = []
    for i, p in enumerate(points):
        key = point_key(p.scenario_hash, code, p.what)
        hit = store.get(key)
        if hit is not None and hit.get("status") == "ok":
            out.results[i] = hit
            out.cached += 1
        else:
            pending.append(_Pending(i, key, p.task(), p.cost))
    if pending:
        from tqdm import tqdm
        bar = tqdm(total=len(points), initial=out.cached, unit="point", desc="compare",
                   file=sys.stderr, disable=not progress, dynamic_ncols=True)
        try:
            for j, result in map_stored(evaluate_quietly, pending, code, store, executor):
                out.results[pending[j].index] = result
                if result["status"] == "ok":
                    out.computed += 1
                else:
                    out.failed += 1
                bar.update(1)
        finally:
            bar.close()
    for p, r in zip(points, out.results):
        out.cpu_s[p.kind] = out.cpu_s.get(p.kind, 0.0) + float(r.get("cpu_s") or 0.0)
    out.wall_s = time.perf_counter() - start
    return out
