"""Lock-step distributed run: three nodes and the recorder as separate processes.

Each repeat runs ``teleop-launch --mode lockstep`` on the 50 s paper scenario exactly as a
user does, then reads the bag: the recorder's receive times split the wall time into
startup (processes, imports, discovery, until the first message is recorded), stepping
(first to last recorded message) and the rest (the bag's close and the launcher's report).
The real-time factor is simulated seconds per stepping second; the end-to-end factor
counts the whole wall time. Each run is checked bit-exact against the reference simulator.
``--config config/planar2.yaml``: the same for the 2-DOF arms (MuJoCo slave) of issue 15.
teleop-launch --timings splits the rest further (launcher_*_s: the interpreter's start,
finishing = the last acknowledgements, the recorder's drain and the bag's close, report =
reading the bag back and the metrics, reaping = waiting for the processes' exit), and
the CPU time of each process (cpu_master_s, cpu_slave_s, cpu_channel_s, cpu_recorder_s,
cpu_launcher_s, cpu_all_s; cpu_s: all the children's, from the kernel, exits included).
"""
from __future__ import annotations

import tempfile
import time
from pathlib import Path

from _common import PY, median, ros_env, run as run_cmd, steal_meter

DURATION = 50.0


def _children_cpu() -> float:
    """User + system CPU seconds of the waited-for children (the launcher and its nodes:
    it waits for them): a run's CPU, less sensitive to other work on the machine than its
    wall time."""
    import resource
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def bag_span(path: Path) -> tuple[float, float, int]:
    """(first, last) receive time in s and the count of the recorded (raw) messages, from
    the bag's summary: the chunks of the per-sample view (log times on the run's time axis,
    teleop_bringup.view.builder) left out."""
    from mcap.reader import make_reader
    from teleop_bringup.view.builder import is_view_topic
    with open(path, "rb") as fh:
        summary = make_reader(fh).get_summary()
    view = {cid for cid, ch in summary.channels.items() if is_view_topic(ch.topic)}
    raw = [ci for ci in summary.chunk_indexes if set(ci.message_index_offsets) - view]
    count = sum(n for cid, n in summary.statistics.channel_message_counts.items()
                if cid not in view)
    return (min(ci.message_start_time for ci in raw) / 1e9,
            max(ci.message_end_time for ci in raw) / 1e9, count)


def launcher_timings(stderr: str, head: str = "timings: ") -> dict:
    """teleop-launch --timings' line as {phase: s} (``head`` "cpu: ": its CPU line,
    {process: CPU s})."""
    for line in stderr.splitlines():
        if line.startswith(head):
            return {k: float(v.split()[0]) for k, v in
                    (part.split(" ", 1) for part in line[len(head):].split(", "))}
    return {}


def bit_exact(bag: Path, reference) -> bool:
    from teleop_runs.bag.reader import read_trajectory
    from teleop_runs.trajectory import max_column_difference
    got = read_trajectory(bag)
    return (len(got) == len(reference) and max_column_difference(got.master, reference.master) == 0.0
            and max_column_difference(got.slave, reference.slave) == 0.0)


def bit_exact_with(tree: Path, bag: Path, duration: float) -> bool | None:
    """bit_exact with another tree's code (its layouts and reference simulator)."""
    proc = run_cmd([PY, str(Path(__file__).with_name("_bagcheck.py")), "bitexact", str(bag),
                    f"{duration:g}"], ros_env(None, tree), 300)
    return {"true": True, "false": False}.get(proc.stdout.strip())


def reference_trajectory(duration: float = DURATION, config: str | None = None):
    from teleop_runs.sim import run_reference
    from teleop_scenario.config import load_scenario
    return run_reference(load_scenario(config, duration=duration)).trajectory


