"""The study's tidy table: one row per point, one column per axis, metric, search result and
provenance field; written as Parquet (pyarrow) and CSV.

Columns, in order: ``point`` (its index), the axes (named as in the spec), ``status`` (ok,
failed, refused) and ``reason``, the metrics asked for, ``diverged``, ``diverged_at`` (s),
``failure`` (the max-delay criterion: "" passes), per search its fields
(``max_round_trip_ok_rt`` ..., ``theory_round_trip_bound_rt``, ``max_wall_stiffness_ok_kw``,
``wall_impedance_abs_low`` ...), then the provenance:
``trajectory_digest``, ``scenario_hash``, ``code_version``, ``host``, ``wall_s``, ``cpu_s``
(where and how long the point was computed: the whole evaluation), ``compute_s`` (CPU s of
its run and metrics alone) and ``cached`` (this run took it from the cache).
"""
from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any
from collections.abc import Mapping, Sequence

from .evaluate import MAX_DELAY_FIELDS, THEORY_FIELDS
from .impedance import BODE_FIELDS, KW_FIELDS
from .points import Point
from .spec import StudySpec

RUN_COLUMNS = ("diverged", "diverged_at", "failure")
PROVENANCE = ("trajectory_digest", "scenario_hash", "code_version", "host", "wall_s", "cpu_s",
              "compute_s", "cached")
SEARCH_FIELDS = {"max_round_trip": MAX_DELAY_FIELDS, "theory_round_trip": THEORY_FIELDS,
                 "max_wall_stiffness": KW_FIELDS, "free_space_impedance": BODE_FIELDS,
                 "wall_impedance": BODE_FIELDS}


def columns(spec: StudySpec) -> list[str]:
    """The table's columns for ``spec``."""
    out = ["point", *spec.axes, "status", "reason", *spec.metrics, *RUN_COLUMNS]
    for s in spec.searches:
        out += [f"{s.name}_{f}" for f in SEARCH_FIELDS[s.name]]
    return out + list(PROVENANCE)


def make_row(spec: StudySpec, point: Point, result: Mapping[str, Any] | None, *,
             status: str = "", reason: str = "", cached: bool = False) -> dict[str, Any]:
    """The row of ``point``: ``result`` of :func:`~.evaluate.evaluate` (None: refused)."""
    result = result or {}
    row: dict[str, Any] = dict.fromkeys(columns(spec))
    row.update(point=point.index, **point.values)
    row["status"] = status or result.get("status", "refused")
    row["reason"] = reason or result.get("reason", "")
    metrics = result.get("metrics") or {}
    for name in spec.metrics:
        row[name] = metrics.get(name, math.nan) if metrics else None
    for name in RUN_COLUMNS:
        row[name] = result.get(name)
    for s in spec.searches:
        found = (result.get("search") or {}).get(s.name) or {}
        for f in SEARCH_FIELDS[s.name]:
            row[f"{s.name}_{f}"] = found.get(f)
    for name in PROVENANCE[:-1]:
        row[name] = result.get(name)
    row["cached"] = cached
    return row


def _column(values: list):
    """One column; a column with a list or mapping in it (an arm's per-joint gains) as
    JSON text, which CSV can hold, as are mixed types."""
    import pyarrow as pa
    if any(isinstance(v, (list, dict)) for v in values):
        return pa.array([None if v is None else json.dumps(v) for v in values])
    try:
        return pa.array(values)
    except (pa.ArrowInvalid, pa.ArrowTypeError):   # mixed types (an axis of 1 and "a")
        return pa.array([None if v is None else json.dumps(v) for v in values])


def to_arrow(spec: StudySpec, rows: Sequence[Mapping[str, Any]]):
    """The rows as a ``pyarrow.Table`` with the columns of :func:`columns`."""
    import pyarrow as pa
    names = columns(spec)
    return pa.table({name: _column([r.get(name) for r in rows]) for name in names})


def write_table(table, out_dir: str | os.PathLike, name: str = "table") -> list[Path]:
    """``out_dir/name.parquet`` and ``out_dir/name.csv`` (each written whole: a temporary
    file renamed over)."""
    import pyarrow.csv as pcsv
    import pyarrow.parquet as pq
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for suffix, write in ((".parquet", pq.write_table), (".csv", pcsv.write_csv)):
        target = out / f"{name}{suffix}"
        tmp = out / f".{name}{suffix}.tmp"
        try:
            write(table, str(tmp))
            os.replace(tmp, target)
        finally:
            tmp.unlink(missing_ok=True)
        paths.append(target)
    return paths
