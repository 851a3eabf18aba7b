"""Which runs the report makes, every configuration validated before the first one starts.

* Table 2: every case of the scenario file's ``cases`` × the controllers, at the file's delay;
* the delay sweep: T1 = T2 in ``delays`` ms, the reference case (the one whose model is exact),
  every controller; a point equal to the file's delay reuses the Table 2 run;
* the boundary-layer sweep: φ_m = φ_s in ``phis`` rad/s, the reference case, the proposed
  controller, the file's delay; the file's own φ reuses the Table 2 run;
* the stability runs: the proposed controller, reference case, at each round-trip delay the
  absolute-stability criterion certifies (:mod:`.stability`), in whole samples (a delay the
  delay sweep has reuses its run);
* the observer ablation: every off-nominal Table 2 case of the paper's two controllers again,
  with the slave observer's model held at the true plant (``slave.observer.m_hat``/``c_hat``
  = ``slave.plant``) while the controller's model keeps the case's error: what the
  observer's wrong model contributes to the case's deviation;
* the transparency runs: every controller with the scenario's ``excitation`` enabled, in
  free space (the path held at 0) and against the wall (the path held at its level); they
  last the excitation's ``t_start`` + ``periods``·P whatever ``duration``.

Case names come from the scenario file only; controller names from the one registry
(:data:`CONTROLLERS`); the two the paper compares are named by their role.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from collections.abc import Sequence

from teleop_control.paper import CONTROLLER_NAMES as CONTROLLERS
from teleop_scenario.config import Scenario, load_scenario

from . import stability
from ..hybrid import LoopModel

from ..cases import reference_case
from .text import ms

DEFAULT_DELAYS_MS = (1.0, 10.0, 50.0, 100.0, 200.0)
# the boundary-layer sweep (rad/s, both sides); 0.3 and 0.4 bracket the transition that the
# reference simulator shows for config/paper.yaml
DEFAULT_PHIS = (0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 1.0, 2.0)
# the paper's two controllers, by their role in its claims (names from the registry)
PROPOSED, BASELINE = "smc", "impedance"
assert PROPOSED in CONTROLLERS and BASELINE in CONTROLLERS


EXCITATION_CONDITIONS = ("free_space", "wall")
# what would flip the stability verdict (docs/stability.md, the stability map): slower
# observers and a softer slave target
FLIP_OVERRIDES = ("master.observer.gain=2.0", "slave.observer.gain=2.0",
                  "slave.impedance.k_bar=2.0")


@dataclass
class RunSpec:
    """One run of the plan: a case, a controller, and what the sweeps change."""

    case: str
    controller: str
    delay_ms: float | None          # T1 = T2 in ms; None: the scenario's own delays
    phi: float | None = None        # φ_m = φ_s in rad/s; None: the scenario's own
    excitation: str | None = None   # one of EXCITATION_CONDITIONS; None: no excitation
    true_observer: bool = False     # the slave observer's model held at the true plant

    def name(self, default_ms: tuple[float, float]) -> str:
        """The run's name (and its bag's stem), e.g. ``nominal_smc_T50ms_phi0.5``."""
        t1, t2 = (self.delay_ms, self.delay_ms) if self.delay_ms is not None else default_ms
        tag = f"T{ms(t1)}ms" if t1 == t2 else f"T1_{ms(t1)}ms_T2_{ms(t2)}ms"
        phi = "" if self.phi is None else f"_phi{ms(self.phi)}"
        exc = "" if self.excitation is None else f"_exc_{self.excitation}"
        obs = "_true_observer" if self.true_observer else ""
        return f"{self.case}_{self.controller}_{tag}{phi}{exc}{obs}"


@dataclass
class Plan:
    """The runs, in the order they are made, and which sweep points reuse a Table 2 run."""

    base: Scenario
    cases: tuple[str, ...]
    reference: str
    controllers: tuple[str, ...]
    delays: list[float]
    phis: list[float]
    matrix: list[tuple[RunSpec, Scenario]]
    sweep: list[tuple[RunSpec, Scenario]]
    phi: list[tuple[RunSpec, Scenario]]
    stability: list[tuple[RunSpec, Scenario]] = field(default_factory=list)
    excitation: list[tuple[RunSpec, Scenario]] = field(default_factory=list)
    ablation: list[tuple[RunSpec, Scenario]] = field(default_factory=list)
    findings: list[stability.FormFinding] = field(default_factory=list)
    flip: stability.FormFinding | None = None     # FLIP_OVERRIDES' derived impedance loop
    reuse_delays: set[float] = field(default_factory=set)
    reuse_phis: set[float] = field(default_factory=set)

    @property
    def default_ms(self) -> tuple[float, float]:
        ch = self.base.values["channel"]
        return ch["T1"] * 1e3, ch["T2"] * 1e3

    @property
    def base_phi(self) -> tuple[float, float]:
        v = self.base.values
        return v["master"]["sliding"]["phi"], v["slave"]["sliding"]["phi"]

    @property
    def case_scales(self) -> dict[str, dict[str, float]]:
        return dict(self.base.values["cases"])

    def runs_to_make(self) -> int:
        return (len(self.matrix) + sum(s.delay_ms not in self.reuse_delays for s, _ in self.sweep)
                + sum(s.phi not in self.reuse_phis for s, _ in self.phi)
                + sum(s.delay_ms not in self.delays for s, _ in self.stability)
                + len(self.excitation) + len(self.ablation))


def scenario_overrides(delay_ms: float | None, phi: float | None) -> list[str]:
    """The ``--set`` items a sweep point adds to the user's."""
    extra = [] if delay_ms is None else [f"channel.T1={delay_ms / 1e3!r}",
                                         f"channel.T2={delay_ms / 1e3!r}"]
    if phi is not None:
        extra += [f"master.sliding.phi={phi!r}", f"slave.sliding.phi={phi!r}"]
    return extra


