"""The comparison's figures (matplotlib, Agg): one overlay per delay, metrics against the
delay, the energy balance, the transparency Bode."""
from __future__ import annotations

import math
from pathlib import Path
from collections.abc import Mapping, Sequence

import numpy as np

DPI = 90
COLORS = {"impedance": "tab:blue", "smc": "tab:orange", "wave": "tab:green",
          "tdpa": "tab:red", "pd": "tab:purple"}


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def color(controller: str) -> str:
    return COLORS.get(controller, "tab:gray")


def rt_label(round_trip_ms: float) -> str:
    return "0 ms (1 sample each way)" if round_trip_ms == 0 else f"{round_trip_ms:g} ms"


def overlay(results: Sequence, path: Path, title: str, x_w: float) -> None:
    """x_m (dashed), x_s; f_e; the displayed force: every controller of one delay."""
    plt = _plt()
    fig, ax = plt.subplots(3, 1, figsize=(10, 9.5), sharex=True, constrained_layout=True)
    for r in results:
        o, c = r.overlay, color(r.spec.controller)
        if not o:
            continue
        lab = r.spec.controller + (" (diverged)" if r.measures and r.measures.diverged else "")
        wide = 2.2 if r.spec.controller == "impedance" else 1.2   # else hidden under others
        ax[0].plot(o["t"], o["x_m"], "--", color=c, lw=0.9)
        ax[0].plot(o["t"], o["x_s"], "-", color=c, lw=wide, label=lab)
        ax[1].plot(o["t"], o["f_e"], "-", color=c, lw=1.0, label=lab)
        ax[2].plot(o["t"], o["f_disp"], "-", color=c, lw=1.0, label=lab)
    ax[0].axhline(x_w, color="k", lw=0.6, ls=":")
    ax[0].set_ylabel("position (rad)\nx_s solid, x_m dashed")
    ax[1].set_ylabel("f_e, environment (N·m)")
    ax[2].set_ylabel("displayed force (N·m)")
    ax[2].set_xlabel("t (s)")
    for a in ax:
        a.grid(alpha=0.3)
    ax[0].legend(ncol=5, fontsize=8, loc="upper left")
    _clip_forces(ax[1:], results)
    ax[0].set_title(title)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def _clip_forces(axes, results) -> None:
    """Keep a diverging run from flattening the others: limit each force axis to the range
    of the runs that did not diverge."""
    ok = [r.overlay for r in results if r.overlay and r.measures and not r.measures.diverged]
    for a, key in zip(axes, ("f_e", "f_disp")):
        if not ok:
            continue
        hi = max(float(np.nanmax(o[key])) for o in ok)
        lo = min(float(np.nanmin(o[key])) for o in ok)
        span = max(hi - lo, 1.0)
        a.set_ylim(lo - 0.08 * span, hi + 0.08 * span)


METRICS = (("tracking_rms", "free-motion tracking RMS (rad)", "log"),
           ("hold_force_mean", "hold force mean (N·m)", "linear"),
           ("held_force_cv", "held-contact force std / mean (floored at 1e-6)", "log"),
           ("force_error_rms", "RMS f_h − f_e^T, hold (N·m)", "log"),
           ("peak_penetration", "peak penetration (rad)", "log"),
           ("drift", "|drift| at rest, x_m − x_s (rad)", "log"))


