"""bench/run.py's headline keys (bench/results.json), targets and table.

``python bench/_table.py`` rewrites the table of docs/performance.md (between the
``bench-table`` markers) from bench/results.json; test/test_bench_tools.py checks that the
committed table is what results.json generates.
"""
from __future__ import annotations

import json
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "bench" / "results.json"
DOC = ROOT / "docs" / "performance.md"
BEGIN, END = "<!-- bench-table:begin -->", "<!-- bench-table:end -->"

TARGETS = {   # key: (comparison, threshold)
    "lockstep_realtime_factor": (">=", 25.0),
    "lockstep_end_to_end_factor": (">=", 15.0),
    "rt_jitter_vs_baseline_alone": ("<=", 0.5),
    "rt_jitter_vs_floor": ("<=", 1.5),
    "delay_error_p99_ms": ("<=", 1.0),
    "rt_loaded_p99_lateness_us": ("<=", 1000.0),
    "rt_loaded_messages_lost": ("<=", 0),
    "rt_loaded_steps_over_5ms_fraction": ("<=", 0.0005),
    "recorder_msgs_per_s": (">=", 20000.0),
    "lockstep_arm_realtime_factor": (">=", 10.0),
    "memory_growth_max": ("<=", 2.0),
    "readback_peak_mb": ("<=", 200.0),
}


def _ratio(a, b):
    return a / b if a is not None and b else None


