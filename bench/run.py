"""`make bench`: the benchmarks of issues 7 and 14, a table on stdout and bench/results.json.

Sections (each figure a median over repeats, every comparison measured in the same run):

  host        what a wakeup across processes costs here: a pipe ping-pong on one CPU and
              across two, interleaved (on a VM the second goes through the hypervisor)
                                                                          (host_wakeup)
  reference   reference simulator, 50 s paper scenario: steps/s        (bench_reference)
  lockstep    teleop-launch --mode lockstep, 3 nodes + recorder as processes: real-time
              factor of the stepping, end to end, its split, bit-exact   (bench_lockstep)
  lockstep_arm  the same for the 2-DOF arms, slave in MuJoCo (config/planar2.yaml, 50 s)
  realtime    like for like, each run alone, interleaved: the system's 1 kHz loops, a
              plain create_timer loop, a lone SCHED_FIFO sleeper (the floor); delay
              accuracy; the system beside the timer loop as a labelled extra
                                                                          (bench_realtime)
  loaded      the real-time run with a CPU hog per core, and with the hogs plus a
              memory/IO-heavy process; the floor under the same load    (bench_loaded)
  recorder    sustained lossless message rate of the recorder process, view off and on
                                                                          (bench_recorder)
  view        the 50 s lock-step teleop-launch with the per-sample view off, on, and on
              with the live Foxglove server (no client), interleaved      (bench_view)
  scaling     lock-step wall time against scenario length (10/50/200 s) and against
              1/2/4 launches at once on separate domains              (bench_scaling)
  stability   one Llewellyn check over 1e5 frequencies, one max-delay bisection
              (bench_stability, the stability analysis' own benchmark)
  memory      peak RSS against run length (50, 500, 3600 s of scenario): teleop-sim, each
              node, the launcher and its bag read-back (time too)       (bench_memory)

``python bench/run.py [--quick] [--only SECTION ...] [--out FILE]``. Writing the default
bench/results.json also appends the run's headline line to bench/history.jsonl (one line a
committed run: date, commit, host, headline figures); --out elsewhere does not. ROS traffic stays on
this machine (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST) on $ROS_DOMAIN_ID, or a domain
derived from the pid. --quick: fewer and shorter runs (a smoke test, not the figures;
memory then measures 50 and 200 s only). The machine's load average is sampled every 10 s
during the whole run (``load_avg``).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import threading
import time
import traceback
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 100))

from _common import machine  # noqa: E402
from _table import TARGETS, headline, table  # noqa: E402

HISTORY = HERE / "history.jsonl"
# the figures of bench/history.jsonl: every target's key and the reference simulator's speed
HISTORY_KEYS = ("reference_steps_per_s", *TARGETS)
SECTIONS = ("host", "reference", "lockstep", "lockstep_arm", "realtime", "loaded", "recorder",
            "view", "scaling", "stability", "memory")
ARM_CONFIG = str(HERE.parent / "config" / "planar2.yaml")


def log(msg: str) -> None:
    print(f"[bench] {msg}", file=sys.stderr, flush=True)


def plan(quick: bool) -> dict:
    """Repeats and lengths of each section (the full run, or --quick's smoke test)."""
    if quick:
        return {"host_pairs": 1, "reference_repeats": 2, "lockstep_repeats": 1, "rt_pairs": 1,
                "rt_seconds": 20.0, "floor_seconds": 10.0, "concurrent_seconds": 20.0,
                "throttling_pairs": 1, "throttling_seconds": 10.0,
                "loaded_seconds": 20.0, "recorder_repeats": 1, "view_repeats": 1,
                "scaling_lengths": (10.0, 50.0), "scaling_concurrency": (1, 2),
                "stability_repeats": 1, "memory_lengths": (50.0, 200.0)}
    return {"host_pairs": 3, "reference_repeats": 5, "lockstep_repeats": 3, "rt_pairs": 3,
            "rt_seconds": 60.0,
            "floor_seconds": 30.0, "concurrent_seconds": 60.0, "loaded_seconds": 60.0,
            "throttling_pairs": 2, "throttling_seconds": 30.0,
            "recorder_repeats": 3, "view_repeats": 3, "scaling_lengths": (10.0, 50.0, 200.0),
            "scaling_concurrency": (1, 2, 4), "stability_repeats": 3,
            "memory_lengths": (50.0, 500.0, 3600.0)}


def _recorder(repeats: int) -> dict:
    """The recorder's sweep, view off (the figure) with the view-on variant's keys."""
    import bench_recorder
    both = bench_recorder.run(repeats=repeats)
    r = both["current"]
    r.pop("sweeps_detail", None)
    for key in ("lossless_rate_per_s", "achieved_per_s", "bytes_at_best", "lower_bound",
                "sweeps"):
        r[f"view_on_{key}"] = both["view_on"][key]
    return r


def _memory(lengths) -> dict:
    """bench_memory in a process of its own: Linux keeps a process's peak RSS across fork
    and exec (ru_maxrss), so every process this one (grown by the sections before) started
    itself would report at least this one's peak (measured: teleop-sim, the launcher and
    the read-back all "153 MB" in a --quick run)."""
    proc = subprocess.run([sys.executable, str(HERE / "bench_memory.py"), "--durations",
                           *(f"{d:g}" for d in lengths)], capture_output=True, text=True,
                          timeout=3600 + 10 * sum(lengths))
    if proc.returncode != 0:
        raise RuntimeError(f"bench_memory.py failed ({proc.returncode}): {proc.stderr[-800:]}")
    return json.loads(proc.stdout[proc.stdout.index("{"):])


def run_section(name: str, p: dict) -> dict:
    if name == "host":
        import host_wakeup
        return host_wakeup.run(pairs=p["host_pairs"])
    if name == "reference":
        import bench_reference
        return bench_reference.run(repeats=p["reference_repeats"])
    if name in ("lockstep", "lockstep_arm"):
        import bench_lockstep
        return bench_lockstep.run(repeats=p["lockstep_repeats"], config=(
            ARM_CONFIG if name == "lockstep_arm" else None))["current"]
    if name == "realtime":
        import bench_realtime
        out = bench_realtime.interleaved(p["rt_pairs"], p["rt_seconds"], p["floor_seconds"],
                                         progress=log)
        log("real time: the system beside the timer loop (the concurrent extra)")
        out["concurrent"] = bench_realtime.concurrent(p["concurrent_seconds"])
        out["throttling"] = bench_realtime.throttling_ab(p["throttling_pairs"],
                                                         p["throttling_seconds"], progress=log)
        return out
    if name == "loaded":
        import bench_loaded
        return bench_loaded.run(p["loaded_seconds"], progress=log)
    if name == "recorder":
        return _recorder(p["recorder_repeats"])
    if name == "view":
        import bench_view
        return bench_view.run(repeats=p["view_repeats"])
    if name == "scaling":
        import bench_scaling
        return bench_scaling.run(p["scaling_lengths"], p["scaling_concurrency"], progress=log)
    if name == "stability":
        try:
            import bench_stability
        except ImportError as err:
            return {"missing": f"bench/bench_stability.py: {err}"}
        return bench_stability.run(repeats=p["stability_repeats"])
    if name == "memory":
        return _memory(p["memory_lengths"])
    raise ValueError(name)


def run_sections(names, quick: bool) -> dict:
    out: dict = {}
    p = plan(quick)
    for name in names:
        t0 = time.monotonic()
        log(f"{name} ...")
        try:
            out[name] = run_section(name, p)
        except Exception as err:   # one section failing must not lose the others
            traceback.print_exc()
            out[name] = {"error": f"{type(err).__name__}: {err}"}
        out[name]["bench_wall_s"] = time.monotonic() - t0
        out[name]["load_avg_after"] = [round(x, 2) for x in os.getloadavg()]
    return out


class LoadSampler:
    """The 1-minute load average every ``period`` s while the benchmarks run."""

    def __init__(self, period: float = 10.0):
        self.samples: list[float] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, args=(period,), daemon=True)

    def _run(self, period: float) -> None:
        while not self._stop.is_set():
            self.samples.append(round(os.getloadavg()[0], 2))
            self._stop.wait(period)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()

    def summary(self) -> dict:
        xs = sorted(self.samples)
        if not xs:
            return {}
        return {"min": xs[0], "median": xs[len(xs) // 2], "max": xs[-1], "samples": self.samples}


def compile_sources() -> None:
    """Write the sources' bytecode first: with PYTHONDONTWRITEBYTECODE set (this machine's
    shells have it) every node process of every launch would otherwise compile each module
    changed since its last .pyc (about 40 ms of CPU per process on a fresh clone)."""
    import compileall
    compileall.compile_dir(str(HERE.parent / "src"), quiet=1)


def history_entry(res: dict, commit: str | None) -> dict:
    """One line of bench/history.jsonl for the results ``res`` of bench/run.py.

    Parameters
    ----------
    res : dict
        What bench/run.py writes to results.json (``started``, ``machine``, ``headline``).
    commit : str or None
        The commit whose tree was measured.

    Returns
    -------
    dict
        ``date``, ``commit``, ``host`` (CPU, cores, kernel), ``quick`` and the headline
        figures of HISTORY_KEYS (None where a section did not run).
    """
    m, h = res.get("machine", {}), res.get("headline", res)
    return {"date": res.get("started"), "commit": commit,
            "host": f"{m.get('cores')} x {m.get('cpu')}, Linux {m.get('kernel')}",
            "quick": bool(res.get("quick")), **{k: h.get(k) for k in HISTORY_KEYS}}


def append_history(res: dict, commit: str | None, path: Path = HISTORY) -> dict:
    """Append the run's line (history_entry) to ``path``; return it."""
    entry = history_entry(res, commit)
    with open(path, "a") as f:
        f.write(json.dumps(entry, default=float) + "\n")
    return entry


def head_commit() -> str | None:
    """The short hash of the checkout's HEAD, with ``+dirty`` when files differ; None off git."""
    git = lambda *a: subprocess.run(["git", *a], cwd=HERE, capture_output=True, text=True)
    head = git("rev-parse", "--short", "HEAD")
    if head.returncode:
        return None
    dirty = git("status", "--porcelain", "--untracked-files=no", "--", "src", "config").stdout
    return head.stdout.strip() + ("+dirty" if dirty.strip() else "")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="fewer and shorter runs (smoke test)")
    p.add_argument("--only", nargs="+", choices=SECTIONS, help="run only these sections")
    p.add_argument("--out", default=str(HERE / "results.json"))
    a = p.parse_args(argv)
    t0 = time.time()
    compile_sources()
    res = {"machine": machine(), "quick": a.quick, "started": time.strftime(
        "%Y-%m-%d %H:%M:%S"), "ros_domain_id": os.environ["ROS_DOMAIN_ID"],
        "nice": os.nice(0), "plan": plan(a.quick)}
    with LoadSampler() as sampler:
        res["sections"] = run_sections(a.only or SECTIONS, a.quick)
    res["load_avg"] = sampler.summary()
    res["headline"] = headline(res["sections"])
    res.update(res["headline"])                 # the issues' keys at the top level too
    res["bench_wall_s"] = time.time() - t0
    Path(a.out).write_text(json.dumps(res, indent=1, default=float) + "\n")
    if Path(a.out).resolve() == (HERE / "results.json").resolve():
        append_history(res, head_commit())
    print(table(res))
    print(f"\nwrote {a.out} ({res['bench_wall_s']:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
