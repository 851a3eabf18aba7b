"""What teleop-launch checks once a run has finished: the nodes' summaries read back, and
why the run is not a clean one (another run on the domain, deliveries refused for their
step index, messages lost or extra), one line each (teleop_bringup.launch.cli)."""

from __future__ import annotations

import json
from pathlib import Path

from teleop_bringup.launch.params import NODES as PROCESSES

__all__ = ["INDEX_REASONS", "REFUSED_MAX", "read_summaries", "refusal_problems",
           "run_problems"]

# the processes whose summaries are read, the recorder last (the order the lines name them)
NODES = (*(n for n in PROCESSES if n != "recorder"), "recorder")

# a real-time station that refused more than this share of its steps' deliveries for
# their step index did not run with its peer (a correct run refuses none; a link stall
# a few late ones): its data are not a teleoperation run
REFUSED_MAX = 0.5
INDEX_REASONS = ("future", "late", "order", "mode", "lag")


def read_summaries(run_dir: Path, names=NODES) -> dict:
    """{node: its summary (``run_dir/<node>.json``), {} if missing or unreadable}."""
    out = {}
    for n in names:
        path = run_dir / f"{n}.json"
        try:
            out[n] = json.loads(path.read_text()) if path.exists() else {}
        except (OSError, ValueError):
            out[n] = {}
    return out


def _count(value) -> int:
    return sum(value.values()) if isinstance(value, dict) else int(value or 0)


def refusal_problems(summaries: dict, steps: int) -> list[str]:
    """Real time: one line per station whose guard refused more than REFUSED_MAX of its
    steps' worth of deliveries for their step index (``INDEX_REASONS``; duplicates and
    stale samples are an impaired channel's normal). E.g. the two sides' step clocks
    seconds apart, every delivery 'future' on one side and 'late' on the other."""
    out = []
    for name in ("master", "slave"):
        guard = (summaries.get(name) or {}).get("guard") or {}
        refused = sum(int(guard.get(r, 0)) for r in INDEX_REASONS)
        if steps > 0 and refused > REFUSED_MAX * steps:
            why = ", ".join(f"{r} {int(guard[r])}" for r in INDEX_REASONS if guard.get(r))
            out.append(f"the {name} refused {refused} of its deliveries ({why}) in {steps} "
                       f"steps: it did not run with its peer")
    return out


def run_problems(summaries: dict, mode: str, steps: int, lost: int, extra: int,
                 foreign_in_bag: int, domain_id, run_id: str) -> list[str]:
    """Why a finished run is not a clean one (empty: it is). ``lost`` / ``extra``: messages
    published and not in the bag / in the bag and not published; ``foreign_in_bag``:
    another run's messages found in the bag."""
    out = []
    foreign = {n: _count((summaries.get(n) or {}).get("foreign", 0)) for n in NODES}
    foreign = {n: v for n, v in foreign.items() if v}
    if foreign or foreign_in_bag:
        who = ", ".join(f"{n} {v}" for n, v in foreign.items())
        out.append(f"another run shares ROS_DOMAIN_ID={domain_id}: its messages reached this "
                   f"run ({who or 'none'} dropped by the nodes, {foreign_in_bag} in the bag); "
                   f"this run's data are its own (run id {run_id}) but it shared "
                   f"the machine's DDS traffic: use a domain of its own (unset "
                   f"ROS_DOMAIN_ID)")
    if mode == "realtime":
        out += refusal_problems(summaries, steps)
    if lost:
        out.append(f"the recorder lost {lost} message(s)")
    if extra:
        out.append(f"the bag holds {extra} message(s) more than were published")
    return out