def headline(sections: dict) -> dict:
    """The issues' keys (None where a section did not run or failed)."""
    g = lambda sec, key: sections.get(sec, {}).get(key)
    rt = sections.get("realtime", {})
    conc = rt.get("concurrent", {}) if isinstance(rt.get("concurrent"), dict) else {}
    thr = rt.get("throttling", {}) if isinstance(rt.get("throttling"), dict) else {}
    loaded = sections.get("loaded", {})
    cpu = loaded.get("cpu", {}) if isinstance(loaded.get("cpu"), dict) else {}
    memio = loaded.get("cpu+memio", {}) if isinstance(loaded.get("cpu+memio"), dict) else {}
    ref, lock = g("reference", "steps_per_s"), g("lockstep", "realtime_factor")
    stepping = g("lockstep", "stepping_s")
    lock_steps = 50_000 / stepping if stepping else None
    loop = g("realtime", "loop_jitter_p99_us")
    lost = [x.get("messages_lost") for x in (cpu, memio) if x]
    out = {
        # the host: a wakeup across processes on one CPU and across two (µs, round trip)
        "host_wakeup_same_cpu_us": g("host", "same_cpu_roundtrip_p50_us"),
        "host_wakeup_cross_cpu_us": g("host", "cross_cpu_roundtrip_p50_us"),
        "host_wakeup_cross_vs_same": g("host", "cross_vs_same"),
        "reference_steps_per_s": ref,
        "reference_steal_share": g("reference", "steal_share"),
        "lockstep_steal_share": g("lockstep", "steal_share"),
        "lockstep_realtime_factor": lock,
        "lockstep_vs_reference": _ratio(lock_steps, ref),
        "lockstep_end_to_end_factor": g("lockstep", "end_to_end_factor"),
        "lockstep_startup_s": g("lockstep", "startup_s"),
        "lockstep_stepping_s": stepping,
        "lockstep_bit_exact": g("lockstep", "bit_exact"),
        "lockstep_arm_realtime_factor": g("lockstep_arm", "realtime_factor"),
        "lockstep_arm_end_to_end_factor": g("lockstep_arm", "end_to_end_factor"),
        "lockstep_arm_bit_exact": g("lockstep_arm", "bit_exact"),
        # real time, each run alone (interleaved)
        "rt_p99_jitter_us": loop,
        "rt_baseline_alone_p99_jitter_us": g("realtime", "baseline_alone_jitter_p99_us"),
        "rt_floor_p99_jitter_us": g("realtime", "floor_jitter_p99_us"),
        "rt_jitter_vs_baseline_alone": _ratio(loop, g("realtime",
                                                      "baseline_alone_jitter_p99_us")),
        "rt_jitter_vs_floor": _ratio(loop, g("realtime", "floor_jitter_p99_us")),
        "rt_missed_deadlines": g("realtime", "loop_missed_deadlines"),
        "rt_failed_runs": g("realtime", "failed_runs"),
        "delay_error_p99_ms": g("realtime", "delay_error_abs_p99_ms"),
        # the extra: the system and the timer loop at the same moment (issue 7's figure)
        "rt_concurrent_p99_jitter_us": conc.get("loop_jitter_p99_us"),
        "rt_baseline_p99_jitter_us": conc.get("baseline_jitter_p99_us"),
        "rt_jitter_vs_baseline": conc.get("jitter_p99_ratio"),
        "rt_cpu_share": g("realtime", "rt_cpu_share"),
        "rt_steps_over_5ms_fraction": g("realtime", "steps_over_5ms_fraction"),
        # the machine's state: the share of its CPU time the hypervisor gave to others
        "rt_steal_share": g("realtime", "steal_share"),
        "rt_baseline_alone_steal_share": g("realtime", "baseline_alone_steal_share"),
        "rt_floor_steal_share": g("realtime", "floor_steal_share"),
        # the extra: RT throttling as the machine has it, then off (interleaved, alone)
        "rt_throttling_default_p99_jitter_us": thr.get("default_loop_jitter_p99_us"),
        "rt_throttling_default_steps_over_5ms_fraction": thr.get(
            "default_steps_over_5ms_fraction"),
        "rt_throttling_off_p99_jitter_us": thr.get("off_loop_jitter_p99_us"),
        "rt_throttling_off_steps_over_5ms_fraction": thr.get("off_steps_over_5ms_fraction"),
        "rt_throttling_off_vs_floor": _ratio(thr.get("off_loop_jitter_p99_us"),
                                             g("realtime", "floor_jitter_p99_us")),
        # loaded
        "rt_loaded_p99_lateness_us": cpu.get("lateness_p99_us"),
        "rt_loaded_cpu_share": cpu.get("rt_cpu_share"),
        "rt_loaded_steal_share": cpu.get("steal_share"),
        "rt_loaded_max_lateness_us": cpu.get("lateness_max_us"),
        "rt_loaded_steps_over_5ms_fraction": cpu.get("steps_over_5ms_fraction"),
        "rt_loaded_messages_lost": sum(lost) if lost and None not in lost else None,
        "rt_loaded_failed_runs": (sum(x.get("failed_runs") or 0 for x in (cpu, memio) if x)
                                  if cpu or memio else None),
        "rt_loaded_p99_jitter_us": cpu.get("loop_jitter_p99_us"),
        "rt_loaded_delay_error_p99_ms": cpu.get("delay_error_abs_p99_ms"),
        "rt_loaded_floor_p99_lateness_us": cpu.get("floor_lateness_p99_us"),
        "rt_loaded_floor_steps_over_5ms_fraction": cpu.get("floor_steps_over_5ms_fraction"),
        "rt_loaded_memio_p99_lateness_us": memio.get("lateness_p99_us"),
        "rt_loaded_memio_steps_over_5ms_fraction": memio.get("steps_over_5ms_fraction"),
        "rt_loaded_memio_messages_lost": memio.get("messages_lost"),
        "recorder_msgs_per_s": g("recorder", "lossless_rate_per_s"),
        "recorder_view_on_msgs_per_s": g("recorder", "view_on_lossless_rate_per_s"),
        "view_off_wall_s": (g("view", "view_off") or {}).get("wall_s"),
        "view_on_wall_s": (g("view", "view_on") or {}).get("wall_s"),
        "view_on_foxglove_wall_s": (g("view", "view_on_foxglove") or {}).get("wall_s"),
        "stability_check_s": g("stability", "stability_check_s"),
        "max_delay_bisection_s": g("stability", "max_delay_bisection_s"),
        "memory_growth_max": _growth_max(sections.get("memory", {})),
        "readback_peak_mb": g("memory", "readback_peak_max_mb"),
        "launcher_peak_mb": g("memory", "launcher_peak_max_mb"),
    }
    sc = sections.get("scaling", {})
    for r in sc.get("length", []) if isinstance(sc.get("length"), list) else []:
        out[f"lockstep_wall_{r['duration_s']:g}s_s"] = r["wall_s"]
    out["lockstep_fixed_s"] = sc.get("fixed_s")
    out["lockstep_wall_per_simulated_s"] = sc.get("wall_per_simulated_s")
    for r in sc.get("concurrency", []) if isinstance(sc.get("concurrency"), list) else []:
        out[f"lockstep_concurrent_{r['launches']}_makespan_s"] = r["makespan_s"]
        out[f"lockstep_concurrent_{r['launches']}_throughput"] = r["throughput_sim_s_per_s"]
    return out


