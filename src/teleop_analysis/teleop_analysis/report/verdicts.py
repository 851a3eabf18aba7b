"""Criteria on single runs and the phrasing of a verdict over a sweep (pure).

A criterion on one run is a :class:`Check` (passed, failed, or not measurable). A claim
(:mod:`.claims`) is judged on the runs the paper shows at the default delay, then on the
delay sweep and, where it depends on it, the boundary-layer sweep, by :data:`THRESHOLDS`,
which REPORT.md states. Every metric is read by its name in :mod:`.metrics`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from collections.abc import Iterable

from teleop_runs.criteria import CRITERIA, relative_to_held

from .results import RunOutcome
from .text import fmt, ms, pct

# The claims' thresholds by name, all from teleop_runs.criteria (lengths relative to |x_w|).
THRESHOLDS = {
    "tracking": CRITERIA.tracking_fraction,      # free-motion tracking RMS / |x_w|
    "robust_ratio": CRITERIA.robust_ratio,       # claim 2
    "contact_kept": CRITERIA.contact_kept,       # sustained contact in the held window ...
    "settling_band": CRITERIA.settling_band,     # ... and the force settles
    "estimation": CRITERIA.estimation,           # force-estimation errors, relative
    "degradation": CRITERIA.degradation,         # claim 8: off-nominal / nominal tracking
}
MARK = {True: "pass", False: "FAIL", None: "n/a"}


@dataclass
class Check:
    """One criterion on one run: passed (True/False) or not measurable (None)."""

    run: RunOutcome
    passed: bool | None
    text: str


@dataclass
class Claim:
    title: str
    paper: str                  # what the paper says, and where
    verdict: str
    numbers: list[str]


def all_le(pairs: Iterable[tuple[float, float]]) -> bool | None:
    """Every value <= its limit; None if a value is missing (NaN)."""
    ok = True
    for value, limit in pairs:
        if value is None or math.isnan(value):
            return None
        ok &= value <= limit
    return ok


def _diverged(r: RunOutcome) -> Check:
    return Check(r, False, f"diverged at {r.diverged_at:.2f} s")


def check_tracking(r: RunOutcome, limit: float) -> Check:
    """Free-motion tracking RMS within LIMIT (rad)."""
    if r.diverged:
        return _diverged(r)
    v = r.value("tracking_rms_free_motion_rad")
    return Check(r, all_le([(v, limit)]), f"free-motion tracking RMS {fmt(v)} rad")


def contact_text(r: RunOutcome) -> str:
    v = r.value
    settled = v("settling_time_s")
    return (f"{fmt(v('contact_onsets'))} contact onset(s) before the path withdraws "
            f"({fmt(v('impact_bounces'))} impact bounce(s)), in contact "
            f"{pct(v('held_contact_fraction'))} of the held window "
            f"({fmt(v('loss_of_contact_s'))} s out of contact after the first), "
            + (f"settled after {fmt(settled)} s at {fmt(v('held_force_Nm'))} N·m ± "
               f"{THRESHOLDS['settling_band']:.0%} (held {fmt(v('held_force_mean_Nm'))} ± "
               f"{fmt(v('held_force_std_Nm'))} N·m)" if not math.isnan(settled) else
               f"never settled within ±{THRESHOLDS['settling_band']:.0%} of "
               f"{fmt(v('held_force_Nm'))} N·m")
            + f", peak force at onset {fmt(v('peak_force_onset_Nm'))} N·m, peak penetration "
            f"{fmt(v('peak_penetration_onset_rad'))} rad")


def check_contact(r: RunOutcome) -> Check:
    """Stable contact: sustained in the held window (impact bounces in the onset phase do
    not count) and the force settles."""
    if r.diverged:
        return _diverged(r)
    onsets = r.value("contact_onsets")
    if math.isnan(onsets) or onsets == 0:
        return Check(r, None, "no wall contact")
    kept = r.value("held_contact_fraction")
    passed = (not math.isnan(r.value("settling_time_s"))
              and kept >= THRESHOLDS["contact_kept"])
    return Check(r, passed, contact_text(r))


def check_estimation(r: RunOutcome) -> Check:
    """The force estimates: RMS(f_h − f̂_h) within the threshold of RMS f_h over the run, and
    RMS(f_e − f̂_e) within the threshold of the held force in the contact-onset window (the
    transient, where the observer's lag shows) and in the held-contact window."""
    if r.diverged:
        return _diverged(r)
    v, lim = r.value, THRESHOLDS["estimation"]
    held = v("held_force_mean_Nm")
    eh = v("f_h_rel_error")
    onset, hold = v("f_e_error_onset_Nm"), v("f_e_error_held_Nm")
    ro, rh = (relative_to_held(x, held) for x in (onset, hold))
    text = (f"RMS error f_h {fmt(v('f_h_rms_error_Nm'))} N·m ({pct(eh)} of RMS f_h); "
            f"f_e at contact onset {fmt(onset)} N·m ({pct(ro)} of the held force "
            f"{fmt(held)} N·m), in held contact {fmt(hold)} N·m ({pct(rh)})")
    return Check(r, all_le([(eh, lim), (ro, lim), (rh, lim)]), text)


def check_degraded(r: RunOutcome, nominal: RunOutcome, limit: float) -> Check:
    """Fig. 4's statement on one off-nominal run: its free-motion tracking RMS fails the
    tracking criterion (LIMIT, rad) and is at least the degradation factor × the nominal
    run's."""
    if r.diverged:
        return Check(r, True, f"diverged at {r.diverged_at:.2f} s")
    v, v0 = r.value("tracking_rms_free_motion_rad"), nominal.value("tracking_rms_free_motion_rad")
    q = v / v0 if v0 > 0 else float("nan")
    passed = (None if math.isnan(q) or math.isnan(v) else
              bool(v > limit and q >= THRESHOLDS["degradation"]))
    return Check(r, passed, f"free-motion tracking RMS {fmt(v)} rad = {fmt(q, 3)} × the "
                 f"nominal run's {fmt(v0)} rad")


# ---- conditions on a swept value -----------------------------------------------------------
def describe_passing(passed: dict[float, bool | None], var: str, unit: str) -> str:
    """The swept values that passed, as a condition on VAR: 'VAR <= x UNIT' when they are the
    lowest ones, 'VAR >= x UNIT' when they are the highest ones, else the list; '' if none
    passed. Values without a verdict (None) are left out."""
    ds = sorted(d for d, p in passed.items() if p is not None)
    good = [d for d in ds if passed[d]]
    if not good:
        return ""
    if good == ds[:len(good)]:
        return f"{var} ≤ {ms(good[-1])} {unit}"
    if good == ds[-len(good):]:
        return f"{var} ≥ {ms(good[0])} {unit}"
    return f"{var} ∈ {{" + ", ".join(ms(d) for d in good) + f"}} {unit}"


def describe_delays(passed: dict[float, bool | None]) -> str:
    """The delays (ms) that passed, as a condition: 'T1 = T2 <= 10 ms' or a list."""
    return describe_passing(passed, "T1 = T2", "ms")


def describe_phis(passed: dict[float, bool | None]) -> str:
    """The boundary layers (rad/s) that passed, as a condition: 'φ >= 0.4 rad/s' or a list."""
    return describe_passing(passed, "φ", "rad/s")


def phi_text(phi_m: float, phi_s: float) -> str:
    return f"φ = {ms(phi_m)} rad/s" if phi_m == phi_s else \
        f"φ_m = {ms(phi_m)} rad/s, φ_s = {ms(phi_s)} rad/s"


def verdict(primary: list[Check], sweep: dict[float, Check], scope: str,
            phis: dict[float, Check] | None = None, assumed: str = "",
            phi_scope: str = "") -> str:
    """holds / does not hold / holds only when ..., from the primary checks (what the paper
    shows) and the delay sweep (the same criterion at other delays).

    With PHIS (the same criterion in the boundary-layer sweep, keyed by φ in rad/s) the
    verdict on the primary checks names the scenario's φ (ASSUMED, e.g. 'φ = 0.5 rad/s')
    and a clause on the φ sweep (PHI_SCOPE: which runs it is) follows: '**holds** with the
    assumed φ = 0.5 rad/s (...); **holds only when φ ≥ 0.4 rad/s** (...)'."""
    prim = [c.passed for c in primary]
    if not prim:
        return "cannot be judged: the runs it needs produced no readable bag"
    if all(p is None for p in prim):
        return "cannot be judged: the runs have no measurable value for this criterion"
    prim_ok = all(p for p in prim if p is not None) and None not in prim
    sweep_pass = {d: c.passed for d, c in sweep.items()}
    judged = {d: p for d, p in sweep_pass.items() if p is not None}
    bad = sorted(d for d, p in judged.items() if not p)
    cond = describe_delays(sweep_pass)
    w = f" with the assumed {assumed}" if phis and assumed else ""
    if prim_ok:
        if not bad:
            head = f"**holds**{w}" + (f" ({scope}, and at every swept delay)" if judged else
                                      f" ({scope})")
        else:
            head = (f"**holds only when {cond}**{w} ({scope}; fails at "
                    f"{', '.join(ms(d) for d in bad)} ms)")
    else:
        failed = [c.run.name for c in primary if c.passed is False]
        if cond:
            head = (f"**does not hold**{w} at the default delay ({', '.join(failed)}); in the "
                    f"delay sweep it **holds only when {cond}**")
        else:
            also = "; it fails at every swept delay too" if judged else ""
            head = f"**does not hold**{w} ({', '.join(failed) or scope}{also})"
    return head + (f"; {phi_clause(phis, phi_scope)}" if phis else "")


def phi_clause(phis: dict[float, Check], scope: str) -> str:
    """What the boundary-layer sweep says about one criterion (the second half of a verdict):
    where it passes as a condition on φ, and where it fails."""
    passed = {p: c.passed for p, c in phis.items()}
    judged = sorted(p for p, ok in passed.items() if ok is not None)
    where = f"φ sweep: {scope}" if scope else "φ sweep"
    if not judged:
        return f"the φ sweep has no measurable value for this criterion ({where})"
    span = (f"φ = {ms(judged[0])} rad/s" if len(judged) == 1 else
            f"φ = {ms(judged[0])}-{ms(judged[-1])} rad/s")
    bad = [p for p in judged if not passed[p]]
    if not bad:
        return f"it holds at every swept φ too ({span}; {where})"
    if len(bad) == len(judged):
        return f"it fails at every swept φ too ({span}; {where})"
    return (f"**holds only when {describe_phis(passed)}** ({where}; fails at φ = "
            f"{', '.join(ms(p) for p in bad)} rad/s)")


def criteria_text(x_w: float) -> dict[str, str]:
    """Each criterion in words (REPORT.md's list and the claims' first line)."""
    x = abs(x_w)
    return {
        "tracking": f"RMS of x_s − kp·x_m(t − T1) over the free-motion window ≤ "
                    f"{THRESHOLDS['tracking']:g} × |x_w| = {THRESHOLDS['tracking'] * x:.4g} "
                    "rad",
        "robustness": "in every off-nominal Table 2 case, the sliding-mode run's RMS deviation "
                      "of x_s from its own nominal-case run over the free-motion window ≤ "
                      f"{THRESHOLDS['robust_ratio']:g} × the impedance law's (the ratio is "
                      "printed for every window)",
        "contact": f"not diverged, in contact ≥ {THRESHOLDS['contact_kept']:.0%} of the "
                   "held-contact window (impact bounces at the onset are counted, not failed), "
                   f"and the contact force settles within ±{THRESHOLDS['settling_band']:.0%} "
                   "of its held value before the path withdraws",
        "estimation": f"RMS(f_h − f̂_h) ≤ {THRESHOLDS['estimation']:.0%} of RMS f_h over the "
                      f"run, and RMS(f_e − f̂_e) ≤ {THRESHOLDS['estimation']:.0%} of the held "
                      "force in the contact-onset window and in the held-contact window",
        "degradation": "in every off-nominal Table 2 case the impedance law's free-motion "
                       "tracking RMS fails the tracking criterion and is ≥ "
                       f"{THRESHOLDS['degradation']:g} × its nominal run's",
        "sliding_impedance": "in every Table 2 case, the sliding-mode run's RMS residual of "
                             "the slave target I_s = m̄s x̃̈ + c̄s x̃̇ + k̄s x̃ + f_e is at most "
                             "the impedance law's, in free motion and in held contact",
        "gain_conditions": "K_g > max |α(t)| after the reaching time on each side, α = "
                           "−(m ṡ + K_g sat(s/φ)) from the recorded s (eqs. 28-33 with the "
                           "sliding condition's μ → 0)",
    }
