"""COMPARISON.md: assembled from a finished :class:`Study` (every number measured).

Each scheme is judged on its fairly tuned gains where it has some (the summary, the plain
words and every section); the textbook defaults' delay matrix is kept for reference
(:func:`teleop_analysis.compare.tuned.section` sets the two side by side).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from teleop_control import registry

from . import document as doc
from .figures import rt_label

from ..h1 import COHERENCE_MIN
from . import tuned
from .maxdelay import HARSH
from .method import definitions, method_lines


@dataclass
class Study:
    command: str
    controllers: list[str]
    delays: list[float]                  # round trips, ms (0: one sample each way)
    case_rt: float                       # ms: the round trip of the Table 2 runs
    impaired_rt: float
    base: object                         # the reference case's scenario (parameters, paths)
    reference: str                       # the file's exact-model case (teleop_analysis.cases)
    other_cases: tuple                   # the file's other Table 2 cases, in file order
    sweep: dict = field(default_factory=dict)      # (controller, rt ms) -> RunResult
    cases: dict = field(default_factory=dict)      # (controller, case) -> RunResult
    impaired: dict = field(default_factory=dict)   # controller -> RunResult
    maxd: dict = field(default_factory=dict)
    theory: dict = field(default_factory=dict)
    harsh: dict = field(default_factory=dict)      # controller -> {round trip s: failure}
    bodes: list = field(default_factory=list)
    bode_delays: list = field(default_factory=list)   # ms, as asked
    figures: dict = field(default_factory=dict)    # name -> relative path
    timings: dict = field(default_factory=dict)    # phase -> wall s
    warnings: list = field(default_factory=list)
    gains: dict = field(default_factory=dict)      # controller -> tuned.Tuned (evaluated)
    defaults: dict = field(default_factory=dict)   # (controller, rt ms) -> RunResult with
    #                                                the textbook gains of a tuned scheme
    launched_all: bool = False           # every run launched through the nodes
    load: float = 0.0                    # 1-minute load average at the start
    cores: int = 1
    where: str = ""                      # what computed the engine's points
    engine: Any = None                   # compute.Computed
    spot: dict = field(default_factory=dict)       # seed, asked, runs (names)

    def gains_of(self, c: str) -> str:
        return "tuned" if c in self.gains else "defaults"

    def gains_label(self) -> str:
        """A title's note on the gains (", tuned gains"; "" if none is tuned)."""
        tuned_ = [c for c in self.controllers if c in self.gains]
        if not tuned_:
            return ""
        return (", tuned gains" if len(tuned_) == len(self.controllers)
                else f", tuned gains of {', '.join(tuned_)}")

    def gains_words(self) -> str:
        tuned_ = [c for c in self.controllers if c in self.gains]
        rest = [c for c in self.controllers if c not in self.gains]
        if not tuned_:
            return "every scheme with the file's textbook gains (no tuned gains given)"
        return ("each scheme with its fairly tuned gains (" + ", ".join(tuned_)
                + "; see *Tuned gains*)"
                + (f"; {', '.join(rest)} with the file's gains (not tuned)" if rest else "")
                + "; the textbook defaults' delay matrix is kept for reference (*Delay "
                "matrix with the textbook defaults*)")

    def textbook(self) -> dict:
        """(controller, rt ms) -> the run with the file's gains, every scheme."""
        return {**{k: r for k, r in self.sweep.items() if k[0] not in self.gains},
                **self.defaults}


def _params(sc, c: str) -> str:
    v = sc.values
    if c in ("impedance", "smc"):
        s = (f"master m̄, c̄, k̄ = {v['master']['impedance']['m_bar']:g}, "
             f"{v['master']['impedance']['c_bar']:g}, {v['master']['impedance']['k_bar']:g}; "
             f"slave {v['slave']['impedance']['m_bar']:g}, {v['slave']['impedance']['c_bar']:g},"
             f" {v['slave']['impedance']['k_bar']:g}; L = {v['master']['observer']['gain']:g}")
        if c == "smc":
            s += (f"; K_g = {v['master']['sliding']['k_g']:g}, "
                  f"φ = {v['master']['sliding']['phi']:g} (both sides)")
        return s
    sec = v.get(c)
    return ", ".join(f"{k} = {val}" for k, val in sec.items()) if isinstance(sec, dict) else ""


def _evaluated(st: Study, c: str) -> str:
    if c not in st.gains:
        return "these (not tuned)"
    return "tuned: " + ", ".join(f"`{i}`" for i in st.gains[c].items)


def _sweep_consistency(st: Study) -> dict[str, str]:
    """Does the bisection's answer agree with the delay matrix's verdicts?"""
    out = {}
    for c, m in st.maxd.items():
        bad = []
        for d in st.delays:
            r = st.sweep.get((c, d))
            if r is None or r.measures is None:
                continue
            rt = r.round_trip
            predicted_ok = m.ok_rt is not None and (m.fail_rt is None or rt <= m.ok_rt)
            if m.fail_rt is not None and m.ok_rt is not None and m.ok_rt < rt < m.fail_rt:
                continue                      # inside the bracket: either is consistent
            if predicted_ok != (not r.measures.failure):
                bad.append(rt_label(d).split(" (")[0])
        out[c] = "yes" if not bad else f"no: {', '.join(bad)} ms"
    return out


