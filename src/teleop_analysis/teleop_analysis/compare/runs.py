"""The comparison's run matrix through the distributed system (teleop_bringup.launch.cli).

Each run is one lock-step launch (master, slave, channel and recorder processes, one MCAP
bag), bit-exact against teleop-sim; its metrics come from the recorded bag. Round trips are
T1 + T2 with T1 = T2; "0 ms" is the shortest a sampled channel has, one sample each way
(T1 = T2 = dt, a 2 ms round trip at dt = 1 ms).
"""
from __future__ import annotations

import contextlib
import io
from dataclasses import dataclass, field
from pathlib import Path
from collections.abc import Callable

import numpy as np

from teleop_scenario.config import load_scenario

from .measures import RunMeasures, displayed_force, measure, network_energy

# the impaired case: a time-varying delay (FIFO: a late sample delays the ones after it)
# and lost samples, seeded (lock-step runs stay reproducible)
IMPAIRED = ("channel.impairments.jitter_steps=20", "channel.impairments.reorder=false",
            "channel.impairments.loss.model=bernoulli", "channel.impairments.loss.p=0.05")
OVERLAY_EVERY = 20          # keep every 20th sample (50 Hz) for the figures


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
    status: int = 1
    wall_time: float = 0.0
    measures: RunMeasures | None = None
    note: str = ""
    warning: str = ""                   # what loading the scenario printed (pd's condition)
    overlay: dict = field(default_factory=dict)   # downsampled columns for the figures

    @property
    def round_trip(self) -> float:
        ch = self.scenario.values["channel"]
        return ch["T1"] + ch["T2"]


def build_scenario(spec: RunSpec, config: str | None, overrides: list[str],
                   duration: float | None):
    """The run's scenario (ConfigError on a bad one); returns (scenario, printed warning)."""
    dt = load_scenario(config, overrides=overrides, controller=spec.controller).dt
    t1, t2 = spec.delays(dt)
    items = [*overrides, f"channel.T1={t1!r}", f"channel.T2={t2!r}",
             *(IMPAIRED if spec.impaired else ()), *spec.tuned]
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        sc = load_scenario(config, case=spec.case, controller=spec.controller,
                           duration=duration, overrides=items)
    return sc, err.getvalue().strip()


def _overlay(cols: dict, scenario) -> dict:
    keep = slice(None, None, OVERLAY_EVERY)
    out = {c: np.asarray(cols[c])[keep].copy() for c in ("t", "x_m", "x_s", "f_e", "f_h")}
    out["f_disp"] = displayed_force(cols, scenario)[keep].copy()
    out["energy"] = network_energy(cols)[keep].copy()
    return out


def launch_run(spec: RunSpec, scenario, bag: Path, keep_bag: bool,
               fraction: Callable[[Callable[[], float]], None] | None = None,
               reuse: bool = False) -> RunResult:
    """One recorded lock-step run (:func:`teleop_analysis.recorded.record`; with ``reuse``
    an up-to-date bag is read again); the launcher's output goes to BAG.log."""
    from teleop_runs.bag.reader import read_trajectory

    from ..recorded import record

    out = RunResult(spec, scenario)
    res = record(scenario, bag, reuse=reuse, on_start=fraction)
    out.wall_time, out.status = res.wall_time, res.status
    try:
        traj = read_trajectory(bag)
    except Exception as err:      # no readable bag: a failed run, reported as such
        out.note = res.no_bag(err)
        return out
    cols = traj.table()
    out.measures = measure(cols, scenario, spec.controller, diverged=res.diverged)
    out.overlay = _overlay(cols, scenario)
    out.note = (f"diverged at t = {res.diverged_at:.3f} s" if res.diverged else res.note)
    if not (keep_bag or reuse) and not res.note:
        for f in (bag, bag.with_suffix(".log"), bag.with_suffix(".run.json")):
            f.unlink(missing_ok=True)
    return out
