"""What a point's result is trusted by: the hashes, and the result cache keyed by them.

- :func:`scenario_hash`: SHA-256 of the fully resolved scenario (``Scenario.values``) as
  canonical JSON (sorted keys, no spaces, floats as Python writes them: the shortest text
  that reads back to the same bits; ``1`` and ``1.0`` stay different, as they are to the
  code);
- :func:`code_version`: SHA-256 of the source of every package that computes a run (plants,
  control, scenario, channel, the stations, runs; the max-delay criterion, the analyses
  behind the theory's bound and this package's evaluation) and of the versions of Python,
  numpy, MuJoCo and xxhash;
- :func:`trajectory_digest`: XXH3-128 of a trajectory's field names and its (steps ×
  fields) float64 table, side by side: two runs with one digest are equal bit for bit (a
  non-cryptographic hash, chosen for speed: 16 MB of a 50 s run in under a millisecond,
  where SHA-256 took 2 % of the run; nothing adversarial chooses the trajectories).

:class:`ResultCache` keeps one JSON file per computed point under the hash of (scenario,
code version, what was computed); a file is written whole or not at all (a temporary file
renamed over), so a study killed at any moment leaves only complete entries, and its rerun
computes only the points that have none.
"""
from __future__ import annotations

import functools
import hashlib
import importlib.util
import json
import os
import sys
import tempfile
from importlib import metadata
from pathlib import Path
from typing import Any
from collections.abc import Mapping

import numpy as np
import xxhash

# the packages whose source computes a run, and the analysis modules a point's result uses
RUN_PACKAGES = ("teleop_plants", "teleop_control", "teleop_scenario", "teleop_channel",
                "teleop_master", "teleop_slave", "teleop_runs")
ANALYSIS_MODULES = ("teleop_analysis.compare.maxdelay", "teleop_analysis.compare.measures",
                    "teleop_analysis.hybrid", "teleop_analysis.llewellyn",
                    "teleop_analysis.llewellyn_poles", "teleop_analysis.njoint_stability",
                    "teleop_analysis.study.evaluate", "teleop_analysis.study.cache",
                    "teleop_analysis.study.impedance", "teleop_analysis.compare.bode",
                    "teleop_analysis.h1", "teleop_analysis.report.transparency",
                    "teleop_analysis.compare.points")
LIBRARIES = ("numpy", "mujoco", "xxhash")


def canonical_json(value: Any) -> str:
    """``value`` as canonical JSON (sorted keys, compact; NaN and infinities as Python's json writes them)."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"), allow_nan=True)


def sha256(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()


def scenario_hash(values: Mapping[str, Any]) -> str:
    """The hash of a resolved scenario's values (``Scenario.values``)."""
    return sha256(canonical_json(values))


def _sources() -> list[Path]:
    files: list[Path] = []
    for pkg in RUN_PACKAGES:
        spec = importlib.util.find_spec(pkg)
        if spec is None or not spec.submodule_search_locations:
            raise RuntimeError(f"package {pkg} not found")
        root = Path(list(spec.submodule_search_locations)[0])
        files += sorted(root.rglob("*.py"))
    for mod in ANALYSIS_MODULES:
        spec = importlib.util.find_spec(mod)
        if spec is None or spec.origin is None:
            raise RuntimeError(f"module {mod} not found")
        files.append(Path(spec.origin))
    return files


@functools.lru_cache(maxsize=1)
def code_version() -> str:
    """The hash of the code that computes a point (16 hex digits; once per process)."""
    h = hashlib.sha256()
    for path in _sources():
        h.update(f"{path.parent.name}/{path.name}\0".encode())
        h.update(path.read_bytes())
        h.update(b"\0")
    versions = [sys.version.split()[0]]
    for lib in LIBRARIES:
        try:
            versions.append(f"{lib}=={metadata.version(lib)}")
        except metadata.PackageNotFoundError:
            versions.append(f"{lib} absent")
    h.update(" ".join(versions).encode())
    return h.hexdigest()[:16]


def trajectory_digest(trajectory) -> str:
    """The XXH3-128 (hex) of a :class:`~teleop_runs.trajectory.Trajectory`: per side
    (master, then slave) its name and field names in layout order, then its (steps ×
    fields) table of float64, row by row."""
    h = xxhash.xxh3_128()
    for side, cols in (("master", trajectory.master), ("slave", trajectory.slave)):
        h.update(f"{side}:{','.join(cols)}\0".encode())
        h.update(side_table(list(cols.values())))
    return h.hexdigest()


def side_table(cols: list[np.ndarray]) -> np.ndarray:
    """The columns as one C-contiguous (steps, fields) float64 array: the array they are
    views of when they are its first rows' columns in order (a simulated run's, no copy),
    else a stacked copy."""
    if not cols:
        return np.empty((0, 0))
    base, n = cols[0].base, len(cols[0])
    if (isinstance(base, np.ndarray) and base.dtype == np.float64 and base.ndim == 2
            and base.flags.c_contiguous and base.shape[1] == len(cols) and len(base) >= n
            and all(c.dtype == np.float64 and len(c) == n and c.strides == base.strides[:1]
                    and c.__array_interface__["data"][0] == base.ctypes.data + 8 * i
                    for i, c in enumerate(cols))):
        return base[:n]
    return np.ascontiguousarray(np.column_stack(cols), dtype=np.float64)


def point_key(scenario_h: str, code: str, task: Mapping[str, Any]) -> str:
    """The cache key of a point: its scenario, the code version and what is computed."""
    return sha256(canonical_json({"scenario": scenario_h, "code": code, "task": task}))


class ResultCache:
    """One JSON file per point result under ``root`` (``root/ab/abcdef....json``)."""

    def __init__(self, root: str | os.PathLike):
        self.root = Path(root)

    def path(self, key: str) -> Path:
        return self.root / key[:2] / f"{key}.json"

    def get(self, key: str) -> dict | None:
        """The stored result, or None (none yet, or an unreadable file: computed again)."""
        try:
            data = json.loads(self.path(key).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return None
        return data if isinstance(data, dict) else None

    def put(self, key: str, result: Mapping[str, Any]) -> None:
        """Store ``result`` whole or not at all (OSError, e.g. a full disk, leaves no file)."""
        target = self.path(key)
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=".tmp-", suffix=".part")
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as fh:
                fh.write(canonical_json(result))
                fh.flush()
                os.fsync(fh.fileno())
            os.replace(tmp, target)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise

    def __len__(self) -> int:
        return sum(1 for _ in self.root.glob("??/*.json")) if self.root.is_dir() else 0