def _bode_at(st: Study, c: str, rt_ms: float):
    """The Bode of controller c at the round trip rt_ms (ms; 0: one sample each way), else
    its first one, else None."""
    rt = max(rt_ms, 2 * st.base.dt * 1e3)
    mine = [b for b in st.bodes if b.controller == c]
    return next((b for b in mine if abs(b.round_trip * 1e3 - rt) < 1e-6),
                mine[0] if mine else None)


def _summary_table(st: Study) -> str:
    rt = st.case_rt
    lines = [f"| controller | gains | tracking RMS at {rt:g} ms (mrad) | hold force (N·m) | "
             "static: f_h / f_e held | static: RMS f_h − f_e^T (N·m) | dynamic: "
             "\\|Z_t/Z_e\\| (Bode, coherent tones) | held std/mean | penetration (mrad) | "
             "drift (mrad) | min E (J) | delay-matrix runs passed | survives up to (round "
             f"trip) | theory | jitter + loss at {st.impaired_rt:g} ms |",
             "|---|" * 1 + "---|" * 14]
    for c in st.controllers:
        r = st.sweep.get((c, rt))
        m = r.measures if r is not None else None
        passed = sum(1 for d in st.delays if doc._ok(st.sweep.get((c, d))))
        md, th = st.maxd.get(c), st.theory.get(c)
        surv = ("—" if md is None else "fails at one sample" if md.ok_rt is None
                else f"≥ {doc.ms(md.ok_rt)}" if md.fail_rt is None else doc.ms(md.ok_rt))
        imp = st.impaired.get(c)
        b = _bode_at(st, c, rt)
        dyn = "not run" if b is None else f"at {doc.ms(b.round_trip)}: {doc.dynamic_text(b)}"
        cells = ([doc.fmt(m.tracking_rms * 1e3), f"{doc.fmt(m.hold_force_mean)}",
                  doc.fmt(m.force_ratio), doc.fmt(m.force_error_rms), dyn,
                  doc.fmt(m.held_force_cv, 2),
                  doc.fmt(m.peak_penetration * 1e3), doc.fmt(m.drift * 1e3),
                  doc.fmt(m.energy_min)] if m is not None else ["—"] * 3 + [dyn] + ["—"] * 5)
        lines.append(f"| {c} | {st.gains_of(c)} | " + " | ".join(cells)
                     + f" | {passed}/{len(st.delays)} | "
                     f"{surv} | {doc.ms(th.bound_rt) if th else '—'} | "
                     f"{doc._verdict(imp) if imp is not None else 'not run'} |")
    return "\n".join(lines)


def _harsh_table(st: Study) -> str:
    rts = list(next(iter(st.harsh.values())).keys())
    lines = ["| controller | " + " | ".join(f"{rt * 1e3:g} ms" if rt > 0 else
                                             "0 ms (1 sample)" for rt in rts) + " |",
             "|---|" + "---|" * len(rts)]
    for c, v in st.harsh.items():
        lines.append(f"| {c} | " + " | ".join(v[rt] or "ok" for rt in rts) + " |")
    return "\n".join(lines)


def _head_lines(st: Study) -> list[str]:
    """The title, the summary and its plain words, the tuning, the controllers and how
    the runs were made."""
    ctl = st.controllers
    L = ["# Comparison with the delay-robust schemes: wave variables, TDPA, PD with damping "
         "injection", "",
         "Generated by `teleop-compare` (`make compare`); do not edit by hand. Command: "
         f"`{st.command}`. The derivations of the three baselines are in "
         "[docs/derivation.md](../derivation.md) §10-12, the paper's laws in §1-6.", "",
         f"Evaluated: {st.gains_words()}.", "",
         "## Summary", "", _summary_table(st), "",
         f'(first columns: the {st.reference} case at a {st.case_rt:g} ms round trip; "gains": '
         'the gains every column of the row was measured with; "theory": what the analysis '
         "certifies at those gains, see the max-delay table.)", "",
         "In plain words (each sentence computed from the tables below, on the gains of the "
         "summary):", ""]
    energy_rows = [((c, d), r) for (c, d), r in st.sweep.items()]
    L += doc.summary_lines(st.sweep, ctl, st.delays, st.maxd, st.impaired, energy_rows,
                           st.harsh, st.base.duration, st.theory, st.impaired_rt, st.bodes)
    L += [""] + tuned.section(st.gains, st.sweep, st.textbook(), ctl, st.delays)
    L += ["## Controllers", "", "| controller | what | parameters (config/paper.yaml) | "
          "evaluated with |", "|---|---|---|---|"]
    for c in ctl:
        L.append(f"| {c} | {registry.get(c).summary} | {_params(st.base, c)} | "
                 f"{_evaluated(st, c)} |")
    L += [""] + method_lines(st)
    if st.warnings:
        L += ["Load-time warnings (pd's damping condition, `pd.damping_check: warn`):", ""]
        L += [f"- {w}" for w in st.warnings] + [""]
    return L


