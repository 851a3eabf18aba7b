"""What each optimisation buys: the benchmarks on variants of the code, in one run.

Variants: this tree; this tree with one optimisation undone (an environment switch, or a
copy of src/ with one line changed); and a baseline revision of the repository (default:
the code before issue 14's work, ``git archive`` of BASELINE_REV; ``--baseline 584e922^``
is the code before issue 7's). Runs are interleaved (every variant's first repeat, then
every second...), so all see the same machine load; real-time variants each run alone,
with the create_timer loop and the lone SCHED_FIFO sleeper after every round. Not part of
``make bench`` (it takes a while): ``python bench/ablation.py [--sections lockstep
realtime loaded recorder] [--repeats N] [--rt-seconds S] [--baseline REV] [--issue 7]``;
the tables it prints are the ones in docs/performance.md.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 100))

from _common import ROOT, machine  # noqa: E402

BASELINE_REV = "22cc1ee"      # the code before issue 14's work (issue 7's: 584e922^)
STATION = "teleop_channel/teleop_channel/station_node.py"
RELAY = "teleop_channel/teleop_channel/relay_node.py"
RELAY_CORE = "teleop_channel/teleop_channel/relay_core.py"
LAUNCH_CORE = "teleop_bringup/teleop_bringup/launch/cli.py"
LAUNCH_PARAMS = "teleop_bringup/teleop_bringup/launch/params.py"
NODE_PARAMS = "teleop_channel/teleop_channel/node_params.py"
CONFIG = "teleop_scenario/teleop_scenario/config.py"
SCHEDULING = "teleop_channel/teleop_channel/scheduling.py"
WIRE = "teleop_channel/teleop_channel/wire.py"

# name: (what is undone, environment, {file under src/: [(regex, replacement)]}, sections)
VARIANTS_14 = {
    "executor_takes": ("stations' deliveries taken by the executor thread (a second Python "
                       "thread: the GIL shared with the loop)", {}, {
        STATION: [(r"private_subscription\(self, self\.sub_in\)", "pass")]},
        ("realtime", "loaded")),
    "no_dds_profile": ("no Fast DDS profile (its threads at SCHED_FIFO 10 as the process's "
                       "others; heartbeat 3 s)", {"TELEOP_DDS_PROFILE": "0"}, {},
                       ("lockstep", "realtime", "loaded")),
    "dds_above_loops": ("Fast DDS threads at SCHED_FIFO 25, above the loops",
                        {"TELEOP_DDS_PRIORITY": "25"}, {}, ("realtime", "loaded")),
    "switch_5ms": ("interpreter switch interval 5 ms (Python's default) instead of 0.5 ms",
                   {}, {SCHEDULING: [(r"sys\.setswitchinterval\(0\.0005\)",
                                 "sys.setswitchinterval(0.005)")]}, ("realtime", "loaded")),
    "release_at_20": ("release thread at the loops' priority", {}, {
        SCHEDULING: [(r"= 20, 19, 10, 5", "= 20, 20, 10, 5")]}, ("realtime",)),
    "relay_rows": ("relay forwards lock-step batches row by row", {}, {
        RELAY_CORE: [(r"fast = self\._forward_run\(\*checked\)", "fast = None")]},
        ("lockstep",)),
    "quiet_drain": ("recorder drains until 0.3 s without a message (no expected counts)", {}, {
        LAUNCH_PARAMS: [(r'"expected_path": str\(run_dir / "expected.json"\)',
                         '"expected_path": ""')]},
        ("lockstep",)),
    "normal_sched": ("lock-step nodes at SCHED_OTHER instead of SCHED_BATCH (wakeup "
                     "preemption on)", {"TELEOP_LOCKSTEP_SCHED": "other"}, {}, ("lockstep",)),
    "default_rx_buffer": ("the recorder's UDP receive buffer at the system's default instead "
                          "of 4 MiB (real time)", {}, {
        LAUNCH_CORE: [(r"rx_buffer=dds_profile\.udp_receive_buffer\(\) if realtime else None",
                       "rx_buffer=None")]}, ("realtime", "loaded")),
    "recorder_reads_samples": ("real time: the recorder a second reader of every 1 kHz sample "
                               "topic instead of taking them from the record taps", {}, {
        LAUNCH_PARAMS: [(r'tapped = mode == "realtime"', "tapped = False")]},
        ("realtime", "loaded")),
    "release_wakes_on_arrival": ("real time: the relay's release thread waits on the "
                                 "subscriptions (an arrival wakes it) instead of sleeping "
                                 "to its next release, at most a step", {}, {
        RELAY: [(r"^RELEASE_WAKES_ON_ARRIVAL = False", "RELEASE_WAKES_ON_ARRIVAL = True")]},
        ("realtime", "loaded")),
    "wire_parses_every_message": ("every received message parsed and checked field by "
                                  "field (wire_own + codec.checked_data), no fast path for "
                                  "the header the nodes write", {}, {
        WIRE: [(r"if body > 0 and body % width8 == 0:", "if False:")]},
        ("lockstep", "realtime")),
    "spin_50us": ("(a candidate, not undone) the last 50 us before each deadline and "
                  "release a busy wait (REALTIME_SPIN)", {}, {
        SCHEDULING: [(r"^REALTIME_SPIN = 0\.0$", "REALTIME_SPIN = 0.00005")]}, ("realtime", "loaded")),
    "spin_100us": ("(a candidate, not undone) the last 100 us before each deadline and "
                   "release a busy wait (REALTIME_SPIN)", {}, {
        SCHEDULING: [(r"^REALTIME_SPIN = 0\.0$", "REALTIME_SPIN = 0.0001")]}, ("realtime", "loaded")),
    "python_yaml": ("scenario YAML read and written with the pure-Python PyYAML", {}, {
        CONFIG: [(r'getattr\(yaml, "CSafeLoader", yaml\.SafeLoader\)', "yaml.SafeLoader")],
        LAUNCH_PARAMS: [(r'getattr\(yaml, "CSafeDumper", yaml\.SafeDumper\)',
                         "yaml.SafeDumper")]},
        ("lockstep",)),
}
VARIANTS_7 = {
    "single_executor": ("SingleThreadedExecutor instead of EventsExecutor",
                        {"TELEOP_EXECUTOR": "single"}, {}, ("lockstep", "realtime")),
    "no_rt_priority": ("no SCHED_FIFO (TELEOP_RT_PRIORITY=0)", {"TELEOP_RT_PRIORITY": "0"}, {},
                       ("realtime", "loaded")),
    "no_batch_cap": ("lock-step batches not capped at D", {}, {
        NODE_PARAMS: [(r'"max_batch": 0,', '"max_batch": -1,')]},
        ("lockstep",)),
    "telemetry_every_batch": ("lock-step telemetry with every sample batch", {}, {
        STATION: [(r"^LOCKSTEP_TELEMETRY_BATCH = \d+", "LOCKSTEP_TELEMETRY_BATCH = 1")]},
        ("lockstep",)),
}


def patched_tree(dest: Path, edits: dict) -> Path | None:
    """A copy of this tree's src/ and config/ with ``edits`` applied (None: they no longer
    apply to the code, the variant is skipped)."""
    shutil.copytree(ROOT / "src", dest / "src", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(ROOT / "config", dest / "config")
    for rel, subs in edits.items():
        path = dest / "src" / rel
        text = path.read_text()
        for pattern, repl in subs:
            text, n = re.subn(pattern, repl, text, flags=re.M)
            if n == 0:
                return None
        path.write_text(text)
    return dest


def baseline_tree(dest: Path, rev: str) -> Path | None:
    dest.mkdir(parents=True, exist_ok=True)
    try:
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "src", "config"],
                                 capture_output=True, check=True).stdout
        subprocess.run(["tar", "-x", "-C", str(dest)], input=archive, check=True)
        return dest
    except (subprocess.CalledProcessError, FileNotFoundError) as err:
        print(f"[ablation] no baseline tree for {rev}: {err}", file=sys.stderr)
        return None


def build_variants(tmp: Path, table: dict, rev: str | None) -> dict:
    """{name: (what, env, tree, sections)}: this tree, each variant, the baseline (None:
    no baseline)."""
    out = {"current": ("nothing undone", {}, None, ("lockstep", "realtime", "loaded",
                                                    "recorder"))}
    for name, (what, env, edits, sections) in table.items():
        tree = patched_tree(tmp / name, edits) if edits else None
        if edits and tree is None:
            print(f"[ablation] {name}: the edit no longer applies, skipped", file=sys.stderr)
            continue
        out[name] = (what, env, tree, sections)
    base = baseline_tree(tmp / "baseline", rev) if rev else None
    if base is not None:
        out["baseline"] = (f"the code at {rev}", {}, base, ("lockstep", "realtime", "loaded",
                                                           "recorder"))
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sections", nargs="+", default=["lockstep", "realtime", "loaded"],
                   choices=["lockstep", "realtime", "loaded", "recorder"])
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--rt-seconds", type=float, default=20.0)
    p.add_argument("--baseline", default=BASELINE_REV)
    p.add_argument("--issue", type=int, choices=(7, 14), default=14,
                   help="whose optimisations to undo (default: issue 14's)")
    p.add_argument("--variants", nargs="+", metavar="NAME",
                   help="only these variants (and this tree; 'baseline' for the baseline "
                        "revision); default: all")
    p.add_argument("--out", default=str(HERE / "ablation.json"))
    a = p.parse_args(argv)
    table = VARIANTS_14 if a.issue == 14 else VARIANTS_7
    if a.variants:
        unknown = set(a.variants) - set(table) - {"baseline"}
        if unknown:
            p.error(f"--variants: no such variant: {', '.join(sorted(unknown))} (known: "
                    f"{', '.join(sorted(table))}, baseline)")
        table = {n: v for n, v in table.items() if n in a.variants}
    tmp = Path(tempfile.mkdtemp(prefix="bench-ablation-"))
    try:
        variants = build_variants(tmp, table, a.baseline if not a.variants
                                  or "baseline" in a.variants else None)
        pick = lambda sec: {n: (env, tree) for n, (_, env, tree, secs) in variants.items()
                            if sec in secs}
        res = {"machine": machine(), "baseline_rev": a.baseline,
               "variants": {n: v[0] for n, v in variants.items()}}
        save = lambda: Path(a.out).write_text(json.dumps(res, indent=1, default=float) + "\n")
        if "lockstep" in a.sections:
            import bench_lockstep
            res["lockstep"] = bench_lockstep.run(a.repeats, variants=pick("lockstep"))
            save()
            print(report(res), flush=True)
        if "realtime" in a.sections:
            import bench_realtime
            res["realtime"] = bench_realtime.run(a.repeats, a.rt_seconds, pick("realtime"))
            save()
        if "loaded" in a.sections:
            import bench_realtime
            res["loaded"] = bench_realtime.run(max(1, a.repeats - 1), a.rt_seconds,
                                               pick("loaded"), load="cpu")
            save()
        if "recorder" in a.sections:
            import bench_recorder
            # view off: what the baseline trees record (they ignore the parameter)
            rec = {n: (*v, "none") for n, v in pick("recorder").items()}
            res["recorder"] = bench_recorder.run(1, rec)
        save()
        print(report(res))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


def report(res: dict) -> str:
    lines = []
    if "lockstep" in res:
        lines += ["lock-step, 50 s paper scenario (median of repeats)",
                  f"{'variant':20s} {'RT factor':>9s} {'e2e factor':>10s} {'whole s':>7s} "
                  f"{'startup':>7s} {'after':>6s}  bit-exact  undone"]
        for n, r in res["lockstep"].items():
            lines.append(f"{n:20s} {r['realtime_factor']:9.1f} {r['end_to_end_factor']:10.1f} "
                         f"{r['wall_s']:7.2f} {r['startup_s']:7.2f} {r['after_s']:6.2f}  "
                         f"{str(r.get('bit_exact')):9s}  {res['variants'][n]}")
    for sec, title in (("realtime", "real time, each run alone"),
                       ("loaded", "real time, a CPU hog per core")):
        if sec not in res:
            continue
        lines += ["", f"{title} (jitter = |period - 1 ms|, us; lateness us; delay error ms)",
                  f"{'variant':20s} {'p99':>6s} {'p99.9':>6s} {'max':>7s} {'missed':>6s} "
                  f"{'late p99':>8s} {'>5 ms':>6s} {'delay p99':>9s} {'lost':>5s} "
                  f"{'timer p99':>9s} {'floor p99':>9s}"]
        for n, r in res[sec].items():
            g = lambda k: r.get(k) if r.get(k) is not None else float("nan")
            lines.append(f"{n:20s} {g('loop_jitter_p99_us'):6.0f} {g('loop_jitter_p999_us'):6.0f}"
                         f" {g('loop_jitter_max_us'):7.0f} {g('loop_missed_deadlines'):6.0f} "
                         f"{g('lateness_p99_us'):8.0f} {g('steps_over_5ms'):6.0f} "
                         f"{g('delay_error_abs_p99_ms'):9.2f} {g('messages_lost'):5.0f} "
                         f"{g('baseline_alone_jitter_p99_us'):9.0f} "
                         f"{g('floor_jitter_p99_us'):9.0f}")
    if "recorder" in res:
        lines += ["", "recorder (sustained lossless rate, msgs/s)"]
        for n, r in res["recorder"].items():
            lines.append(f"{n:20s} {r['lossless_rate_per_s']:9.0f}  achieved "
                         f"{r['achieved_per_s']:9.0f}")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