def _growth_max(mem: dict):
    """The largest peak-RSS ratio, longest over shortest run, of teleop-sim and the nodes."""
    growth = [mem.get("sim_growth"), *(mem.get("node_growth") or {}).values()]
    growth = [g for g in growth if g is not None]
    return max(growth) if growth else None


def verdict(key, value) -> str:
    if key not in TARGETS:
        return ""
    if value is None:
        return "not measured"
    op, th = TARGETS[key]
    ok = value >= th if op == ">=" else value <= th
    return f"{'met' if ok else 'MISSED'} ({op} {th:g})"


def _pct(v) -> str:
    return "-" if v is None else f"{100 * v:.2g}"


def fmt(v, nd=3) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "NO"
    if isinstance(v, float):
        return f"{v:,.{nd}g}" if abs(v) < 1e4 else f"{v:,.0f}"
    return str(v)


def _q(d: dict, prefix: str, unit: str = "us") -> str:
    return "/".join(fmt(d.get(f"{prefix}_{q}_{unit}")) for q in ("p50", "p99", "p999", "max"))


def _throttle_note(rt: dict) -> str:
    """What the kernel's RT throttling was during the run (sched_rt_runtime_us, read by
    the throttling extra): e.g. 950000 of a 1 s period lets real-time threads have 0.95 of
    each CPU; the whole period or -1, no throttling."""
    thr = rt.get("throttling") if isinstance(rt.get("throttling"), dict) else {}
    runtime = thr.get("kernel_sched_rt_runtime_us")
    if runtime is None:
        return ""
    if runtime < 0 or runtime >= 1_000_000:
        return f"(no RT throttling: sched_rt_runtime_us {runtime})"
    return f"(kernel throttles at {runtime / 1e6:.2f} of each CPU)"


