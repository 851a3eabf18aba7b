"""Bag checks run with the code of the tree that wrote the bag (its layouts, its reference
simulator): ``python bench/_bagcheck.py bitexact BAG DURATION`` prints true/false;
``python bench/_bagcheck.py rtarrays BAG OUT.npz`` saves each side's lateness and
remote_delay columns."""
from __future__ import annotations

import sys


def bit_exact(bag: str, duration: float) -> bool:
    from teleop_runs.bag.reader import read_trajectory
    from teleop_runs.sim import run_reference
    from teleop_runs.trajectory import max_column_difference
    from teleop_scenario.config import load_scenario
    ref = run_reference(load_scenario(duration=duration)).trajectory
    got = read_trajectory(bag)
    return (len(got) == len(ref) and max_column_difference(got.master, ref.master) == 0.0
            and max_column_difference(got.slave, ref.slave) == 0.0)


def rt_arrays(bag: str, out: str) -> None:
    import numpy as np
    from teleop_runs.bag.reader import read_trajectory
    t = read_trajectory(bag)
    np.savez(out, master_lateness=t.master["lateness"], slave_lateness=t.slave["lateness"],
             master_remote_delay=t.master["remote_delay"],
             slave_remote_delay=t.slave["remote_delay"])


if __name__ == "__main__":
    cmd, bag, arg = sys.argv[1:4]
    if cmd == "bitexact":
        print("true" if bit_exact(bag, float(arg)) else "false")
    else:
        rt_arrays(bag, arg)
