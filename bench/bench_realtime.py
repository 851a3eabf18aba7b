"""Real-time mode, like for like: the system's 1 kHz loops, a plain rclpy timer loop and a
lone SCHED_FIFO sleeper, each ALONE on the machine, interleaved; the channel's delay
accuracy; the old side-by-side figure as a labelled extra.

Runs (``interleaved``): for each pair, ``teleop-launch --mode realtime`` (the three nodes
and the recorder as processes, the paper scenario for SECONDS), then the baseline
(rt_baseline_timer.py: a node's create_timer(0.001) spun by the SingleThreadedExecutor,
normal scheduling), then the floor (rt_floor.py: one SCHED_FIFO thread sleeping to
absolute deadlines, nothing else), each with nothing else of ours running, so that
machine load drifting during the benchmark is shared out evenly.

Figures: the period of step k is dt + lateness[k] - lateness[k-1] (from the telemetry
for the loops, master and slave pooled; from the recorded lateness for the floor; the
differences of the callback times for the baseline); jitter = |period - dt|; a missed
deadline is a period longer than 2 dt. Lateness = start of a step minus its deadline.
Delay accuracy: delivered delay (arrival at the receiver minus the sender's stamp, as
the receivers record it) minus the requested T1 / T2. Messages lost: published minus
recorded, from teleop-launch's table (a loss is counted, not an error).

``concurrent``: the system and the baseline at the same moment (what issue 7 measured):
the baseline then also suffers the system's SCHED_FIFO threads, so it is an extra only.

``throttling_ab`` (an extra): the system alone with the kernel's RT throttling as the
machine has it and with it off (sched_rt_runtime_us = -1, put back after each run),
interleaved. Each system run also reports ``rt_cpu_share``: the share of the CPUs its
SCHED_FIFO threads used (teleop-launch's "real-time threads" line, rt_budget). Every run
(system, baseline, floor) reports ``steal_share``: the share of the machine's CPU time the
hypervisor gave to other guests while it ran (/proc/stat), the machine state the figure
was measured in.
"""
from __future__ import annotations

import contextlib
import os
import re
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from _common import PY, ROOT, median, ros_env, steal_meter, udp_meter
from _load import machine_load

SECONDS = 60.0
DT = 0.001
LATE_LIMIT_S = 0.005        # "a step more than 5 ms late"


def period_stats(periods: np.ndarray, dt: float = DT) -> dict:
    j = np.abs(periods - dt) * 1e6
    q = lambda p: float(np.percentile(j, p))
    return {"jitter_p50_us": q(50), "jitter_p99_us": q(99), "jitter_p999_us": q(99.9),
            "jitter_max_us": float(j.max()), "missed_deadlines": int(np.sum(periods > 2 * dt)),
            "periods": int(periods.size)}


def lateness_stats(late_s: np.ndarray) -> dict:
    us = late_s * 1e6
    q = lambda p: float(np.percentile(us, p))
    n_over = int(np.sum(late_s > LATE_LIMIT_S))
    return {"lateness_p50_us": q(50), "lateness_p99_us": q(99), "lateness_p999_us": q(99.9),
            "lateness_max_us": float(us.max()), "steps_over_5ms": n_over,
            "steps_over_5ms_fraction": n_over / us.size, "steps": int(us.size)}


def floor_run(seconds: float, load: str | None = None) -> dict:
    """The lone SCHED_FIFO sleeper for ``seconds``."""
    with tempfile.TemporaryDirectory(prefix="bench-rt-") as tmp, machine_load(load):
        out = Path(tmp) / "floor.npy"
        with steal_meter() as steal:
            proc = subprocess.run([PY, str(ROOT / "bench" / "rt_floor.py"), f"{seconds:g}",
                                   str(out)], env=ros_env(), capture_output=True, text=True,
                                  timeout=seconds + 60)
        if proc.returncode != 0:
            raise RuntimeError(f"rt_floor.py failed: {proc.stderr[-1000:]}")
        late = np.load(out)
    return {**period_stats(DT + np.diff(late)), **lateness_stats(late),
            "steal_share": steal["steal_share"], "scheduling": proc.stdout.strip()}


