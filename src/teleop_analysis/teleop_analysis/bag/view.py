"""``teleop-bag view OLD_BAG -o NEW_BAG``: a copy of a bag with the per-sample view topics.

For a bag recorded without the view (``teleop-launch --no-view``, or before the view
existed): NEW_BAG holds every message of OLD_BAG as it was (same bytes, log and publish
times, channels, QoS and schemas) and the view built from its telemetry exactly as the
recorder builds it (teleop_bringup.view.builder: same topics, messages, stamps, sim-mode epoch =
the log time of the bag's first message). View topics already in OLD_BAG are dropped and
made anew, so the view of a bag recorded with it comes out identical. OLD_BAG is never
modified. An arm bag's view (teleop_bringup.view.arm) names the joints its telemetry names;
its tip forces need the arms' link lengths: ``--config`` (and ``--set``) the run's scenario.

The verb is one module (``add_parser`` / ``run``) of teleop-bag (teleop_analysis.bag.cli).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from teleop_runs.bag.reader import BagError, require_finished
from teleop_bringup.view.builder import VIEW_PREFIX, is_view_topic, view_topic

__all__ = ["add_parser", "copy_with_view", "describe_topic", "run", "summary_line",
           "time_axes"]

PROG = "teleop-bag"


def add_parser(sub) -> argparse.ArgumentParser:
    """The ``view`` subcommand on teleop-bag's subparsers."""
    p = sub.add_parser(
        "view", help="copy a bag, adding the per-sample view topics",
        description="Write NEW_BAG: every message of OLD_BAG unchanged plus the per-sample "
        f"view topics ({VIEW_PREFIX}/..., /clock: sensor_msgs/JointState, "
        "geometry_msgs/WrenchStamped, rosgraph_msgs/Clock, one message per step) built "
        "from its telemetry as the recorder builds them; view topics OLD_BAG already has "
        "are made anew. Time: 'sim' (lock-step runs) stamps each step with the log time "
        "of the bag's first message + t, 'wall' (real-time runs) with the wall clock of its "
        "sample, 'auto' (default) picks by the samples' stamps. An arm bag (n joints) gets "
        "JointStates with every joint, the tips as PointStamped and, given its --config, "
        "the tip forces as WrenchStamped. See docs/view.md.")
    p.add_argument("bag", metavar="OLD_BAG", help="the .mcap file to read")
    p.add_argument("-o", "--out", required=True, metavar="NEW_BAG", help="the bag to write")
    p.add_argument("--time", choices=("auto", "sim", "wall"), default="auto",
                   help="the view's time axis (default: auto)")
    p.add_argument("--force", action="store_true", help="overwrite NEW_BAG if it exists")
    from teleop_scenario.cli import add_scenario_arguments
    add_scenario_arguments(p, options=("config", "set"), of_run=True)
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    info = require_finished(args.bag)
    src, dst = info.path, Path(args.out)
    if dst.exists() and (dst.resolve() == src.resolve() or not args.force):
        why = "is OLD_BAG" if dst.resolve() == src.resolve() else "exists (--force overwrites)"
        raise BagError(f"-o {dst}: {why}")
    arm = None
    if args.config is not None or args.overrides:
        from teleop_bringup.view.arm import ArmView
        from teleop_scenario.cli import scenario_from_args
        arm = ArmView.of_scenario(scenario_from_args(args))
    copied, counts, mode, joints = copy_with_view(src, dst, args.time, overwrite=args.force,
                                                  arm=arm)
    steps = sorted(set(counts.values()))
    print(f"{PROG}: wrote {dst}: {copied} message(s) of {src.name} and the view, "
          f"{len(counts)} topics of {'/'.join(map(str, steps)) or 0} message(s) "
          f"({mode} time)")
    if joints and arm is None:
        why = ("--config is not an arm scenario" if args.config is not None
               else "give the run's --config to add them")
        print(f"{PROG}: an arm bag (joints {', '.join(joints)}): no tip forces without the "
              f"link lengths; {why}", file=sys.stderr)
    return 0


