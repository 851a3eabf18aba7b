"""Where a teleop-launch run's wall time and CPU went (``teleop-launch --timings``).

The launcher marks the wall-clock times of its phases; the bag's own statistics (first and
last message) split the nodes' part into start-up and stepping. Each node's summary says
the CPU time it used (``cpu_s``).
"""
from __future__ import annotations

import os
import time
from pathlib import Path

ORDER = ("process", "startup", "stepping", "finishing", "report", "reaping", "total")


def phase_timings(marks: dict[str, float], bag: Path) -> dict[str, float]:
    """Seconds per phase from the launcher's ``marks`` (wall clock, s: ``start``, ``end``,
    ``bag_finished``, ``reported``) and the bag's message span: ``process`` (the
    interpreter's start and the launcher's imports, before run()), ``startup`` (processes,
    imports, discovery, the start gate: until the bag's first message), ``stepping``
    (first to last message), ``finishing`` (the nodes' last acknowledgements and
    summaries, the recorder's drain and the bag's close), ``report`` (reading the bag back,
    the metrics), ``reaping`` (waiting for the processes' exit) and ``total``."""
    m, out = marks, {}
    if "start" in m and "end" in m:
        out["process"] = max(0.0, m["start"] - process_start_time())
        out["total"] = m["end"] - m["start"] + out["process"]
    span = bag_span(bag)
    if span is not None and "start" in m:
        out["startup"], out["stepping"] = span[0] - m["start"], span[1] - span[0]
        if "bag_finished" in m:
            out["finishing"] = m["bag_finished"] - span[1]
    if "bag_finished" in m and "reported" in m:
        out["report"] = m["reported"] - m["bag_finished"]
    if "reported" in m and "end" in m:
        out["reaping"] = m["end"] - m["reported"]
    return out


def process_start_time() -> float:
    """This process's start (wall clock, s; 1/CLK_TCK resolution), from /proc."""
    try:
        ticks = int(Path("/proc/self/stat").read_text().rsplit(")", 1)[1].split()[19])
        uptime = float(Path("/proc/uptime").read_text().split()[0])
        return time.time() - uptime + ticks / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return time.time()


def bag_span(bag: Path) -> tuple[float, float] | None:
    """(first, last) receive time of a finished bag's raw messages, s, from its summary's
    chunk indexes (the per-sample view's chunks, stamped on the run's simulated time axis,
    left out); None if there is no such summary."""
    try:
        from mcap.reader import make_reader

        from teleop_bringup.view.builder import is_view_topic
        with open(bag, "rb") as fh:
            summary = make_reader(fh).get_summary()
        view = {cid for cid, ch in summary.channels.items() if is_view_topic(ch.topic)}
        raw = [ci for ci in summary.chunk_indexes if set(ci.message_index_offsets) - view]
        return (min(ci.message_start_time for ci in raw) / 1e9,
                max(ci.message_end_time for ci in raw) / 1e9)
    except Exception:   # no bag, unfinished, no summary or no raw chunk: no span
        return None


def format_timings(t: dict[str, float]) -> str:
    """The one line ``--timings`` prints (s per phase)."""
    return "timings: " + ", ".join(f"{k} {t[k]:.3f} s" for k in ORDER if k in t)


def run_cpu(summaries: dict[str, dict], launcher_s: float) -> dict[str, float]:
    """CPU seconds (user + system) per process of a run: each node's from its summary
    (``cpu_s``, taken when it wrote the summary: its interpreter's exit is left out), the
    launcher's ``launcher_s`` (its run(): supervising, the read-back, the report) and
    ``all``, their sum. A node without a summary (it died) is left out."""
    out = {n: float(s["cpu_s"]) for n, s in summaries.items()
           if isinstance(s, dict) and isinstance(s.get("cpu_s"), (int, float))}
    out["launcher"] = float(launcher_s)
    out["all"] = sum(out.values())
    return out


def format_cpu(cpu: dict[str, float]) -> str:
    """The second line ``--timings`` prints: CPU s per process (:func:`run_cpu`)."""
    return "cpu: " + ", ".join(f"{k} {v:.3f} s" for k, v in cpu.items())
