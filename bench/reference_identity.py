"""Bit identity of the reference simulator against another source tree, over many runs.

Each run of :data:`RUNS` (every controller, the Table 2 cases, channel impairments, the
lock-step watchdog, the hand's excitation, a run that diverges, the 2-DOF arms) is run by
this tree and by ``--base`` (a source tree, e.g. ``git archive 1670aae src | tar -x -C
/tmp/base``) in child processes; each prints one SHA-256 over the kept trajectory's
arrays (bytes), the chunks a sink is handed, the progress calls, the divergence and the
fault counters. Any difference is a failure (exit 1).

    .venv/bin/python bench/reference_identity.py --base /tmp/base [--only NAME ...]
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

from _common import PY, ROOT, ros_env

IMPAIRED = ["channel.impairments.jitter_steps=3", "channel.impairments.loss.model=bernoulli",
            "channel.impairments.loss.p=0.05", "channel.impairments.duplicate_p=0.1",
            "channel.impairments.duplicate_max_lag=2", "channel.impairments.seed=7"]
WATCHDOG = ["channel.impairments.loss.model=gilbert_elliott",
            "channel.impairments.loss.p_good_to_bad=0.002",
            "channel.impairments.loss.p_bad_to_good=0.01", "watchdog.in_lockstep=true",
            "watchdog.timeout=0.05"]
EXCITE = ["excitation.enabled=true", "excitation.t_start=20.0", "excitation.periods=2",
          "excitation.omega_min=2.0"]
CONTROLLERS = ("impedance", "smc", "wave", "tdpa", "pd")

# name -> (config file or None, case, controller, duration s, overrides)
RUNS: dict[str, tuple] = {}
for c in CONTROLLERS:
    RUNS[f"nominal/{c}"] = (None, "nominal", c, 50.0, [])
    RUNS[f"impaired/{c}"] = (None, "nominal", c, 25.0, IMPAIRED)
    RUNS[f"watchdog/{c}"] = (None, "nominal", c, 25.0, WATCHDOG)
for case in ("over", "under"):
    for c in ("impedance", "smc"):
        RUNS[f"{case}/{c}"] = (None, case, c, 50.0, [])
RUNS["reorder/smc"] = (None, "nominal", "smc", 25.0,
                       IMPAIRED + ["channel.impairments.reorder=true"])
RUNS["excitation_position/smc"] = (None, "nominal", "smc", 30.0, EXCITE)
RUNS["excitation_force/impedance"] = (None, "nominal", "impedance", 30.0,
                                      EXCITE + ["excitation.quantity=force"])
RUNS["asym_delay/wave"] = (None, "nominal", "wave", 25.0, ["channel.T1=0.02",
                                                           "channel.T2=0.11"])
RUNS["diverges/pd"] = (None, "nominal", "pd", 15.0, ["pd.k_s=5000"])
RUNS["diverges/smc"] = (None, "nominal", "smc", 15.0, ["slave.observer.gain=3000"])
RUNS["diverges_wall/impedance"] = (None, "nominal", "impedance", 25.0, ["wall.k_w=10000000"])
RUNS["kp2/impedance"] = (None, "nominal", "impedance", 25.0, ["scale.kp=2.0"])
for c in CONTROLLERS:
    RUNS[f"arm/{c}"] = ("config/planar2.yaml", None, c, 8.0, [])
RUNS["arm_over/smc"] = ("config/planar2.yaml", "over", "smc", 1.2, [])
RUNS["arm_impaired/impedance"] = ("config/planar2.yaml", None, "impedance", 4.0, IMPAIRED)

CHILD = r"""
import hashlib, json, sys
import numpy as np
from teleop_runs.sim import run_reference
from teleop_scenario.config import load_scenario
path, case, controller, duration, overrides = json.loads(sys.argv[1])
sc = load_scenario(path, case=case, controller=controller, duration=duration,
                   overrides=overrides)
h = hashlib.sha256()


def sink(chunk):        # what every sink is handed: the chunks, in order, by field
    h.update(f"chunk {len(chunk)}".encode())
    for side in (chunk.master, chunk.slave):
        for name, a in side.items():
            h.update(name.encode()); h.update(np.ascontiguousarray(a, dtype=float).tobytes())


res = run_reference(sc, sinks=[sink], progress=lambda k, n: h.update(f"at {k}/{n}".encode()))
tr = res.trajectory
for side in (tr.master, tr.slave):
    for name, a in side.items():
        a = np.ascontiguousarray(a, dtype=float)
        h.update(f"{name}{a.shape}".encode()); h.update(a.tobytes())
h.update(repr((res.diverged, res.diverged_at, res.faults)).encode())
safe = sum(w["safe_steps"] for s, w in res.faults.items() if s.endswith("_watchdog"))
print(json.dumps({"sha256": h.hexdigest(), "steps": len(tr), "diverged": res.diverged,
                  "safe_steps": safe}))
"""


def digest(tree: Path | None, run: tuple) -> dict:
    path, case, controller, duration, overrides = run
    if path is not None:
        path = str(ROOT / path)
    env = ros_env(tree=tree)
    out = subprocess.run([PY, "-c", CHILD, json.dumps([path, case, controller, duration,
                                                       overrides])],
                         env=env, capture_output=True, text=True, cwd=ROOT, timeout=900)
    if out.returncode != 0:
        return {"error": out.stderr.strip().splitlines()[-1:]}
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--base", type=Path, required=True, help="the baseline source tree")
    ap.add_argument("--new", type=Path, default=None,
                    help="the tree to check (default: this one)")
    ap.add_argument("--only", nargs="*", default=None, help="run names (default: all)")
    ap.add_argument("--out", type=Path, default=None, help="write the digests here (JSON)")
    a = ap.parse_args(argv)
    names = a.only or list(RUNS)
    unknown = [n for n in names if n not in RUNS]
    if unknown:
        print(f"error: unknown run(s): {', '.join(unknown)}", file=sys.stderr)
        return 2
    table, bad = {}, 0
    for name in names:
        new, base = digest(a.new, RUNS[name]), digest(a.base, RUNS[name])
        same = "error" not in new and new == base
        bad += not same
        table[name] = {"same": same, "new": new, "base": base}
        print(f"{'same' if same else 'DIFFERENT'}  {name}  steps={new.get('steps')} "
              f"diverged={new.get('diverged')} safe={new.get('safe_steps')}  "
              f"{new.get('sha256', new)}", flush=True)
    if a.out is not None:
        out = {"base": str(a.base), "new": str(a.new or ROOT), "runs": table,
               "identical": len(names) - bad, "of": len(names)}
        a.out.write_text(json.dumps(out, indent=1) + "\n")
    print(f"{len(names) - bad} of {len(names)} runs bit-identical")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
