"""The comparison's runs: what each is (:class:`RunSpec`) and its result (:class:`RunResult`),
from a reference point of the study engine (:func:`from_reference`, the default) or from a
lock-step launch through the distributed system (:func:`launch_run`, ``--launch-all``).

Both give the same numbers: the reference simulator is the nodes' own code in one process,
bit-exact against the lock-step launch (master, slave, channel and recorder processes, one
MCAP bag), and the measures and figure columns are computed from the trajectory table
alike (:func:`teleop_analysis.compare.points.search_compare_run`). Round trips are T1 + T2
with T1 = T2; "0 ms" is the shortest a sampled channel has, one sample each way (T1 = T2 =
dt, a 2 ms round trip at dt = 1 ms).
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from collections.abc import Callable, Mapping
from typing import Any

from teleop_scenario.cli import Exit

from .measures import RunMeasures, measure
from .points import measures_from, overlay, overlay_from, plain

# the impaired case: a time-varying delay (FIFO: a late sample delays the ones after it)
# and lost samples, seeded (lock-step runs stay reproducible)
IMPAIRED = ("channel.impairments.jitter_steps=20", "channel.impairments.reorder=false",
            "channel.impairments.loss.model=bernoulli", "channel.impairments.loss.p=0.05")


@dataclass(frozen=True)
class RunSpec:
    controller: str
    case: str
    round_trip_ms: float        # 0: one sample each way
    impaired: bool = False
    tuned: tuple[str, ...] = ()  # the tuned gains' section.key=value items (compare.tuned)

    def delays(self, dt: float) -> tuple[float, float]:
        if self.round_trip_ms == 0:
            return dt, dt
        half = self.round_trip_ms / 2000.0
        return half, half

    @property
    def name(self) -> str:
        return (f"{self.case}_{self.controller}_rt{self.round_trip_ms:g}ms"
                + ("_impaired" if self.impaired else "") + ("_tuned" if self.tuned else ""))


@dataclass
class RunResult:
    spec: RunSpec
    scenario: object
    status: int = 1                     # a launch's exit status (0 ok, 1 diverged or failed)
    wall_time: float = 0.0              # s, the launch's or the reference point's
    measures: RunMeasures | None = None
    note: str = ""
    warning: str = ""                   # what loading the scenario printed (pd's condition)
    overlay: dict = field(default_factory=dict)   # downsampled columns for the figures

    @property
    def round_trip(self) -> float:
        ch = self.scenario.values["channel"]
        return ch["T1"] + ch["T2"]


def _diverged_note(at: float | None) -> str:
    return "" if at is None else f"diverged at t = {at:.3f} s"


def from_reference(spec: RunSpec, scenario, result: Mapping[str, Any],
                   warning: str = "") -> RunResult:
    """The run of a computed point (:func:`teleop_analysis.study.evaluate.evaluate`'s
    result with a ``compare_run`` search); the status is what the launch exits with."""
    out = RunResult(spec, scenario, warning=warning, wall_time=float(result.get("wall_s", 0)))
    if result.get("status") != "ok":
        out.note = f"not computed ({result.get('reason', 'no result')})"
        return out
    run = result["search"]["compare_run"]
    out.measures = measures_from(run["measures"])
    out.overlay = overlay_from(run["overlay"])
    out.status = Exit.FAILED if run["diverged_at"] is not None else Exit.OK
    out.note = _diverged_note(run["diverged_at"])
    return out


def launch_run(spec: RunSpec, scenario, bag: Path, keep_bag: bool,
               fraction: Callable[[Callable[[], float]], None] | None = None,
               reuse: bool = False, warning: str = "") -> RunResult:
    """One recorded lock-step run (:func:`teleop_analysis.recorded.record`; with ``reuse``
    an up-to-date bag is read again); the launcher's output goes to BAG.log."""
    from teleop_runs.bag.reader import read_trajectory

    from ..recorded import record

    out = RunResult(spec, scenario, warning=warning)
    res = record(scenario, bag, reuse=reuse, on_start=fraction)
    out.wall_time, out.status = res.wall_time, res.status
    try:
        traj = read_trajectory(bag)
    except Exception as err:      # no readable bag: a failed run, reported as such
        out.note = res.no_bag(err)
        return out
    cols = traj.table()
    # through the reference point's JSON types (numpy scalars as Python ones): one object
    m = measure(cols, scenario, spec.controller, diverged=res.diverged)
    out.measures = measures_from(plain(dataclasses.asdict(m)))
    out.overlay = overlay(cols, scenario)
    out.note = _diverged_note(res.diverged_at) if res.diverged else res.note
    if not (keep_bag or reuse) and not res.note:
        for f in (bag, bag.with_suffix(".log"), bag.with_suffix(".run.json")):
            f.unlink(missing_ok=True)
    return out
