"""The verdict on each of the paper's claims (pure: reads the runs' metrics, the stability
findings and the transparency estimates; writes nothing)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from collections.abc import Callable, Iterable

from ..cases import reference_case
from .metrics import WINDOW_TITLES, WINDOWS
from .plan import BASELINE, FLIP_OVERRIDES, PROPOSED
from .results import ReportRuns, RunOutcome
from .stability import FormFinding
from .text import count_word, fmt, ms, pct, ratio
from ..h1 import COHERENCE_MIN
from .transparency import AGREEMENT
from .verdicts import (MARK, THRESHOLDS, Check, Claim, check_contact, check_degraded,
                       check_estimation, check_tracking, criteria_text, phi_text, verdict)


@dataclass
class Judging:
    """What every claim reads: the runs by role, the limits, and how to list checks."""

    runs: ReportRuns
    x_w: float
    default_label: str
    findings: list[FormFinding] = field(default_factory=list)
    comparisons: dict = field(default_factory=dict)   # (controller, condition) -> Comparison
    flip: FormFinding | None = None     # the derived loop with plan.FLIP_OVERRIDES

    def __post_init__(self):
        some = next(iter(self.runs.matrix.values()), None)
        cases = some.scenario.values["cases"] if some is not None else {}
        self.cases = tuple(cases)
        self.reference = reference_case(cases) if cases else ""
        self.track_lim = THRESHOLDS["tracking"] * abs(self.x_w)
        self.proposed = {c: self.runs.matrix.get((c, PROPOSED)) for c in self.cases}
        self.baseline = {c: self.runs.matrix.get((c, BASELINE)) for c in self.cases}
        ref = self.proposed.get(self.reference)
        self.assumed = phi_text(ref.phi_m, ref.phi_s) if ref else ""
        self.assumed_values = {ref.phi_m, ref.phi_s} if ref else set()
        self.phi_scope = f"{self.reference} case, {PROPOSED}, {self.default_label}"
        self.criteria = criteria_text(self.x_w)

    @staticmethod
    def ok_runs(runs: Iterable[RunOutcome | None]) -> list[RunOutcome]:
        return [r for r in runs if r and r.ok]

    def sweep_checks(self, controller: str, fn: Callable) -> dict[float, Check]:
        return {d: fn(r) for (c, d), r in sorted(self.runs.sweep.items())
                if c == controller and r.ok}

    def phi_checks(self, fn: Callable) -> dict[float, Check]:
        return {p: fn(r) for p, r in sorted(self.runs.phis.items()) if r.ok}

    def phi_lines(self, checks: dict[float, Check]) -> list[str]:
        if not checks:
            return []
        return [f"φ sweep ({self.phi_scope}):"] + [
            f"φ = {ms(p)} rad/s{' (assumed)' if {p} == self.assumed_values else ''}: "
            f"{c.run.name}: {c.text} → {MARK[c.passed]}" for p, c in checks.items()]

    @staticmethod
    def unique(checks: Iterable[Check]) -> list[Check]:
        """Each run once (the sweep's point at the default delay is a Table 2 run)."""
        seen, out = set(), []
        for c in checks:
            if id(c.run) not in seen:
                seen.add(id(c.run))
                out.append(c)
        return out

    def lines(self, checks: Iterable[Check]) -> list[str]:
        return [f"{c.run.name}: {c.text} → {MARK[c.passed]}" for c in self.unique(checks)]

    def off_nominal(self) -> list[str]:
        return [c for c in self.cases if c != self.reference]


def claim_tracking(j: Judging) -> Claim:
    """1. Free-motion tracking (Fig. 3)."""
    fn = lambda r: check_tracking(r, j.track_lim)    # noqa: E731
    prim = [fn(r) for r in j.ok_runs([j.proposed.get(j.reference)])]
    sw = j.sweep_checks(PROPOSED, fn)
    ctx = [fn(r) for r in j.ok_runs([j.baseline.get(j.reference)])]
    ctx_sw = j.sweep_checks(BASELINE, fn)
    return Claim(
        "Free-motion tracking",
        'Fig. 3 / Sec. 4: "during free motion, the slave robot follows the master one '
        'properly" (nominal case, proposed controller)',
        verdict(prim, sw, f"{j.reference} case, {PROPOSED}, {j.default_label}"),
        [f"criterion: {j.criteria['tracking']}"] + j.lines(prim + list(sw.values()))
        + [f"context ({BASELINE} controller): " + "; ".join(
            f"{c.run.name} {c.text}" for c in j.unique(ctx + list(ctx_sw.values())))])


def window_deviations(p: RunOutcome | None,
                      b: RunOutcome | None) -> dict[str, tuple[float, float, float]]:
    """Per window: (proposed deviation, baseline deviation, their ratio), rad."""
    out = {}
    for w in WINDOWS:
        dp = p.value(f"x_s_deviation_{w}_rad") if p and p.ok else float("nan")
        db = b.value(f"x_s_deviation_{w}_rad") if b and b.ok else float("nan")
        out[w] = (dp, db, ratio(dp, db))
    return out


def deviation_ratios(j: Judging, case: str) -> dict[str, tuple[float, float, float]]:
    return window_deviations(j.proposed.get(case), j.baseline.get(case))


def claim_robustness(j: Judging) -> Claim:
    """2. The sliding mode removes the impedance law's degradation under Table 2 (Figs. 4-5),
    judged comparatively: the two controllers' deviations from their nominal runs."""
    lim = THRESHOLDS["robust_ratio"]
    rows, passed = [], {}
    for case in j.off_nominal():
        d = deviation_ratios(j, case)
        dp, db, q = d["free_motion"]
        diverged = any(r is not None and r.diverged for r in (j.proposed.get(case),))
        passed[case] = False if diverged else (None if math.isnan(q) else q <= lim)
        rows.append(f"{case}: " + "; ".join(
            f"{WINDOW_TITLES[w]} {fmt(a)} rad ({PROPOSED}) vs {fmt(b)} rad ({BASELINE}), "
            f"ratio {fmt(r)}" for w, (a, b, r) in d.items()) + f" → {MARK[passed[case]]}")
    judged = [c for c, p in passed.items() if p is not None]
    good = [c for c in judged if passed[c]]
    if not judged:
        head = "cannot be judged: the runs it needs produced no readable bag"
    elif len(good) == len(passed):
        head = (f"**holds** (in every off-nominal case the {PROPOSED} run deviates at most "
                f"{lim:g} × as much as the {BASELINE} law's in free motion)")
    elif good:
        head = (f"**holds only for the {', '.join(good)} case(s)** (free-motion deviation "
                f"ratio > {lim:g} in {', '.join(c for c in judged if c not in good)})")
    else:
        qs = ", ".join(f"{c} {fmt(deviation_ratios(j, c)['free_motion'][2])}"
                       for c in judged)
        head = (f"**does not hold**: the sliding mode does not reduce the deviation Table 2 "
                f"causes in free motion (ratio {PROPOSED}/{BASELINE}: {qs})"
                + mechanism_clause(j))
    base_dev = [deviation_ratios(j, c)["free_motion"][1] for c in j.off_nominal()]
    return Claim(
        "Robustness of the sliding-mode controller under Table 2 (comparative)",
        'Figs. 4-5: without sliding mode "tracking performance is not achieved properly in '
        'free motion when there are uncertainties"; with it "the slave robot has reliable '
        'outputs for all cases", "completely robust against the parameter uncertainties"',
        head,
        [f"criterion: {j.criteria['robustness']}"] + rows
        + [f"size of the degradation: the {BASELINE} law's free-motion deviation is at most "
           f"{fmt(max(base_dev, default=float('nan')))} rad, against the tracking threshold "
           f"{j.track_lim:.4g} rad",
           "sweep: none varies it (Table 2 runs at the default delay and φ only)"]
        + ablation_lines(j))


def observer_share(case_run: RunOutcome | None, ablated: RunOutcome | None) -> float:
    """The share of a case's free-motion deviation that the slave observer's wrong model
    accounts for: 1 − (deviation with the observer at the true plant) / (deviation), NaN
    when either is missing."""
    if not (case_run and case_run.ok and ablated and ablated.ok):
        return float("nan")
    d, d_true = (r.value("x_s_deviation_free_motion_rad") for r in (case_run, ablated))
    return 1.0 - d_true / d if d > 0 else float("nan")


def mechanism_clause(j: Judging) -> str:
    """'; with the slave observer's model at the true plant ...': the ablation's shares of
    the sliding-mode run's deviation, '' without ablation runs."""
    shares = {c: observer_share(j.proposed.get(c), j.runs.ablation.get((c, PROPOSED)))
              for c in j.off_nominal()}
    shares = {c: v for c, v in shares.items() if not math.isnan(v)}
    if not shares:
        return ""
    return ("; the observer ablation shows why: the slave observer's wrong model accounts "
            f"for {', '.join(f'{pct(v)} ({c})' for c, v in shares.items())} of the "
            f"{PROPOSED} run's deviation, an error in the force estimate f̂_e that both laws "
            "feed forward alike and that the sliding term, which drives the target residual "
            "computed with f̂_e to zero, cannot see")


def ablation_lines(j: Judging) -> list[str]:
    """Claim 2's mechanism: each off-nominal case again with the slave observer's model at
    the true plant (the controller's model keeps the case's error)."""
    if not j.runs.ablation:
        return []
    out = ["mechanism (observer ablation: the same cases with the slave observer's model "
           "held at the true plant, the controller's model still scaled):"]
    for case in j.off_nominal():
        parts = []
        for ctrl, runs in ((BASELINE, j.baseline), (PROPOSED, j.proposed)):
            abl = j.runs.ablation.get((case, ctrl))
            if abl is None or not abl.ok:
                continue
            share = observer_share(runs.get(case), abl)
            key = "x_s_deviation_free_motion_rad"
            parts.append(f"{ctrl}: free-motion deviation {fmt(runs[case].value(key))}"
                         f" rad → {fmt(abl.value(key))} rad with "
                         f"the true observer model, so the observer's model error accounts for "
                         f"{pct(share)} of it")
        if parts:
            out.append(f"{case}: " + "; ".join(parts))
    return out


def claim_contact(j: Judging) -> Claim:
    """3. Stable contact with the hard wall under the proposed controller."""
    prim = [check_contact(r) for r in j.ok_runs(j.proposed.values())]
    sw = j.sweep_checks(PROPOSED, check_contact)
    ph = j.phi_checks(check_contact)
    return Claim(
        "Stable contact with the hard wall (sliding-mode controller)",
        'Sec. 4 / Fig. 5: with the sliding mode "the slave robot has reliable outputs for all '
        'cases" and "the operation on the remote environment ... is performed properly" '
        "(wall at 1.5 rad, 18-38 s)",
        verdict(prim, sw, f"{PROPOSED}, all {count_word(len(j.cases))} cases, "
                f"{j.default_label}", ph, j.assumed, j.phi_scope),
        [f"criterion: {j.criteria['contact']}"]
        + j.lines(prim + list(sw.values())) + j.phi_lines(ph))


def claim_baseline_contact(j: Judging) -> Claim:
    """4. The impedance law loses stable contact under Table 2's uncertainty (Fig. 4)."""
    checks = {c: check_contact(r) for c, r in j.baseline.items() if r and r.ok}
    nominal = checks.get(j.reference)
    unstable = [c for c in j.off_nominal() if c in checks and checks[c].passed is False]
    stable_nominal = nominal is not None and nominal.passed
    if not checks or nominal is None:
        head = "cannot be judged: the runs it needs produced no readable bag"
    elif unstable and stable_nominal:
        how = "; ".join(f"{c}: {fmt(checks[c].run.value('contact_onsets'))} onsets, "
                        f"{fmt(checks[c].run.value('loss_of_contact_s'))} s out of contact, "
                        + ("settles" if checks[c].run.has("settling_time_s") and not math.isnan(
                            checks[c].run.value("settling_time_s")) else "never settles")
                        for c in unstable)
        head = (f"**holds**: the {BASELINE} law's contact fails the stable-contact criterion "
                f"in {', '.join(unstable)} and passes it in the {j.reference} case ({how})")
    elif unstable:
        head = (f"**holds only in part**: the {BASELINE} law's contact fails in "
                f"{', '.join(unstable)}, but in the {j.reference} case too (not an effect of "
                "the uncertainty)")
    else:
        head = (f"**does not hold**: the {BASELINE} law's contact passes the stable-contact "
                "criterion in every Table 2 case")
    sw = j.sweep_checks(BASELINE, check_contact)
    return Claim(
        "Unstable contact of the impedance law under uncertainty",
        'Sec. 4 / Fig. 4: without sliding mode "there is an unstable contact in the dynamic '
        'model in the presence of parameter uncertainties"',
        head,
        [f"criterion (the stable-contact criterion of the previous claim, failed): "
         f"{j.criteria['contact']}"] + j.lines(checks.values())
        + ([f"delay sweep ({BASELINE}, {j.reference} case, no uncertainty): "
            + "; ".join(f"T1 = T2 = {ms(d)} ms → {MARK[c.passed]}" for d, c in sw.items())]
           if sw else [])
        + ["sweep: the uncertainty is swept only over Table 2's cases (default delay)"])


def claim_estimation(j: Judging) -> Claim:
    """5. Force-estimation accuracy (Fig. 6)."""
    prim = [check_estimation(r) for r in j.ok_runs([j.proposed.get(j.reference)])]
    sw = j.sweep_checks(PROPOSED, check_estimation)
    ph = j.phi_checks(check_estimation)
    ctx = [check_estimation(r) for r in j.ok_runs(j.baseline.values())] + \
        [check_estimation(r) for case, r in j.proposed.items()
         if case != j.reference and r and r.ok]
    return Claim(
        "Force-estimation accuracy",
        'Fig. 6: "force estimation strategy performance is proper and it could estimate '
        'external force reliably"',
        verdict(prim, sw, f"{j.reference} case, {PROPOSED}, {j.default_label}", ph,
                j.assumed, j.phi_scope),
        [f"criterion: {j.criteria['estimation']}"]
        + j.lines(prim + list(sw.values())) + j.phi_lines(ph)
        + ["context (other runs of Table 2): " + "; ".join(
            f"{c.run.name} {c.text}" for c in ctx)])


def duration_text(s: float) -> str:
    """A duration in its natural unit: '0.96 µs', '5.91 ms', '0.117 s'."""
    if s == 0.0:
        return "0 s"
    if s < 1e-3:
        return f"{s * 1e6:.3g} µs"
    return f"{s * 1e3:.3g} ms" if s < 1.0 else f"{s:.3g} s"


def finding_text(f: FormFinding) -> str:
    what = ("eq. (36) as printed" if f.form == "printed" else
            f"the loop as implemented ({f.controller})")
    at = ("absolutely stable" if f.absolutely_stable else
          "not absolutely stable: " + "; ".join(f.failing))
    most = (f"certifies T1 + T2 ≤ {duration_text(f.max_round_trip)}" if f.holds_without_delay
            else "certifies no delay at all (fails at T1 + T2 = 0)")
    return (f"{what}, band [{f.band[0]:g}, {f.band[1]:.5g}] rad/s: at T1 + T2 = "
            f"{duration_text(f.round_trip)} {at}; {most}")


def _run_state(r: RunOutcome | None) -> str:
    if r is None or not r.ok:
        return "no readable bag"
    if r.diverged:
        return f"{r.name}: diverged at {r.diverged_at:.2f} s"
    return (f"{r.name}: bounded (no divergence; peak penetration "
            f"{fmt(r.value('peak_penetration_rad'))} rad, peak |s_m|, |s_s| "
            f"{fmt(r.value('peak_s_m_radps'), 3)}, {fmt(r.value('peak_s_s_radps'), 3)} rad/s)")


def claim_stability(j: Judging) -> Claim:
    """6. Table 1 satisfies Llewellyn's absolute-stability criterion (Secs. 3.6, 4)."""
    main = [f for f in j.findings if f.band_name == "full" and f.controller in ("", PROPOSED)]
    if not main:
        head = "cannot be judged: no stability analysis"
    else:
        ok = {f.form: f.absolutely_stable for f in main}
        best = ", ".join(f"{duration_text(f.max_round_trip) if f.holds_without_delay else 'none'}"
                         f" ({f.form})" for f in main)
        rt = duration_text(main[0].round_trip)
        if all(ok.values()):
            head = f"**holds** in both forms at T1 + T2 = {rt}"
        elif any(ok.values()):
            head = (f"**holds only in the {', '.join(k for k, v in ok.items() if v)} form** "
                    f"at T1 + T2 = {rt}")
        else:
            head = (f"**does not hold**: neither eq. (36) as printed nor the loop as "
                    f"implemented ({PROPOSED}) is absolutely stable at T1 + T2 = {rt} over "
                    f"[{main[0].band[0]:g}, π/dt]; the largest certified round trip is {best}")
    shortest = min((d for c, d in j.runs.sweep if c == PROPOSED), default=None)
    lines = [finding_text(f) for f in j.findings]
    for f in j.findings:
        if f.controller not in ("", PROPOSED):
            continue
        if f.runnable_ms is not None:
            lines.append(f"time domain at the largest whole-sample delay it certifies "
                         f"({f.form}, {f.band_name} band), T1 = T2 = {ms(f.runnable_ms)} ms: "
                         + _run_state(j.runs.stability.get(f.runnable_ms)))
        else:
            lines.append(f"time domain ({f.form}, {f.band_name} band): the certified delay is "
                         "below one sample each way, which a sampled channel cannot run"
                         + ("" if shortest is None else
                            f"; the shortest runnable, T1 = T2 = {ms(shortest)} ms: "
                            + _run_state(j.runs.sweep.get((PROPOSED, shortest)))))
    others = [r for r in j.runs.order if r.ok and r.spec.excitation is None]
    lines.append(f"every run of this report: {sum(r.diverged for r in others)} of {len(others)} "
                 "diverged (absolute stability is sufficient, not necessary: the terminations "
                 "here are one operator model and one wall)")
    if j.flip is not None:
        f = j.flip
        what = (f"absolutely stable up to T1 + T2 = {duration_text(f.max_round_trip)}"
                if f.holds_without_delay else "still not absolutely stable at T1 + T2 = 0")
        lines.append(f"what would flip it (docs/stability.md, stability map): with "
                     f"{', '.join(FLIP_OVERRIDES)} the derived loop of the {BASELINE} law is "
                     f"{what} over the full band (computed in this run)")
    return Claim("Absolute stability of Table 1 (Llewellyn)",
                 'Secs. 3.6-3.9 and 4: "we must choose these parameters to satisfy absolute '
                 "stability conditions. Therefore, the impedance parameters and force "
                 'estimation gains are used as illustrated in Table 1"', head, lines)


def _transparency_line(key, cmp, measured) -> tuple[str, dict]:
    ctrl, cond = key
    good = cmp.good
    worst, w_at = cmp.worst()
    zt = measured.zt
    facts = {"worst": worst, "good": int(good.sum()), "lines": len(good),
             "disagree": cmp.disagreeing().tolist()}
    if not good.any():             # nothing periodic in P to read: no transfer function
        text = (f"{ctrl}, {cond.replace('_', ' ')}: no line with γ² ≥ {COHERENCE_MIN:g} "
                f"(max γ² {fmt(float(zt.coherence.max()), 3)} over {len(good)} lines, "
                f"{zt.segments} periods): the response is not periodic in the excitation's "
                "period, so no Z_t is stated")
        return text, facts
    low = int(good.argmax())                      # the lowest coherent line
    facts.update(omega=float(zt.omega[low]), zt=float(abs(zt.H[low])))
    text = (f"{ctrl}, {cond.replace('_', ' ')}: |Z_t| {fmt(float(abs(zt.H[good]).min()), 3)}-"
            f"{fmt(float(abs(zt.H[good]).max()), 3)} N·m·s/rad over the {facts['good']} of "
            f"{facts['lines']} lines with γ² ≥ {COHERENCE_MIN:g} ({zt.omega[0]:.3g}-"
            f"{zt.omega[-1]:.3g} rad/s, {zt.segments} periods); measured vs analytic there: "
            f"largest relative error {fmt(worst, 3)} (at {fmt(w_at, 3)} rad/s)")
    ze = measured.ze
    if ze is not None and ze.coherence[low] >= COHERENCE_MIN:
        facts["ze"] = float(abs(ze.H[low]))
        facts["ratio"] = facts["zt"] / facts["ze"]
        text += (f"; at {zt.omega[low]:.3g} rad/s ω|Z_t| = {zt.omega[low] * facts['zt']:.4g} "
                 f"N·m/rad against ω|Z_e| = {ze.omega[low] * facts['ze']:.4g} N·m/rad "
                 f"(|Z_t|/|Z_e| = {facts['ratio']:.3g}); contact "
                 f"{100 * measured.contact_fraction:.1f} % of the measured time")
    if ctrl == PROPOSED:          # the sliding term is linear only while |s| < φ
        s_m, s_s = measured.max_abs_s
        text += f"; max |s_m|, |s_s| {fmt(s_m, 3)}, {fmt(s_s, 3)} rad/s"
    return text, facts


def claim_transparency(j: Judging) -> Claim:
    """7. Transparency: what the operator feels, measured and analytic (no pass/fail claim),
    read only at the lines with γ² ≥ COHERENCE_MIN."""
    lines, facts = [], {}
    for key, r in sorted(j.runs.excitation.items()):
        if r.transparency is None or key not in j.comparisons:
            lines.append(f"{r.name}: no estimate ({r.status_text})")
            continue
        text, facts[key] = _transparency_line(key, j.comparisons[key], r.transparency)
        lines.append(text)
    if not facts:
        return Claim("Transparency", TRANSPARENCY_PAPER,
                     "cannot be judged: no excitation run produced an estimate", lines)
    wall = facts.get((PROPOSED, "wall"))
    if wall is None or "ratio" not in wall:
        wall = next((f for (c, k), f in sorted(facts.items()) if k == "wall" and "ratio" in f),
                    None)
    wall_ctrl = next((c for (c, k), f in facts.items() if f is wall), PROPOSED)
    free = facts.get((PROPOSED, "free_space"))
    parts = []
    if wall is not None:
        parts.append(f"against the wall the operator feels |Z_t| = {wall['ratio']:.3g} |Z_e| "
                     f"at {wall['omega']:.3g} rad/s ({wall_ctrl})")
    if free is not None and "zt" in free:
        parts.append(f"in free space |Z_t| ≥ {fmt(free['zt'], 3)} N·m·s/rad at "
                     f"{free['omega']:.3g} rad/s instead of 0")
    none = [f"{c} {k.replace('_', ' ')}" for (c, k), f in sorted(facts.items())
            if f["good"] == 0]
    if none:
        parts.append(f"no line with γ² ≥ {COHERENCE_MIN:g} (not periodic in the excitation's "
                     "period, no Z_t stated): " + ", ".join(none))
    bad = {k: f["disagree"] for k, f in facts.items() if f["disagree"]}
    worsts = [f["worst"] for f in facts.values() if math.isfinite(f["worst"])]
    agree = ("no line to compare" if not worsts else
             f"measured and analytic Z_t agree within {AGREEMENT:.0%} (worst "
             f"{fmt(max(worsts), 3)}) wherever γ² ≥ {COHERENCE_MIN:g}" if not bad else
             "measured and analytic Z_t differ by more than "
             f"{AGREEMENT:.0%} at " + "; ".join(
                 f"{c} {k.replace('_', ' ')}: " + ", ".join(f"{w:.3g}" for w in ws) + " rad/s"
                 for (c, k), ws in bad.items()))
    head = "**measured** (the paper states no figure): " + "; ".join(parts + [agree])
    return Claim("Transparency", TRANSPARENCY_PAPER, head,
                 [f"criterion: none in the paper; agreement with the derived loop stated "
                  f"within {AGREEMENT:.0%} where γ² ≥ {COHERENCE_MIN:g}"] + lines)


def claim_fig4(j: Judging) -> Claim:
    """8. Fig. 4: the impedance law's tracking degrades "to a great extent" under Table 2."""
    nominal = j.baseline.get(j.reference)
    off = [r for c in j.off_nominal() if (r := j.baseline.get(c)) is not None and r.ok]
    if nominal is None or not nominal.ok or not off:
        head, checks = "cannot be judged: the runs it needs produced no readable bag", []
    else:
        checks = [check_degraded(r, nominal, j.track_lim) for r in off]
        key = "tracking_rms_free_motion_rad"
        marks = [c.passed for c in checks]
        if None in marks:
            head = "cannot be judged: a run has no free-motion tracking value"
        elif all(marks):
            head = (f"**holds**: in every off-nominal case the {BASELINE} law's free-motion "
                    "tracking fails the tracking criterion and is "
                    + ", ".join(f"{fmt(c.run.value(key) / nominal.value(key), 3)}×"
                                f" ({c.run.spec.case})" for c in checks)
                    + " the nominal run's")
        else:
            head = ("**does not hold**: " + ", ".join(c.run.spec.case for c in checks
                                                      if not c.passed)
                    + f" stays within the criterion or below {THRESHOLDS['degradation']:g}× "
                    "the nominal run's tracking")
    return Claim(
        "Fig. 4: the impedance law's tracking under uncertainty",
        'Sec. 4 / Fig. 4: "tracking performance is not achieved properly in free motion when '
        'there are uncertainties ... the tracking error between other cases and nominal slave '
        'trajectory is grown to a great extent"',
        head, [f"criterion: {j.criteria['degradation']} (tracking criterion: "
               f"{j.criteria['tracking']})"] + j.lines(checks))


RESIDUAL_WINDOWS = ("free_motion", "held_contact")


def claim_sliding_impedance(j: Judging) -> Claim:
    """9. The sliding surface makes the slave show its desired impedance (eqs. 24-28)."""
    rows, marks = [], []
    for case in j.cases:
        p, b = j.proposed.get(case), j.baseline.get(case)
        if not (p and p.ok and b and b.ok):
            continue
        parts = []
        for w in RESIDUAL_WINDOWS:
            key = f"impedance_residual_slave_rms_{w}_Nm"
            rp, rb = p.value(key), b.value(key)
            ok = None if math.isnan(rp) or math.isnan(rb) else rp <= rb
            marks.append(ok)
            parts.append(f"{WINDOW_TITLES[w]} {fmt(rp)} N·m ({PROPOSED}) vs {fmt(rb)} N·m "
                         f"({BASELINE}) → {MARK[ok]}")
        rows.append(f"{case}: " + "; ".join(parts))
    judged = [m for m in marks if m is not None]
    if not judged:
        head = "cannot be judged: the runs it needs produced no readable bag"
    elif all(judged):
        head = (f"**holds**: the {PROPOSED} run's slave target residual is at most the "
                f"{BASELINE} law's in every Table 2 case, in free motion and in held contact")
    else:
        worse = sum(not m for m in judged)
        head = (f"**does not hold**: the {PROPOSED} run's slave target residual is larger "
                f"than the {BASELINE} law's in {worse} of {len(judged)} case-windows (the "
                "residual is computed with the true f_e from the recorded signals; the "
                "lines below give both laws' values)")
    return Claim(
        "The desired impedance from the sliding surface",
        'Sec. 3.4-3.5: "the desired impedance control is the same as the sliding surface ... '
        'the slave robot demonstrates the desired behavior" (eqs. 24-28)',
        head, [f"criterion: {j.criteria['sliding_impedance']}"] + rows)


def claim_gain_conditions(j: Judging) -> Claim:
    """10. The switching gains meet the conditions (30) and (33) on the measured α(t)."""
    rows, marks = [], []
    for case in j.cases:
        r = j.proposed.get(case)
        if not (r and r.ok) or r.diverged:
            continue
        parts = []
        for side, key in (("master", "peak_alpha_m_Nm"), ("slave", "peak_alpha_s_Nm")):
            k_g = float(r.scenario.values[side]["sliding"]["k_g"])
            a = r.value(key)
            ok = None if math.isnan(a) else a < k_g
            marks.append(ok)
            parts.append(f"{side}: max |α| {fmt(a, 3)} N·m against K_g = {k_g:g} N·m "
                         f"→ {MARK[ok]}")
        rows.append(f"{r.name}: " + "; ".join(parts))
    judged = [m for m in marks if m is not None]
    if not judged:
        head = "cannot be judged: no sliding-mode run with recorded sliding variables"
    elif all(judged):
        peaks = [r.value(k) for c in j.cases if (r := j.proposed.get(c)) and r.ok
                 for k in ("peak_alpha_m_Nm", "peak_alpha_s_Nm")]
        head = (f"**holds**: on both sides of every Table 2 run of {PROPOSED}, max |α(t)| "
                f"after the reaching time stays below K_g (largest {fmt(max(peaks), 3)} N·m)")
    else:
        head = (f"**does not hold**: max |α(t)| reaches K_g in {sum(not m for m in judged)} "
                f"of {len(judged)} side-runs")
    return Claim(
        "The switching gains' conditions (30) and (33)",
        'Sec. 3.5: "K_gm ≥ m_m(μ_m + |α_m(t)|)" (30) and "K_gs ≥ m_s(μ_s + |α_s(t)|)" (33), '
        "with α the lumped uncertainty of the sliding dynamics (28)-(29), (31)-(32)",
        head, [f"criterion: {j.criteria['gain_conditions']} (the printed m(μ + |α|) mixes "
               "units; with α a torque the sliding condition s ṡ ≤ −μ|s| needs K_g ≥ m μ + "
               "|α|)"] + rows)


TRANSPARENCY_PAPER = ('Abstract: "the absolute stability criterion is used to investigate the '
                      "stability of the closed-loop teleoperation system along with "
                      'transparency" (perfect transparency: Z_t = Z_e, Lawrence 1993)')


def judge(runs: ReportRuns, x_w: float, default_label: str,
          findings: list[FormFinding] | None = None,
          comparisons: dict | None = None, flip: FormFinding | None = None) -> list[Claim]:
    """The verdict on each claim, in the order REPORT.md numbers them."""
    j = Judging(runs, x_w, default_label, list(findings or []), dict(comparisons or {}), flip)
    return [claim_tracking(j), claim_robustness(j), claim_contact(j),
            claim_baseline_contact(j), claim_estimation(j), claim_stability(j),
            claim_transparency(j), claim_fig4(j), claim_sliding_impedance(j),
            claim_gain_conditions(j)]