def baseline_run(seconds: float, load: str | None = None) -> dict:
    """The plain create_timer loop for ``seconds`` (+ 1 s start-up, not counted)."""
    with tempfile.TemporaryDirectory(prefix="bench-rt-") as tmp, machine_load(load):
        stamps = Path(tmp) / "baseline.npy"
        with steal_meter() as steal:
            subprocess.run([PY, str(ROOT / "bench" / "rt_baseline_timer.py"),
                            f"{seconds + 1:g}", str(stamps)], env=ros_env(),
                           capture_output=True, timeout=seconds + 60, check=True)
        return {**_baseline_stats(np.load(stamps), seconds),
                "steal_share": steal["steal_share"]}


def _baseline_stats(t: np.ndarray, seconds: float) -> dict:
    t = t[t > t[0] + 1.0]                  # skip the first second (start-up)
    t = t[: int(seconds / DT) + 1]
    return period_stats(np.diff(t))


def lost_from_table(stdout: str) -> tuple[int, int]:
    """(messages lost, messages published) from teleop-launch's table."""
    lost = published = 0
    for _, pub, rec in re.findall(r"^(/teleop/\S+)\s+(\d+)\s+(\d+)", stdout, re.M):
        published += int(pub)
        lost += max(0, int(pub) - int(rec))
    return lost, published


def launch_error(status: int, stderr: str) -> str:
    """A failed launch's reason: the launcher's own one-line error, else its last line."""
    lines = [ln.strip() for ln in stderr.splitlines() if ln.strip()]
    mine = [ln for ln in lines if ln.startswith("teleop-launch: error:")]
    last = mine[-1] if mine else lines[-1] if lines else "no message"
    return f"exit status {status}: {last}"


