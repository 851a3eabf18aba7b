"""teleop-launch: start the master, slave and channel nodes and the recorder as processes.

Each node is a separate process with its own rclpy context; the resolved scenario reaches
them as a generated ROS params file. The launcher keeps ROS on this machine
(ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST unless set) and on a domain of its own (unless
ROS_DOMAIN_ID is set), shows progress, stops everything cleanly at the end, on Ctrl-C or when
a node dies, checks that the recorder received every message that was published, and prints
the bag path, the messages per topic and the run's metrics.
"""
from __future__ import annotations

import argparse
import ctypes
import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections import deque
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path

import yaml

from teleop_channel import dds_profile, topics
from teleop_channel.node_tools import (RECORDER_PRIORITY, RECORDER_PRIORITY_ENV,
                                       realtime_permitted)

from .cli_common import add_scenario_arguments, scenario_from_args

PROG = "teleop-launch"
MODES = ("lockstep", "realtime")
NODES = {   # process name -> (module, ROS node name)
    "recorder": ("teleop_bringup.recorder_node", "teleop_recorder"),
    "master": ("teleop_master.master_node", "teleop_master"),
    "slave": ("teleop_slave.slave_node", "teleop_slave"),
    "channel": ("teleop_channel.relay_node", "teleop_channel"),
}
EXIT_OK, EXIT_FAILED, EXIT_CONFIG, EXIT_INTERRUPTED = 0, 1, 2, 130
NODE_EXIT_DIVERGED = 4      # a station node's status when its state diverged
POLL_S = 0.01               # how often the launcher looks at its children


@dataclass
class LaunchResult:
    """What a run produced, for callers such as teleop-report."""

    status: int
    bag: Path
    sent: dict = field(default_factory=dict)
    received: dict = field(default_factory=dict)
    metrics: object = None
    diverged_at: float | None = None
    wall_time: float = 0.0
    timings: dict = field(default_factory=dict)   # phase -> s (Launcher.timings)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=PROG, description="Run the distributed teleoperation system (master, slave and "
        "channel nodes, MCAP recorder) as separate processes and record the run.")
    add_scenario_arguments(p)
    p.add_argument("--mode", choices=MODES, default="lockstep",
                   help="lockstep: deterministic, as fast as possible, bit-exact against "
                        "teleop-sim (default); realtime: 1/dt against the wall clock")
    p.add_argument("--bag", metavar="PATH",
                   help="bag file (default: bags/<case>_<controller>_<mode>_<time>.mcap)")
    p.add_argument("--timeout", type=float, metavar="S",
                   help="give up after S wall seconds (default: generous for the mode)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--timings", action="store_true",
                   help="print where the wall time went (start-up, stepping, finishing, "
                        "report...) on stderr at the end")
    p.add_argument("--node-param", dest="node_params", action="append", default=[],
                   metavar="NODE:NAME=VALUE",
                   help="an extra ROS parameter for one node (master, slave, channel or "
                        "recorder), e.g. master:stall_timeout=5 or recorder:flush_period=0.5 "
                        "(repeatable; the node validates it)")
    return p


def parse_node_params(items: list[str]) -> dict[str, dict]:
    """``NODE:NAME=VALUE`` items as {ROS node name: {parameter: value}} (values as YAML)."""
    out: dict[str, dict] = {}
    for item in items:
        node, sep, rest = item.partition(":")
        name, eq, text = rest.partition("=")
        if not sep or not eq or not name or node not in NODES:
            raise ValueError(f"--node-param {item!r}: expected NODE:NAME=VALUE with NODE one "
                             f"of {', '.join(NODES)}")
        out.setdefault(NODES[node][1], {})[name.strip()] = yaml.safe_load(text)
    return out


def default_bag_path(case: str, controller: str, mode: str) -> Path:
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    return Path("bags") / f"{case}_{controller}_{mode}_{stamp}.mcap"


