"""The sweeps' figures: the verdicts' metrics against the delay and against φ (Agg)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .figure_common import DPI, delay_text, legend_unique, plt_agg
from .plan import BASELINE, PROPOSED
from .results import RunOutcome
from .text import ms
from .verdicts import THRESHOLDS


def _value(key: str):
    return lambda r: r.value(key)


def _log_ticks(ax, ticks, fontsize=None, rotation=0) -> None:
    from matplotlib.ticker import FixedLocator, NullLocator
    ax.set_xscale("log")
    ax.xaxis.set_major_locator(FixedLocator(ticks))
    ax.xaxis.set_minor_locator(NullLocator())
    ax.set_xticklabels([ms(d) for d in ticks], fontsize=fontsize, rotation=rotation)
    if ticks:
        ax.set_xlim(min(ticks) / 1.3, max(ticks) * 1.3)


def _missing(ax, xs: np.ndarray, ys: np.ndarray, color: str) -> None:
    """Points without a value (e.g. a force that never settles) as crosses at the top."""
    bad = ~np.isfinite(ys)
    if bad.any():
        top = ax.get_ylim()[1]
        ax.plot(xs[bad], np.full(bad.sum(), top * 0.95), "x", color=color, ms=8, mew=1.5,
                label="no value (never settles)", clip_on=False)


def _finish_y(ax, index: int, top: float | None = None) -> None:
    if index == 0:
        ax.set_yscale("log")
    else:
        ax.set_ylim(0, top)


def _panels(x_w: float):
    """(series [(value, label suffix, line style)], y label, threshold, title) per panel;
    the first one (tracking) on a log axis."""
    return [
        ([(_value("tracking_rms_free_motion_rad"), "", "-")],
         "tracking RMS, free motion (rad, log)", THRESHOLDS["tracking"] * abs(x_w),
         "free-motion tracking (claim 1)"),
        ([(_value("held_contact_fraction"), "", "-")], "in contact, held window (–)",
         THRESHOLDS["contact_kept"], "sustained contact (claims 3, 4)"),
        ([(_value("settling_time_s"), "", "-")], "settling time of the contact force (s)",
         None, "settling (claims 3, 4; missing: never settles)"),
        ([(_value("f_h_rel_error"), ": $f_h$", "-"), (_value("f_e_rel_error"), ": $f_e$", ":")],
         r"RMS($f - \hat{f}$) / RMS($f$) (–)", THRESHOLDS["estimation"],
         "force estimation (claim 5)"),
    ]


def fig_sweep(sweep: dict[tuple[str, float], RunOutcome], path: Path, x_w: float,
              controllers) -> None:
    """The delay sweep: the verdicts' metrics against T1 = T2 (log axis), per controller."""
    plt = plt_agg()
    fig, axes = plt.subplots(2, 2, figsize=(9, 6), constrained_layout=True)
    markers = "osD^v<>"
    delays = sorted({d for _, d in sweep})
    for idx, (ax, (series, ylabel, limit, title)) in enumerate(zip(axes.flat, _panels(x_w))):
        pending = []
        for i, ctrl in enumerate(controllers):
            pts = sorted((d, r) for (c, d), r in sweep.items() if c == ctrl and r.ok)
            if not pts:
                continue
            ds = np.array([d for d, _ in pts])
            div = np.array([r.diverged for _, r in pts])
            for fn, suffix, ls in series:
                ys = np.array([fn(r) for _, r in pts], dtype=float)
                ax.plot(ds, ys, ls=ls, ms=5, label=f"{ctrl}{suffix}", color=f"C{i}",
                        marker=markers[i % len(markers)])
                if div.any():
                    ax.plot(ds[div], ys[div], "x", color="red", ms=11, mew=2,
                            label="diverged run")
                pending.append((ds, ys, f"C{i}"))
        if limit is not None:
            ax.axhline(limit, color="k", ls="--", lw=0.8, label="verdict threshold")
        _log_ticks(ax, delays)
        _finish_y(ax, idx, None if idx == 0 else ax.get_ylim()[1] * 1.15)
        for ds, ys, color in pending:
            _missing(ax, ds, ys, color)
        ax.set_xlabel("delay T1 = T2 (ms)")
        ax.set_ylabel(ylabel, fontsize=8.5)
        ax.set_title(title, fontsize=9)
        ax.grid(alpha=0.3)
        legend_unique(ax, fontsize=7, loc="best")
    fig.suptitle("Delay sweep (nominal case): the verdicts' metrics against T1 = T2",
                 fontsize=10)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def fig_phi(phis: dict[float, RunOutcome], path: Path, x_w: float,
            reference: RunOutcome | None = None, assumed: float | None = None) -> None:
    """The boundary-layer sweep: the verdicts' metrics against φ_m = φ_s (log axis), with the
    thresholds; REFERENCE (the baseline controller's nominal run) as a grey line, the
    scenario's own φ (ASSUMED) as a vertical line."""
    plt = plt_agg()
    fig, axes = plt.subplots(2, 2, figsize=(9, 6), constrained_layout=True)
    pts = sorted((p, r) for p, r in phis.items() if r.ok)
    xs = np.array([p for p, _ in pts], dtype=float)
    div = np.array([r.diverged for _, r in pts], dtype=bool)
    ticks = [p for p, _ in pts] or [1.0]
    for idx, (ax, (series, ylabel, limit, title)) in enumerate(zip(axes.flat, _panels(x_w))):
        top, pending = limit or 0.0, []
        for fn, suffix, ls in series:
            ys = np.array([fn(r) for _, r in pts], dtype=float)
            if np.isfinite(ys).any():
                top = max(top, float(np.nanmax(ys)))
            ax.plot(xs, ys, ls=ls, marker="s", ms=5, color="C1", label=PROPOSED + suffix)
            pending.append(ys)
            if div.any():
                ax.plot(xs[div], ys[div], "x", color="red", ms=11, mew=2, label="diverged run")
            if reference is not None and reference.ok:
                ax.axhline(fn(reference), color="0.55", ls=ls, lw=1.0,
                           label=f"{BASELINE}{suffix} (nominal, no φ)")
        if limit is not None:
            ax.axhline(limit, color="k", ls="--", lw=0.8, label="verdict threshold")
        if assumed is not None:
            ax.axvline(assumed, color="C3", ls=":", lw=1.0,
                       label=f"assumed φ = {ms(assumed)} rad/s")
        _log_ticks(ax, ticks, fontsize=7.5, rotation=60)
        _finish_y(ax, idx, 1.7 * top if top > 0 else None)    # room for the legend
        for ys in pending:
            _missing(ax, xs, ys, "C1")
        ax.set_xlabel(r"boundary layer $\varphi_m = \varphi_s$ (rad/s)")
        ax.set_ylabel(ylabel, fontsize=8.5)
        ax.set_title(title, fontsize=9)
        ax.grid(alpha=0.3)
        legend_unique(ax, fontsize=6.5, loc="upper right")
    ref = pts[0][1] if pts else None
    fig.suptitle("Sensitivity to the sliding-mode boundary layer (nominal case, smc"
                 + (f", {delay_text(ref)}" if ref is not None else "") + ")", fontsize=10)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
