"""Making the plan's runs through :class:`teleop_bringup.launch.cli.Launcher` (lock-step mode).

Each run is master, slave, channel and recorder as separate processes, recorded into one MCAP
bag; its console output goes to BAG.log. The bag is read back at once and reduced to its
metrics; only the Table 2 runs keep their trajectory (the figures need it).
"""
from __future__ import annotations

import sys
import threading
import time
from pathlib import Path
from collections.abc import Callable

from .metrics import Reference, run_metrics
from .plan import PROPOSED, Plan, RunSpec

from .results import ReportRuns, RunOutcome
from .text import ms

PROG = "teleop-report"


class Progress:
    """A progress bar over the runs on stderr (one line per run when stderr is no tty)."""

    def __init__(self, total: int, stream=None):
        self.total, self.done = total, 0
        self.stream = stream or sys.stderr
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.start = time.monotonic()
        self.label = ""
        self.fraction: Callable[[], float] = lambda: 0.0
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None

    def _line(self) -> str:
        frac = min(1.0, (self.done + self.fraction()) / self.total) if self.total else 1.0
        n = int(30 * frac)
        el = time.monotonic() - self.start
        return (f"[{'#' * n}{'-' * (30 - n)}] run {min(self.done + 1, self.total)}/"
                f"{self.total} {self.label} {self.fraction() * 100:3.0f}% | "
                f"{int(el // 60)}:{int(el % 60):02d} elapsed")

    def _draw(self) -> None:
        if self.tty:
            with self._lock:
                self.stream.write("\r\033[K" + self._line())
                self.stream.flush()

    def _loop(self) -> None:
        while not self._stop.wait(0.5):
            self._draw()

    def begin(self, label: str, fraction: Callable[[], float]) -> None:
        self.label, self.fraction = label, fraction
        if self.tty:
            if self._thread is None:
                self._thread = threading.Thread(target=self._loop, daemon=True)
                self._thread.start()
            self._draw()
        else:
            print(f"{PROG}: run {self.done + 1}/{self.total}: {label} ...", file=self.stream,
                  flush=True)

    def end(self, text: str) -> None:
        with self._lock:
            self.done += 1
            self.fraction = lambda: 0.0
            if self.tty:
                self.stream.write("\r\033[K")
            print(f"{PROG}: run {self.done}/{self.total}: {self.label}: {text}",
                  file=self.stream, flush=True)
            self.label = "(next run starting)"

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2)
        if self.tty:
            self.stream.write("\r\033[K")
            self.stream.flush()


def _label(spec: RunSpec, out: RunOutcome, duration: float) -> str:
    return (f"{spec.case}/{spec.controller} T1={ms(out.t1_ms)} ms T2={ms(out.t2_ms)} ms"
            + ("" if spec.phi is None else f" φ={ms(spec.phi)} rad/s")
            + (", slave observer at the true plant" if spec.true_observer else "")
            + f", {duration:g} s")


def launch_run(spec: RunSpec, scenario, bag: Path, progress: Progress,
               keep_traj: bool, reference: Reference | None = None,
               reuse: bool = False) -> RunOutcome:
    """One recorded lock-step run (:func:`teleop_analysis.recorded.record`; with ``reuse``
    an up-to-date bag is read again instead), reduced to a :class:`RunOutcome`: its metrics
    (deviations against REFERENCE), and for an excitation run its H1 estimates."""
    from teleop_runs.bag.reader import read_trajectory

    from ..recorded import record
    from .transparency import measure

    out = RunOutcome(spec, bag.stem, scenario, bag)
    label = _label(spec, out, scenario.duration)
    started = []

    def begin(fraction) -> None:
        started.append(True)
        progress.begin(label, fraction)
    res = record(scenario, bag, reuse=reuse, on_start=begin)
    if not started:
        progress.begin(label + " (bag reused)", lambda: 0.0)
    out.status, out.diverged_at, out.wall_time = res.status, res.diverged_at, res.wall_time
    try:
        traj = read_trajectory(bag)
    except Exception as err:     # no readable bag: a failed run, reported as such
        out.note = res.no_bag(err)
        progress.end(f"FAILED (status {res.status}): {out.note}")
        return out
    cols = traj.table()
    out.metrics = run_metrics(cols, scenario, reference, res.diverged)
    if spec.excitation is not None and not out.diverged:
        out.transparency = measure(cols, scenario)
    out.note = res.note
    if keep_traj:
        out.traj = traj
    state = (f"DIVERGED at t = {out.diverged_at:.3f} s" if out.diverged
             else "ok" if not out.note else f"FAILED ({out.note})")
    progress.end(f"{state}, {out.wall_time:.1f} s wall" + (" (reused)" if res.reused else ""))
    return out


def run_plan(plan: Plan, bags: Path, progress: Progress, reuse: bool = False) -> ReportRuns:
    """Every run of the plan, Table 2 first (reference case first per controller: the
    deviations need it); KeyboardInterrupt propagates."""
    runs = ReportRuns()

    def one(spec: RunSpec, sc, keep: bool = False, ref: Reference | None = None) -> RunOutcome:
        r = launch_run(spec, sc, bags / f"{spec.name(plan.default_ms)}.mcap", progress,
                       keep_traj=keep, reference=ref, reuse=reuse)
        runs.order.append(r)
        return r

    refs: dict[str, Reference] = {}
    ordered = sorted(plan.matrix, key=lambda p: (plan.controllers.index(p[0].controller),
                                                 p[0].case != plan.reference))
    for spec, sc in ordered:
        r = one(spec, sc, True, refs.get(spec.controller))
        if spec.case == plan.reference and r.reference() is not None:
            refs[spec.controller] = r.reference()
            r.metrics = run_metrics(r.traj.table(), sc, refs[spec.controller],
                                    r.diverged)    # its own deviations: 0
        runs.matrix[(spec.case, spec.controller)] = r
    for spec, sc in plan.sweep:
        key = (spec.controller, spec.delay_ms)
        if spec.delay_ms in plan.reuse_delays:
            runs.sweep[key] = runs.matrix[(plan.reference, spec.controller)]
        else:
            runs.sweep[key] = one(spec, sc)
    for spec, sc in plan.phi:
        if spec.phi not in plan.reuse_phis:
            runs.phis[spec.phi] = one(spec, sc)
        elif (plan.reference, spec.controller) in runs.matrix:
            runs.phis[spec.phi] = runs.matrix[(plan.reference, spec.controller)]
    for spec, sc in plan.stability:
        reused = runs.sweep.get((PROPOSED, spec.delay_ms))
        runs.stability[spec.delay_ms] = reused if reused is not None else one(spec, sc)
    for spec, sc in plan.ablation:
        runs.ablation[(spec.case, spec.controller)] = one(spec, sc, ref=refs.get(spec.controller))
    for spec, sc in plan.excitation:
        runs.excitation[(spec.controller, spec.excitation)] = one(spec, sc)
    return runs
