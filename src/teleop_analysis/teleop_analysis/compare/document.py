"""COMPARISON.md and its csv files, from the comparison's results (no number typed in)."""
from __future__ import annotations

import csv
import math
from pathlib import Path
from collections.abc import Mapping, Sequence

import numpy as np

from ..h1 import COHERENCE_MIN
from .measures import PASSIVE_TOL

# (key, what, scale for the text, unit, tie: values within this of the best tie)
LOWER_IS_BETTER = (("tracking_rms", "free-motion tracking", 1e3, "mrad", 1e-5),
                   ("force_error_rms", "static force match (RMS f_h − f_e^T in held "
                    "contact; no statement on dynamics, see the Bode)", 1.0, "N·m", 1e-3),
                   ("held_force_cv", "contact-force steadiness (held-contact std/mean)", 100.0,
                    "%", 1e-3),
                   ("peak_penetration", "peak penetration", 1e3, "mrad", 1e-5),
                   ("abs_drift", "position drift at rest", 1e3, "mrad", 1e-5))


# f_h / f_e under the two channels differs when by more than this (TDPA's sentence)
FORCE_MATCH_CHANGE = 0.01


def fmt(v, digits: int = 3) -> str:
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if not math.isfinite(v):
        return "∞" if v > 0 and math.isinf(v) else "—"
    if v == 0:
        return "0"
    return f"{v:.{digits}g}"


def ms(v: float | None) -> str:
    if v is None:
        return "—"
    return "∞" if math.isinf(v) else f"{v * 1e3:.4g} ms"


def _value(r, key: str) -> float:
    if r is None or r.measures is None:
        return math.nan
    if key == "abs_drift":
        return abs(r.measures.drift)
    return float(getattr(r.measures, key))


def _ok(r) -> bool:
    return r is not None and r.measures is not None and not r.measures.failure


# ---- csv -------------------------------------------------------------------------------------
def write_runs_csv(path: Path, results: Sequence) -> None:
    """One row per run: what it is, its status and note, every measure (the same file
    whether the runs were launched or computed on the reference simulator: no wall time)."""
    rows = []
    for r in results:
        row = {"run": r.spec.name, "controller": r.spec.controller, "case": r.spec.case,
               "round_trip_ms_label": r.spec.round_trip_ms,
               "round_trip_s": r.round_trip, "impaired": r.spec.impaired,
               "status": r.status, "note": r.note,
               "condition_warning": bool(r.warning)}
        if r.measures is not None:
            row.update(r.measures.columns())
        rows.append(row)
    fields = list(dict.fromkeys(k for row in rows for k in row))
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=fields)
        w.writeheader()
        for row in rows:
            w.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in row.items()})


def write_maxdelay_csv(path: Path, maxd: Mapping, theory: Mapping) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["controller", "passed_round_trip_s", "failed_round_trip_s", "failure",
                    "bounded_round_trip_s", "bounded_failed_s", "runs", "theory_s",
                    "theory_source", "points"])
        for c, m in maxd.items():
            th = theory.get(c)
            pts = ";".join(f"{k:.4g}:{v or 'ok'}" for k, v in m.points.items())
            w.writerow([c, m.ok_rt, m.fail_rt, m.fail_mode, m.bounded_rt, m.bounded_fail_rt,
                        m.runs, th.bound_rt if th else "", th.source if th else "", pts])


def write_bode_csv(path: Path, bodes: Sequence) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["controller", "round_trip_s", "hz", "zt_re", "zt_im", "ze_re", "ze_im",
                    "ratio_db", "ratio_deg", "coherence", "coherent", "in_contact",
                    "t_excite_s", "t_fit_s", "periods"])
        for b in bodes:
            for i, hz in enumerate(b.hz):
                r = b.ratio[i]
                w.writerow([b.controller, b.round_trip, repr(float(hz)),
                            repr(float(b.z_t[i].real)), repr(float(b.z_t[i].imag)),
                            repr(float(b.z_e[i].real)), repr(float(b.z_e[i].imag)),
                            repr(20 * math.log10(float(abs(r)))) if np.isfinite(r) else "nan",
                            repr(math.degrees(float(np.angle(r)))) if np.isfinite(r) else "nan",
                            repr(float(b.coherence[i])), bool(b.coherent[i]), b.in_contact,
                            b.t_excite, b.t_fit, b.segments])


