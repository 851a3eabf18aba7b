"""The 2-DOF experiment's figures: the tips' paths and the contact forces (matplotlib, Agg)."""
from __future__ import annotations

from pathlib import Path

import numpy as np


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def fig_paths(runs, path: Path, wall) -> None:
    """The tips' paths, master against slave, one panel per run (runs with ``cols``)."""
    plt = _plt()
    fig, axes = plt.subplots(1, len(runs), figsize=(5 * len(runs), 4.6), squeeze=False,
                             constrained_layout=True)
    for ax, r in zip(axes[0], runs):
        c = r.cols
        ax.plot(c["p_d_x"], c["p_d_y"], "k:", lw=1, label="operator's target $p_d$")
        ax.plot(c["p_m_x"], c["p_m_y"], lw=1.2, label="master tip")
        ax.plot(c["p_s_x"], c["p_s_y"], "--", lw=1.2, label="slave tip")
        ax.axvline(wall.x_w - wall.radius, color="r", lw=0.8, ls="--",
                   label="wall (tip centre at contact)")
        ax.set_title(f"{r.controller}, {r.case}")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower left")
    fig.suptitle("End-effector paths in the arm's plane, master against slave")
    fig.savefig(path, dpi=90)
    plt.close(fig)


def fig_forces(runs, path: Path) -> None:
    """The contact force, MuJoCo's against the observer's, in task and joint space."""
    from teleop_runs.metrics.arm import tip_forces
    plt = _plt()
    fig, axes = plt.subplots(len(runs), 2, figsize=(12, 3.2 * len(runs)), squeeze=False,
                             constrained_layout=True)
    for row, r in zip(axes, runs):
        c, sc = r.cols, r.scenario
        t = c["t"]
        f, f_hat = tip_forces(c, sc)
        joints = sc.values["robots"]["joints"]
        contact = f[:, 0] > 0.0           # the normal tip force (teleop_runs.metrics.arm)
        for ax in row:
            if contact.any():
                a, b = t[np.argmax(contact)], t[len(contact) - 1 - np.argmax(contact[::-1])]
                ax.axvspan(a, b, color="0.92", zorder=0)
            ax.grid(alpha=0.3)
        row[0].plot(t, f[:, 0], lw=1, label="normal force $f_{e,x}$, MuJoCo")
        row[0].plot(t, f_hat[:, 0], "--", lw=1, label=r"$\hat f_{e,x}$, observer")
        row[0].plot(t, f[:, 1], lw=1, label="$f_{e,y}$, MuJoCo")
        row[0].plot(t, f_hat[:, 1], "--", lw=1, label=r"$\hat f_{e,y}$, observer")
        row[0].set_ylabel("tip force (N)")
        row[0].set_title(f"{r.controller}, {r.case}: contact force, task space")
        for j in joints:
            row[1].plot(t, c[f"f_e__{j}"], lw=1, label=fr"$\tau_e$ {j}, MuJoCo")
            row[1].plot(t, c[f"f_e_hat__{j}"], "--", lw=1, label=fr"$\hat\tau_e$ {j}")
        row[1].set_ylabel("joint torque (N·m)")
        row[1].set_title("the same in joint space")
        for ax in row:
            ax.legend(fontsize=7, ncol=2, loc="lower right")
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    fig.savefig(path, dpi=90)
    plt.close(fig)