def _rows(res: dict) -> list[tuple]:
    h, s = res["headline"], res["sections"]
    lk, rt = s.get("lockstep", {}), s.get("realtime", {})
    conc = rt.get("concurrent", {}) if isinstance(rt.get("concurrent"), dict) else {}
    v = lambda key: verdict(key, h.get(key))
    rows = [
        ("host: pipe round trip between processes, one CPU / two",
         f"{fmt(h.get('host_wakeup_same_cpu_us'))} / {fmt(h.get('host_wakeup_cross_cpu_us'))}",
         "us p50", f"ratio {fmt(h.get('host_wakeup_cross_vs_same'))}"),
        ("reference simulator (50 s paper scenario)", fmt(h["reference_steps_per_s"], 4),
         "steps/s", f"hypervisor steal {_pct(h.get('reference_steal_share'))} %; "
         f"lock-step runs {_pct(h.get('lockstep_steal_share'))} %"),
        ("lock-step: real-time factor (stepping)", fmt(h["lockstep_realtime_factor"]), "x",
         v("lockstep_realtime_factor")),
        ("  end-to-end factor (whole teleop-launch)", fmt(h["lockstep_end_to_end_factor"]),
         "x", v("lockstep_end_to_end_factor")),
        ("  start-up / stepping / after / whole", "/".join(fmt(lk.get(k)) for k in (
            "startup_s", "stepping_s", "after_s", "wall_s")), "s", ""),
        ("  after = finishing / report / reaping", "/".join(fmt(lk.get(k)) for k in (
            "launcher_finishing_s", "launcher_report_s", "launcher_reaping_s")), "s", ""),
        ("  CPU: master / slave / channel / recorder / launcher; all",
         "/".join(fmt(lk.get(f"cpu_{k}_s")) for k in (
             "master", "slave", "channel", "recorder", "launcher"))
         + f"; {fmt(lk.get('cpu_all_s'))}", "s", "(each process's own figure)"),
        ("  vs reference simulator speed; bit-exact", f"{fmt(h['lockstep_vs_reference'])}; "
         f"{fmt(h['lockstep_bit_exact'])}", "", ""),
        ("2-DOF lock-step (MuJoCo slave, planar2.yaml): real-time factor",
         fmt(h["lockstep_arm_realtime_factor"]), "x", v("lockstep_arm_realtime_factor")),
        ("  start-up / stepping / whole; bit-exact", "/".join(fmt(s.get(
            "lockstep_arm", {}).get(k)) for k in ("startup_s", "stepping_s", "wall_s"))
         + f"; {fmt(h['lockstep_arm_bit_exact'])}", "s", ""),
        ("real time, each alone: loop |period-dt| p50/p99/p99.9/max",
         _q(rt, "loop_jitter"), "us", ""),
        ("  missed deadlines (periods > 2 ms), all pairs' median; runs that failed",
         f"{fmt(rt.get('loop_missed_deadlines'))}; {fmt(rt.get('failed_runs'))} of "
         f"{fmt(rt.get('repeats'))}", "", ""),
        ("  create_timer loop alone: p50/p99/p99.9/max", _q(rt, "baseline_alone_jitter"),
         "us", ""),
        ("  lone SCHED_FIFO sleeper (floor): p50/p99/p99.9/max", _q(rt, "floor_jitter"),
         "us", ""),
        ("  loop p99 / timer loop p99", fmt(h["rt_jitter_vs_baseline_alone"]), "ratio",
         v("rt_jitter_vs_baseline_alone")),
        ("  loop p99 / floor p99", fmt(h["rt_jitter_vs_floor"]), "ratio",
         v("rt_jitter_vs_floor")),
        ("  delivered - requested delay p50 / p99 |err|",
         f"{fmt(rt.get('delay_error_p50_ms'))} / {fmt(h['delay_error_p99_ms'])}", "ms",
         v("delay_error_p99_ms")),
        ("  (extra) side by side: loop p99 / timer p99 / ratio",
         f"{fmt(conc.get('loop_jitter_p99_us'))} / {fmt(conc.get('baseline_jitter_p99_us'))}"
         f" / {fmt(conc.get('jitter_p99_ratio'))}", "us", "(concurrent: not like for like)"),
        ("  real-time threads' share of the CPUs; steps > 5 ms late",
         f"{fmt(h.get('rt_cpu_share'))}; {fmt(h.get('rt_steps_over_5ms_fraction'))}",
         "fraction", _throttle_note(rt)),
        ("  hypervisor steal while they ran: system / timer loop / floor",
         f"{_pct(h.get('rt_steal_share'))} / {_pct(h.get('rt_baseline_alone_steal_share'))}"
         f" / {_pct(h.get('rt_floor_steal_share'))}", "% of CPU time", "(/proc/stat)"),
        ("  (extra) RT throttling default / off: loop p99; > 5 ms",
         f"{fmt(h.get('rt_throttling_default_p99_jitter_us'))} / "
         f"{fmt(h.get('rt_throttling_off_p99_jitter_us'))}; "
         f"{fmt(h.get('rt_throttling_default_steps_over_5ms_fraction'))} / "
         f"{fmt(h.get('rt_throttling_off_steps_over_5ms_fraction'))}", "us; fraction",
         "(sched_rt_runtime_us -1, interleaved)"),
    ]
    for load, d in (s.get("loaded") or {}).items():
        if not isinstance(d, dict) or "lateness_p99_us" not in d:
            continue
        key = "rt_loaded" if load == "cpu" else None
        rows += [
            (f"loaded ({load}): lateness p50/p99/p99.9/max", _q(d, "lateness"), "us",
             v("rt_loaded_p99_lateness_us") if key else ""),
            ("  steps > 5 ms late (fraction); missed deadlines",
             f"{fmt(d.get('steps_over_5ms'))} ({fmt(d.get('steps_over_5ms_fraction'))}); "
             f"{fmt(d.get('loop_missed_deadlines'))}", "",
             v("rt_loaded_steps_over_5ms_fraction") if key else ""),
            ("  messages lost / published; delay |err| p99",
             f"{fmt(d.get('messages_lost'))} / {fmt(d.get('messages_published'))}; "
             f"{fmt(d.get('delay_error_abs_p99_ms'))} ms", "",
             v("rt_loaded_messages_lost") if key else ""),
            *([("  the run failed", str(d["failed"]), "", "")] if d.get("failed") else []),
            ("  real-time threads' share of the CPUs; hypervisor steal",
             f"{fmt(d.get('rt_cpu_share'))}; {_pct(d.get('steal_share'))} %", "fraction", ""),
            ("  floor under the same load: lateness p99/max; > 5 ms",
             f"{fmt(d.get('floor_lateness_p99_us'))}/{fmt(d.get('floor_lateness_max_us'))}; "
             f"{fmt(d.get('floor_steps_over_5ms_fraction'))}", "us; fraction", ""),
        ]
    rows += [
        ("recorder: sustained lossless rate", fmt(h["recorder_msgs_per_s"]), "msgs/s",
         v("recorder_msgs_per_s")),
        ("  with the per-sample view on (13 view messages a step)",
         fmt(h["recorder_view_on_msgs_per_s"]), "msgs/s",
         verdict("recorder_msgs_per_s", h["recorder_view_on_msgs_per_s"])),
        ("  load generator short of the rate asked from", fmt(
            s.get("recorder", {}).get("generator_limited_above_per_s")), "msgs/s",
         "(the figure is a lower bound)" if s.get("recorder", {}).get("lower_bound") else ""),
        ("50 s lock-step teleop-launch: view off / on / on + Foxglove server",
         f"{fmt(h['view_off_wall_s'])} / {fmt(h['view_on_wall_s'])} / "
         f"{fmt(h['view_on_foxglove_wall_s'])}", "s", ""),
    ]
    sc = s.get("scaling", {})
    if isinstance(sc.get("length"), list):
        rows.append(("scaling: wall time for 10/50/200 s scenarios", "/".join(
            fmt(r["wall_s"]) for r in sc["length"]), "s",
            f"fixed {fmt(sc.get('fixed_s'))} s + {fmt(sc.get('wall_per_simulated_s'))} "
            f"s per simulated s"))
    if isinstance(sc.get("concurrency"), list):
        rows.append(("  1/2/4 launches at once: makespan", "/".join(
            fmt(r["makespan_s"]) for r in sc["concurrency"]), "s", "throughput " + "/".join(
            fmt(r["throughput_sim_s_per_s"]) for r in sc["concurrency"]) + " sim s per s"))
    rows += [
        ("stability check, 1e5 frequencies; max-delay bisection",
         f"{fmt(h['stability_check_s'])}; {fmt(h['max_delay_bisection_s'])}", "s", ""),
    ]
    rows += memory_rows(s.get("memory", {}), h)
    return rows


