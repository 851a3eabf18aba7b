"""The report's tables: CSV (full precision) and Markdown, from the result objects.

Every run table is a list of :class:`Column`: the CSV column is the metric's name in
:mod:`.metrics` (so metrics.csv names each window), the Markdown header says it in words.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from collections.abc import Callable, Sequence

import numpy as np

from .claims import window_deviations
from .metrics import WINDOW_TITLES, WINDOWS
from .plan import BASELINE, PROPOSED
from .results import ReportRuns, RunOutcome
from .text import fmt, ms, pct


@dataclass(frozen=True)
class Column:
    """One column: CSV name, Markdown header, and how to read it from a run."""

    name: str
    header: str
    get: Callable[[RunOutcome], object] | None = None    # default: the metric NAME
    md: Callable[[RunOutcome], str] | None = None        # default: fmt of the value

    def value(self, r: RunOutcome):
        return self.get(r) if self.get is not None else r.value(self.name)

    def cell(self, r: RunOutcome) -> str:
        if self.md is not None:
            return self.md(r)
        v = self.value(r)
        return fmt(v) if isinstance(v, float) else str(v)


def _intervals(r: RunOutcome, w: str) -> str:
    iv = r.windows.intervals(w) if r.windows is not None else ()
    return "; ".join(f"{a:.3f}-{b:.3f}" for a, b in iv) or "–"


def delay_cell(r: RunOutcome) -> str:
    return ms(r.t1_ms) if r.t1_ms == r.t2_ms else f"{ms(r.t1_ms)} / {ms(r.t2_ms)}"


def diverged_cell(r: RunOutcome) -> str:
    if r.diverged:
        return f"**yes** (t = {r.diverged_at:.2f} s)"
    if not r.ok:
        return f"**failed**: {r.note}"
    return "no" + (f" ({r.note})" if r.note else "")


def phi_cell(r: RunOutcome) -> str:
    return ms(r.phi_m) if r.phi_m == r.phi_s else f"{ms(r.phi_m)} / {ms(r.phi_s)}"


IDENTITY = [Column("name", "run", lambda r: r.name), Column("case", "case", lambda r: r.spec.case),
            Column("controller", "controller", lambda r: r.spec.controller),
            Column("T1_ms", "T1 (ms)", lambda r: ms(r.t1_ms)),
            Column("T2_ms", "T2 (ms)", lambda r: ms(r.t2_ms))]
PHI = [Column("phi_m_radps", "φ_m (rad/s)", lambda r: r.phi_m),
       Column("phi_s_radps", "φ_s (rad/s)", lambda r: r.phi_s)]
STATUS = [Column("status", "status", lambda r: r.status_text),
          Column("diverged", "diverged", lambda r: r.diverged, diverged_cell),
          Column("diverged_at_s", "diverged at (s)",
                 lambda r: "" if r.diverged_at is None else r.diverged_at)]
WINDOW_COLUMNS = (
    [Column(k, h) for k, h in (("first_contact_s", "first contact (s)"),
                               ("settled_at_s", "settled at (s)"),
                               ("hold_end_s", "path withdraws (s)"),
                               ("last_release_s", "last release (s)"),
                               ("held_force_Nm", "held force (N·m)"))]
    + [c for w in WINDOWS for c in (
        Column(f"{w}_intervals", f"{WINDOW_TITLES[w]} (s)", lambda r, w=w: _intervals(r, w)),
        Column(f"{w}_duration_s", f"{WINDOW_TITLES[w]}: length (s)"))])
CONTACT_COLUMNS = [Column(k, h) for k, h in (
    ("contact_onsets", "contact onsets"), ("release_recontacts", "re-contacts at release"),
    ("loss_of_contact_s", "out of contact after first contact (s)"),
    ("settling_time_s", "settling time (s)"), ("peak_force_onset_Nm", "peak force at onset (N·m)"),
    ("peak_penetration_onset_rad", "peak penetration at onset (rad)"),
    ("time_in_contact_s", "time in contact (s)"), ("held_force_mean_Nm", "held force mean (N·m)"),
    ("held_force_std_Nm", "held force std (N·m)"), ("impact_bounces", "impact bounces"),
    ("held_contact_fraction", "in contact, share of the held window"),
    ("force_ratio", "hand/wall force ratio, held"),
    ("force_rms_error_Nm", "RMS f_h − kf f_e^T, held (N·m)"))]
RESIDUAL_COLUMNS = [Column(f"impedance_residual_{side}_rms_{w}_Nm",
                           f"RMS I_{side[0]} {WINDOW_TITLES[w]} (N·m)")
                    for side in ("master", "slave") for w in WINDOWS]
DEVIATION_COLUMNS = [Column(f"x_s_deviation_{w}_rad", f"x_s dev. from nominal, "
                            f"{WINDOW_TITLES[w]} (rad)") for w in WINDOWS]
ESTIMATION_COLUMNS = [
    Column("f_h_rms_error_Nm", "f_h RMS error (N·m)",
           md=lambda r: f"{fmt(r.value('f_h_rms_error_Nm'))} ({pct(r.value('f_h_rel_error'))})"),
    Column("f_h_rel_error", "f_h rel. error"),
    Column("f_e_rms_error_Nm", "f_e RMS error (N·m)",
           md=lambda r: f"{fmt(r.value('f_e_rms_error_Nm'))} ({pct(r.value('f_e_rel_error'))})"),
    Column("f_e_rel_error", "f_e rel. error"),
    Column("f_e_error_onset_Nm", "f_e RMS error, contact onset (N·m)"),
    Column("f_e_error_held_Nm", "f_e RMS error, held contact (N·m)")]
TAIL = [Column("peak_penetration_rad", "peak penetration (rad)"),
        Column("peak_s_m_radps", "peak \\|s_m\\| (rad/s)"),
        Column("peak_s_s_radps", "peak \\|s_s\\| (rad/s)"),
        Column("peak_alpha_m_Nm", "peak \\|α_m\\| (N·m)"),
        Column("peak_alpha_s_Nm", "peak \\|α_s\\| (N·m)"),
        Column("wall_time_s", "wall time (s)", lambda r: round(r.wall_time, 2)),
        Column("bag", "bag", lambda r: f"bags/{r.bag.name}"),
        Column("note", "note", lambda r: r.note)]
TRACKING = [Column("tracking_rms_free_motion_rad", "tracking RMS, free motion (rad)")]
METRICS_COLUMNS = (IDENTITY + PHI + STATUS + TRACKING + CONTACT_COLUMNS + DEVIATION_COLUMNS
                   + RESIDUAL_COLUMNS + ESTIMATION_COLUMNS + TAIL
                   + [c for c in WINDOW_COLUMNS if not c.name.endswith("_intervals")])
# the Markdown views: a few columns each
MD_SHORT = (IDENTITY[1:3] + [Column("delay", "T1 = T2 (ms)", delay_cell)] + TRACKING
            + [CONTACT_COLUMNS[0], CONTACT_COLUMNS[3],
               Column("held", "held force mean ± std (N·m)",
                      md=lambda r: f"{fmt(r.value('held_force_mean_Nm'))} ± "
                                   f"{fmt(r.value('held_force_std_Nm'))}"),
               ESTIMATION_COLUMNS[0], ESTIMATION_COLUMNS[2],
               Column("diverged", "diverged", md=diverged_cell)])
MD_PHI = MD_SHORT[:3] + [Column("phi", "φ_m = φ_s (rad/s)", md=phi_cell)] + MD_SHORT[3:]


def write_csv(path: Path, runs: Sequence[RunOutcome], columns: Sequence[Column]) -> None:
    """The runs as CSV, floats with repr (a round trip is exact)."""
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow([c.name for c in columns])
        for r in runs:
            w.writerow([repr(v) if isinstance(v, float) else v
                        for v in (c.value(r) for c in columns)])


def markdown_table(runs: Sequence[RunOutcome], columns: Sequence[Column]) -> str:
    head = [c.header for c in columns]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(c.cell(r) for c in columns) + " |" for r in runs]
    return "\n".join(lines)


def csv_row(r: RunOutcome, columns: Sequence[Column] = METRICS_COLUMNS) -> dict:
    return {c.name: c.value(r) for c in columns}


def matrix_order(controllers: Sequence[str], cases: Sequence[str]):
    """A sort key for Table 2 keys (case, controller): by controller, then by case."""
    def key(k: tuple[str, str]) -> tuple[int, int]:
        case, ctrl = k
        return (controllers.index(ctrl) if ctrl in controllers else len(controllers),
                cases.index(case) if case in cases else len(cases))
    return key


def matrix_runs(runs: ReportRuns, controllers, cases) -> list[RunOutcome]:
    return [runs.matrix[k] for k in sorted(runs.matrix, key=matrix_order(controllers, cases))]


# ---- the tables of the analyses ------------------------------------------------------------
def robustness_rows(runs: ReportRuns, cases: Sequence[str], reference: str) -> list[dict]:
    """Claim 2's numbers: per off-nominal case and window, both deviations and their ratio."""
    rows = []
    for case in cases:
        if case == reference:
            continue
        d = window_deviations(runs.matrix.get((case, PROPOSED)),
                              runs.matrix.get((case, BASELINE)))
        rows += [{"case": case, "window": w, f"{PROPOSED}_deviation_rad": a,
                  f"{BASELINE}_deviation_rad": b, "ratio": q} for w, (a, b, q) in d.items()]
    return rows