def metrics_vs_delay(sweep: Mapping[tuple[str, float], object], controllers: Sequence[str],
                     delays: Sequence[float], path: Path) -> None:
    plt = _plt()
    fig, axes = plt.subplots(2, 3, figsize=(13, 7), constrained_layout=True)
    xs = [max(d, 2.0) for d in delays]           # "0" is a 2 ms round trip
    for (key, label, scale), a in zip(METRICS, axes.flat):
        for c in controllers:
            ys = []
            for d in delays:
                r = sweep.get((c, d))
                v = getattr(r.measures, key) if r is not None and r.measures else math.nan
                ys.append(abs(v) if key == "drift" else v)
            ys = np.array(ys, float)
            if key == "held_force_cv":
                ys = np.maximum(ys, 1e-6)
            if scale == "log":
                ys = np.where(ys > 0, ys, np.nan)
            a.plot(xs, ys, "o-", color=color(c), label=c)
        a.set_xscale("log")
        a.set_yscale(scale)
        a.set_xlabel("round trip (ms; 0 plotted at 2 ms)")
        a.set_title(label, fontsize=10)
        a.grid(alpha=0.3, which="both")
    axes.flat[0].legend(fontsize=8)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def energy(panels: Sequence[tuple[str, Sequence]], path: Path) -> None:
    """The network energy E(t) per controller, one panel per (title, results)."""
    plt = _plt()
    fig, axes = plt.subplots(len(panels), 1, figsize=(10, 3.6 * len(panels)),
                             constrained_layout=True, squeeze=False)
    for (title, results), a in zip(panels, axes[:, 0]):
        for r in results:
            if r.overlay:
                a.plot(r.overlay["t"], r.overlay["energy"], color=color(r.spec.controller),
                       label=r.spec.controller)
        a.axhline(0.0, color="k", lw=0.6)
        a.set_yscale("symlog", linthresh=0.01)
        a.set_ylabel("E absorbed by controllers\n+ channel (J)")
        a.set_title(title, fontsize=10)
        a.grid(alpha=0.3)
        a.legend(ncol=5, fontsize=8)
    axes[-1, 0].set_xlabel("t (s)")
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def bode(groups: Sequence[tuple[str, Sequence]], path: Path) -> None:
    """|Z_t/Z_e| (dB), its phase and the coherence γ², one column per (title, Bode results);
    tones with γ² < COHERENCE_MIN are open markers (not read)."""
    from ..h1 import COHERENCE_MIN
    plt = _plt()
    fig, axes = plt.subplots(3, len(groups), figsize=(5.5 * len(groups), 8.5),
                             constrained_layout=True, squeeze=False, sharex=True,
                             gridspec_kw={"height_ratios": [2, 1.5, 1]})
    for j, (title, items) in enumerate(groups):
        for b in items:
            if not np.all(np.isfinite(b.z_t)):
                continue
            r, ok, col = b.ratio, b.coherent, color(b.controller)
            ls = "-" if b.in_contact else ":"
            lab = b.controller + ("" if b.in_contact else " (contact lost)")
            db, deg = 20 * np.log10(np.abs(r)), np.degrees(np.angle(r))
            axes[0, j].semilogx(b.hz, db, ls, color=col, lw=0.8, label=lab)
            axes[1, j].semilogx(b.hz, deg, ls, color=col, lw=0.8)
            for a, y in ((axes[0, j], db), (axes[1, j], deg)):
                a.semilogx(b.hz[ok], y[ok], "o", color=col)
                a.semilogx(b.hz[~ok], y[~ok], "o", color=col, mfc="none")
            axes[2, j].semilogx(b.hz, b.coherence, "o" + ls, color=col, ms=4)
        axes[0, j].axhline(0.0, color="k", lw=0.6)
        axes[1, j].axhline(0.0, color="k", lw=0.6)
        axes[2, j].axhline(COHERENCE_MIN, color="k", ls="--", lw=0.7)
        axes[0, j].set_title(title, fontsize=10)
        axes[0, j].set_ylabel("|Z_t / Z_e| (dB)")
        axes[1, j].set_ylabel("∠ Z_t / Z_e (deg)")
        axes[2, j].set_ylabel(f"γ² (open: < {COHERENCE_MIN:g})")
        axes[2, j].set_ylim(-0.02, 1.02)
        axes[2, j].set_xlabel("frequency (Hz)")
        for a in axes[:, j]:
            a.grid(alpha=0.3, which="both")
        axes[0, j].legend(fontsize=8)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
