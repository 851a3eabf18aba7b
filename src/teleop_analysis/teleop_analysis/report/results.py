"""The report's result objects: one outcome per run, and the runs of the whole plan.

Compute, then draw: the runner fills these from the bags, the metrics and verdicts are pure
functions of them, and the tables, figures and document only read them.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from teleop_scenario.cli import Exit

from .metrics import Reference, RunMetrics, Windows
from .plan import RunSpec

NAN = float("nan")


@dataclass
class RunOutcome:
    """One run: its scenario and bag, how it ended, and its metrics (None if it failed)."""

    spec: RunSpec
    name: str
    scenario: object
    bag: Path
    status: int = Exit.FAILED
    metrics: RunMetrics | None = None
    diverged_at: float | None = None
    wall_time: float = 0.0
    note: str = ""                       # why a run failed, if it did
    traj: object = None                  # kept where a figure or an estimate needs it
    transparency: object = None          # transparency.Measured, for the excitation runs

    @property
    def t1_ms(self) -> float:
        return self.scenario.values["channel"]["T1"] * 1e3

    @property
    def t2_ms(self) -> float:
        return self.scenario.values["channel"]["T2"] * 1e3

    @property
    def phi_m(self) -> float:
        return float(self.scenario.values["master"]["sliding"]["phi"])

    @property
    def phi_s(self) -> float:
        return float(self.scenario.values["slave"]["sliding"]["phi"])

    @property
    def diverged(self) -> bool:
        return self.diverged_at is not None

    @property
    def ok(self) -> bool:
        """A result to report (finished or diverged), as opposed to a failed run."""
        return self.metrics is not None

    @property
    def status_text(self) -> str:
        return "diverged" if self.diverged else "ok" if self.ok and not self.note else "failed"

    @property
    def windows(self) -> Windows | None:
        return self.metrics.windows if self.metrics is not None else None

    def value(self, key: str) -> float:
        """A metric by name (:class:`RunMetrics` values); NaN if absent or the run failed."""
        if self.metrics is None:
            return NAN
        return float(self.metrics.values.get(key, NAN))

    def has(self, key: str) -> bool:
        return self.metrics is not None and key in self.metrics.values

    def reference(self) -> Reference | None:
        """This run as the reference of the deviations (needs the kept trajectory)."""
        if self.traj is None or self.metrics is None:
            return None
        return Reference(self.traj.column("x_s"), self.metrics.windows)


@dataclass
class ReportRuns:
    """Every outcome of a plan, keyed as the verdicts read them."""

    matrix: dict[tuple[str, str], RunOutcome] = field(default_factory=dict)
    sweep: dict[tuple[str, float], RunOutcome] = field(default_factory=dict)
    phis: dict[float, RunOutcome] = field(default_factory=dict)
    stability: dict[float, RunOutcome] = field(default_factory=dict)    # by T1 = T2 (ms)
    excitation: dict[tuple[str, str], RunOutcome] = field(default_factory=dict)
    ablation: dict[tuple[str, str], RunOutcome] = field(default_factory=dict)  # (case, ctrl)
    order: list[RunOutcome] = field(default_factory=list)     # as run (each once)

    def failed(self) -> list[str]:
        return [r.name for r in self.order if not r.ok or (r.note and not r.diverged)]