def ros_environment(env: dict[str, str]) -> dict[str, str]:
    """The children's environment: loopback discovery and a domain id unless the user chose."""
    env = dict(env)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 100))
    env["PYTHONUNBUFFERED"] = "1"
    return env


def write_params(path: Path, scenario, mode: str, bag: Path, run_dir: Path,
                 extra: dict[str, dict] | None = None) -> None:
    values = {k: v for k, v in scenario.values.items() if k != "cases"}
    common = dict(values, mode=mode, recorders=1)
    params = {
        "teleop_master": {"ros__parameters": dict(
            common, summary_path=str(run_dir / "master.json"),
            progress_every=max(1, scenario.steps // 200))},
        "teleop_slave": {"ros__parameters": dict(common, summary_path=str(run_dir / "slave.json"))},
        "teleop_channel": {"ros__parameters": dict(common,
                                                   summary_path=str(run_dir / "channel.json"))},
        "teleop_recorder": {"ros__parameters": {
            "bag_path": str(bag), "topics": list(topics.ALL_TOPICS),
            "durability": "transient_local",
            "summary_path": str(run_dir / "recorder.json"),
            "expected_path": str(run_dir / "expected.json")}},
    }
    for node, values in (extra or {}).items():
        params[node]["ros__parameters"].update(values)
    path.write_text(yaml.dump(params, Dumper=_NoAliasDumper, sort_keys=False))


class _NoAliasDumper(getattr(yaml, "CSafeDumper", yaml.SafeDumper)):   # libyaml if there
    """rcl's params parser refuses YAML anchors/aliases: write shared sections out in full."""

    def ignore_aliases(self, data):
        return True


def _die_with_parent() -> None:
    """Child pre-exec: get SIGTERM if the launcher dies (no orphans, even on SIGKILL)."""
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)   # PR_SET_PDEATHSIG
    except OSError:
        pass


@dataclass
class Child:
    name: str
    proc: subprocess.Popen
    tail: deque = field(default_factory=lambda: deque(maxlen=40))
    progress: tuple[int, int] | None = None
    diverged_at: float | None = None

    def describe_exit(self) -> str:
        rc = self.proc.returncode
        if rc is not None and rc < 0:
            return f"killed by {signal.Signals(-rc).name}"
        return f"exit status {rc}"


def _pump(child: Child, echo) -> None:
    """Read a child's output: progress lines update the bar, warnings and errors are shown."""
    assert child.proc.stdout is not None
    for raw in child.proc.stdout:
        line = raw.rstrip("\n")
        if line.startswith("PROGRESS "):
            _, k, n = line.split()
            child.progress = (int(k), int(n))
            continue
        if line.startswith("DIVERGED "):
            child.diverged_at = float(line.split()[1])
            continue
        child.tail.append(line)
        if "[WARN]" in line or "[ERROR]" in line or line.startswith("error:"):
            echo(f"[{child.name}] {line}")


class Launcher:
    def __init__(self, scenario, mode: str, bag: Path, timeout: float, quiet: bool,
                 node_params: dict[str, dict] | None = None):
        self.scenario, self.mode, self.bag = scenario, mode, bag
        self.node_params = node_params or {}
        self.timeout, self.quiet = timeout, quiet
        self.children: dict[str, Child] = {}
        self._bar_shown = False
        self._interrupted = False
        self.diverged_at: float | None = None
        self.result = LaunchResult(EXIT_FAILED, bag)
        self.dds_profiles: dict[str, Path] = {}
        self.marks: dict[str, float] = {}      # wall-clock times of the run's phases

    # -- output ---------------------------------------------------------------------------
    def echo(self, text: str) -> None:
        if self._bar_shown:
            sys.stderr.write("\n")
            self._bar_shown = False
        print(text, file=sys.stderr, flush=True)

    def show_progress(self) -> None:
        if self.quiet:
            return
        master = self.children.get("master")
        if master is None or master.progress is None:
            return
        k, n = master.progress
        dt = self.scenario.dt
        frac = k / n if n else 1.0
        bar = "#" * int(30 * frac) + "-" * (30 - int(30 * frac))
        if sys.stderr.isatty():
            sys.stderr.write(f"\r[{bar}] {k * dt:6.2f} / {n * dt:.2f} s simulated")
            sys.stderr.flush()
            self._bar_shown = True

    # -- processes ------------------------------------------------------------------------
    def child_env(self, name: str, env: dict[str, str]) -> dict[str, str]:
        """Every node: the Fast DDS profile (writers' heartbeat; in real time the Fast
        DDS threads' priority: teleop_channel.dds_profile). Real-time mode: the
        recorder's threads get a SCHED_FIFO priority (where
        permitted): a receive thread preempted while holding a shared-memory port lock that
        the plant loops' sends also take stalled both loops for up to 100 ms under load, and
        a starved writing thread fell behind the publishers' history and lost messages.
        The station and relay nodes raise their other threads themselves
        (teleop_channel.node_tools)."""
        env = dict(env)
        if name == "recorder" and self.mode == "realtime":
            env.setdefault(RECORDER_PRIORITY_ENV, str(RECORDER_PRIORITY))
        profile = self.dds_profiles.get("recorder" if name == "recorder" else "nodes")
        if profile is not None:
            env = dds_profile.profile_environment(env, profile)
        return env

    def write_dds_profiles(self, run_dir: Path) -> dict[str, Path]:
        """The Fast DDS profiles (teleop_channel.dds_profile), {"nodes": path,
        "recorder": path}: the writers' heartbeat; in real-time mode, where SCHED_FIFO is
        permitted, the Fast DDS threads' priority (unless TELEOP_DDS_PRIORITY=0), and the
        recorder on UDP only: no shared-memory port of the recorder's, whose lock the
        loops' sends would take and which Fast DDS cuts off for good when its reader
        does not answer for 1 s (a stalled recorder stalled the loops, then got
        nothing more). None of them with TELEOP_DDS_PROFILE=0."""
        if not dds_profile.profile_wanted(os.environ):
            return {}
        priority = dds_profile.configured_priority(os.environ)
        if self.mode != "realtime" or priority == 0 or not realtime_permitted():
            priority = None
        realtime = self.mode == "realtime"
        return {"nodes": dds_profile.write_profile(run_dir / "fastdds.xml", priority),
                "recorder": dds_profile.write_profile(run_dir / "fastdds_recorder.xml",
                                                      priority, udp_only=realtime)}

    def start(self, name: str, params: Path, env: dict[str, str]) -> None:
        module, _ = NODES[name]
        proc = subprocess.Popen(
            [sys.executable, "-m", module, "--ros-args", "--params-file", str(params)],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
            text=True, env=env, start_new_session=True, preexec_fn=_die_with_parent)
        child = Child(name, proc)
        threading.Thread(target=_pump, args=(child, self.echo), daemon=True).start()
        self.children[name] = child

    def stop(self, names, sig=signal.SIGINT, grace: float = 10.0) -> None:
        """Signal the named children, wait up to ``grace`` s, then SIGKILL what is left."""
        live = [self.children[n] for n in names if n in self.children]
        for c in live:
            if c.proc.poll() is None:
                c.proc.send_signal(sig)
        deadline = time.monotonic() + grace
        for c in live:
            try:
                c.proc.wait(timeout=max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                c.proc.kill()
                c.proc.wait()

    def run(self) -> int:
        start = time.monotonic()
        self.marks["start"] = time.time()
        status = self._run()
        self.marks["end"] = time.time()
        self.result.status = status
        self.result.diverged_at = self.diverged_at
        self.result.wall_time = time.monotonic() - start
        self.result.timings = self.timings()
        return status

    def timings(self) -> dict:
        """Where the wall time went (s): ``process`` (the interpreter's start and this
        module's imports, before run()), ``startup`` (processes, imports, discovery, the
        start gate: until the bag's first message), ``stepping`` (first to last message),
        ``finishing`` (the nodes' last acknowledgements and summaries, the recorder's drain
        and the bag's close), ``report`` (reading the bag back, the metrics), ``reaping``
        (waiting for the processes' exit) and ``total``."""
        m, out = self.marks, {}
        if "start" in m and "end" in m:
            out["process"] = max(0.0, m["start"] - _process_start_time())
            out["total"] = m["end"] - m["start"] + out["process"]
        span = _bag_span(self.bag)
        if span is not None and "start" in m:
            out["startup"], out["stepping"] = span[0] - m["start"], span[1] - span[0]
            if "bag_finished" in m:
                out["finishing"] = m["bag_finished"] - span[1]
        if "bag_finished" in m and "reported" in m:
            out["report"] = m["reported"] - m["bag_finished"]
        if "reported" in m and "end" in m:
            out["reaping"] = m["end"] - m["reported"]
        return out

    def _run(self) -> int:
        env = ros_environment(os.environ)
        self.bag.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(prefix="teleop-launch-") as tmp:
            run_dir = Path(tmp)
            params = run_dir / "params.yaml"
            write_params(params, self.scenario, self.mode, self.bag, run_dir, self.node_params)
            self.dds_profiles = self.write_dds_profiles(run_dir)
            self.echo(f"{PROG}: {self.scenario.case} case, {self.scenario.controller} "
                      f"controller, {self.mode} mode, {self.scenario.duration:g} s; "
                      f"ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']}")
            previous = signal.signal(signal.SIGINT, self._on_interrupt)
            prev_term = signal.signal(signal.SIGTERM, self._on_interrupt)
            try:
                self.run_dir = run_dir
                status = self._supervise(params, env)
                self.marks["bag_finished"] = time.time()
                if status == EXIT_OK or self.diverged_at is not None:
                    # the bag is finished: read it while the processes shut down
                    status = self._report(run_dir)
                self.marks["reported"] = time.time()
                status = self._reap(status)
            finally:
                self.stop(["master", "slave", "channel"], grace=5.0)
                self.stop(["recorder"], grace=15.0)
                signal.signal(signal.SIGINT, previous)
                signal.signal(signal.SIGTERM, prev_term)
            return status

    def _summary_path(self, name: str) -> Path:
        return self.run_dir / f"{name}.json"

    def _finished(self, name: str) -> bool:
        """A node is finished when it wrote a summary with exit code 0 (after every
        subscriber acknowledged what it published) or exited cleanly; its process may
        still be shutting down (checked by _reap). A summary with another exit code
        leaves the verdict to the process's exit status."""
        if self.children[name].proc.poll() == 0:
            return True
        try:
            summary = json.loads(self._summary_path(name).read_text())
        except (OSError, ValueError):
            return False
        return summary.get("exit_code", 0) == 0

    def _reap(self, status: int, grace: float = 10.0) -> int:
        """Wait for the children to exit on their own (they were finished); a failure
        there (a nonzero status after the summary) fails the run."""
        deadline = time.monotonic() + grace
        for name, c in self.children.items():
            try:
                rc = c.proc.wait(timeout=max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                continue          # the finally's stop() ends it
            if rc not in (0, NODE_EXIT_DIVERGED) and status == EXIT_OK:
                self.echo(f"{PROG}: node '{name}' ({NODES[name][1]}) failed while shutting "
                          f"down: {c.describe_exit()}")
                status = EXIT_FAILED
        return status

    def _on_interrupt(self, signum, frame) -> None:
        self._interrupted = True

    def _supervise(self, params: Path, env: dict[str, str]) -> int:
        for name in ("recorder", "master", "slave", "channel"):
            self.start(name, params, self.child_env(name, env))
        nodes = ["master", "slave", "channel"]
        deadline = time.monotonic() + self.timeout
        while True:
            time.sleep(POLL_S)
            self.show_progress()
            if self._interrupted:
                self.echo(f"{PROG}: interrupted; stopping the nodes and finishing the bag")
                self.stop(nodes)
                self.stop(["recorder"], grace=15.0)
                self.echo(f"{PROG}: partial bag: {self.bag}")
                return EXIT_INTERRUPTED
            for name, c in self.children.items():
                rc = c.proc.poll()
                if rc == NODE_EXIT_DIVERGED and name != "recorder":
                    time.sleep(0.2)   # the other side may have diverged too: take the first
                    self.diverged_at = min(x.diverged_at for x in self.children.values()
                                           if x.diverged_at is not None)
                    self.echo(f"{PROG}: the run diverged at t = {self.diverged_at:.3f} s; "
                              f"stopping and finishing the bag")
                    self.stop([n for n in nodes if n != name])
                    self.stop(["recorder"], grace=15.0)
                    return EXIT_FAILED
                if rc is not None and (rc != 0 or name == "recorder"):
                    self.echo(f"{PROG}: node '{name}' ({NODES[name][1]}) died: "
                              f"{c.describe_exit()}")
                    for line in list(c.tail)[-10:]:
                        self.echo(f"  [{name}] {line}")
                    self.stop([n for n in nodes if n != name])
                    if name != "recorder":
                        self.stop(["recorder"], grace=15.0)
                        self.echo(f"{PROG}: bag so far: {self.bag}")
                    return EXIT_FAILED
            if all(self._finished(n) for n in nodes):
                break
            if time.monotonic() > deadline:
                stuck = [n for n in nodes if self.children[n].proc.poll() is None]
                self.echo(f"{PROG}: timed out after {self.timeout:g} s; still running: "
                          f"{', '.join(stuck)}")
                return EXIT_FAILED
        self.show_progress()
        # every publisher is done and acknowledged: tell the recorder what was published,
        # so that it finishes as soon as it has all of it, and wait for its summary
        self._write_expected()
        return self._finish_recorder()

    def _write_expected(self) -> None:
        sent: dict[str, int] = {}
        for n in ("master", "slave", "channel"):
            try:
                sent.update(json.loads(self._summary_path(n).read_text())["sent"])
            except (OSError, ValueError, KeyError):
                pass            # no summary: the recorder falls back to its quiet drain
        tmp = self.run_dir / "expected.json.tmp"
        tmp.write_text(json.dumps(sent))
        os.replace(tmp, self.run_dir / "expected.json")

    def _finish_recorder(self, grace: float = 30.0) -> int:
        """SIGINT the recorder; done when its summary is written (the bag is finished
        before it) or it exited."""
        rec = self.children["recorder"]
        if rec.proc.poll() is None:
            rec.proc.send_signal(signal.SIGINT)
        deadline = time.monotonic() + grace
        while not self._summary_path("recorder").exists() and rec.proc.poll() is None:
            if time.monotonic() > deadline:
                rec.proc.kill()
                rec.proc.wait()
                break
            time.sleep(POLL_S)
        if rec.proc.poll() not in (None, 0):
            self.echo(f"{PROG}: the recorder failed: {rec.describe_exit()}")
            return EXIT_FAILED
        return EXIT_OK

    def _report(self, run_dir: Path) -> int:
        from .bag_reader import read_trajectory
        from .metrics import compute_metrics
        summaries = {}
        for n in ("master", "slave", "channel", "recorder"):
            path = run_dir / f"{n}.json"
            summaries[n] = json.loads(path.read_text()) if path.exists() else {"sent": {}}
        summaries["recorder"].setdefault("received", {})
        sent: dict[str, int] = {}
        for n in ("master", "slave", "channel"):
            sent.update(summaries[n]["sent"])
        received = summaries["recorder"]["received"]
        self.result.sent, self.result.received = sent, received
        diverged = self.diverged_at is not None
        print(f"bag: {self.bag}")
        print(f"{'topic':34s} {'published':>10s} {'recorded':>10s}")
        lost = 0
        for topic in topics.ALL_TOPICS:
            s, r = sent.get(topic, 0), received.get(topic, 0)
            lost += max(0, s - r)
            print(f"{topic:34s} {s:10d} {r:10d}" + ("  LOST" if r != s else ""))
        traj = read_trajectory(self.bag)
        metrics = compute_metrics(traj.table(), self.scenario, diverged=diverged)
        self.result.metrics = metrics
        print(metrics.summary())
        if self.mode == "realtime":
            print(realtime_summary(traj, self.scenario))
        print(f"export: teleop-bag export {self.bag} --csv run.csv")
        if diverged:
            print(f"{PROG}: the run diverged at t = {self.diverged_at:.3f} s", file=sys.stderr)
            return EXIT_FAILED
        if lost:
            print(f"{PROG}: error: the recorder lost {lost} message(s)", file=sys.stderr)
            return EXIT_FAILED
        return EXIT_OK


def _process_start_time() -> float:
    """This process's start (wall clock, s; 1/CLK_TCK resolution), from /proc."""
    try:
        ticks = int(Path("/proc/self/stat").read_text().rsplit(")", 1)[1].split()[19])
        uptime = float(Path("/proc/uptime").read_text().split()[0])
        return time.time() - uptime + ticks / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return time.time()


def _bag_span(bag: Path) -> tuple[float, float] | None:
    """(first, last) log time of a finished bag, s, from its summary (None if none)."""
    try:
        from mcap.reader import make_reader
        with open(bag, "rb") as fh:
            st = make_reader(fh).get_summary().statistics
        return st.message_start_time / 1e9, st.message_end_time / 1e9
    except Exception:   # no bag, unfinished, no statistics: no span
        return None


def format_timings(t: dict) -> str:
    order = ("process", "startup", "stepping", "finishing", "report", "reaping", "total")
    return "timings: " + ", ".join(f"{k} {t[k]:.3f} s" for k in order if k in t)


def realtime_summary(traj, scenario) -> str:
    """Step lateness and delivered-delay error of a real-time run, in ms."""
    import numpy as np
    late = np.concatenate([traj.master["lateness"], traj.slave["lateness"]]) * 1e3
    err_m = traj.master["remote_delay"] - scenario.values["channel"]["T2"]
    err_s = traj.slave["remote_delay"] - scenario.values["channel"]["T1"]
    err = np.concatenate([err_m, err_s]) * 1e3
    err = err[np.isfinite(err)]
    p = lambda x, q: float(np.percentile(x, q)) if x.size else float("nan")
    return (f"real-time: step lateness p50 {p(late, 50):.3f} ms, p99 {p(late, 99):.3f} ms, "
            f"max {float(late.max()):.3f} ms | delivered delay - requested: p50 "
            f"{p(err, 50):.3f} ms, p99 {p(err, 99):.3f} ms")


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    scenario = scenario_from_args(PROG, args)
    try:
        node_params = parse_node_params(args.node_params)
        dds_profile.configured_priority(os.environ)
    except (ValueError, yaml.YAMLError) as err:
        print(f"{PROG}: error: {err}", file=sys.stderr)
        return EXIT_CONFIG
    bag = Path(args.bag) if args.bag else default_bag_path(scenario.case, scenario.controller,
                                                           args.mode)
    if bag.exists():
        print(f"{PROG}: error: --bag {str(bag)!r} exists; the recorder never overwrites a bag",
              file=sys.stderr)
        return EXIT_CONFIG
    timeout = args.timeout or (120.0 + (2.0 if args.mode == "realtime" else 1.0)
                               * scenario.duration)
    launcher = Launcher(scenario, args.mode, bag, timeout, args.quiet, node_params)
    status = launcher.run()
    if args.timings:
        print(format_timings(launcher.result.timings), file=sys.stderr, flush=True)
    return status


if __name__ == "__main__":
    sys.exit(main())
