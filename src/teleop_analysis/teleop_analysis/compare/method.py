"""COMPARISON.md's "How it was run" and "Definitions": the method, its parameters and its
wall time, each read from the code and the finished :class:`~.markdown.Study`."""
from __future__ import annotations

import math

from teleop_runs.criteria import CRITERIA, describe

from ..h1 import COHERENCE_MIN, SETTLE_S
from . import bode
from . import document as doc
from .figures import rt_label
from .measures import PASSIVE_TOL
from .runs import IMPAIRED

KINDS = (("run", "runs"), ("bisection", "bisections"), ("harsh", "stiff-hand grid"),
         ("bode", "Bodes"))


def _runs_line(st, n_runs: int) -> str:
    if st.launched_all:
        return (f"- **Runs.** {n_runs} lock-step launches of the distributed system "
                "(`teleop_bringup.launch.cli.Launcher`: master, slave, channel and recorder "
                "processes, one MCAP bag each, bit-exact against `teleop-sim`), one after "
                "the other (`--launch-all`); every metric below is computed from the "
                "recorded bag's telemetry.")
    e = st.engine
    return (f"- **Runs.** {n_runs} runs on the reference simulator "
            "`teleop_runs.sim.run_reference` (the stations' and the channel's own code in one "
            "process, bit-exact against the lock-step launch of the distributed system: "
            "test_bit_identity, and the spot check below), each a point of the study engine "
            "(`teleop_analysis.study`; `teleop_analysis.compare.points`) beside the "
            f"analyses' points, {st.where}; a point is cached under its resolved scenario "
            "and the code version, so a rerun computes only what changed (this one: "
            f"{e.computed} of {e.computed + e.cached} points computed, {e.cached} from the "
            "cache). Every metric below is computed from the run's trajectory table, as from "
            "a launch's bag; `--launch-all` launches every run through the nodes instead, "
            "with the same numbers (test_compare).")


def _spot_line(st) -> str:
    if st.launched_all:
        return ""
    s = st.spot
    if not s or not s.get("runs"):
        return ("- **Spot check.** none (`--spot-check 0`): no run was launched through "
                "the nodes.")
    return (f"- **Spot check.** {len(s['runs'])} of the runs drawn at random (seed "
            f"{s['seed']}, `--spot-check {s['asked']} --seed {s['seed']}`) among those that "
            "did not diverge, launched again through the nodes (`teleop-launch --mode "
            "lockstep --config FILE --set ...` with the run's items): "
            + ", ".join(f"`{n}`" for n in s["runs"]) + ". Each bag's trajectory has the "
            "reference run's digest (XXH3-128 of every field of both sides) and gives the same "
            "measures to the last bit; a difference would have failed the command (exit 1, "
            "nothing written).")


def _wall_line(st) -> str:
    t = st.timings
    parts = []
    if st.launched_all:
        parts.append(f"the launches {t.get('launches', 0):.0f} s")
    e = st.engine
    if e is not None:
        cpu = ", ".join(f"{word} {e.cpu_s[k]:.0f} s" for k, word in KINDS if k in e.cpu_s)
        parts.append(f"the engine {t.get('engine', 0):.0f} s ({e.computed} points computed, "
                     f"{e.cached} from the cache; CPU of the points when computed: {cpu})")
    if "spot check" in t:
        parts.append(f"the spot check's launches {t['spot check']:.0f} s, one after the "
                     f"other (the figures, {t.get('figures', 0):.0f} s, drawn during the "
                     "first)")
    else:
        parts.append(f"the figures {t.get('figures', 0):.0f} s")
    return (f"- **Wall time** of this run on a {st.cores}-core machine (1-minute load "
            f"average {st.load:.2f} at its start): " + ", ".join(parts)
            + f"; total {t.get('total', 0):.0f} s.")


def method_lines(st) -> list[str]:
    sc = st.base
    p = sc.path
    h0, h1 = p.t_rise + p.rise_time, p.t_fall
    n_runs = (len(st.sweep) + len(st.cases) + len(st.impaired)
              + len(st.defaults))
    r_imp = next(iter(st.impaired.values()), None)
    imp = (r_imp.scenario if r_imp is not None else sc).values["channel"]["impairments"]
    jit = imp["jitter_steps"] * sc.dt * 1e3
    half = st.impaired_rt / 2
    return [
        "## How it was run",
        "",
        _runs_line(st, n_runs),
        f"- **Scenario.** `config/paper.yaml` as it is ({sc.duration:g} s: rest until "
        f"{p.t_rise:g} s, rise to {p.level:g} rad, the wall at {sc.wall.x_w:g} rad, hold "
        f"{h0:g}–{h1:g} s, fall until {p.t_fall + p.fall_time:g} s), one design per "
        f"controller at every delay (no re-tuning to the delay): {st.gains_words()}.",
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
        f"simulator `teleop_runs.sim.run_reference` (one engine point per controller), "
        f"bit-exact against the lock-step system (test_inprocess, test_baselines). A run "
        f"**fails** on divergence (non-finite, "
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
        *([_spot_line(st)] if _spot_line(st) else []),
        _wall_line(st),
        "",
    ]


def _bode_method(st) -> str:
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


def definitions() -> list[str]:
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


