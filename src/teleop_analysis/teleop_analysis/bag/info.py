"""teleop-bag info BAG: what ``ros2 bag info`` shows, and the layouts and simulated time."""
from __future__ import annotations

import argparse
from datetime import datetime
from pathlib import Path

from teleop_runs.bag.reader import BagInfo, first_and_last, inspect_bag, require_finished
from teleop_scenario.cli import Exit

from . import view
from .common import add_bag_argument

NAME = "info"
HELP = "duration, topics, counts, rates, fields and QoS of a bag"


def _size(n: int) -> str:
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.1f} {unit}" if unit != "B" else f"{n} B"
        n /= 1024
    return f"{n} B"


def _stamp(ns: int | None) -> str:
    if ns is None:
        return "-"
    dt = datetime.fromtimestamp(ns / 1e9)
    return f"{dt.strftime('%b %e %Y %H:%M:%S')}.{(ns % 10**9) // 10**6:03d} " \
           f"({ns // 10**9}.{ns % 10**9:09d})"


def _duration(d: dict | None) -> str:
    if not isinstance(d, dict):
        return "?"
    sec, nsec = int(d.get("sec", 0)), int(d.get("nsec", 0))
    if (sec, nsec) in ((9223372036, 854775807), (0x7FFFFFFF, 0xFFFFFFFF)) or \
            sec >= 9223372036:
        return "infinite"
    if (sec, nsec) == (0, 0):
        return "0 (default)"
    return f"{sec + nsec / 1e9:g} s"


def qos_summary(profile: dict) -> str:
    """One line for one offered QoS profile (rosbag2 metadata strings)."""
    hist = profile.get("history", "?")
    depth = profile.get("depth", "?")
    parts = [f"reliability {profile.get('reliability', '?')}",
             f"durability {profile.get('durability', '?')}",
             f"history {hist} (depth {depth})",
             f"liveliness {profile.get('liveliness', '?')}"]
    times = {k: _duration(profile.get(k))
             for k in ("deadline", "lifespan", "liveliness_lease_duration")}
    if len(set(times.values())) == 1:
        parts.append(f"deadline/lifespan/lease {next(iter(times.values()))}")
    else:
        parts += [f"{k.replace('liveliness_lease_duration', 'lease')} {v}"
                  for k, v in times.items()]
    return ", ".join(parts)


def simulated_span(bag: Path, info: BagInfo) -> str | None:
    """"t0 .. t1 s (n steps of dt)" from the first and last telemetry rows, if there are any."""
    topic = next((t for t in info.topics if t.layout == "master_telemetry" and t.count), None)
    if topic is None:
        return None
    ends = first_and_last(bag, topic.topic)
    if ends is None:
        return None
    first, last = ends
    fields = topic.fields
    try:
        ik, it = fields.index("k"), fields.index("t")
    except ValueError:
        return None
    width = len(fields)
    k0, t0 = first.data[ik], first.data[it]
    k1, t1 = last.data[-width + ik], last.data[-width + it]
    steps = int(round(k1 - k0)) + 1
    dt = (t1 - t0) / (k1 - k0) if k1 > k0 else float("nan")
    return (f"{t0:.3f} .. {t1:.3f} s ({steps} steps of dt = {dt * 1e3:.6g} ms; "
            f"from {topic.topic})")


def run(args: argparse.Namespace) -> int:
    info = inspect_bag(args.bag)
    if not info.finished:
        # say what the truncated bag still holds (stdout), then the one-line error (stderr)
        from teleop_bag.recover import bag_health
        print(bag_health(info.path).describe())
        require_finished(args.bag)
    dur = info.duration_ns / 1e9
    meta = info.metadata.get("rosbag2", {})
    distro = "-"
    if meta.get("serialized_metadata"):
        try:
            import yaml
            distro = yaml.safe_load(meta["serialized_metadata"]).get("ros_distro") or "-"
        except Exception:
            pass
    w = 19
    out = [f"{'Files:':{w}s}{info.path}",
           f"{'Bag size:':{w}s}{_size(info.size)}",
           f"{'Storage id:':{w}s}mcap (profile {info.profile or '-'}, written by "
           f"{info.library or '-'}; {info.chunk_count} chunks, compression "
           f"{', '.join(info.compression) or 'none'})",
           f"{'ROS Distro:':{w}s}{distro}",
           f"{'Status:':{w}s}finished (footer and summary present)",
           f"{'Duration:':{w}s}{dur:.9f}s ({view.time_axes(info)})",
           f"{'Start:':{w}s}{_stamp(info.start_ns)}",
           f"{'End:':{w}s}{_stamp(info.end_ns)}",
           f"{'Messages:':{w}s}{info.message_count}"]
    span = simulated_span(info.path, info)
    if span:
        out.append(f"{'Simulated time:':{w}s}{span}")
    if view.summary_line(info):
        out.append(f"{'View:':{w}s}{view.summary_line(info)}")
    out.append(f"{'Topic information:':{w}s}{len(info.topics)} topics")
    for t in info.topics:
        rate = f"{t.count / dur:.1f} msg/s" if dur > 0 else "-"
        out.append(f"  Topic: {t.topic}")
        out.append(f"    Type: {t.type} | Count: {t.count} | Rate: {rate} | "
                   f"Serialization Format: {t.encoding}")
        if t.layout is not None:
            out.append(f"    Layout: {t.layout}, {len(t.fields)} fields: {', '.join(t.fields)}")
        elif view.describe_topic(t.topic, info):
            out.append(f"    {view.describe_topic(t.topic, info)}")
        else:
            out.append("    Layout: - (no labelled message)")
        if t.qos:
            for i, q in enumerate(t.qos):
                lead = "QoS:" if i == 0 else "    "
                out.append(f"    {lead} {qos_summary(q)}")
        else:
            out.append("    QoS: - (none recorded)")
        if t.type_hash:
            out.append(f"    Type hash: {t.type_hash}")
    print("\n".join(out))
    return Exit.OK


def add_parser(sub) -> argparse.ArgumentParser:
    i = sub.add_parser(
        NAME, help=HELP,
        description="Describe a bag in the manner of `ros2 bag info`: file, size, storage, "
        "status (finished = footer and summary present), duration, start and end (wall "
        "clock of the recording), message count, the simulated time its telemetry covers, "
        "and per topic its type, message count, rate (messages per second of recording), "
        "layout and field names (from the messages' dim labels) and offered QoS (from the "
        "channel metadata). For a truncated bag it prints what can still be read (messages "
        "per topic, log-time span), then a one-line error (exit status 2) pointing to "
        "`teleop-bag recover`.")
    add_bag_argument(i)
    return i