def system_run(seconds: float = SECONDS, env_extra=None, tree=None, load: str | None = None,
               baseline_beside: bool = False) -> dict:
    """teleop-launch --mode realtime for ``seconds``, under ``load``; with
    ``baseline_beside`` the baseline runs at the same moment (the concurrent extra).

    A run that failed (e.g. a loop so far behind that its peer refused the deliveries) is
    a result too: ``failed`` says why, and its figures are taken from its bag where that
    can be read (they stay in the medians: they are what the system did); without a
    readable bag the run has ``failed`` and the message counts only."""
    from teleop_scenario.config import load_scenario
    sc = load_scenario(duration=seconds)
    with tempfile.TemporaryDirectory(prefix="bench-rt-") as tmp, machine_load(load):
        bag, stamps = Path(tmp) / "rt.mcap", Path(tmp) / "baseline.npy"
        env = ros_env(env_extra, tree)
        base = None
        if baseline_beside:
            base = subprocess.Popen([PY, str(ROOT / "bench" / "rt_baseline_timer.py"),
                                     f"{seconds + 2:g}", str(stamps)], env=ros_env(),
                                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        with steal_meter() as steal, udp_meter() as udp:
            proc = subprocess.run([PY, "-m", "teleop_bringup.launch.cli", "--quiet", "--mode",
                                   "realtime", "--duration", f"{seconds:g}", "--bag", str(bag)],
                                  env=env, capture_output=True, text=True,
                                  timeout=seconds + 240)
        if base is not None:
            base.wait(timeout=seconds + 60)
        lost, published = lost_from_table(proc.stdout)
        failed = None
        if proc.returncode != 0 and not (lost and "lost" in proc.stderr):
            failed = launch_error(proc.returncode, proc.stderr)
        arrays = Path(tmp) / "rt.npz"          # read with the code that wrote the bag
        chk = subprocess.run([PY, str(ROOT / "bench" / "_bagcheck.py"), "rtarrays", str(bag),
                              str(arrays)], env=env, capture_output=True, text=True,
                             timeout=300)
        if chk.returncode != 0:
            if failed is not None:
                return {"failed": failed, "messages_lost": lost,
                        "messages_published": published, "steal_share": steal["steal_share"]}
            raise RuntimeError(f"reading the bag failed: {chk.stderr[-2000:]}")
        a = np.load(arrays)
        periods, late = [], []
        for side in ("master", "slave"):
            lat = np.asarray(a[f"{side}_lateness"], dtype=float)
            periods.append(DT + np.diff(lat))
            late.append(lat)
        share = re.search(r"^real-time threads: (\d+) %", proc.stdout, re.M)
        out = {"failed": failed, "loop": period_stats(np.concatenate(periods)), **udp,
               "rt_cpu_share": int(share.group(1)) / 100 if share else None,
               "steal_share": steal["steal_share"],
               **lateness_stats(np.concatenate(late)),
               "messages_lost": lost, "messages_published": published,
               "demoted": len(re.findall(r"cannot hold the real-time schedule", proc.stderr)),
               "warnings": len(re.findall(r"\[WARN\]", proc.stderr)),
               "warning_lines": [ln for ln in proc.stderr.splitlines() if "[WARN]" in ln][:10]}
        err = np.concatenate([a["master_remote_delay"] - sc.values["channel"]["T2"],
                              a["slave_remote_delay"] - sc.values["channel"]["T1"]]) * 1e3
        err = err[np.isfinite(err)]
        out.update(delay_error_p50_ms=float(np.percentile(err, 50)),
                   delay_error_p99_ms=float(np.percentile(err, 99)),
                   delay_error_abs_p99_ms=float(np.percentile(np.abs(err), 99)),
                   delay_error_max_ms=float(np.abs(err).max()), delay_samples=int(err.size))
        if base is not None:
            out["baseline"] = _baseline_stats(np.load(stamps), seconds)
        return out


def _flat(r: dict) -> dict:
    out = {f"loop_{k}": v for k, v in r.get("loop", {}).items()}
    out.update({f"baseline_{k}": v for k, v in r.get("baseline", {}).items()})
    out.update({k: v for k, v in r.items() if not isinstance(v, (dict, str, list))})
    return out


def summarise(runs: list[dict], prefix: str = "") -> dict:
    """Medians over ``runs`` of every figure any of them has (a failed run without a bag
    has none of the timing figures); ``failed_runs``: how many failed."""
    rows = [_flat(r) for r in runs]
    keys = list(dict.fromkeys(k for r in rows for k in r))
    s = {f"{prefix}{k}": median([r.get(k) for r in rows]) for k in keys}
    s[f"{prefix}repeats"] = len(runs)
    s[f"{prefix}failed_runs"] = sum(1 for r in runs if r.get("failed"))
    return s


def interleaved(pairs: int = 3, seconds: float = SECONDS, floor_seconds: float | None = None,
                progress=None) -> dict:
    """system, baseline, floor, system, baseline, floor ... each alone; medians over the
    pairs, every run kept in ``runs``."""
    floor_seconds = seconds if floor_seconds is None else floor_seconds
    runs = {"system": [], "baseline": [], "floor": []}
    for i in range(pairs):
        for name, fn in (("system", lambda: system_run(seconds)),
                         ("baseline", lambda: baseline_run(seconds)),
                         ("floor", lambda: floor_run(floor_seconds))):
            if progress:
                progress(f"real time, alone: pair {i + 1}/{pairs}, {name}")
            runs[name].append(fn())
    s = {**summarise(runs["system"]), **summarise(runs["baseline"], "baseline_alone_"),
         **summarise(runs["floor"], "floor_")}
    loop, base, floor = (s.get("loop_jitter_p99_us"), s["baseline_alone_jitter_p99_us"],
                         s["floor_jitter_p99_us"])
    # the ratio of the medians, and each pair's own ratio (the spread)
    # None where every system run failed without a bag
    s["jitter_p99_vs_baseline_alone"] = loop / base if loop is not None and base else None
    s["jitter_p99_vs_floor"] = loop / floor if loop is not None and floor else None
    s["pair_ratios_vs_baseline_alone"] = [
        r["loop"]["jitter_p99_us"] / b["jitter_p99_us"] if "loop" in r else None
        for r, b in zip(runs["system"], runs["baseline"])]
    s["pair_ratios_vs_floor"] = [r["loop"]["jitter_p99_us"] / f["jitter_p99_us"]
                                 if "loop" in r else None
                                 for r, f in zip(runs["system"], runs["floor"])]
    s["runs"] = runs
    return s


RT_RUNTIME = Path("/proc/sys/kernel/sched_rt_runtime_us")


@contextlib.contextmanager
def rt_throttling(runtime_us: int | None):
    """The kernel's RT runtime per period set to ``runtime_us`` (-1: no throttling) for
    the block and put back after it; None: left as it is."""
    if runtime_us is None:
        yield
        return
    old = RT_RUNTIME.read_text().strip()
    RT_RUNTIME.write_text(str(int(runtime_us)))
    try:
        yield
    finally:
        RT_RUNTIME.write_text(old)


def throttling_ab(pairs: int = 2, seconds: float = 30.0, progress=None) -> dict:
    """A labelled extra: the system alone with the kernel's RT throttling as the machine
    has it, then with it off (sched_rt_runtime_us = -1), interleaved, ``pairs`` times;
    what the throttling costs the loops. Needs root (else {"skipped": why})."""
    if not os.access(RT_RUNTIME, os.W_OK):
        return {"skipped": f"{RT_RUNTIME} is not writable (needs root)"}
    runs = {"default": [], "off": []}
    for i in range(pairs):
        for name, runtime in (("default", None), ("off", -1)):
            if progress:
                progress(f"real time, RT throttling {name}: pair {i + 1}/{pairs}")
            with rt_throttling(runtime):
                runs[name].append(system_run(seconds))
    s = {**summarise(runs["default"], "default_"), **summarise(runs["off"], "off_")}
    s["kernel_sched_rt_runtime_us"] = int(RT_RUNTIME.read_text())
    s["runs"] = runs
    return s


def concurrent(seconds: float = SECONDS, repeats: int = 1) -> dict:
    """The system and the baseline at the same moment (issue 7's figure; an extra)."""
    s = summarise([system_run(seconds, baseline_beside=True) for _ in range(repeats)])
    s["jitter_p99_ratio"] = s["loop_jitter_p99_us"] / s["baseline_jitter_p99_us"]
    return s


def run(repeats: int = 3, seconds: float = SECONDS, variants=None, load: str | None = None,
        baseline: bool = True) -> dict:
    """Variants of the system ({name: (env_extra, tree)}), interleaved, each alone, with
    the baseline and the floor (half as long) alone after each round, under ``load``
    (bench/ablation.py)."""
    variants = variants or {"current": ({}, None)}
    runs = {name: [] for name in variants}
    base, floor = [], []
    for _ in range(repeats):
        for name, (env_extra, tree) in variants.items():
            runs[name].append(system_run(seconds, env_extra, tree, load=load))
        if baseline:
            base.append(baseline_run(seconds, load=load))
            floor.append(floor_run(seconds / 2, load=load))
    out = {name: summarise(r) for name, r in runs.items()}
    if base:
        b = {**summarise(base, "baseline_alone_"), **summarise(floor, "floor_")}
        for name in out:
            out[name].update(b)
            loop = out[name].get("loop_jitter_p99_us")
            out[name]["jitter_p99_ratio"] = (loop / b["baseline_alone_jitter_p99_us"]
                                             if loop is not None else None)
    return out


if __name__ == "__main__":
    import argparse
    import json
    import sys
    p = argparse.ArgumentParser(description="real-time benchmark: interleaved runs alone "
                                "(default), or one kind of run")
    p.add_argument("--pairs", type=int, default=1)
    p.add_argument("--seconds", type=float, default=SECONDS)
    p.add_argument("--only", choices=("system", "baseline", "floor", "concurrent"),
                   help="one run of that kind instead of the interleaved runs")
    p.add_argument("--load", help="cpu, memio or cpu+memio during the run(s)")
    p.add_argument("--env", action="append", default=[], metavar="K=V",
                   help="extra environment for the system run (--only system)")
    a = p.parse_args()
    log = lambda m: print(f"[bench_realtime] {m}", file=sys.stderr, flush=True)
    if a.only == "system":
        res = system_run(a.seconds, dict(kv.split("=", 1) for kv in a.env), load=a.load)
    elif a.only == "baseline":
        res = baseline_run(a.seconds, a.load)
    elif a.only == "floor":
        res = floor_run(a.seconds, a.load)
    elif a.only == "concurrent":
        res = concurrent(a.seconds)
    else:
        res = interleaved(a.pairs, a.seconds, progress=log)
        res.pop("runs")
    print(json.dumps(res, indent=1))
