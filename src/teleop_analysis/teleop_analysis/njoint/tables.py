"""The 2-DOF experiment's tables: Markdown for NJOINT.md and the CSVs (one row per arm run,
the metric names of :meth:`teleop_runs.metrics.arm.ArmMetrics.columns`)."""
from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path

from teleop_runs.criteria import relative_to_held
from teleop_runs.metrics.arm import COLUMNS, WINDOWS

from . import verdict

WINDOW_TITLES = {"free_motion": "free motion", "contact_onset": "contact onset",
                 "held_contact": "held contact", "release": "release"}
RUN_FIELDS = ("name", "controller", "case", "status", "bit_exact", "diverged_at_s", "note")


def _f(x, scale=1.0, nd=3) -> str:
    return "n/a" if x is None or x != x else f"{x * scale:.{nd}f}"


def _g(x, scale=1.0, nd=3) -> str:
    return "n/a" if x is None or x != x else f"{x * scale:.{nd}g}"


def metrics_table(runs) -> str:
    """One row per run: bit-exact, tracking, penetration, held force, settling, bounces,
    sustained contact, force transmission and the tip-force estimate."""
    head = ("| run | bit-exact | tracking RMS, free motion (rad) | tips (mm) "
            "| peak penetration (mm) | held force mean ± std (N) | settling time (s) "
            "| impact bounces | held contact fraction | hand/wall force ratio "
            "| hand − wall RMS (N) | tip-force RMS error, onset (N) "
            "| tip-force RMS error, held (N) |")
    lines = [head, "|" + "---|" * 13]
    for r in runs:
        m = r.metrics
        if m is None:
            lines.append(f"| {r.controller}, {r.case} | – | {r.note} |" + " |" * 10)
            continue
        lines.append(
            f"| {r.controller}, {r.case}"
            + (f" (DIVERGED at {r.diverged_at:.3f} s)" if m.diverged else "") + " | "
            f"{'yes' if r.bit_exact else 'NO'} | {_g(m.tracking_rms)} | "
            f"{_g(m.task_tracking_rms, 1e3)} | {_f(m.peak_penetration, 1e3)} | "
            f"{_f(m.hold_force_mean)} ± {_f(m.hold_force_std)} | {_f(m.settling_time, 1, 2)} | "
            f"{m.bounces} | {_f(m.hold_contact_fraction)} | {_f(m.force_ratio)} | "
            f"{_f(m.force_rms)} | {_f(m.f_e_error_onset)} | {_f(m.f_e_error_held)} |")
    return "\n".join(lines)


def phase_table(m) -> str:
    """The run's phase windows (teleop_runs.phases): intervals and their numbers."""
    lines = ["| window | intervals (s) | length (s) | contact | tip tracking RMS (mm) "
             "| normal force mean (N) | tip-force RMS error (N) |", "|---|---|---|---|---|---|---|"]
    for name in WINDOWS:
        p = m.phases[name]
        iv = "; ".join(f"{a:.3f}–{b:.3f}" for a, b in p["intervals"]) or "–"
        share = p["contact_share"]
        lines.append(f"| {WINDOW_TITLES[name]} | {iv} | {p['duration']:.3f} | "
                     f"{'n/a' if share is None or share != share else f'{share:.0%}'} | "
                     f"{_g(p['task_tracking_rms'], 1e3)} | {_f(p['force_mean'])} | "
                     f"{_f(p['force_rms_error'])} |")
    return "\n".join(lines)


def _value(v):
    return repr(v) if isinstance(v, float) else ("" if v is None else v)


def write_runs_csv(path: Path, runs) -> None:
    """``njoint_metrics.csv``: one row per arm run, the shared metric names, and whether
    it meets the criterion (:mod:`.verdict`)."""
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow([*RUN_FIELDS, *COLUMNS.values(), "meets_criterion"])
        for r in runs:
            cols = (r.metrics.columns() if r.metrics is not None
                    else dict.fromkeys(COLUMNS.values()))
            w.writerow([_value(v) for v in (r.name, r.controller, r.case, r.status,
                                            r.bit_exact, r.diverged_at, r.note,
                                            *cols.values(),
                                            verdict.passes(r.metrics, r.bit_exact))])


def write_phi_csv(path: Path, rows: Sequence) -> None:
    """``njoint_phi_sweep.csv``: one row per φ (rad/s), the shared metric names, whether it
    meets the criterion and the items it misses."""
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["phi_radps", "diverged_at_s", *COLUMNS.values(), "meets_criterion",
                    "misses", "wall_time_s"])
        for r in rows:
            cols = (r.metrics.columns() if r.metrics is not None
                    else dict.fromkeys(COLUMNS.values()))
            misses = ("; ".join(c.label for c in verdict.missed(r.metrics))
                      if r.metrics is not None else "")
            w.writerow([_value(v) for v in (r.phi, r.diverged_at, *cols.values(), r.ok,
                                            misses, round(r.wall, 2))])


def phi_table(rows: Sequence) -> str:
    """The sweep as Markdown: one row per φ."""
    lines = ["| φ (rad/s) | tips (mm) | held force mean ± std (N) | held contact fraction "
             "| tip-force error onset / held (% of held force) | criterion |",
             "|---|---|---|---|---|---|"]
    for r in rows:
        m = r.metrics
        onset = relative_to_held(m.f_e_error_onset, m.hold_force_mean)
        held = relative_to_held(m.f_e_error_held, m.hold_force_mean)
        lines.append(f"| {r.phi:g} | {_g(m.task_tracking_rms, 1e3)} | {_f(m.hold_force_mean)} "
                     f"± {_f(m.hold_force_std)} | {_f(m.hold_contact_fraction)} | "
                     f"{_g(onset, 100, 4)} / {_g(held, 100, 4)} | "
                     + ("holds" if r.ok else "; ".join(
                         f"✗ {c.label}" for c in verdict.missed(m))
                        if r.diverged_at is None else f"diverges at {r.diverged_at:.3f} s")
                     + " |")
    return "\n".join(lines)
