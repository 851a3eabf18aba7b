"""What several teleop-bag verbs share: the program name, the bag argument, the scenario."""
from __future__ import annotations

import argparse

PROG = "teleop-bag"


def add_bag_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument("bag", metavar="BAG", help="the .mcap file (or a folder holding one)")


def scenario(args: argparse.Namespace):
    """The scenario the verb's scenario options name (the run's, for its metrics/plot)."""
    from teleop_scenario.cli import scenario_from_args
    return scenario_from_args(args)


def run_diverged(traj) -> bool:
    """Whether the recorded run ends in the divergence criterion the nodes stop on."""
    from teleop_plants.plant import diverging
    if not len(traj):
        return False
    m, s = traj.master, traj.slave
    if getattr(traj, "joints", ()):        # n-joint arms: every joint's state and torque
        from teleop_plants.joint_layouts import per_joint
        j = traj.joints
        return bool(diverging(*(m[f][-1] for f in per_joint(("x_m", "v_m", "tau_m"), j)),
                              *(s[f][-1] for f in per_joint(("x_s", "v_s", "tau_s"), j))))
    return bool(diverging(m["x_m"][-1], m["v_m"][-1], s["x_s"][-1], s["v_s"][-1],
                          m["tau_m"][-1], s["tau_s"][-1]))
