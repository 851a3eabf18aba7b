"""The comparison's spot check: runs drawn from its matrix launched again through the real
nodes (``teleop-launch --mode lockstep``, the scenario file and the run's ``--set`` items)
and compared with the reference simulator's result the document is written from.

A drawn run (one whose reference run did not diverge: a diverged lock-step launch exits
1) must give a bag whose trajectory has the reference's digest (every field of both sides,
:func:`teleop_analysis.study.cache.trajectory_digest`) and the same measures
(:func:`.measures.measure`), every field to the last bit (NaN equal to NaN). The launches
run side by side as child processes (:func:`start`), while the driver does other work;
:func:`finish` waits for each and returns the differences.
"""
from __future__ import annotations

import dataclasses
import math
import os
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from collections.abc import Mapping, Sequence

from teleop_scenario.cli import one_line
from teleop_scenario.config import load_scenario

from ..recorded import default_timeout
from ..study import spotcheck as study_spot
from ..study.cache import scenario_hash, trajectory_digest
from .measures import measure
from .points import plain


def draw(points: Sequence, results: Sequence[Mapping[str, Any]], n: int,
         seed: int | None) -> list[int]:
    """``n`` of the runs (indices into ``points``) computed by a run that did not diverge,
    drawn with ``seed`` (:func:`teleop_analysis.study.spotcheck.draw`)."""
    rows = []
    for i, (p, r) in enumerate(zip(points, results)):
        run = (r.get("search") or {}).get("compare_run") or {}
        rows.append({"point": i, "status": r.get("status"),
                     "trajectory_digest": run.get("trajectory_digest"),
                     "diverged": bool((run.get("measures") or {}).get("diverged"))})
    return study_spot.draw(rows, n, seed)


@dataclass
class Launch:
    """A spot check's launch under way."""

    point: Any                  # the plan's Point
    reference: Mapping[str, Any]   # its compare_run result
    bag: Path
    proc: subprocess.Popen | None
    problem: str = ""           # the scenario teleop-launch would resolve is another


def start(config: Path, point, reference: Mapping[str, Any], bag: Path) -> Launch:
    """Start the lock-step launch of ``point`` into ``bag`` (its output into BAG.log)."""
    scenario = load_scenario(config, overrides=list(point.items))
    if scenario_hash(scenario.values) != point.scenario_hash:
        return Launch(point, reference, bag, None, f"{point.name}: teleop-launch would "
                      "resolve another scenario from the same items")
    for stale in (bag, bag.with_suffix(".log")):
        stale.unlink(missing_ok=True)
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    with open(bag.with_suffix(".log"), "w") as log:
        proc = subprocess.Popen(study_spot.launch_command(config, point.items, bag), env=env,
                                stdout=log, stderr=subprocess.STDOUT, text=True)
    return Launch(point, reference, bag, proc)


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return type(a) is type(b) and a == b


def differences(name: str, got: Mapping[str, Any], want: Mapping[str, Any],
                prefix: str = "") -> list[str]:
    """Every field of two measures mappings that is not the same bits (nested: Metrics)."""
    out = []
    for key in dict.fromkeys([*want, *got]):
        a, b = got.get(key), want.get(key)
        if isinstance(a, Mapping) and isinstance(b, Mapping):
            out += differences(name, a, b, f"{prefix}{key}.")
        elif not _same(a, b):
            out.append(f"{name}: {prefix}{key} {a!r} from the launch, {b!r} in the "
                       "reference result")
    return out


def finish(launch: Launch, keep_bag: bool = False) -> list[str]:
    """Wait for ``launch`` and return its differences from the reference (empty: equal
    bit for bit)."""
    from teleop_runs.bag.reader import read_trajectory
    p, name = launch.point, launch.point.name
    if launch.proc is None:
        return [launch.problem]
    try:
        status = launch.proc.wait(timeout=default_timeout(p.scenario))
    except subprocess.TimeoutExpired:
        launch.proc.kill()
        launch.proc.wait()
        return [f"{name}: the launch did not end within {default_timeout(p.scenario):.0f} s"]
    if status != 0:
        log = launch.bag.with_suffix(".log")
        tail = [ln for ln in log.read_text().splitlines() if ln.strip()][-1:] \
            if log.exists() else []
        return [f"{name}: teleop-launch exited {status}"
                + (f" ({one_line(tail[0])})" if tail else "") + f"; its output: {log}"]
    traj = read_trajectory(launch.bag)
    out = []
    digest = trajectory_digest(traj)
    if digest != launch.reference["trajectory_digest"]:
        out.append(f"{name}: the launch's trajectory differs from the reference's (digest "
                   f"{digest[:12]} != {str(launch.reference['trajectory_digest'])[:12]})")
    m = measure(traj.table(), p.scenario, p.controller, diverged=False)
    out += differences(name, plain(dataclasses.asdict(m)), launch.reference["measures"])
    if not out and not keep_bag:
        for f in (launch.bag, launch.bag.with_suffix(".log")):
            f.unlink(missing_ok=True)
    return out
