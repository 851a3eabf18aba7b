"""A figure of one n-joint arm run: the tips' paths, their coordinates over time, the
contact force true against estimated (task and joint space)."""
from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from teleop_plants.joint_layouts import joint_field
from teleop_scenario import arm as arm_scenario

from teleop_runs.metrics.arm import tip_forces


def contact_spans(t: np.ndarray, contact: np.ndarray) -> list[tuple[float, float]]:
    inside = np.concatenate([[False], contact, [False]])
    edges = np.flatnonzero(np.diff(inside.astype(int)))
    return [(float(t[a]), float(t[min(b, len(t)) - 1])) for a, b in zip(edges[::2], edges[1::2])]


def plot_arm_run(cols: Mapping[str, np.ndarray], scenario, out: str, title: str = "") -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    joints = arm_scenario.joints(scenario)
    wall = arm_scenario.wall_spec(scenario)
    t = np.asarray(cols["t"])
    f_true, f_est = tip_forces(cols, scenario)
    contact = f_true[:, 0] > 0.0          # the normal tip force (teleop_runs.metrics.arm)
    fig = plt.figure(figsize=(10, 10), constrained_layout=True)
    grid = fig.add_gridspec(3, 2)
    ax = fig.add_subplot(grid[0, 0])
    ax.plot(cols["p_d_x"], cols["p_d_y"], "k:", lw=1, label="target $p_d$")
    ax.plot(cols["p_m_x"], cols["p_m_y"], label="master tip")
    ax.plot(cols["p_s_x"], cols["p_s_y"], "--", label="slave tip")
    ax.axvline(wall.x_w - wall.radius, color="r", lw=0.8, ls="--",
               label="wall (tip centre at contact)")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title("end-effector paths")
    axes = [fig.add_subplot(grid[0, 1]), fig.add_subplot(grid[1, :]),
            fig.add_subplot(grid[2, :])]
    for a, b in contact_spans(t, contact):
        for axis in axes:
            axis.axvspan(a, b, color="0.9", zorder=0)
    axes[0].plot(t, cols["p_d_x"], "k:", lw=1, label="$x_d$")
    axes[0].plot(t, cols["p_m_x"], label="$x$ master")
    axes[0].plot(t, cols["p_s_x"], "--", label="$x$ slave")
    axes[0].plot(t, cols["p_m_y"], label="$y$ master")
    axes[0].plot(t, cols["p_s_y"], "--", label="$y$ slave")
    axes[0].set_ylabel("tip (m)")
    axes[1].plot(t, f_true[:, 0], label="normal force $f_{e,x}$ (MuJoCo)")
    axes[1].plot(t, f_est[:, 0], "--", label=r"$\hat f_{e,x}$ (observer)")
    axes[1].plot(t, f_true[:, 1], label="$f_{e,y}$ (MuJoCo)")
    axes[1].plot(t, f_est[:, 1], "--", label=r"$\hat f_{e,y}$")
    axes[1].set_ylabel("tip force (N)")
    for j in joints:
        axes[2].plot(t, cols[joint_field("f_e", j)], label=fr"$\tau_e$ {j}")
        axes[2].plot(t, cols[joint_field("f_e_hat", j)], "--", label=fr"$\hat\tau_e$ {j}")
    axes[2].set_ylabel("contact torque (N·m)")
    axes[2].set_xlabel("time (s)")
    for axis in [ax] + axes:
        axis.legend(loc="best", fontsize=7, ncol=2)
        axis.grid(alpha=0.3)
    if title:
        fig.suptitle(title + " (grey: wall contact)")
    fig.savefig(out, dpi=90)
    plt.close(fig)
