"""How the cost of a lock-step launch grows with the work, to size a sweep.

* length: ``teleop-launch --mode lockstep`` of the paper scenario cut to 10, 50 and 200 s
  (simulated), one after the other: wall time (s) of the whole command, its split (from
  --timings) and the end-to-end factor (simulated / wall seconds). The fixed part
  (start-up, finishing, report) and the part proportional to the length follow from a
  least-squares line through the points.
* concurrency: 1, 2 and 4 launches of the 50 s scenario started at the same moment, each
  on a free ROS domain of its own (the launcher picks it): the wall time of each (median)
  and of all of them (the makespan), the throughput in simulated seconds per wall second,
  and whether every run was lossless (teleop-launch's own check) and bit-exact against
  the reference simulator.

``python bench/bench_scaling.py [--lengths 10 50 200] [--concurrency 1 2 4]``
"""
from __future__ import annotations

import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from _common import PY, ROOT, median, ros_env
from bench_lockstep import launcher_timings

LENGTHS = (10.0, 50.0, 200.0)
CONCURRENCY = (1, 2, 4)


def _launch_cmd(duration: float, bag: Path) -> list[str]:
    return [PY, "-m", "teleop_bringup.launch.cli", "--quiet", "--mode", "lockstep", "--duration",
            f"{duration:g}", "--bag", str(bag), "--timings"]


def length_run(duration: float) -> dict:
    with tempfile.TemporaryDirectory(prefix="bench-scaling-") as tmp:
        t0 = time.time()
        proc = subprocess.run(_launch_cmd(duration, Path(tmp) / "run.mcap"), env=ros_env(),
                              capture_output=True, text=True, timeout=120 + 5 * duration)
        wall = time.time() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"teleop-launch failed ({proc.returncode}): {proc.stderr[-2000:]}")
    return {"duration_s": duration, "wall_s": wall, "end_to_end_factor": duration / wall,
            **{f"launcher_{k}_s": v for k, v in launcher_timings(proc.stderr).items()}}


def _free_domain_env() -> dict:
    """A launch's environment without ROS_DOMAIN_ID: each launcher takes a free domain of
    its own (teleop_bringup.launch.domain's locks; TELEOP_DOMAIN_RANGE narrows the ids), never one
    another run on this machine holds."""
    env = ros_env()
    env.pop("ROS_DOMAIN_ID", None)
    return env


def concurrent_run(n: int, duration: float = 50.0) -> dict:
    with tempfile.TemporaryDirectory(prefix="bench-scaling-") as tmp:
        bags = [Path(tmp) / f"run{i}.mcap" for i in range(n)]
        t0 = time.time()
        procs = [subprocess.Popen(_launch_cmd(duration, bag), env=_free_domain_env(),
                                  stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
                 for bag in bags]
        walls, statuses = [], []
        for p in procs:
            p.communicate(timeout=300 + 5 * duration)
            walls.append(time.time() - t0)
            statuses.append(p.returncode)
        makespan = time.time() - t0
        exact = [_bit_exact(bag, duration) if rc == 0 else False
                 for bag, rc in zip(bags, statuses)]
    return {"launches": n, "wall_each_s": walls, "wall_median_s": median(walls),
            "makespan_s": makespan, "throughput_sim_s_per_s": n * duration / makespan,
            "all_lossless": all(rc == 0 for rc in statuses), "all_bit_exact": all(exact)}


def _bit_exact(bag: Path, duration: float) -> bool:
    proc = subprocess.run([PY, str(ROOT / "bench" / "_bagcheck.py"), "bitexact", str(bag),
                           f"{duration:g}"], env=ros_env(), capture_output=True, text=True,
                          timeout=300)
    return proc.stdout.strip() == "true"


def run(lengths=LENGTHS, concurrency=CONCURRENCY, progress=None) -> dict:
    by_length = []
    for d in lengths:
        if progress:
            progress(f"scaling: {d:g} s scenario")
        by_length.append(length_run(d))
    x = np.array([r["duration_s"] for r in by_length])
    y = np.array([r["wall_s"] for r in by_length])
    slope, intercept = np.polyfit(x, y, 1) if len(x) > 1 else (float("nan"), float("nan"))
    by_n = []
    for n in concurrency:
        if progress:
            progress(f"scaling: {n} launch(es) at once")
        by_n.append(concurrent_run(n))
    return {"length": by_length, "fixed_s": float(intercept),
            "wall_per_simulated_s": float(slope), "concurrency": by_n}


if __name__ == "__main__":
    import argparse
    import json
    import sys
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--lengths", nargs="+", type=float, default=list(LENGTHS))
    p.add_argument("--concurrency", nargs="+", type=int, default=list(CONCURRENCY))
    a = p.parse_args()
    log = lambda m: print(f"[bench_scaling] {m}", file=sys.stderr, flush=True)
    print(json.dumps(run(a.lengths, a.concurrency, progress=log), indent=1))
