"""A study's run: the Python API behind ``teleop-study``.

:func:`run_study` checks the spec against the scenario (bad input before any point runs),
resolves every point, takes what the cache already holds, maps the rest over an executor
(:mod:`.cluster`) and stores each result the moment it arrives, with a progress bar on
stderr; it returns a :class:`StudyResult` whose ``table`` is a ``pyarrow.Table``::

    from teleop_analysis.study.engine import run_study
    from teleop_analysis.study.spec import load_spec

    result = run_study(load_spec("studies/max_delay.yaml"), cache="max_delay.study/cache")
    result.table.to_pylist()

A point the scenario refuses (an invalid combination) or whose computation fails is a row
with its reason; failures are not cached, so a rerun tries them again. A cache that cannot
be written (a full disk) ends the study with :class:`RunFailed`: every point stored before
is kept and a rerun resumes from there.
"""
from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from collections.abc import Callable, Iterator, Sequence

from teleop_scenario.cli import RunFailed, describe_os_error, one_line
from teleop_scenario.config import MAX_STEPS, ConfigError

from .cache import ResultCache, code_version, point_key, scenario_hash
from .cluster import Serial
from .evaluate import evaluate
from .points import BaseScenario, Point, check_axes, combine
from .spec import StudySpec
from .table import make_row, to_arrow


@dataclass
class StudyResult:
    """A study's table (``pyarrow.Table``, one row per point) and what this run did."""

    table: Any
    rows: list[dict[str, Any]]
    points: list[Point]
    computed: int = 0          # points computed by this run
    cached: int = 0            # taken from the cache
    refused: int = 0
    failed: int = 0
    keys: dict[int, str] = field(default_factory=dict)   # point -> cache key (resolved ones)

    def summary(self) -> str:
        return (f"{len(self.rows)} points: {self.computed} computed, {self.cached} from the "
                f"cache, {self.refused} refused, {self.failed} failed")


# what a search costs, about, in runs (a bisection: the limit, one sample, then halving;
# the analysis: none; a Bode: about 4 runs of a 12 s scenario); only the order in which
# the points are handed out depends on it
SEARCH_RUNS = {"max_round_trip": 10, "theory_round_trip": 0, "max_wall_stiffness": 10,
               "free_space_impedance": 4, "wall_impedance": 4}


@dataclass
class _Pending:
    point: Point
    key: str
    task: dict[str, Any]
    cost: float = 0.0          # an estimate of its compute: simulator steps


def cost(scenario, what: dict[str, Any]) -> float:
    """The simulator steps a point will take, about (its run and its searches)."""
    steps = scenario.values["duration"] / scenario.values["dt"]
    return steps * (int(bool(what["run"]))
                    + sum(SEARCH_RUNS[s["name"]] for s in what["searches"]))


def priorities(pending: list[_Pending]) -> list[float]:
    """Longest first (on equal cost: in point order), so that the last points to finish
    are short ones and no worker waits idle for another's long one."""
    order = sorted(range(len(pending)), key=lambda i: (-pending[i].cost, i))
    prio = [0.0] * len(pending)
    for rank, i in enumerate(order):
        prio[i] = float(len(pending) - rank)
    return prio


def _resolve(spec: StudySpec, base: BaseScenario, code: str, cache: ResultCache,
             rows: dict[int, dict], res: StudyResult) -> list[_Pending]:
    """Rows for the refused and cached points; the points left to compute."""
    what = {"run": bool(spec.metrics),
            "searches": [{"name": s.name, "params": s.params} for s in spec.searches]}
    pending = []
    for point in res.points:
        try:
            data, scenario = base.resolve(point.overrides)
        except ConfigError as err:
            rows[point.index] = make_row(spec, point, None, status="refused",
                                         reason=one_line(err).removeprefix("--set "))
            res.refused += 1
            continue
        h = scenario_hash(scenario.values)
        key = point_key(h, code, what)
        res.keys[point.index] = key
        hit = cache.get(key)
        if hit is not None:
            rows[point.index] = make_row(spec, point, hit, cached=True)
            res.cached += 1
        else:
            pending.append(_Pending(point, key, dict(what, data=data, scenario_hash=h),
                                    cost(scenario, what)))
    return pending


def _progress(total: int, initial: int, enabled: bool):
    from tqdm import tqdm
    return tqdm(total=total, initial=initial, unit="point", desc="study", file=sys.stderr,
                disable=not enabled, dynamic_ncols=True)


def checked(result: Any, code: str) -> dict[str, Any]:
    """A point's result as the driver keeps it: an exception that stands for it (a worker
    died, a result was lost) and a result of another code version become ``status:
    failed`` with the reason."""
    if isinstance(result, BaseException):
        return {"status": "failed", "reason": f"{type(result).__name__}: {one_line(result)}"}
    if result.get("code_version") != code:
        return dict(result, status="failed", reason=(
            f"computed by code version {result.get('code_version')}, this driver's is "
            f"{code}: install the same code on every worker"))
    return result


def map_stored(fn: Callable, jobs: Sequence, code: str, store: ResultCache,
               executor: Any = None) -> Iterator[tuple[int, dict[str, Any]]]:
    """``fn`` of each job's ``task`` on ``executor`` (default :class:`~.cluster.Serial`),
    longest first (the jobs' ``cost``, :func:`priorities`); yields ``(position in jobs,
    result)`` as they finish, each result :func:`checked` and, when it is ok, stored under
    the job's ``key`` before it is yielded. A cache that cannot be written raises
    :class:`RunFailed`, every result stored before kept."""
    stored = 0
    with executor if executor is not None else Serial() as ex:
        for i, result in ex.map_unordered(fn, [j.task for j in jobs], priorities(jobs)):
            result = checked(result, code)
            if result["status"] == "ok":
                try:
                    store.put(jobs[i].key, result)
                except OSError as err:
                    raise RunFailed(f"cannot store a point in the cache "
                                    f"({describe_os_error(err)}); the {stored} points "
                                    f"stored before are kept in {store.root}: rerun to "
                                    f"resume") from None
                stored += 1
            yield i, result


def run_study(spec: StudySpec, *, cache: str | Path, executor: Any = None,
              progress: bool = False, max_steps: int | None = MAX_STEPS,
              on_start: Callable[[int], None] | None = None) -> StudyResult:
    """Run ``spec``; ``cache``: the result cache's folder; ``executor``: a context manager
    of :mod:`.cluster` (default :class:`~.cluster.Serial`), entered only if some point is
    not cached; ``on_start(n)``: called with the number of points to compute, before."""
    base = BaseScenario(spec.scenario, max_steps)
    check_axes(spec, base)
    code = code_version()
    store = ResultCache(cache)
    res = StudyResult(table=None, rows=[], points=combine(spec))
    rows: dict[int, dict] = {}
    pending = _resolve(spec, base, code, store, rows, res)
    if on_start is not None:
        on_start(len(pending))
    if pending:
        bar = _progress(len(res.points), len(res.points) - len(pending), progress)
        try:
            for i, result in map_stored(evaluate, pending, code, store, executor):
                job = pending[i]
                result.setdefault("scenario_hash", job.task["scenario_hash"])
                if result["status"] == "ok":
                    res.computed += 1
                else:
                    res.failed += 1
                rows[job.point.index] = make_row(spec, job.point, result)
                bar.update(1)
        finally:
            bar.close()
    res.rows = [rows[p.index] for p in res.points]
    res.table = to_arrow(spec, res.rows)
    return res