# ---- markdown tables ---------------------------------------------------------------------------
def _verdict(r) -> str:
    if r is None:
        return "not run"
    if r.measures is None:
        return f"FAILED: {r.note}"
    return r.measures.failure or "ok"


def metrics_table(rows: Sequence[tuple[str, object]]) -> str:
    head = ("| run | tracking RMS (mrad) | onsets | settling (s) | penetration (mrad) | "
            "hold force (N·m) | held std/mean | RMS f_h − f_e^T (N·m) | f_h / f_e | "
            "RMS displayed − f_e^T (N·m) | hold offset (mrad) | drift (mrad) | "
            "target residual m / s (N·m) | verdict |")
    lines = [head, "|" + "---|" * 14]
    for label, r in rows:
        m = r.measures if r is not None else None
        if m is None:
            lines.append(f"| {label} |" + " — |" * 12 + f" {_verdict(r)} |")
            continue
        res = ("—" if not math.isfinite(m.residual_m)
               else f"{fmt(m.residual_m)} / {fmt(m.residual_s)}")
        lines.append(
            f"| {label} | {fmt(m.tracking_rms * 1e3)} | {m.onsets} | {fmt(m.settling_time)} | "
            f"{fmt(m.peak_penetration * 1e3)} | {fmt(m.hold_force_mean)} ± "
            f"{fmt(m.hold_force_std, 2)} | {fmt(m.held_force_cv, 2)} | "
            f"{fmt(m.force_error_rms)} | {fmt(m.force_ratio)} | {fmt(m.display_error_rms)} | "
            f"{fmt(m.hold_offset * 1e3)} | {fmt(m.drift * 1e3)} | {res} | {_verdict(r)} |")
    return "\n".join(lines)


def energy_table(rows: Sequence[tuple[str, object]]) -> str:
    lines = ["| run | min E (J) | final E (J) | no deficit (min E ≥ −1e-6 J) | "
             "scheme's own accounting, min (J) |", "|---|---|---|---|---|"]
    for label, r in rows:
        m = r.measures if r is not None else None
        if m is None:
            lines.append(f"| {label} | — | — | — | — |")
            continue
        own = fmt(m.own_margin) if math.isfinite(m.own_margin) else "—"
        lines.append(f"| {label} | {fmt(m.energy_min)} | {fmt(m.energy_final)} | "
                     f"{fmt(m.energy_min >= -PASSIVE_TOL)} | {own} |")
    return "\n".join(lines)


def maxdelay_table(controllers, maxd: Mapping, theory: Mapping, sweep_fail: Mapping) -> str:
    lines = ["| controller | survives up to (round trip) | first failure | failure mode | "
             "bounded up to (divergence only) | theory certifies | source | runs | "
             "consistent with the delay matrix |", "|---|---|---|---|---|---|---|---|---|"]
    for c in controllers:
        m, th = maxd.get(c), theory.get(c)
        if m is None:
            continue
        lo = ("fails at one sample" if m.ok_rt is None else
              f"≥ {ms(m.ok_rt)} (the limit)" if m.fail_rt is None else ms(m.ok_rt))
        b_lo = ("diverges at one sample" if m.bounded_rt is None else
                f"≥ {ms(m.bounded_rt)}" if m.bounded_fail_rt is None else ms(m.bounded_rt))
        lines.append(f"| {c} | {lo} | {ms(m.fail_rt)} | {m.fail_mode or '—'} | {b_lo} | "
                     f"{ms(th.bound_rt) if th else '—'} | {th.source if th else '—'} | "
                     f"{m.runs} | {sweep_fail.get(c, '—')} |")
    return "\n".join(lines)