def stability_rows(findings) -> list[dict]:
    return [{"form": f.form, "controller": f.controller or "–", "band": f.band_name,
             "band_min_radps": f.band[0], "band_max_radps": f.band[1],
             "round_trip_s": f.round_trip,
             "absolutely_stable": "yes" if f.absolutely_stable else "no",
             "eta_min": f.eta_min, "worst_omega_radps": f.worst_omega,
             "re_h11_min": f.re_h11_min, "re_h22_min": f.re_h22_min,
             "failing": "; ".join(f.failing), "max_round_trip_s": f.max_round_trip,
             "holds_without_delay": f.holds_without_delay, "limiting": f.limiting,
             "runnable_T1_T2_ms": "" if f.runnable_ms is None else f.runnable_ms}
            for f in findings]


def transparency_rows(runs: ReportRuns, comparisons: dict) -> list[dict]:
    rows = []
    for (ctrl, cond), r in sorted(runs.excitation.items()):
        m, c = r.transparency, comparisons.get((ctrl, cond))
        if m is None or c is None:
            continue
        ze = m.ze
        for i, w in enumerate(m.zt.omega):
            rows.append({
                "controller": ctrl, "condition": cond, "T1_ms": ms(r.t1_ms),
                "T2_ms": ms(r.t2_ms), "omega_radps": float(w),
                "Zt_mag": float(abs(m.zt.H[i])), "Zt_phase_deg": float(m.zt.phase_deg[i]),
                "Zt_analytic_mag": float(abs(c.analytic[i])),
                "Zt_analytic_phase_deg": float(np.degrees(np.angle(c.analytic[i]))),
                "rel_error": float(c.rel_error[i]), "coherence": float(m.zt.coherence[i]),
                "Ze_mag": float(abs(ze.H[i])) if ze is not None else math.nan,
                "Ze_phase_deg": float(ze.phase_deg[i]) if ze is not None else math.nan,
                "Ze_coherence": float(ze.coherence[i]) if ze is not None else math.nan})
    return rows


