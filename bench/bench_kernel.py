"""The reference simulator's CPU time per run against another source tree, interleaved.

For each run of :data:`RUNS` (the 1-DOF paper scenario under every controller, the 2-DOF
arm), a child process of this tree and one of ``--base`` (e.g. ``git archive 1670aae src
config | tar -x -C /tmp/base``) alternate, ``--repeats`` times each: every child warms up
(imports, a short run), then times one :func:`teleop_runs.sim.run_reference` of the run in
CPU time (``time.process_time``, the machine is shared). The result is the ratio of the
medians, base / this (> 1: this tree is faster), measured in the same run.

    .venv/bin/python bench/bench_kernel.py --base /tmp/base [--repeats 3] [--out FILE]
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

from _common import PY, ROOT, machine, median, ros_env

# name -> (config file or None, controller, duration s)
RUNS = {c: (None, c, 50.0) for c in ("impedance", "smc", "wave", "tdpa", "pd")}
RUNS["arm_impedance"] = ("config/planar2.yaml", "impedance", 10.0)
RUNS["arm_smc"] = ("config/planar2.yaml", "smc", 10.0)

CHILD = r"""
import json, sys, time
from teleop_runs.sim import run_reference
from teleop_scenario.config import load_scenario
path, controller, duration = json.loads(sys.argv[1])
sc = load_scenario(path, controller=controller, duration=duration)
run_reference(sc, steps=2000)
t0, w0 = time.process_time(), time.perf_counter()
res = run_reference(sc)
cpu, wall = time.process_time() - t0, time.perf_counter() - w0
assert len(res.trajectory) == sc.steps and not res.diverged
print(json.dumps({"cpu_s": cpu, "wall_s": wall, "steps": sc.steps}))
"""


def _tree() -> str:
    """This tree's commit, with "+changes" if its sources differ from it."""
    git = ["git", "-C", str(ROOT)]
    head = subprocess.run(git + ["rev-parse", "--short", "HEAD"], capture_output=True,
                          text=True).stdout.strip()
    dirty = subprocess.run(git + ["status", "--porcelain", "src"], capture_output=True,
                           text=True).stdout.strip()
    return head + ("+changes" if dirty else "")


def one(tree: Path | None, run: tuple) -> dict:
    path, controller, duration = run
    arg = json.dumps([None if path is None else str(ROOT / path), controller, duration])
    out = subprocess.run([PY, "-c", CHILD, arg], env=ros_env(tree=tree), cwd=ROOT,
                         capture_output=True, text=True, timeout=900)
    if out.returncode != 0:
        raise RuntimeError(f"{run}: {out.stderr.strip().splitlines()[-1:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--base", type=Path, required=True, help="the baseline source tree")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--only", nargs="*", default=None, help="run names (default: all)")
    ap.add_argument("--duration", type=float, default=None,
                    help="override every run's duration (s)")
    ap.add_argument("--out", type=Path, default=None, help="write the result here (JSON)")
    a = ap.parse_args(argv)
    names = a.only or list(RUNS)
    unknown = [n for n in names if n not in RUNS]
    if unknown or a.repeats < 1:
        print(f"error: unknown run(s): {', '.join(unknown)}" if unknown
              else "error: --repeats must be >= 1", file=sys.stderr)
        return 2
    result = {"machine": machine(), "tree": _tree(), "base": str(a.base),
              "repeats": a.repeats, "runs": {}}
    t_start = time.time()
    for name in names:
        path, controller, duration = RUNS[name]
        run = (path, controller, a.duration or duration)
        new, base = [], []
        for _ in range(a.repeats):       # interleaved: base, this, base, this, ...
            base.append(one(a.base, run))
            new.append(one(None, run))
        b = median([r["cpu_s"] for r in base])
        n = median([r["cpu_s"] for r in new])
        steps = new[0]["steps"]
        result["runs"][name] = {
            "config": path or "config/paper.yaml", "controller": controller,
            "duration_s": run[2], "steps": steps,
            "base_cpu_s": b, "new_cpu_s": n, "ratio": b / n,
            "ratio_of_minima": min(r["cpu_s"] for r in base) / min(r["cpu_s"] for r in new),
            "base_us_per_step": 1e6 * b / steps, "new_us_per_step": 1e6 * n / steps,
            "base_cpu_all_s": [r["cpu_s"] for r in base],
            "new_cpu_all_s": [r["cpu_s"] for r in new]}
        print(f"{name:14s} base {1e6 * b / steps:6.2f} us/step  new {1e6 * n / steps:6.2f} "
              f"us/step  ratio {b / n:5.2f}", flush=True)
    result["load_avg_at_end"] = [round(x, 2) for x in os.getloadavg()]
    result["elapsed_s"] = time.time() - t_start
    if a.out is not None:
        a.out.write_text(json.dumps(result, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