def _run_lines(st: Study) -> list[str]:
    """The runs' tables: the delay matrix (and the defaults'), Table 2's cases, jitter and
    loss, the energy balance."""
    ctl = st.controllers
    L: list[str] = []
    L += [f"## Delay matrix ({st.reference} case{st.gains_label()})", ""]
    rows = [(f"{c} @ {rt_label(d)}", st.sweep.get((c, d))) for c in ctl for d in st.delays]
    L += [doc.metrics_table(rows), ""]
    if "metrics" in st.figures:
        L += [f"![metrics against the round trip]({st.figures['metrics']})", ""]
    if st.defaults:
        tuned_ = [c for c in ctl if c in st.gains]
        L += ["## Delay matrix with the textbook defaults (reference)", "",
              f"The same runs with the file's gains, for the schemes evaluated above with "
              f"tuned ones ({', '.join(tuned_)}).", ""]
        rows = [(f"{c} @ {rt_label(d)}, defaults", st.defaults.get((c, d))) for c in tuned_
                for d in st.delays]
        L += [doc.metrics_table(rows), ""]
    if st.cases:
        L += [f"## Table 2's cases at {st.case_rt:g} ms", ""]
        rows = []
        for c in ctl:
            rows.append((f"{c}, {st.reference}", st.sweep.get((c, st.case_rt))))
            rows += [(f"{c}, {case}", r) for (cc, case), r in st.cases.items() if cc == c]
        L += [doc.metrics_table(rows), ""]
    if st.impaired:
        L += [f"## Jitter and loss at {st.impaired_rt:g} ms (time-varying delay)", ""]
        rows = []
        for c in ctl:
            rows.append((f"{c}, constant delay", st.sweep.get((c, st.impaired_rt))))
            rows.append((f"{c}, jitter + loss", st.impaired.get(c)))
        L += [doc.metrics_table(rows), ""]
    L += ["## Energy balance", "",
          "Per run: the network energy E (see *How it was run*).", ""]
    rows = [(f"{c} @ {rt_label(d)}", st.sweep.get((c, d))) for c in ctl for d in st.delays]
    rows += [(f"{c}, jitter + loss @ {st.impaired_rt:g} ms", r) for c, r in st.impaired.items()]
    L += [doc.energy_table(rows), ""]
    if "energy" in st.figures:
        L += [f"![network energy]({st.figures['energy']})", ""]
    return L


def _analysis_lines(st: Study) -> list[str]:
    """The bisection, the stiff-hand grid, the Bode and the overlays."""
    ctl = st.controllers
    L: list[str] = []
    if st.maxd:
        L += ["## Largest round-trip delay survived", "",
              doc.maxdelay_table(ctl, st.maxd, st.theory, _sweep_consistency(st)), ""]
    if st.harsh:
        L += ["## A stiff hand and a stiff wall (time domain)", "",
              "The same criterion on the reference simulator with the harsher passive "
              "terminations of docs/stability.md's time-domain cross-check: "
              + ", ".join(f"`{h}`" for h in HARSH) + " (a ten times stiffer, ten times "
              "less damped hand; a ten times stiffer wall without damping). Each cell is "
              f"one {st.base.duration:g} s run; no bisection, since the passing delays need not form one "
              "interval here.", "", _harsh_table(st), ""]
    if st.bodes:
        L += ["## Transparency Bode (measured Z_t / Z_e, in contact)", "",
              f"Each cell: 20 log |Z_t/Z_e|, its phase and γ²; a tone with γ² < "
              f"{COHERENCE_MIN:g} is in parentheses and not read. The last column is the "
              "dynamic transparency; the static force match is f_h / f_e in the tables "
              "above.", "", doc.bode_table(st.bodes), ""]
        if "bode" in st.figures:
            L += [f"![transparency Bode]({st.figures['bode']})", ""]
    L += ["## Overlays, one per delay", ""]
    for d in st.delays:
        key = f"overlay_{d:g}"
        if key in st.figures:
            L += [f"### {rt_label(d)}", "", f"![overlay at {rt_label(d)}]({st.figures[key]})",
                  ""]
    if "overlay_impaired" in st.figures:
        L += [f"### {st.impaired_rt:g} ms with jitter and loss", "",
              f"![overlay, impaired]({st.figures['overlay_impaired']})", ""]
    return L


def write_markdown(path: Path, st: Study) -> None:
    L = _head_lines(st) + _run_lines(st) + _analysis_lines(st)
    L += definitions()
    L += ["Files: `comparison/runs.csv` (every run, every metric), `comparison/max_delay.csv` "
          "(every bisection point), `comparison/bode.csv`.", ""]
    path.write_text("\n".join(L))