def dynamic_text(b) -> str:
    """The dynamic transparency of one Bode, read at its coherent tones only: the range of
    |Z_t/Z_e| (dB) and of its phase, or that no tone is coherent."""
    if not np.all(np.isfinite(b.z_t)):
        return "diverged"
    n, tot = int(np.count_nonzero(b.coherent)), len(b.hz)
    if n == 0:
        return (f"no coherent tone (max γ² {gamma2(np.max(b.coherence), 4)} < "
                f"{COHERENCE_MIN:g}): the response is not periodic with the excitation "
                "(nonlinear), no transfer function stated")
    db, deg = b.coherent_db(), b.coherent_deg()
    low = float(b.hz[b.coherent][0])
    return (f"{db[0]:+.1f} dB ∠{deg[0]:+.0f}° at {low:g} Hz (lowest coherent tone); "
            f"{db.min():+.1f} to {db.max():+.1f} dB over {n} of {tot} tones")


def gamma2(g: float, digits: int = 3) -> str:
    """γ² to ``digits`` decimals, truncated instead of rounded where rounding would carry it
    across COHERENCE_MIN (0.9895 is 0.989, not 0.990)."""
    g = float(g)
    text = f"{g:.{digits}f}"
    if (g < COHERENCE_MIN) != (float(text) < COHERENCE_MIN):
        q = 10 ** digits
        text = f"{math.floor(g * q) / q:.{digits}f}"
    return text


def bode_table(bodes: Sequence) -> str:
    """Z_t/Z_e per tone with its γ² (a tone below COHERENCE_MIN in parentheses: not read),
    and the dynamic transparency over the coherent tones."""
    if not bodes:
        return "(not run)"
    hz = bodes[0].hz
    lines = ["| controller | round trip | " + " | ".join(f"{h:.3g} Hz" for h in hz)
             + f" | min γ² | dynamic: \\|Z_t/Z_e\\| over the tones with γ² ≥ "
             f"{COHERENCE_MIN:g} |", "|---|---|" + "---|" * (len(hz) + 2)]
    for b in bodes:
        cells = []
        for r, g, ok in zip(b.ratio, b.coherence, b.coherent):
            v = ("—" if not np.isfinite(r) else
                 f"{20 * math.log10(abs(r)):+.1f} dB ∠{math.degrees(np.angle(r)):+.0f}° "
                 f"(γ² {gamma2(g)})")
            cells.append(v if ok or v == "—" else f"({v})")
        note = "" if b.in_contact else " (contact lost)"
        lines.append(f"| {b.controller}{note} | {ms(b.round_trip)} | " + " | ".join(cells)
                     + f" | {gamma2(np.min(b.coherence))} | {dynamic_text(b)} |")
    return "\n".join(lines)


def dynamic_lines(bodes: Sequence) -> list[str]:
    """One sentence per round trip on dynamic transparency (coherent tones only)."""
    by: dict[float, list] = {}
    for b in bodes:
        by.setdefault(b.round_trip, []).append(b)
    return [f"- Dynamic transparency at a {ms(rt)} round trip (Z_t/Z_e in contact, "
            f"measured at the tones with γ² ≥ {COHERENCE_MIN:g}; 0 dB, 0° = transparent): "
            + "; ".join(f"{b.controller} {dynamic_text(b)}" for b in bs) + "."
            for rt, bs in by.items()]


