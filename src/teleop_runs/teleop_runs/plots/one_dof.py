"""A figure of one run: positions, forces with their estimates, torques, sliding variables."""
from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from teleop_scenario.config import Scenario


def contact_intervals(t: np.ndarray, f_e: np.ndarray) -> list[tuple[float, float]]:
    """[(start, end)] of the intervals where the slave touches the wall (f_e > 0)."""
    inside = np.concatenate([[False], f_e > 0.0, [False]])
    edges = np.flatnonzero(np.diff(inside.astype(int)))
    return [(float(t[a]), float(t[min(b, len(t)) - 1])) for a, b in zip(edges[::2], edges[1::2])]


def plot_run(cols: Mapping[str, np.ndarray], scenario: Scenario, out: str,
             title: str = "") -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = cols["t"]
    fig, ax = plt.subplots(4, 1, figsize=(9, 10), sharex=True, constrained_layout=True)
    for a, b in contact_intervals(t, cols["f_e"]):
        for axis in ax:
            axis.axvspan(a, b, color="0.9", zorder=0)
    ax[0].plot(t, cols["x_d"], "k:", lw=1, label="desired $x_d$")
    ax[0].plot(t, cols["x_m"], label="master $x_m$")
    ax[0].plot(t, cols["x_s"], label="slave $x_s$")
    ax[0].axhline(scenario.wall.x_w, color="r", lw=0.8, ls="--", label="wall")
    ax[0].set_ylabel("position (rad)")
    ax[1].plot(t, cols["f_h"], label="$f_h$ (true)")
    ax[1].plot(t, cols["f_h_hat"], "--", label=r"$\hat f_h$")
    ax[1].plot(t, cols["f_e"], label="$f_e$ (true)")
    ax[1].plot(t, cols["f_e_hat"], "--", label=r"$\hat f_e$")
    ax[1].set_ylabel("force (N·m)")
    ax[2].plot(t, cols["tau_m"], label=r"$\tau_m$")
    ax[2].plot(t, cols["tau_s"], label=r"$\tau_s$")
    ax[2].set_ylabel("torque (N·m)")
    ax[3].plot(t, cols["s_m"], label="$s_m$")
    ax[3].plot(t, cols["s_s"], label="$s_s$")
    ax[3].set_ylabel("sliding variable (rad/s)")
    ax[3].set_xlabel("time (s)")
    for axis in ax:
        axis.legend(loc="upper right", fontsize=8, ncol=2)
        axis.grid(alpha=0.3)
    if title:
        ax[0].set_title(title + " (grey: wall contact)")
    fig.savefig(out, dpi=90)
    plt.close(fig)