def one_run(duration: float = DURATION, env_extra: dict | None = None, tree=None,
            reference=None, timeout: float = 300.0, args=(), config: str | None = None) -> dict:
    """One ``teleop-launch`` (``args``: more of its options; ``config``: the scenario)."""
    with tempfile.TemporaryDirectory(prefix="bench-lockstep-") as tmp:
        bag = Path(tmp) / "run.mcap"
        env = ros_env(env_extra, tree)
        cpu0 = _children_cpu()
        t0 = time.time()
        cmd = [PY, "-m", "teleop_bringup.launch.cli", "--quiet", "--mode", "lockstep",
               "--duration", f"{duration:g}", "--bag", str(bag), *args]
        cmd += ["--config", config] if config else []
        if tree is None:
            cmd.append("--timings")           # older trees may not have it
        with steal_meter() as steal:
            proc = run_cmd(cmd, env, timeout)
        wall = time.time() - t0
        cpu = _children_cpu() - cpu0
        if proc.returncode != 0:
            raise RuntimeError(f"teleop-launch failed ({proc.returncode}): {proc.stderr[-2000:]}")
        first, last, count = bag_span(bag)
        out = {"wall_s": wall, "startup_s": first - t0, "stepping_s": last - first,
               "after_s": t0 + wall - last, "messages": count,
               "realtime_factor": duration / (last - first),
               "end_to_end_factor": duration / wall, "bag_bytes": bag.stat().st_size,
               "cpu_s": cpu, "steal_share": steal["steal_share"]}
        out.update({f"launcher_{k}_s": v for k, v in launcher_timings(proc.stderr).items()})
        # CPU per process (the nodes' summaries; "all" is their sum, without the
        # interpreters' exits that cpu_s above includes)
        out.update({f"cpu_{k}_s": v for k, v in launcher_timings(proc.stderr, "cpu: ").items()})
        if tree is not None:
            out["bit_exact"] = bit_exact_with(tree, bag, duration)
        elif reference is not None:
            out["bit_exact"] = bit_exact(bag, reference)
        return out


def summarise(runs: list[dict]) -> dict:
    keys = ["wall_s", "startup_s", "stepping_s", "after_s", "realtime_factor",
            "end_to_end_factor", "messages", "bag_bytes", "cpu_s", "steal_share"]
    keys += sorted({k for r in runs for k in r if k.startswith(("launcher_", "cpu_"))
                    and k != "cpu_s"})
    s = {k: median([r.get(k) for r in runs]) for k in keys}
    s["repeats"] = len(runs)
    if any("bit_exact" in r for r in runs):
        s["bit_exact"] = all(r.get("bit_exact", False) for r in runs)
    return s


def run(repeats: int = 3, duration: float = DURATION, variants: dict | None = None,
        config: str | None = None) -> dict:
    """Median over ``repeats`` runs of each variant ({name: (env_extra, tree)}), interleaved
    so that every variant sees the same machine load; ``config``: the scenario file."""
    variants = variants or {"current": ({}, None)}
    reference = reference_trajectory(duration, config)
    runs = {name: [] for name in variants}
    for _ in range(repeats):
        for name, (env_extra, tree) in variants.items():
            runs[name].append(one_run(duration, env_extra, tree, reference, config=config))
    return {name: summarise(r) for name, r in runs.items()}


if __name__ == "__main__":
    import argparse
    import json
    p = argparse.ArgumentParser()
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--duration", type=float, default=DURATION)
    p.add_argument("--baseline-tree", help="also run this source tree (same run, interleaved)")
    p.add_argument("--config", help="scenario file (default: config/paper.yaml)")
    p.add_argument("--env", action="append", default=[], metavar="NAME:K=V,K=V",
                   help="a variant of the current tree with extra environment variables")
    a = p.parse_args()
    variants = {"current": ({}, None)}
    if a.baseline_tree:
        variants["baseline"] = ({}, Path(a.baseline_tree))
    for spec in a.env:
        name, _, kvs = spec.partition(":")
        variants[name] = (dict(kv.split("=", 1) for kv in kvs.split(",") if kv), None)
    print(json.dumps(run(a.repeats, a.duration, variants, a.config), indent=1))