def copy_with_view(src: Path, dst: Path, mode: str = "auto", *, overwrite: bool = False,
                   arm=None) -> tuple[int, dict[str, int], str, tuple[str, ...]]:
    """Copy ``src`` to ``dst`` with the view; (messages copied, view messages per topic,
    the time mode used, the joints of an arm bag or ()). ``arm``: an arm run's
    :class:`~teleop_bringup.view.arm.ArmView` (None: found from the telemetry, no tip
    forces)."""
    from mcap.reader import make_reader
    from teleop_bag.writer import Ros2McapWriter
    from teleop_bringup.view.recording import METADATA_NAME, ViewRecorder
    with open(src, "rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        metadata = [(m.name, dict(m.metadata)) for m in reader.iter_metadata()
                    if m.name not in ("rosbag2", METADATA_NAME)]
        with Ros2McapWriter(dst, overwrite=overwrite) as writer:
            for cid, ch in sorted(summary.channels.items()):
                if is_view_topic(ch.topic):
                    continue
                schema = summary.schemas.get(ch.schema_id)
                writer.add_topic(ch.topic, schema.name,
                                 ch.metadata.get("offered_qos_profiles", "[]"),
                                 ch.metadata.get("topic_type_hash", ""),
                                 definition=schema.data.decode())
            view = ViewRecorder(writer, mode, source="teleop-bag view", arm=arm)
            copied = 0
            for _schema, ch, msg in reader.iter_messages(log_time_order=True):
                if is_view_topic(ch.topic):
                    continue
                writer.write(ch.topic, msg.data, msg.log_time, msg.publish_time)
                view.offer(ch.topic, msg.data, msg.log_time)
                copied += 1
            counts = view.finish()
            for name, data in metadata:
                writer.add_metadata(name, data)
    joints = view.builder.arm.joints if view.builder.arm is not None else ()
    return copied, counts, view.builder.mode, joints


def describe_topic(topic: str, info=None) -> str | None:
    """``teleop-bag info``'s line for a view topic (None for others); ``info``: the bag's
    (an arm bag's view topics are described as the arm view's)."""
    from teleop_bringup.view.recording import METADATA_NAME
    meta = (info.metadata.get(METADATA_NAME) or {}) if info is not None else {}
    vt = view_topic(topic, arm=bool(meta.get("joints")))
    if vt is None:
        return None
    return f"View: {vt.what} ({vt.side} telemetry; docs/view.md)"


def summary_line(info) -> str | None:
    """``teleop-bag info``'s summary of a bag's view (None if it has none)."""
    from teleop_bringup.view.recording import METADATA_NAME
    meta = info.metadata.get(METADATA_NAME)
    topics = [t for t in info.topics if is_view_topic(t.topic)]
    if not meta and not topics:
        return None
    meta = meta or {}
    n = sum(1 for t in topics if t.count)
    if meta.get("time") == "sim":
        epoch = int(meta.get("epoch_ns", 0))
        axis = (f"simulated time: stamp = epoch + t, epoch {epoch // 10**9}.{epoch % 10**9:09d}"
                f" (the bag's first log time)")
    elif meta.get("time") == "wall":
        axis = "wall clock of each step"
    else:
        axis = "time axis not recorded"
    arm = (f"; arm joints {meta['joints'].replace(',', ', ')}, tip forces "
           f"{meta.get('tip_forces', '?')}") if meta.get("joints") else ""
    return f"{n} topics with messages ({axis}; written by {meta.get('source', '?')}{arm})"


def time_axes(info) -> str:
    """What the log times of a bag are (``teleop-bag info``'s Duration line)."""
    if summary_line(info) is None:
        return "wall clock of the recording"
    return "raw topics: wall clock of the recording; view topics: the run's time axis"