def memory_rows(mem: dict, h: dict) -> list[tuple[str, str, str, str]]:
    """The table's memory rows: peak RSS per run length, growth, read-back time."""
    if not mem.get("sim"):
        return [("memory", "-", "", "not measured" if "error" not in mem else mem["error"])]
    lengths = list(mem["sim"])
    per = lambda f: " / ".join(fmt(f(d)) for d in lengths)      # noqa: E731
    launch = mem["launch"]
    rows = [(f"peak RSS at {' / '.join(lengths)} s of scenario: teleop-sim",
             per(lambda d: mem["sim"][d]["peak_mb"]), "MB", "")]
    for node in sorted(launch[lengths[0]]["nodes_peak_mb"]):
        rows.append((f"  {node} node", per(lambda d: launch[d]["nodes_peak_mb"].get(node)),
                     "MB", ""))
    rows += [("  launcher (run + read-back)", per(lambda d: launch[d]["launcher_peak_mb"]),
              "MB", ""),
             ("  read-back alone", per(lambda d: launch[d]["readback_peak_mb"]), "MB",
              verdict("readback_peak_mb", h["readback_peak_mb"])),
             ("  read-back time", per(lambda d: launch[d]["readback_s"]), "s", ""),
             ("  largest growth, shortest to longest run", fmt(h["memory_growth_max"]), "x",
              verdict("memory_growth_max", h["memory_growth_max"]))]
    return rows