def excitation_overrides(sc: Scenario, condition: str) -> list[str]:
    """The ``--set`` items of a transparency run: the excitation on, the run as long as the
    excitation, the path held (at 0 in free space, at its level against the wall)."""
    e = sc.values["excitation"]
    from teleop_plants.operator import multisine
    t_end = multisine(e["quantity"], e["rms"], e["omega_min"], e["omega_max"], e["lines"],
                      e["t_start"], e["periods"], sc.dt).t_end
    t_end = round(t_end / sc.dt) * sc.dt
    out = ["excitation.enabled=true", f"duration={t_end!r}", f"path.t_fall={t_end!r}"]
    return out + (["path.level=0.0"] if condition == "free_space" else [])


def true_observer_overrides(sc: Scenario) -> list[str]:
    """The ``--set`` items that hold the slave observer's model at the true plant."""
    plant = sc.values["slave"]["plant"]
    return [f"slave.observer.m_hat={float(plant['m'])!r}",
            f"slave.observer.c_hat={float(plant['c'])!r}"]


def make_plan(config: str | None, overrides: Sequence[str], duration: float | None,
              delays: Sequence[float], phis: Sequence[float],
              controllers: Sequence[str] = CONTROLLERS, transparency: bool = True) -> Plan:
    """Every run's scenario, loaded and validated (ConfigError on the first bad one)."""
    def scenario(case: str | None, controller: str, delay_ms: float | None = None,
                 phi: float | None = None, extra: Sequence[str] = (),
                 length: float | None = duration) -> Scenario:
        return load_scenario(config, case=case, controller=controller, duration=length,
                             overrides=list(overrides) + scenario_overrides(delay_ms, phi)
                             + list(extra))

    first = scenario(None, PROPOSED)
    cases = tuple(first.values["cases"])
    ref = reference_case(first.values["cases"])
    base = scenario(ref, PROPOSED)
    delays, phis = sorted(set(delays)), sorted(set(phis))
    matrix = [(RunSpec(case, ctrl, None), scenario(case, ctrl))
              for ctrl in controllers for case in cases]
    sweep = [(RunSpec(ref, ctrl, d), scenario(ref, ctrl, d))
             for ctrl in controllers for d in delays]
    phi_runs = [(RunSpec(ref, PROPOSED, None, p), scenario(ref, PROPOSED, None, p))
                for p in phis]
    plan = Plan(base, cases, ref, tuple(controllers), delays, phis, matrix, sweep, phi_runs)
    plan.findings = stability.analyse(base, [c for c in (PROPOSED, BASELINE)
                                             if c in controllers])
    if BASELINE in controllers:
        flip = LoopModel.from_scenario(scenario(ref, BASELINE, extra=FLIP_OVERRIDES))
        plan.flip = stability.finding(replace(flip, controller=BASELINE), "derived", "full")
    plan.stability = [(RunSpec(ref, PROPOSED, d), scenario(ref, PROPOSED, d))
                      for d in stability.delays_to_run(plan.findings, PROPOSED)]
    plan.ablation = [(RunSpec(case, ctrl, None, true_observer=True),
                      scenario(case, ctrl, extra=true_observer_overrides(base)))
                     for ctrl in (BASELINE, PROPOSED) if ctrl in controllers
                     for case in cases if case != ref]
    if transparency:
        plan.excitation = [
            (RunSpec(ref, ctrl, None, None, cond),
             scenario(ref, ctrl, extra=excitation_overrides(base, cond), length=None))
            for ctrl in controllers for cond in EXCITATION_CONDITIONS]
    # a sweep point at the default delay (same steps both ways) is the Table 2 run
    plan.reuse_delays = {d for d in delays if base.d1 == base.d2 and sweep
                         and sweep[0][1].dt == base.dt and round(d / 1e3 / base.dt) == base.d1}
    # a φ equal to the scenario's own on both sides is the Table 2 run of the reference case
    plan.reuse_phis = {p for p in phis if plan.base_phi == (p, p)}
    return plan

