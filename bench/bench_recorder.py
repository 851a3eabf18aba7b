"""Recorder: the sustained lossless rate for this system's messages.

For each offered rate (messages/s) a load process (recorder_load.py) publishes the six
topics' messages in the real-time mix for a few seconds to a recorder process started as
teleop-launch starts it in lock-step mode (its Fast DDS profile too); the recorder is
stopped with SIGINT after the publisher has every message acknowledged, and its summary
tells what it wrote. A rate is sustained when no message is lost and the recorder kept
pace: its receive times span no more than the publishing time plus a small backlog
allowance (so a rate is not credited to buffering).
The figure is the highest rate sustained; its achieved rate is received / receive span.
Two variants, in turn within each repeat: the recorder with the per-sample view off
("current", the figure of make bench since issue 7) and on ("view_on": it also writes 13
view messages per step of the load).
"""
from __future__ import annotations

import json
import signal
import subprocess
import tempfile
from pathlib import Path

from _common import PY, ROOT, median, ros_env

RATES = (10000, 20000, 30000, 40000, 50000, 60000)
SECONDS = 4.0
BACKLOG_S = 0.25


def one_rate(rate: float, seconds: float = SECONDS, env_extra=None, tree=None,
             view: str | None = None) -> dict:
    """``view``: the recorder's ``view`` parameter (None: the tree's default)."""
    from teleop_channel import dds_profile, topics
    with tempfile.TemporaryDirectory(prefix="bench-recorder-") as tmp:
        # the Fast DDS profile teleop-launch gives a lock-step run's processes
        profile = dds_profile.write_profile(Path(tmp) / "fastdds.xml", None)
        env = dds_profile.profile_environment(ros_env(env_extra, tree), profile)
        load_env = dds_profile.profile_environment(ros_env(env_extra), profile)
        bag, summary = Path(tmp) / "rec.mcap", Path(tmp) / "rec.json"
        rec = subprocess.Popen(
            [PY, "-m", "teleop_bringup.recorder.node", "--ros-args",
             "-p", f"bag_path:={bag}", "-p", f"topics:=[{','.join(topics.ALL_TOPICS)}]",
             "-p", f"summary_path:={summary}"] + ([] if view is None else
                                                     ["-p", f"view:={view}"]),
            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            load = subprocess.run([PY, str(ROOT / "bench" / "recorder_load.py"), str(rate),
                                   str(seconds)], env=load_env, capture_output=True, text=True,
                                  timeout=120)
            lines = load.stdout.strip().splitlines()
            pub = json.loads(lines[-1]) if lines else {"error": load.stderr[-500:]}
            rec.send_signal(signal.SIGINT)
            rec.wait(timeout=60)
        finally:
            if rec.poll() is None:
                rec.kill()
                rec.wait()
        if "error" in pub:
            return {"rate": rate, "error": pub["error"], "lost": None, "kept_pace": False}
        s = json.loads(summary.read_text())
        from mcap.reader import make_reader
        with open(bag, "rb") as fh:
            st = make_reader(fh).get_summary().statistics
        # the raw messages' receive times (the view's log times are the samples' stamps)
        first, last = s.get("first_receive_ns"), s.get("last_receive_ns")
        span = ((last - first) if first is not None else
                (st.message_end_time - st.message_start_time)) / 1e9
        received = sum(s["received"].values())
        view_msgs = sum((s.get("view") or {}).values())
        lost = sum(max(0, n - s["received"].get(t, 0)) for t, n in pub["sent"].items())
        return {"rate": rate, "offered_per_s": pub["offered_per_s"], "sent": pub["total"],
                "received": received, "lost": lost, "receive_span_s": span,
                "publish_s": pub["wall_s"], "achieved_per_s": received / span if span else 0.0,
                "kept_pace": span <= pub["wall_s"] + BACKLOG_S, "bytes": s["bytes"],
                "view_messages": view_msgs,
                "payload_bytes": s["payload_bytes"]}


def sweep(rates=RATES, seconds=SECONDS, env_extra=None, tree=None, view=None) -> dict:
    """Rates in increasing order until one fails twice in a row."""
    rows, best, fails = [], None, 0
    for rate in rates:
        r = one_rate(rate, seconds, env_extra, tree, view)
        rows.append(r)
        ok = r.get("lost") == 0 and r["kept_pace"]
        if ok:
            best, fails = r, 0
        else:
            fails += 1
            if fails >= 2:
                break
    return {"rows": rows, "best": best}


# the recorder without and with the per-sample view (teleop_bringup.view.builder), measured in turn
VIEW_VARIANTS = {"current": ({}, None, "none"), "view_on": ({}, None, "auto")}


def run(repeats: int = 3, variants=None, rates=RATES, seconds=SECONDS) -> dict:
    """``variants``: name -> (environment, source tree, view parameter or None)."""
    variants = variants or VIEW_VARIANTS
    out = {}
    sweeps = {name: [] for name in variants}
    for _ in range(repeats):
        for name, (env_extra, tree, *view) in variants.items():
            sweeps[name].append(sweep(rates, seconds, env_extra, tree, *view))
    for name, ss in sweeps.items():
        bests = [s["best"] for s in ss]
        tops = [s["rows"][-1] for s in ss if s["rows"]]
        out[name] = {
            # the highest rate tried was sustained: the figure is a lower bound
            "lower_bound": any(b is not None and b is t for b, t in zip(bests, tops)),
            # the load process could not offer the rate asked (it shares the 2 cores)
            "generator_limited_above_per_s": median([
                next((r["rate"] for r in s["rows"] if r.get("offered_per_s", 0)
                      < 0.95 * r["rate"]), None) for s in ss]),
            "lossless_rate_per_s": median([b["rate"] if b else 0 for b in bests]),
            "achieved_per_s": median([b["achieved_per_s"] if b else 0 for b in bests]),
            "bytes_at_best": median([b["bytes"] if b else 0 for b in bests]),
            "sweeps": ss, "repeats": repeats}
    return out


if __name__ == "__main__":
    import argparse
    p = argparse.ArgumentParser()
    p.add_argument("--repeats", type=int, default=1)
    p.add_argument("--rates", default=",".join(map(str, RATES)))
    p.add_argument("--seconds", type=float, default=SECONDS)
    p.add_argument("--baseline-tree")
    a = p.parse_args()
    variants = dict(VIEW_VARIANTS)
    if a.baseline_tree:
        variants["baseline"] = ({}, Path(a.baseline_tree), None)
    res = run(a.repeats, variants, [float(x) for x in a.rates.split(",")], a.seconds)
    for name, r in res.items():
        print(name, "lossless", r["lossless_rate_per_s"], "achieved", round(r["achieved_per_s"]))
        for s in r["sweeps"]:
            for row in s["rows"]:
                print("   ", {k: (round(v, 3) if isinstance(v, float) else v)
                             for k, v in row.items()})