def tdpa_lines(sweep: Mapping, impaired: Mapping, impaired_rt: float) -> list[str]:
    """TDPA's static force match under constant delay and under jitter + loss at the same
    round trip, beside its passivity controllers' activity in held contact (measured)."""
    pair = [("constant delay", sweep.get(("tdpa", impaired_rt))),
            ("jitter + loss", impaired.get("tdpa"))]
    pair = [(k, r.measures) for k, r in pair if r is not None and r.measures is not None]
    if len(pair) < 2 or not all(math.isfinite(m.pc_energy_held_m) for _, m in pair):
        return []
    parts = [f"{k}: f_h/f_e {fmt(m.force_ratio)}; the PCs dissipate {fmt(m.pc_energy_held_m)} "
             f"J (master) and {fmt(m.pc_energy_held_s)} J (slave), acting in "
             f"{100 * m.pc_active_held_m:.0f} % and {100 * m.pc_active_held_s:.0f} % of the "
             f"samples; the master PC's term α v_m averages {fmt(m.pc_force_held_m)} N·m "
             f"against the received slave force's {fmt(m.pc_received_held_m)} N·m"
             for k, m in pair]
    (_, a), (_, b) = pair
    if not abs(a.force_ratio - b.force_ratio) > FORCE_MATCH_CHANGE:
        return [f"- TDPA's static force match is the same under both channels at "
                f"{impaired_rt:g} ms (held contact, within {FORCE_MATCH_CHANGE:g} of f_h/f_e): "
                + "; ".join(parts) + "."]
    return [f"- TDPA's static force match changes with the channel at {impaired_rt:g} ms "
            "(held contact): " + "; ".join(parts) + ". The displayed force is the received "
            "force plus the master PC's term, so that term accounts for the difference in "
            "f_h/f_e; why the master's passivity observer calls for it under one channel and "
            "not the other is not shown (measured co-occurrence, no ablation)."]


# ---- the plain-words summary -------------------------------------------------------------------
def _spans(labels: Sequence[float]) -> str:
    """"0, 20, 100 ms" (round trips; 0 is one sample each way)."""
    return ", ".join(f"{d:g}" for d in labels) + " ms"


def winners(sweep: Mapping, controllers, delays, key: str, tie: float = 0.0):
    """Per delay (the controllers within ``tie`` of the best, the best value), among the
    runs that passed."""
    out = {}
    for d in delays:
        cands = [(c, _value(sweep.get((c, d)), key)) for c in controllers
                 if _ok(sweep.get((c, d)))]
        cands = [(c, v) for c, v in cands if math.isfinite(v)]
        if cands:
            best = min(v for _, v in cands)
            out[d] = (tuple(c for c, v in cands if v <= best + tie), best)
    return out


def best_lines(sweep: Mapping, controllers, delays) -> list[str]:
    """The plain-words 'best ...' sentences over the runs of SWEEP ((controller, rt) keys)."""
    lines = []
    for key, label, scale, unit, tie in LOWER_IS_BETTER:
        w = winners(sweep, controllers, delays, key, tie)
        if not w:
            continue
        by: dict[tuple, list[float]] = {}
        for d, (names, _) in w.items():
            by.setdefault(names, []).append(d)
        parts = []
        for names, ds in by.items():
            vals = [w[d][1] * scale for d in ds]
            who = " and ".join(f"**{c}**" for c in names) + (" (tied)" if len(names) > 1 else "")
            parts.append(f"{who} at {_spans(ds)} ({fmt(min(vals))}–{fmt(max(vals))} {unit})")
        lines.append(f"- Best {label} (among the runs that passed): " + "; ".join(parts) + ".")
    lo_d, hi_d = min(delays), max(delays)
    if lo_d != hi_d:
        parts = []
        for c in controllers:
            a = _value(sweep.get((c, lo_d)), "hold_force_mean")
            b = _value(sweep.get((c, hi_d)), "hold_force_mean")
            if math.isfinite(a) or math.isfinite(b):
                parts.append(f"{c} {fmt(a)} → {fmt(b)}")
        lines.append(f"- Contact force held against the same push of the hand, from "
                     f"{_spans([lo_d])} to {_spans([hi_d])} (N·m; lower = the operator "
                     f"feels a softer wall): " + "; ".join(parts) + ".")
    parts = []
    for c in controllers:
        vals = [_value(sweep.get((c, d)), "force_ratio") for d in delays]
        vals = [v for v in vals if math.isfinite(v)]
        if vals:
            parts.append(f"{c} {fmt(min(vals))}–{fmt(max(vals))}")
    if parts:
        lines.append("- Static force match: the force the hand feels over the true "
                     "environment force (mean f_h / kf f_e(t − T2) in held contact, over the "
                     "delays; 1 = the hand feels the wall's held force; a static match, not "
                     "transparency): " + "; ".join(parts) + ".")
    failed: dict[str, list[str]] = {}
    for c in controllers:
        for d in delays:
            r = sweep.get((c, d))
            if r is not None and not _ok(r):
                f = r.measures.failure if r.measures else "no bag"
                failed.setdefault(c, []).append(f"{_spans([d])} ({f})")
    if failed:
        lines.append("- Runs of the delay matrix that fail the criterion: "
                     + "; ".join(f"{c}: {', '.join(v)}" for c, v in failed.items()) + ".")
    return lines


