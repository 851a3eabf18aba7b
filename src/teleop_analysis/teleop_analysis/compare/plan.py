"""The comparison's points: every run of its matrix and every point of its analyses, each
as ``--set`` items on the scenario file, resolved before anything runs.

Each scheme is evaluated with its fairly tuned gains where the tuning gave it some
(:mod:`.tuned`; else with the file's textbook gains): the delay matrix, Table 2's cases, the
jitter + loss runs, the max-delay bisection, the stiff-hand grid and the transparency Bode.
The delay matrix runs again with the textbook gains of every tuned scheme, for reference.

A point's items are the command line's ``--set`` items, then its own (delays, impairments,
tuned gains, the harsh terminations), then ``case``, ``controller`` and ``duration``: the
same items on ``teleop-launch --config FILE --set ...`` make the same run (the spot check
launches them so). :class:`Point` carries the resolved scenario, the raw mapping a study
worker resolves again (:func:`teleop_analysis.study.evaluate.evaluate`) and what it
computes (``run`` / ``searches``, :mod:`.points`).
"""
from __future__ import annotations

import contextlib
import io
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from teleop_scenario.config import default_config_path, load_scenario

from ..cases import reference_case
from ..study.cache import scenario_hash
from ..study.engine import SEARCH_RUNS
from ..study.points import BaseScenario, value_text
from . import bode, tuned
from .maxdelay import HARSH
from .runs import IMPAIRED, RunSpec

ROLES = ("sweep", "case", "impaired", "defaults")


@dataclass
class Point:
    """One point of the comparison.

    Attributes
    ----------
    kind : str
        ``run`` (a run of the matrix), ``harsh`` (a point of the stiff-hand grid),
        ``bisection`` (a controller's max-delay bisection) or ``bode``.
    controller : str
        The registered controller.
    items : tuple of str
        The ``--set`` items on the scenario file that make the point's scenario.
    scenario : teleop_scenario.config.Scenario
        The resolved scenario (a bisection's: at the file's delays, which it replaces).
    data : dict
        The raw scenario mapping with the items applied (what a worker resolves again).
    warning : str
        What resolving it printed (pd's damping condition).
    spec : RunSpec or None
        A run's spec; ``role`` says where the document puts it (:data:`ROLES`).
    round_trip : float
        The stiff-hand grid's round trip (s) or the Bode's (ms).
    """

    kind: str
    controller: str
    items: tuple[str, ...]
    scenario: Any
    data: dict
    warning: str = ""
    spec: RunSpec | None = None
    role: str = ""
    round_trip: float = 0.0
    params: dict = field(default_factory=dict)     # a bisection's max and resolution (s)

    @property
    def name(self) -> str:
        if self.spec is not None:
            return self.spec.name
        rt = f"{self.round_trip:g}" + ("s" if self.kind == "harsh" else "ms")
        return f"{self.kind}_{self.controller}" + ("" if self.kind == "bisection" else
                                                   f"_rt{rt}")

    @property
    def what(self) -> dict[str, Any]:
        """What the point computes (a study task's ``run`` and ``searches``)."""
        search = {"run": "compare_run", "bisection": "compare_bisection",
                  "bode": "compare_bode"}.get(self.kind)
        return {"run": self.kind == "harsh",
                "searches": [] if search is None else [{"name": search,
                                                        "params": dict(self.params)}]}

    @property
    def scenario_hash(self) -> str:
        return scenario_hash(self.scenario.values)

    def task(self) -> dict[str, Any]:
        return dict(self.what, data=self.data, scenario_hash=self.scenario_hash)

    @property
    def cost(self) -> float:
        """The simulator steps it takes, about."""
        sc = self.scenario
        if self.kind == "bode":
            return bode.plan(sc).t_end / sc.dt
        return sc.steps * (SEARCH_RUNS["max_round_trip"] if self.kind == "bisection" else 1)


@dataclass
class Plan:
    """Every point of a comparison, and what the document needs to place them."""

    config: Path
    reference: str                   # the file's exact-model case
    others: tuple[str, ...]          # its other Table 2 cases
    gains: dict                      # controller -> tuned.Tuned (the schemes tuned)
    base: Any                        # the textbook scenario of the first controller
    runs: list[Point]
    bisection: list[Point]
    harsh: list[Point]
    bode: list[Point]

    @property
    def points(self) -> list[Point]:
        return self.runs + self.bisection + self.harsh + self.bode


