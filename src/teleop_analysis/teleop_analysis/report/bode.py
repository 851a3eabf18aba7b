"""The transparency figure: Bode plots of Z_t (measured and analytic) and Z_e (Agg)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .figure_common import DPI, delay_text, legend_unique, plt_agg
from .plan import EXCITATION_CONDITIONS
from .results import ReportRuns
from ..h1 import COHERENCE_MIN
from .transparency import analytic_for, environment

TITLES = {"free_space": "free space ($Z_e = 0$)", "wall": "against the wall"}


def _target(scenario, omega: np.ndarray) -> np.ndarray:
    """The master's target impedance Z_m = m̄ s + c̄ + k̄/s (what the ideal loop gives)."""
    i = scenario.values["master"]["impedance"]
    s = 1j * omega
    return i["m_bar"] * s + i["c_bar"] + i["k_bar"] / s


def _phases(analytic: np.ndarray, dense_w: np.ndarray, measured: np.ndarray,
            w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unwrapped analytic phase (°) and the measured ones on the same branch (nearest)."""
    ph = np.degrees(np.unwrap(np.angle(analytic)))
    ref = np.interp(w, dense_w, ph)
    meas = np.degrees(np.angle(measured))
    return ph, meas + 360.0 * np.round((ref - meas) / 360.0)


def fig_transparency(runs: ReportRuns, comparisons: dict, path: Path) -> None:
    """|Z| (top), phase (middle) and coherence (bottom), free space and wall side by side."""
    plt = plt_agg()
    from matplotlib.ticker import NullFormatter
    fig, axes = plt.subplots(3, 2, figsize=(10, 7.6), sharex=True, constrained_layout=True,
                             gridspec_kw={"height_ratios": [2.2, 1.4, 0.9]})
    ctrls = sorted({c for c, _ in runs.excitation})
    some = None
    for col, cond in enumerate(EXCITATION_CONDITIONS):
        mag, ph, coh = axes[:, col]
        for i, ctrl in enumerate(ctrls):
            r = runs.excitation.get((ctrl, cond))
            cmp = comparisons.get((ctrl, cond))
            if r is None or cmp is None:
                continue
            some = r
            w = cmp.omega
            dense = np.geomspace(w[0], w[-1], 400)
            an = analytic_for(r.scenario, cond, dense)
            color = f"C{i}"
            mag.loglog(dense, np.abs(an), color=color, lw=1.2, label=f"{ctrl}: analytic $Z_t$")
            mag.loglog(w, np.abs(cmp.measured), "o", color=color, ms=4, mfc="none",
                       label=f"{ctrl}: measured $Z_t$")
            p_an, p_meas = _phases(an, dense, cmp.measured, w)
            ph.semilogx(dense, p_an, color=color, lw=1.2)
            ph.semilogx(w, p_meas, "o", color=color, ms=4, mfc="none")
            coh.semilogx(w, r.transparency.zt.coherence, "o-", color=color, ms=3, lw=0.8,
                         label=f"{ctrl}: $\\gamma^2$ of $Z_t$")
            if col == 1 and r.transparency.ze is not None and i == 0:
                ze = r.transparency.ze
                mag.loglog(dense, np.abs(environment(r.scenario, cond, dense)), "k--", lw=1.0,
                           label="wall model $Z_e$")
                mag.loglog(ze.omega, np.abs(ze.H), "k+", ms=6, label="measured $Z_e$")
                ph.semilogx(ze.omega, ze.phase_deg, "k+", ms=6)
            if col == 0 and i == 0:
                mag.loglog(dense, np.abs(_target(r.scenario, dense)), ":", color="0.5",
                           lw=1.2, label="master target $Z_m$")
        coh.axhline(COHERENCE_MIN, color="k", ls="--", lw=0.7, label=f"$\\gamma^2$ = "
                    f"{COHERENCE_MIN:g}")
        mag.set_title(TITLES[cond], fontsize=9.5)
        mag.set_ylabel("|Z| (N·m·s/rad)")
        ph.set_ylabel("phase (°)")
        coh.set_ylabel("$\\gamma^2$")
        coh.set_ylim(min(0.9, coh.get_ylim()[0]), 1.005)
        coh.set_xlabel("ω (rad/s)")
        for ax in (mag, ph, coh):
            ax.grid(alpha=0.3, which="both")
            ax.xaxis.set_minor_formatter(NullFormatter())
        legend_unique(mag, fontsize=7, loc="best")
        legend_unique(coh, fontsize=6.5, loc="lower left")
    fig.suptitle("Transparency: the impedance the operator feels, $Z_t = F_h/V_m$"
                 + (f" ({delay_text(some)})" if some is not None else "")
                 + "\nH1 estimates (markers; one-period rectangular windows) and the derived "
                 "loop (lines)", fontsize=10)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