def _delay_lines(maxd: Mapping, theory: Mapping | None, harsh: Mapping | None,
                 duration: float) -> list[str]:
    lines = []
    if maxd:
        order = sorted(maxd.values(), key=lambda m: -(m.ok_rt or -1.0) if m.fail_rt
                       else -math.inf)
        parts = [f"{m.controller} " + ("fails already at one sample each way"
                                       if m.ok_rt is None else
                                       f"≥ {ms(m.ok_rt)}" if m.fail_rt is None
                                       else f"{ms(m.ok_rt)} ({m.fail_mode} at {ms(m.fail_rt)})")
                 for m in order]
        lines.append(f"- Largest round trip survived on the {duration:g} s scenario (time "
                     "domain, up to the bisection's limit): " + "; ".join(parts) + ".")
    if theory:
        lines.append("- What the analysis certifies beside it: " + "; ".join(
            f"{c} {ms(th.bound_rt)} ({th.source})" for c, th in theory.items()) + ".")
    if harsh:
        parts = []
        for c, v in harsh.items():
            bad = [f"{rt * 1e3:g} ms ({f})" for rt, f in v.items() if f]
            parts.append(f"{c} " + ("passes at every round trip tried" if not bad
                                    else "fails at " + ", ".join(bad)))
        lines.append("- With a stiff, lightly damped hand and a stiff undamped wall: "
                     + "; ".join(parts) + ".")
    return lines


def _energy_lines(controllers, energy_rows: Sequence, impaired: Mapping,
                  impaired_rt: float) -> list[str]:
    lines = []
    if energy_rows:
        mins = {c: [r.measures.energy_min for (cc, _), r in energy_rows
                    if cc == c and r.measures is not None] for c in controllers}
        no_def = [c for c, v in mins.items() if v and min(v) >= -PASSIVE_TOL]
        deficit = {c: min(v) for c, v in mins.items() if v and c not in no_def}
        lines.append("- Energy: " + (", ".join(no_def) or "no controller")
                     + " never generated energy (min E ≥ −1e-6 J in every run of the matrix)"
                     + ("; the others did: " + ", ".join(f"{c} down to {fmt(v)} J"
                                                         for c, v in deficit.items())
                        if deficit else "") + ".")
    parts = []
    for c in controllers:
        r = impaired.get(c)
        if r is None or r.measures is None:
            continue
        m = r.measures
        own = (f", own accounting min {fmt(m.own_margin)} J"
               if math.isfinite(m.own_margin) else "")
        parts.append(f"{c}: {m.failure or 'passes'} (tracking {fmt(m.tracking_rms * 1e3)}"
                     f" mrad, held std/mean {fmt(m.held_force_cv, 2)}, min E "
                     f"{fmt(m.energy_min)} J{own})")
    if parts:
        lines.append(f"- With jitter and loss at a {impaired_rt:g} ms round trip: "
                     + "; ".join(parts) + ".")
    return lines


def summary_lines(sweep: Mapping, controllers, delays, maxd: Mapping, impaired: Mapping,
                  energy_rows: Sequence, harsh: Mapping | None = None,
                  duration: float = 50.0, theory: Mapping | None = None,
                  impaired_rt: float = 200.0, bodes: Sequence = ()) -> list[str]:
    """The plain-words summary: one computed sentence per finding."""
    return (best_lines(sweep, controllers, delays) + dynamic_lines(bodes)
            + tdpa_lines(sweep, impaired, impaired_rt)
            + _delay_lines(maxd, theory, harsh, duration)
            + _energy_lines(controllers, energy_rows, impaired, impaired_rt))