def file_cases(args) -> tuple[str, tuple[str, ...]]:
    """The scenario file's Table 2 cases: (the exact-model one, the others in file order)."""
    cases = load_scenario(args.config, controller=args.controllers[0],
                          overrides=args.overrides).values["cases"]
    ref = reference_case(cases)
    return ref, tuple(c for c in cases if c != ref)


def tuned_gains(args) -> dict[str, tuned.Tuned]:
    """The tuned gains to run (ConfigError on a bad --tuned file); {} if skipped."""
    if args.no_tuned or (args.tuned == str(tuned.DEFAULT) and not tuned.DEFAULT.exists()):
        return {}
    return tuned.load(args.tuned, args.controllers)


class _Builder:
    def __init__(self, args):
        self.args = args
        self.config = Path(args.config) if args.config else default_config_path()
        self.file = BaseScenario(self.config)
        self.dt: dict[str, float] = {}

    def tail(self, controller: str, case: str | None = None) -> list[str]:
        out = [] if case is None else [f"case={value_text(case)}"]
        out.append(f"controller={value_text(controller)}")
        if self.args.duration is not None:
            out.append(f"duration={value_text(float(self.args.duration))}")
        return out

    def point(self, kind: str, controller: str, items: list[str], **kw) -> Point:
        """ConfigError if the scenario must not run."""
        err = io.StringIO()
        with contextlib.redirect_stderr(err):
            data, scenario = self.file.resolve(items)
        return Point(kind, controller, tuple(items), scenario, data,
                     err.getvalue().strip(), **kw)

    def sample_time(self, controller: str) -> float:
        if controller not in self.dt:
            self.dt[controller] = self.point("probe", controller, [
                *self.args.overrides, *self.tail(controller)]).scenario.dt
        return self.dt[controller]

    def run(self, spec: RunSpec, role: str) -> Point:
        t1, t2 = spec.delays(self.sample_time(spec.controller))
        items = [*self.args.overrides, f"channel.T1={t1!r}", f"channel.T2={t2!r}",
                 *(IMPAIRED if spec.impaired else ()), *spec.tuned,
                 *self.tail(spec.controller, spec.case)]
        return self.point("run", spec.controller, items, spec=spec, role=role)


def make_plan(args) -> Plan:
    """Every point of the comparison ``args`` ask for (ConfigError on a scenario that must
    not run: nothing has run yet)."""
    b = _Builder(args)
    ref, others = file_cases(args)
    gains = tuned_gains(args)
    ctl = list(args.controllers)
    mine = {c: gains[c].items if c in gains else () for c in ctl}
    runs = [b.run(RunSpec(c, ref, d, tuned=mine[c]), "sweep") for d in args.delays
            for c in ctl]
    if not args.no_cases:
        runs += [b.run(RunSpec(c, case, args.case_delay, tuned=mine[c]), "case")
                 for c in ctl for case in others]
    if not args.no_impaired:
        runs += [b.run(RunSpec(c, ref, args.impaired_delay, impaired=True, tuned=mine[c]),
                       "impaired") for c in ctl]
    runs += [b.run(RunSpec(c, ref, d), "defaults") for d in args.delays for c in ctl
             if c in gains]
    judged = "pd.damping_check=warn"     # pd's condition fails above its bound: measured
    bisection = [] if args.no_bisect else [
        b.point("bisection", c, [*args.overrides, *mine[c], judged, *b.tail(c)],
                params={"max": float(args.max_delay), "resolution": 0.01}) for c in ctl]
    harsh = []
    if not args.no_harsh:
        grid = list(dict.fromkeys([d / 1e3 for d in args.delays] + [args.max_delay]))
        for c in ctl:
            for rt in grid:
                half = max(b.sample_time(c), rt / 2)
                harsh.append(b.point("harsh", c, [
                    *args.overrides, *mine[c], *HARSH, f"channel.T1={half!r}",
                    f"channel.T2={half!r}", judged, *b.tail(c)], round_trip=rt))
    bodes = []
    for d in args.bode_delays:
        for c in ctl:
            p = b.run(RunSpec(c, ref, d, tuned=mine[c]), "")
            bodes.append(Point("bode", c, p.items, p.scenario, p.data, p.warning,
                               round_trip=d))
    base = b.run(RunSpec(ctl[0], ref, args.case_delay), "").scenario
    return Plan(b.config, ref, others, gains, base, runs, bisection, harsh, bodes)
