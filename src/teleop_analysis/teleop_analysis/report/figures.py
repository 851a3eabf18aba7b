"""The report's time-domain figures (matplotlib, Agg): they only draw the result objects.

The sweeps are drawn by :mod:`.sweep_figures`, the transparency Bode plot by :mod:`.bode`.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .metrics import WINDOW_TITLES, peak_deviation
from ..cases import case_label
from .plan import BASELINE, PROPOSED, Plan
from .results import ReportRuns, RunOutcome
from .verdicts import THRESHOLDS
from .figure_common import DPI, delay_text, plt_agg

WINDOW_COLORS = {"contact_onset": "#f6d7b0", "held_contact": "0.88", "release": "#cfe3f3"}


def shade_windows(ax, r: RunOutcome, label: bool = True) -> None:
    """The contact windows of a run as coloured spans (free motion stays white)."""
    w = r.windows
    if w is None:
        return
    for name, color in WINDOW_COLORS.items():
        for i, (a, b) in enumerate(w.intervals(name)):
            ax.axvspan(a, b, color=color, zorder=0,
                       label=WINDOW_TITLES[name] if (label and i == 0) else None)


def fig3(r: RunOutcome, path: Path, x_w: float) -> None:
    plt = plt_agg()
    c = r.traj.table()
    fig, ax = plt.subplots(figsize=(8, 3.8), constrained_layout=True)
    shade_windows(ax, r)
    ax.plot(c["t"], c["x_d"], "k:", lw=1, label="desired $x_d$")
    ax.plot(c["t"], c["x_m"], lw=1.3, label="master $x_m$")
    ax.plot(c["t"], c["x_s"], lw=1.3, label="slave $x_s$")
    ax.axhline(x_w, color="r", ls="--", lw=0.8, label=f"wall $x_w$ = {x_w:g} rad")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("position (rad)")
    ax.set_title(f"Fig. 3 — master and slave position ({r.spec.case} case, sliding-mode "
                 f"controller, {delay_text(r)})", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", fontsize=7.5, ncol=2)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def case_styles(cases, reference: str) -> dict[str, dict]:
    dashes = ["--", "-.", ":", (0, (5, 1, 1, 1))]
    out, i = {}, 0
    for case in cases:
        if case == reference:
            out[case] = dict(lw=2.2, color="C0")
        else:
            out[case] = dict(lw=1.2, color=f"C{i + 1}", ls=dashes[i % len(dashes)])
            i += 1
    return out


def fig_cases(runs: dict[str, RunOutcome], path: Path, x_w: float, title: str,
              dev_ylim: float, scales: dict[str, dict], reference: str) -> None:
    """Slave position of every case superposed (top), and its difference from the reference
    case (bottom); SCALES: each case's Table 2 scales (legend labels)."""
    plt = plt_agg()
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(8, 5.6), sharex=True,
                                  gridspec_kw={"height_ratios": [2, 1.2]},
                                  constrained_layout=True)
    nominal = runs.get(reference)
    if nominal is not None and nominal.traj is not None:
        shade_windows(ax, nominal)
        shade_windows(ax2, nominal, label=False)
        ax.plot(nominal.traj.column("t"), nominal.traj.column("x_d"), "k:", lw=1,
                label="desired $x_d$")
    styles = case_styles(scales, reference)
    x_nom = nominal.traj.column("x_s") if nominal is not None and nominal.traj else None
    for case in scales:
        r = runs.get(case)
        if r is None or r.traj is None:
            continue
        t, x_s = r.traj.column("t"), r.traj.column("x_s")
        lab = case_label(case, scales[case]) + (
            f" — diverged at {r.diverged_at:.2f} s" if r.diverged else "")
        ax.plot(t, x_s, label=lab, **styles[case])
        if x_nom is not None and case != reference:
            n = min(len(x_s), len(x_nom))
            ax2.plot(t[:n], x_s[:n] - x_nom[:n], label=f"{case} − {reference}",
                     **styles[case])
        if r.diverged:
            ax.plot([t[-1]], [np.clip(x_s[-1], *ax.get_ylim())], "rx", ms=9)
    ax.axhline(x_w, color="r", ls="--", lw=0.8, label=f"wall $x_w$ = {x_w:g} rad")
    ax.set_ylabel("slave position $x_s$ (rad)")
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", fontsize=7, ncol=2)
    ax2.axhline(0, color="k", lw=0.6)
    ax2.set_ylim(-dev_ylim, dev_ylim)
    ax2.set_ylabel(f"$x_s$ − {reference} $x_s$ (rad)")
    ax2.set_xlabel("time (s)")
    ax2.grid(alpha=0.3)
    ax2.legend(loc="upper left", fontsize=7.5)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def zoom_window(t: np.ndarray, scenario) -> tuple[float, float]:
    """One second in the middle of the hold phase if the run has one, else of the run."""
    path = scenario.path
    lo, hi = path.t_rise + path.rise_time, path.t_fall
    end = float(t[-1]) if len(t) else 0.0
    mid = (lo + hi) / 2 if hi <= end and hi > lo else end / 2
    half = min(0.5, end / 4) if end > 0 else 0.5
    return mid - half, mid + half


