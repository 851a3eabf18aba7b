"""COMPARISON.md: assembled from a finished :class:`Study` (every number measured)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from teleop_control import registry

from . import document as doc
from .figures import rt_label
from teleop_runs.criteria import CRITERIA, describe

from ..h1 import COHERENCE_MIN, SETTLE_S
from . import bode, tuned
from .measures import PASSIVE_TOL
from .maxdelay import HARSH
from .runs import IMPAIRED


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
    figures: dict = field(default_factory=dict)    # name -> relative path
    timings: dict = field(default_factory=dict)    # phase -> wall s
    warnings: list = field(default_factory=list)
    gains: dict = field(default_factory=dict)      # controller -> tuned.Tuned
    tuned: dict = field(default_factory=dict)      # (controller, rt ms) -> RunResult, tuned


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
    lines = [f"| controller | tracking RMS at {rt:g} ms (mrad) | hold force (N·m) | "
             "static: f_h / f_e held | static: RMS f_h − f_e^T (N·m) | dynamic: "
             "\\|Z_t/Z_e\\| (Bode, coherent tones) | held std/mean | penetration (mrad) | "
             "drift (mrad) | min E (J) | delay-matrix runs passed | survives up to (round "
             f"trip) | theory | jitter + loss at {st.impaired_rt:g} ms |",
             "|---|" * 1 + "---|" * 13]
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
        lines.append(f"| {c} | " + " | ".join(cells) + f" | {passed}/{len(st.delays)} | "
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


def _method(st: Study) -> list[str]:
    sc = st.base
    p = sc.path
    h0, h1 = p.t_rise + p.rise_time, p.t_fall
    n_runs = len(st.sweep) + len(st.cases) + len(st.impaired)
    t = st.timings
    r_imp = next(iter(st.impaired.values()), None)
    imp = (r_imp.scenario if r_imp is not None else sc).values["channel"]["impairments"]
    jit = imp["jitter_steps"] * sc.dt * 1e3
    half = st.impaired_rt / 2
    return [
        "## How it was run",
        "",
        f"- **Runs.** {n_runs} lock-step launches of the distributed system "
        f"(`teleop_bringup.launch.cli.Launcher`: master, slave, channel and recorder processes, "
        f"one MCAP bag each, bit-exact against `teleop-sim`); every metric below is computed "
        f"from the recorded bag's telemetry. The scenario is `config/paper.yaml` as it is "
        f"({sc.duration:g} s: rest until {p.t_rise:g} s, rise to {p.level:g} rad, the wall "
        f"at {sc.wall.x_w:g} rad, hold {h0:g}–{h1:g} s, fall until "
        f"{p.t_fall + p.fall_time:g} s), one design per controller at every delay (no "
        f"re-tuning to the delay).",
        f"- **Delays.** Round trips T1 + T2 ∈ {{{', '.join(f'{d:g}' for d in st.delays)}}} ms "
        f'with T1 = T2. A sampled channel delays at least one sample, so **"0" is one '
        f"sample each way** (T1 = T2 = dt = {sc.dt * 1e3:g} ms, a {2 * sc.dt * 1e3:g} ms "
        f"round trip). Table 2's other cases ({', '.join(st.other_cases)}) run at "
        f"{st.case_rt:g} ms for every controller (the {st.reference} case is the delay "
        f"matrix's run); wave, tdpa and pd use no "
        f"model of the slave, so for them the case changes only the unused observer.",
        ("- **Impaired channel.** not run (`--no-impaired`)." if not st.impaired else
        f"- **Impaired channel.** {st.impaired_rt:g} ms round trip with "
        + ", ".join(f"`{i}`" for i in IMPAIRED)
        + f" (seed {imp['seed']}, each direction its own streams): each sample is "
        f"0–{jit:g} ms late, in order, so the delay varies between {half:g} and "
        f"{half + jit:g} ms per direction, and {imp['loss']['p']:.0%} of the samples are "
        f"lost (the receiver holds the newest sample it has)."),
        f"- **Max delay.** Bisection of the round trip (T1 = T2, whole samples) between one "
        f"sample each way and 2 s on the full {sc.duration:g} s scenario, with the reference "
        f"simulator `teleop_runs.sim.run_reference` instead of launches: it is the same "
        f"code and bit-exact against the lock-step system (test_inprocess, test_baselines), "
        f"and about 40× faster than a launch. A run **fails** on divergence (non-finite, "
        f"|state| > 1e3, or |x| > {CRITERIA.x_bound:g} rad) or when, in the held-contact "
        f"window (Definitions), the contact is not sustained (f_e > 0 less than "
        f'{CRITERIA.contact_kept:.0%} of the time; "no contact" if never) or oscillates '
        f"(std f_e > {CRITERIA.oscillation_cv:.0%} of its mean). Resolution 10 ms or 2 %. "
        f"The bisection "
        f"assumes the passing delays form one interval; the last column of the max-delay "
        f'table checks that against the delay matrix. "Bounded" repeats it with divergence '
        f"as the only failure.",
        "- **Energy.** E(t) = −Σ (τ_m Δx_m + τ_s Δx_s): the energy absorbed by everything "
        "between the two robots' actuators (both controllers and the channel), exact for "
        "the held torques. A passive teleoperator keeps E ≥ 0 (zero initial storage); "
        f"min E < −{PASSIVE_TOL:g} J is a deficit (energy generated). Beside it, each "
        "passive scheme's own accounting: the wave channel's stored wave energy (waves in − "
        "waves out) and the lower of TDPA's two passivity observers.",
        _bode_method(st),
        f"- **Wall time** on the shared 2-core machine: launches {t.get('runs', 0):.0f} s, "
        f"bisection {t.get('bisect', 0):.0f} s, stiff-hand grid {t.get('harsh', 0):.0f} s, Bode {t.get('bode', 0):.0f} s, "
        f"Llewellyn {t.get('theory', 0):.0f} s, total {sum(t.values()):.0f} s.",
        "",
    ]


def _bode_method(st: Study) -> str:
    """How the Bode was measured, its numbers from compare/bode.py and teleop_analysis.h1."""
    hz = ", ".join(f"{k / bode.PERIOD:g}" for k in bode.HARMONICS)
    measured = {k: r.measures for k, r in st.sweep.items() if r.measures is not None}
    settle = [m.settling_time for m in measured.values() if math.isfinite(m.settling_time)]
    never = [f"{c} at {rt_label(d).split(' (')[0]} ms" for (c, d), m in measured.items()
             if not math.isfinite(m.settling_time) and math.isfinite(m.onset_time)]
    check = ("" if not settle else
             f" {SETTLE_S:g} s is {'longer' if max(settle) < SETTLE_S else 'NOT longer'} "
             f"than every contact settling time of the delay matrix (at most "
             f"{max(settle):.3g} s" + (f"; never settled: {', '.join(never)}" if never else "")
             + "); γ² checks what is left.")
    fits = ", ".join(f"{b.controller} at {doc.ms(b.round_trip)}: from {b.t_fit:g} s"
                     for b in st.bodes[:1])
    return ("- **Transparency Bode.** `compare/bode.py`, with the H1 estimator of "
            "`teleop_analysis/h1.py` (the report's): the paper scenario runs to the hold "
            "(its end moved out so that the hold lasts the experiment); from "
            f"{bode.ONSET:g} s into it a periodic multisine force of period "
            f"{bode.PERIOD:g} s ({len(bode.HARMONICS)} tones at {hz} Hz, "
            f"{bode.AMPLITUDE:g} N·m each, Schroeder phases, faded in over half a period) "
            "is added to the hand. Z_t = F_h/V_m is the H1 estimate over "
            f"{bode.PERIODS} one-period rectangular segments (u = v_m, y = f_h), with "
            "coherence γ² = |Σ conj(U) Y|² / (Σ|U|² Σ|Y|²) per tone; the periods that start "
            f"within the round trip plus {SETTLE_S:g} s of the excitation's start are "
            f"discarded ({fits}).{check} A tone is read only where γ² ≥ "
            f"{COHERENCE_MIN:g}: below it the response is not periodic with the excitation "
            "(noise-free here, so a transient, a self-sustained oscillation or switching not "
            "locked to it); a static nonlinearity keeps γ² = 1 and gives a describing-"
            "function-like value. Against the wall's Z_e = b_w + k_w/(jω) (same stations, "
            "channel and inbox as the reference simulator, constant delays).")


def _definitions() -> list[str]:
    return [
        "## Definitions",
        "",
        describe(),
        "",
        "- *tracking RMS*: x_s(t) − kp x_m(t − T1) over the free-motion window, "
        "`teleop_runs.metrics.one_dof`;",
        "- *onsets*: contact onsets before the path withdraws (the first touch and impact "
        "bounces); "
        "*settling*: from the first onset until the force settled (— if it never does);",
        "- *hold force*: f_e over the held-contact window, mean ± std; *held std/mean*: "
        "their ratio;",
        "- *RMS f_h − f_e^T*: what the operator's hand feels against the true environment "
        "force delivered through T2, kf f_e(t − T2), in the held-contact window (force "
        "static force match); *f_h / f_e*: the ratio of their means (static force match: "
        "a held force, not transparency); *RMS displayed − f_e^T*: the "
        "same for the force the master's controller displays (kf f̂_e^T for impedance and "
        "smc, F_m of the wave transform, TDPA's F_md, the pd coupling spring);",
        "- *dynamic transparency*: Z_t/Z_e of the Bode (F_h/V_m over the wall's "
        f"b_w + k_w/(jω)) at the tones with γ² ≥ {COHERENCE_MIN:g} only; 0 dB, 0° is "
        "transparent;",
        "- *hold offset*: mean x_m − x_s/kp in the hold (the compliance the operator feels); "
        "*drift*: the same at rest after the fall;",
        "- *target residual*: RMS of the paper's targets with the true forces, master "
        "m̄ẍ + c̄ẋ + k̄x − (f_h − kf f_e^T), slave m̄x̃'' + c̄x̃' + k̄x̃ + f_e (only impedance "
        "and smc have a target);",
        "- *verdict*: the max-delay failure criterion applied to the run.",
        "",
    ]


def write_markdown(path: Path, st: Study) -> None:
    ctl = st.controllers
    L = ["# Comparison with the delay-robust schemes: wave variables, TDPA, PD with damping "
         "injection", "",
         "Generated by `teleop-compare` (`make compare`); do not edit by hand. Command: "
         f"`{st.command}`. The derivations of the three baselines are in "
         "[docs/derivation.md](../derivation.md) §10-12, the paper's laws in §1-6.", "",
         "## Summary", "", _summary_table(st), "",
         f'(first columns: the {st.reference} case at a {st.case_rt:g} ms round trip; "theory": '
         "what the analysis certifies, see the max-delay table.)", "",
         "In plain words (each sentence computed from the tables below):", ""]
    energy_rows = [((c, d), r) for (c, d), r in st.sweep.items()]
    L += doc.summary_lines(st.sweep, ctl, st.delays, st.maxd, st.impaired, energy_rows,
                           st.harsh, st.base.duration, st.theory, st.impaired_rt, st.bodes)
    L += [""] + tuned.section(st.gains, st.tuned, st.sweep, ctl, st.delays)
    L += ["## Controllers", "", "| controller | what | parameters (config/paper.yaml) |",
          "|---|---|---|"]
    for c in ctl:
        L.append(f"| {c} | {registry.get(c).summary} | {_params(st.base, c)} |")
    L += [""] + _method(st)
    if st.warnings:
        L += ["Load-time warnings (pd's damping condition, `pd.damping_check: warn`):", ""]
        L += [f"- {w}" for w in st.warnings] + [""]
    L += [f"## Delay matrix ({st.reference} case)", ""]
    rows = [(f"{c} @ {rt_label(d)}", st.sweep.get((c, d))) for c in ctl for d in st.delays]
    L += [doc.metrics_table(rows), ""]
    if "metrics" in st.figures:
        L += [f"![metrics against the round trip]({st.figures['metrics']})", ""]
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
    L += _definitions()
    L += ["Files: `comparison/runs.csv` (every run, every metric), `comparison/max_delay.csv` "
          "(every bisection point), `comparison/bode.csv`.", ""]
    path.write_text("\n".join(L))
