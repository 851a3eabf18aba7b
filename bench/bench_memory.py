"""Peak memory against run length: teleop-sim, every node, the launcher and its read-back.

For each scenario length (default 50, 500 and 3600 s of the paper scenario):

* ``sim``: ``teleop-sim --duration S`` (metrics only), its peak RSS (``ru_maxrss`` of the
  process, through bench/_peak.py);
* ``launch``: ``teleop-launch --mode lockstep --duration S``: the peak RSS of each node
  (``VmHWM`` polled every 0.1 s from /proc for every process below the launcher, by
  module), and of the launcher process itself (bench/_peak.py), which includes reading the
  bag back (metrics, counts); the bag's size; the read-back alone timed (imports excluded)
  and measured in a fresh process (``readback``: the launcher's own read-back function on
  the bag; for an older tree, what its launcher did: read_trajectory + compute_metrics).

Targets (issue 16): teleop-sim and every node flat within 2x from the shortest to the
longest run; the launcher's read-back bounded by ``READBACK_BOUND_MB`` whatever the length.

``python bench/bench_memory.py [--durations 50 500 3600] [--tree DIR]`` (``--tree``: measure
another source tree, e.g. an older checkout, with this venv).
"""
from __future__ import annotations

import json
import subprocess
import tempfile
import time
from pathlib import Path

from _common import PY, ros_env

HERE = Path(__file__).resolve().parent
DURATIONS = (50.0, 500.0, 3600.0)
READBACK_BOUND_MB = 200.0
FLAT_FACTOR = 2.0
NODE_MODULES = {"teleop_master.master_node": "master", "teleop_slave.slave_node": "slave",
                "teleop_channel.relay_node": "channel",
                "teleop_bringup.recorder.node": "recorder"}

READBACK = """
import json, resource, sys, time
from pathlib import Path
import mcap.reader, numpy
from teleop_scenario.config import load_scenario
sc = load_scenario(duration=float(sys.argv[2]))
try:
    from teleop_bringup.launch.readback import read_back
    t0 = time.perf_counter()       # the read-back itself, imports excluded
    steps = read_back(Path(sys.argv[1]), sc, "lockstep").steps
except ImportError:          # a tree without read_back: what its launcher did
    from teleop_runs.bag.reader import read_trajectory
    from teleop_runs.kinds import compute_metrics
    t0 = time.perf_counter()
    traj = read_trajectory(sys.argv[1])
    compute_metrics(traj.table(), sc)
    steps = len(traj)
print(json.dumps({"s": time.perf_counter() - t0, "steps": steps,
                  "peak_kb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss}))
"""


def _descendants(pid: int) -> list[int]:
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        for task in Path(f"/proc/{p}/task").glob("*"):
            try:
                kids = [int(x) for x in (task / "children").read_text().split()]
            except OSError:
                continue
            out += kids
            todo += kids
    return out


def _hwm_kb(pid: int) -> tuple[str, int] | None:
    try:
        cmd = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return None
    name = next((NODE_MODULES[a.decode()] for a in cmd if a.decode(errors="replace")
                 in NODE_MODULES), None)
    if name is None:
        return None
    for line in status.splitlines():
        if line.startswith("VmHWM:"):
            return name, int(line.split()[1])
    return None


def _peak_run(cmd: list[str], env: dict, timeout: float, poll: bool = False):
    """Run ``python bench/_peak.py OUT cmd...``; (returncode, stderr, own peak KiB, node
    peaks KiB by name, wall s)."""
    with tempfile.NamedTemporaryFile("r", suffix=".rss") as rss:
        t0 = time.monotonic()
        proc = subprocess.Popen([PY, str(HERE / "_peak.py"), rss.name, *cmd], env=env,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        nodes: dict[str, int] = {}
        while poll and proc.poll() is None:
            for pid in _descendants(proc.pid):
                got = _hwm_kb(pid)
                if got is not None:
                    nodes[got[0]] = max(nodes.get(got[0], 0), got[1])
            time.sleep(0.1)
        _, err = proc.communicate(timeout=timeout)
        wall = time.monotonic() - t0
        own = int(Path(rss.name).read_text() or 0)
    return proc.returncode, err, own, nodes, wall


def sim(duration: float, env: dict) -> dict:
    rc, err, own, _, wall = _peak_run(
        ["teleop_runs.sim_cli", "--duration", f"{duration:g}"],
        env, timeout=60 + duration)
    if rc != 0:
        raise RuntimeError(f"teleop-sim --duration {duration:g}: status {rc}: {err[-800:]}")
    return {"peak_mb": own / 1024, "wall_s": wall}


def launch(duration: float, env: dict) -> dict:
    with tempfile.TemporaryDirectory(prefix="bench-memory-") as tmp:
        bag = Path(tmp) / "run.mcap"
        rc, err, own, nodes, wall = _peak_run(
            ["teleop_bringup.launch.cli", "--quiet", "--duration", f"{duration:g}",
             "--bag", str(bag)], env, timeout=300 + duration, poll=True)
        if rc != 0:
            raise RuntimeError(f"teleop-launch --duration {duration:g}: status {rc}: "
                               f"{err[-800:]}")
        size = bag.stat().st_size
        back = subprocess.run([PY, "-c", READBACK, str(bag), f"{duration:g}"], env=env,
                              capture_output=True, text=True, timeout=600)
        if back.returncode != 0:
            raise RuntimeError(f"read-back: {back.stderr[-800:]}")
        rb = json.loads(back.stdout.strip().splitlines()[-1])
    return {"launcher_peak_mb": own / 1024, "wall_s": wall, "bag_mb": size / 2**20,
            "nodes_peak_mb": {k: v / 1024 for k, v in sorted(nodes.items())},
            "readback_peak_mb": rb["peak_kb"] / 1024, "readback_s": rb["s"],
            "readback_steps": rb["steps"]}


def _flat(values: list[float]) -> float | None:
    values = [v for v in values if v]
    return max(values) / min(values) if values else None


def run(durations=DURATIONS, tree: Path | None = None) -> dict:
    env = ros_env(None, tree)
    out: dict = {"durations_s": list(durations), "sim": {}, "launch": {}}
    for d in durations:
        out["sim"][f"{d:g}"] = sim(d, env)
        out["launch"][f"{d:g}"] = launch(d, env)
    sims = [r["peak_mb"] for r in out["sim"].values()]
    launches = list(out["launch"].values())
    names = sorted({n for r in launches for n in r["nodes_peak_mb"]})
    out["sim_growth"] = _flat(sims)
    out["node_growth"] = {n: _flat([r["nodes_peak_mb"].get(n) for r in launches])
                          for n in names}
    out["launcher_peak_max_mb"] = max(r["launcher_peak_mb"] for r in launches)
    out["readback_peak_max_mb"] = max(r["readback_peak_mb"] for r in launches)
    growth = [out["sim_growth"], *out["node_growth"].values()]
    out["flat_within_2x"] = all(g is not None and g <= FLAT_FACTOR for g in growth)
    out["readback_bounded"] = out["readback_peak_max_mb"] <= READBACK_BOUND_MB
    return out


if __name__ == "__main__":
    import argparse
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--durations", type=float, nargs="+", default=list(DURATIONS))
    p.add_argument("--tree", help="measure this source tree instead of the current one")
    a = p.parse_args()
    print(json.dumps(run(a.durations, Path(a.tree) if a.tree else None), indent=1))