def write_dicts(path: Path, rows: list[dict]) -> None:
    with open(path, "w", newline="") as fh:
        if not rows:
            return
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        for row in rows:
            w.writerow({k: repr(v) if isinstance(v, float) else v for k, v in row.items()})


def dict_table(rows: list[dict], columns: Sequence[tuple[str, str]]) -> str:
    """Markdown of dict rows: COLUMNS are (key, header); floats with 4 digits."""
    head = [h for _, h in columns]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for row in rows:
        lines.append("| " + " | ".join(fmt(row[k]) if isinstance(row[k], float) else
                                       str(row[k]) for k, _ in columns) + " |")
    return "\n".join(lines)


TRANSPARENCY_MD = [("controller", "controller"), ("condition", "condition"),
                   ("omega_radps", "ω (rad/s)"), ("Zt_mag", "\\|Z_t\\| measured"),
                   ("Zt_analytic_mag", "\\|Z_t\\| analytic"),
                   ("Zt_phase_deg", "∠Z_t measured (°)"),
                   ("Zt_analytic_phase_deg", "∠Z_t analytic (°)"),
                   ("rel_error", "rel. error"), ("coherence", "γ²"),
                   ("Ze_mag", "\\|Z_e\\| measured")]
STABILITY_MD = [("form", "form"), ("controller", "controller"), ("band", "band"),
                ("band_max_radps", "band top (rad/s)"),
                ("absolutely_stable", "abs. stable at the scenario's delay"),
                ("eta_min", "η_min"), ("failing", "failing conditions"),
                ("max_round_trip_s", "max certified T1 + T2 (s)"),
                ("runnable_T1_T2_ms", "largest whole-sample T1 = T2 within it (ms)")]
