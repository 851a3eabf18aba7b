"""The spot check: points of a finished study run again on the real nodes, ``teleop-launch
--mode lockstep``, and compared with the study's reference result bit for bit.

A drawn point (one computed with a run that did not diverge: a diverged lock-step launch
exits 1) is launched with the study's scenario file and the point's ``--set`` items; the
bag's trajectory must have the digest of the study's trajectory (every field of both sides,
the check of ``bench/bench_lockstep.py``'s ``bit_exact``, as a hash) and give the same
metrics, to the last bit (NaN equal to NaN).
"""
from __future__ import annotations

import math
import os
import random
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any
from collections.abc import Callable, Mapping, Sequence

from teleop_scenario.cli import one_line
from teleop_scenario.config import load_scenario

from teleop_runs.bag.reader import read_trajectory
from teleop_runs.kinds import compute_metrics

from .cache import scenario_hash, trajectory_digest
from .evaluate import scalar_metrics
from .points import Point

LAUNCH_TIMEOUT = 600.0      # s per launch


def candidates(rows: Sequence[Mapping[str, Any]]) -> list[int]:
    """The points a spot check may draw: computed by a run that did not diverge."""
    return [r["point"] for r in rows
            if r["status"] == "ok" and r.get("trajectory_digest") and not r.get("diverged")]


def draw(rows: Sequence[Mapping[str, Any]], n: int, seed: int | None) -> list[int]:
    pool = candidates(rows)
    return sorted(random.Random(seed).sample(pool, min(n, len(pool))))


def _same(a: float | None, b: float | None) -> bool:
    if a is None or b is None:
        return a is b
    return (math.isnan(a) and math.isnan(b)) or a == b


def launch_command(config: Path, overrides: Sequence[str], bag: Path) -> list[str]:
    """The lock-step launch of the scenario file with ``overrides`` into ``bag``."""
    return [sys.executable, "-m", "teleop_bringup.launch.cli", "--quiet", "--mode",
            "lockstep", "--no-view", "--config", str(config), "--bag", str(bag),
            *(["--set", *overrides] if overrides else [])]


def check_point(config: Path, point: Point, row: Mapping[str, Any],
                metrics: Sequence[str], timeout: float = LAUNCH_TIMEOUT) -> list[str]:
    """The differences between the lock-step launch of ``point`` and its ``row`` (empty:
    equal bit for bit)."""
    scenario = load_scenario(config, overrides=list(point.overrides))
    if scenario_hash(scenario.values) != row["scenario_hash"]:
        return [f"point {point.index}: teleop-launch would resolve another scenario"]
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    with tempfile.TemporaryDirectory(prefix="teleop-study-spot-") as tmp:
        bag = Path(tmp) / "run.mcap"
        proc = subprocess.run(launch_command(config, point.overrides, bag), env=env,
                              capture_output=True, text=True, timeout=timeout)
        if proc.returncode != 0:
            tail = one_line(proc.stderr.strip().splitlines()[-1] if proc.stderr.strip()
                            else "")
            return [f"point {point.index}: teleop-launch exited {proc.returncode} ({tail})"]
        traj = read_trajectory(bag)
    out = []
    if trajectory_digest(traj) != row["trajectory_digest"]:
        out.append(f"point {point.index}: the launch's trajectory differs from the study's "
                   f"(digest {trajectory_digest(traj)[:12]} != "
                   f"{str(row['trajectory_digest'])[:12]})")
    got = scalar_metrics(compute_metrics(traj.table(), scenario))
    for name in metrics:
        mine = got.get(name, math.nan)          # as the study's row has it (table.make_row)
        if not _same(mine, row.get(name)):
            out.append(f"point {point.index}: {name} {mine!r} from the launch, "
                       f"{row.get(name)!r} in the study")
    return out


def spot_check(config: Path, points: Sequence[Point], rows: Sequence[Mapping[str, Any]],
               metrics: Sequence[str], n: int, seed: int | None = None,
               report: Callable[[str], None] = print) -> list[str]:
    """Launch ``n`` randomly drawn points (``seed``: the draw) and return every difference."""
    drawn = draw(rows, n, seed)
    if len(drawn) < n:
        report(f"spot check: {len(drawn)} of the points can be checked (computed by a run "
               f"that did not diverge), not {n}")
    problems = []
    for i in drawn:
        found = check_point(config, points[i], rows[i], metrics)
        report(f"spot check: point {i}: " + ("equal bit for bit" if not found
                                             else f"{len(found)} difference(s)"))
        problems += found
    return problems
