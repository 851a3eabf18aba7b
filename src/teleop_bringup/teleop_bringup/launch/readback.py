"""What teleop-launch reads back from a run's bag, in one streaming pass of constant memory.

:func:`read_back` feeds the telemetry of the bag (:func:`bag_arrays.iter_trajectory`, a
piece at a time) to the metrics accumulator and, for a real-time run, to histograms of the
steps' lateness and of the delivered delay's error, so memory does not grow with the run
(about 1 MB of histograms besides one chunk of the bag). It also counts telemetry messages
of another run in the bag.

Deadline report (real-time runs): a step is *late* when it started more than ``late_bound``
(default: one period, dt) after its deadline t0 + k dt, i.e. after the next step's
deadline had passed; the report gives how many were, and :attr:`ReadBack.late_warning` is
set when more than ``late_warn`` (default :data:`LATE_WARN`, 0.1 %) of the steps were.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from teleop_runs.bag.arrays import TrajectoryStream, iter_trajectory, read_trajectory
from teleop_bringup.launch.params import LATE_WARN   # the launcher's --late-warn default (a fraction)
from teleop_runs.metrics.one_dof import Metrics
from teleop_runs.kinds import metrics_accumulator


class Histogram:
    """Counts of values in bins of ``resolution`` between ``lo`` and ``hi`` (outside: counted
    below/above, with the exact extremes); quantiles to one bin."""

    def __init__(self, lo: float, hi: float, resolution: float):
        self.lo, self.res = lo, resolution
        self.bins = np.zeros(int(math.ceil((hi - lo) / resolution)), dtype=np.int64)
        self.below = self.above = self.n = 0
        self.min, self.max = math.inf, -math.inf

    def add(self, values: np.ndarray) -> None:
        v = np.asarray(values, dtype=float)
        v = v[np.isfinite(v)]
        if not v.size:
            return
        self.n += v.size
        self.min, self.max = min(self.min, float(v.min())), max(self.max, float(v.max()))
        idx = np.floor((v - self.lo) / self.res).astype(np.int64)
        self.below += int(np.count_nonzero(idx < 0))
        self.above += int(np.count_nonzero(idx >= len(self.bins)))
        inside = idx[(idx >= 0) & (idx < len(self.bins))]
        self.bins += np.bincount(inside, minlength=len(self.bins))

    def quantile(self, q: float) -> float:
        if not self.n:
            return float("nan")
        rank = q / 100.0 * (self.n - 1)
        if rank < self.below:
            return self.min
        c = np.cumsum(self.bins)
        i = int(np.searchsorted(c, rank - self.below, side="right"))
        if i >= len(self.bins):
            return self.max
        return min(self.max, max(self.min, self.lo + (i + 0.5) * self.res))


@dataclass
class ReadBack:
    """The read-back of one run's bag."""

    steps: int = 0
    metrics: Metrics | None = None
    foreign: dict[str, int] = field(default_factory=dict)   # other runs' messages in it
    lateness: Histogram | None = None        # s, both sides' steps (real time)
    delay_error: Histogram | None = None     # s, delivered - requested delay (real time)
    late_bound: float = 0.0                  # s
    late_steps: int = 0
    late_warn: float = LATE_WARN

    @property
    def late_fraction(self) -> float:
        n = self.lateness.n if self.lateness is not None else 0
        return self.late_steps / n if n else 0.0

    @property
    def late_warning(self) -> bool:
        return self.lateness is not None and self.late_fraction > self.late_warn

    def realtime_summary(self) -> str:
        """Step lateness and delivered-delay error, in ms, and the deadline count."""
        lat, err = self.lateness, self.delay_error
        ms = lambda h, q: h.quantile(q) * 1e3          # noqa: E731
        return (f"real-time: step lateness p50 {ms(lat, 50):.3f} ms, p99 {ms(lat, 99):.3f} "
                f"ms, max {lat.max * 1e3:.3f} ms | delivered delay - requested: p50 "
                f"{ms(err, 50):.3f} ms, p99 {ms(err, 99):.3f} ms\n"
                f"deadlines: {self.late_steps} of {lat.n} steps ({100 * self.late_fraction:.3g}"
                f" %) started more than {self.late_bound * 1e3:g} ms late (warning above "
                f"{100 * self.late_warn:g} %)")

    def warning(self) -> str:
        return (f"{self.late_steps} of {self.lateness.n} steps "
                f"({100 * self.late_fraction:.2f} %) started more than "
                f"{self.late_bound * 1e3:g} ms late, above {100 * self.late_warn:g} %: the "
                f"machine did not hold the real-time schedule (max lateness "
                f"{self.lateness.max * 1e3:.1f} ms)")


def read_back(bag: Path, scenario, mode: str, run_id: str | None = None, *,
              late_bound: float | None = None, late_warn: float = LATE_WARN,
              diverged: bool = False) -> ReadBack:
    """Metrics (and, in real time, lateness, delay error, deadline count) of ``bag``;
    ``run_id``: count (and skip) telemetry of other runs."""
    bound = scenario.dt if late_bound is None else late_bound
    channel = scenario.values["channel"]
    delays = (channel["T1"], channel["T2"]) if mode == "realtime" else None
    out, acc = _fresh(scenario, bound, late_warn, delays)
    stream = TrajectoryStream()
    for piece in iter_trajectory(bag, run_id=run_id, stream=stream):
        _feed(out, acc, piece, delays)
    if not stream.ordered:      # steps out of order in the bag: sort the whole run instead
        out, acc = _fresh(scenario, bound, late_warn, delays)
        traj = read_trajectory(bag)
        _feed(out, acc, traj, delays)
        stream.steps = len(traj)
    out.steps, out.foreign = stream.steps, dict(stream.foreign)
    out.metrics = acc.result(diverged=diverged)
    return out


def _fresh(scenario, bound: float, late_warn: float, delays):
    out = ReadBack(late_bound=bound, late_warn=late_warn)
    if delays is not None:
        out.lateness = Histogram(0.0, 0.2, 1e-6)         # 1 us bins up to 200 ms
        out.delay_error = Histogram(-0.05, 0.2, 1e-6)
    return out, metrics_accumulator(scenario)


def _feed(out: ReadBack, acc, piece, delays) -> None:
    acc.add(piece.table())
    if delays is not None:
        m, s = piece.master, piece.slave
        for late in (m["lateness"], s["lateness"]):
            out.lateness.add(late)
            out.late_steps += int(np.count_nonzero(late > out.late_bound))
        out.delay_error.add(m["remote_delay"] - delays[1])
        out.delay_error.add(s["remote_delay"] - delays[0])