def table(res: dict) -> str:
    rows = _rows(res)
    w0 = max(len(r[0]) for r in rows)
    w1 = max(len(r[1]) for r in rows)
    m = res["machine"]
    la = res.get("load_avg", {})
    lines = [f"machine: {m['cores']} cores ({m['cpu']}), Linux {m['kernel']}, Python "
             f"{m['python']}, rclpy {m['rclpy']}, Fast DDS {m['fast_dds']} "
             f"(rmw_fastrtps_cpp {m['rmw_fastrtps_cpp']}); load average at start "
             f"{m['load_avg_at_start']}, during the run min/median/max "
             f"{la.get('min')}/{la.get('median')}/{la.get('max')}", ""]
    lines += [f"{a:<{w0}}  {b:>{w1}} {c:<12} {d}" for a, b, c, d in rows]
    return "\n".join(lines)


def markdown(res: dict) -> str:
    """The table of ``table`` as markdown: the machine line, then one row per figure.

    Parameters
    ----------
    res : dict
        What bench/run.py writes to results.json.

    Returns
    -------
    str
        The machine line and a markdown table (figure, value, unit, target or note).
    """
    machine_line = table(res).split("\n", 1)[0]
    cell = lambda text: text.strip().replace("|", "\\|") or " "
    lines = [f"Machine: {machine_line.removeprefix('machine: ')}.", "",
             "| figure | value | unit | target / note |", "| --- | ---: | --- | --- |"]
    sub = lambda text: ("· " if text.startswith("  ") else "") + cell(text)   # a sub-row
    lines += [f"| {sub(a)} | {cell(b)} | {cell(c)} | {cell(d)} |" for a, b, c, d in _rows(res)]
    return "\n".join(lines)


def update_doc(doc: Path = DOC, results: Path = RESULTS) -> bool:
    """Rewrite the block between BEGIN and END in ``doc`` from ``results``; True if changed."""
    text = doc.read_text()
    block = f"{BEGIN}\n{markdown(json.loads(results.read_text()))}\n{END}"
    new = re.sub(re.escape(BEGIN) + ".*?" + re.escape(END), lambda _: block, text, flags=re.S)
    if new != text:
        doc.write_text(new)
    return new != text


if __name__ == "__main__":
    print(f"updated {DOC}" if update_doc() else f"{DOC} already current")
    sys.exit(0)
