"""Writing the report directory's tables: every CSV (full precision) and its Markdown view."""
from __future__ import annotations

from pathlib import Path

from .metrics import WINDOW_TITLES
from .tables import (CONTACT_COLUMNS, IDENTITY, MD_PHI, MD_SHORT, METRICS_COLUMNS,
                     RESIDUAL_COLUMNS, STABILITY_MD, TRANSPARENCY_MD, WINDOW_COLUMNS,
                     dict_table, markdown_table, matrix_runs, robustness_rows, stability_rows,
                     transparency_rows, write_csv, write_dicts)

FOOT = "\n\nSee REPORT.md for the definitions and the verdicts.\n"


def _md(path: Path, title: str, body: str) -> None:
    path.write_text(f"# {title}\n\n{body}{FOOT}")


def write_tables(out: Path, plan, runs, comparisons: dict, default_label: str) -> None:
    """metrics, windows, contact, impedance (Table 2 runs), robustness, sweep, phi_sweep,
    stability and transparency, each as .csv and .md; ablation (the observer ablation's
    runs) as .csv."""
    t2 = matrix_runs(runs, plan.controllers, plan.cases)
    sweep = [runs.sweep[k] for k in sorted(runs.sweep)]
    phis = [runs.phis[p] for p in sorted(runs.phis)]
    ident = IDENTITY
    write_csv(out / "metrics.csv", t2, METRICS_COLUMNS)
    write_csv(out / "sweep.csv", sweep, METRICS_COLUMNS)
    write_csv(out / "phi_sweep.csv", phis, METRICS_COLUMNS)
    ablation = [runs.ablation[k] for k in sorted(runs.ablation)]
    write_csv(out / "ablation.csv", ablation, METRICS_COLUMNS)
    write_csv(out / "windows.csv", t2, ident + WINDOW_COLUMNS)
    write_csv(out / "contact.csv", t2, ident + CONTACT_COLUMNS)
    write_csv(out / "impedance.csv", t2, ident + RESIDUAL_COLUMNS)
    _md(out / "metrics.md", "Metrics: Table 2 cases × controllers", markdown_table(t2, MD_SHORT))
    _md(out / "windows.md", "Phase windows (Table 2 runs)",
        markdown_table(t2, ident[:3] + WINDOW_COLUMNS))
    _md(out / "contact.md", "Contact events (Table 2 runs)",
        markdown_table(t2, ident[:3] + CONTACT_COLUMNS))
    _md(out / "impedance.md", "Target-impedance residuals, RMS per window (Table 2 runs)",
        markdown_table(t2, ident[:3] + RESIDUAL_COLUMNS))
    _md(out / "sweep.md", "Delay sweep (nominal case, T1 = T2)", markdown_table(sweep, MD_SHORT))
    _md(out / "phi_sweep.md", f"Boundary-layer sweep (nominal case, smc, {default_label}, "
        "φ_m = φ_s)", markdown_table(phis, MD_PHI))
    rob = robustness_rows(runs, plan.cases, plan.reference)
    write_dicts(out / "robustness.csv", rob)
    stab = stability_rows(plan.findings)
    write_dicts(out / "stability.csv", stab)
    _md(out / "stability.md", "Absolute stability (Llewellyn), both forms",
        dict_table(stab, STABILITY_MD) if stab else "(no analysis)")
    trans = transparency_rows(runs, comparisons)
    write_dicts(out / "transparency.csv", trans)
    _md(out / "transparency.md", "Transparency: Z_t measured (H1) and analytic, per line",
        dict_table(trans, TRANSPARENCY_MD) if trans else "No excitation run.")


__all__ = ["write_tables", "WINDOW_TITLES"]