def fig6(r: RunOutcome, path: Path) -> None:
    plt = plt_agg()
    c = r.traj.table()
    t = c["t"]
    a, b = zoom_window(t, r.scenario)
    z = (t >= a) & (t <= b)
    fig, axes = plt.subplots(2, 2, figsize=(9, 5.6), constrained_layout=True,
                             gridspec_kw={"width_ratios": [2.2, 1]})
    for row, (f, fh, name) in enumerate([("f_h", "f_h_hat", "operator force"),
                                          ("f_e", "f_e_hat", "environment force")]):
        for col, mask in enumerate([slice(None), z]):
            ax = axes[row, col]
            if col == 0:
                shade_windows(ax, r, label=(row == 0))
                ax.axvspan(a, b, fill=False, ec="0.3", ls=":", lw=0.8)
            ax.plot(t[mask], c[f][mask], lw=1.0, color="C0", label=f"true ${f}$")
            ax.plot(t[mask], c[fh][mask], lw=1.4, ls="--", color="C3",
                    label=rf"estimate $\hat f_{f[-1]}$")
            ax.set_ylabel(f"{name} (N·m)")
            ax.grid(alpha=0.3)
            if row == 1:
                ax.set_xlabel("time (s)")
            if col == 0:
                ax.legend(loc="upper left", fontsize=7)
                ax.set_title(f"${f}$ and its estimate, whole run", fontsize=9)
            else:
                ax.set_title(f"zoom {a:.2f}–{b:.2f} s", fontsize=9)
    fig.suptitle(f"Fig. 6 — force estimation ({r.spec.case} case, {r.spec.controller} "
                 f"controller, {delay_text(r)})", fontsize=10)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def fig_contact(plan: Plan, runs: ReportRuns, path: Path) -> None:
    """The contact force at first contact and at release, every case, both controllers."""
    plt = plt_agg()
    fig, axes = plt.subplots(2, 2, figsize=(9, 5.4), constrained_layout=True, sharey=True)
    styles = case_styles(plan.cases, plan.reference)
    for row, ctrl in enumerate((BASELINE, PROPOSED)):
        ref = runs.matrix.get((plan.reference, ctrl))
        w = ref.windows if ref is not None else None
        spans = [None, None]
        if w is not None and np.isfinite(w.first_contact):
            spans[0] = (w.first_contact - 0.3, w.first_contact + 1.2)
        if w is not None and np.isfinite(w.last_release):
            spans[1] = (w.last_release - 0.7, w.last_release + 0.5)
        for col, span in enumerate(spans):
            ax = axes[row, col]
            for case in plan.cases:
                r = runs.matrix.get((case, ctrl))
                if r is None or r.traj is None or span is None:
                    continue
                t, f_e = r.traj.column("t"), r.traj.column("f_e")
                m = (t >= span[0]) & (t <= span[1])
                ax.plot(t[m], f_e[m], label=f"{case}: {r.value('contact_onsets'):.0f} "
                        "onset(s)" if col == 0 else case, **styles[case])
            ax.set_title(f"{ctrl}: {'first contact' if col == 0 else 'release'}", fontsize=9)
            ax.grid(alpha=0.3)
            ax.set_xlabel("time (s)")
            ax.set_ylabel("$f_e$ (N·m)")
            if ax.get_legend_handles_labels()[0]:
                ax.legend(fontsize=7, loc="upper left")
    fig.suptitle("Contact transients: the wall force at first contact and at release "
                 "(Table 2 cases)", fontsize=10)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def draw_figures(plan: Plan, runs: ReportRuns, out: Path, comparisons: dict) -> dict[str, str]:
    """Every figure the runs allow; returns {key: file name} of those drawn."""
    from .bode import fig_transparency
    from .sweep_figures import fig_phi, fig_sweep
    x_w = plan.base.wall.x_w
    figures: dict[str, str] = {}
    nom = runs.matrix.get((plan.reference, PROPOSED))
    if nom is not None and nom.traj is not None:
        fig3(nom, out / "fig3.png", x_w)
        fig6(nom, out / "fig6.png")
        figures["fig3"], figures["fig6"] = "fig3.png", "fig6.png"
    refs = {c: r.traj.column("x_s") for (case, c), r in runs.matrix.items()
            if case == plan.reference and r.traj is not None}
    peak = peak_deviation((r.traj.column("x_s"), refs[r.spec.controller])
                          for r in runs.matrix.values()
                          if r.traj is not None and r.spec.controller in refs)
    dev_ylim = max(peak * 1.15, THRESHOLDS["tracking"] * abs(x_w) * 0.5, 1e-3)
    for key, ctrl, ttl in (("fig4", BASELINE, "impedance controller"),
                           ("fig5", PROPOSED, "sliding-mode controller")):
        cases = {case: runs.matrix[(case, ctrl)] for case in plan.cases
                 if (case, ctrl) in runs.matrix}
        if any(r.traj is not None for r in cases.values()):
            ref = cases.get(plan.reference) or next(iter(cases.values()))
            fig_cases(cases, out / f"{key}.png", x_w,
                      f"{'Fig. 4' if key == 'fig4' else 'Fig. 5'} — slave position, "
                      f"{ttl}, Table 2 cases ({delay_text(ref)})", dev_ylim,
                      plan.case_scales, plan.reference)
            figures[key] = f"{key}.png"
    if any(r.traj is not None for r in runs.matrix.values()):
        fig_contact(plan, runs, out / "contact.png")
        figures["contact"] = "contact.png"
    if runs.sweep:
        fig_sweep(runs.sweep, out / "sweep.png", x_w, plan.controllers)
        figures["sweep"] = "sweep.png"
    if runs.phis:
        phi_m, phi_s = plan.base_phi
        fig_phi(runs.phis, out / "phi_sweep.png", x_w,
                runs.matrix.get((plan.reference, BASELINE)), phi_m if phi_m == phi_s else None)
        figures["phi_sweep"] = "phi_sweep.png"
    if comparisons:
        fig_transparency(runs, comparisons, out / "transparency.png")
        figures["transparency"] = "transparency.png"
    return figures
