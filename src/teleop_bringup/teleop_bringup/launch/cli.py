"""teleop-launch: start the master, slave and channel nodes and the recorder as processes.

Each node is a separate process with its own rclpy context; the resolved scenario reaches
them as a generated ROS params file. The launcher keeps ROS on this machine
(ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST unless set) and on a domain no other run on this
machine uses (:mod:`domain`, unless ROS_DOMAIN_ID is set), gives the run a random run id
that every message carries (a node drops and counts another run's), shows progress, stops
everything cleanly at the end, on Ctrl-C (exit 130), SIGTERM (143) or when a node dies,
checks that the recorder received every message that was published and nothing else, and
prints the bag path, the messages per topic and the run's metrics (read back in constant
memory, :mod:`readback`).

Everything the user gives is checked before a node starts (one line, exit 2): the scenario,
``--node-param``, the bag destination. A run fails (exit 1, one line saying why) when it
diverged, a node died, a message was lost, the bag holds more messages than were
published, or any node received another run's traffic.
"""
from __future__ import annotations

import ctypes
import json
import os
import secrets
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from teleop_channel import dds_profile, topics
from teleop_channel.scheduling import (RECORDER_PRIORITY, RECORDER_PRIORITY_ENV,
                                       realtime_permitted)
from teleop_scenario.cli import BadInput, Exit, command, scenario_from_args

from teleop_bringup.launch import child_sched

from teleop_bringup.launch import domain as domains
from teleop_bringup.launch.child_output import Child, pump
from teleop_bringup.launch.checks import NODES as SUMMARY_NODES, read_summaries, run_problems
from teleop_runs.divergence import describe as describe_divergence, find as find_divergence
from teleop_scenario.config import ConfigError
from teleop_scenario.hardware import check_mode
from teleop_bringup.launch.args import PROG, build_parser, default_bag_path
from teleop_bringup.launch.params import (LATE_WARN, NODES, ROBOT_NODES,
                                          bag_destination, check_foxglove, check_operator,
                                          operator_line, parse_node_params, view_params,
                                          with_external_robots, write_params)
from teleop_bringup.launch.timings import format_cpu, format_timings, phase_timings, run_cpu
from teleop_bringup.view.live import parse_address
from teleop_bringup.launch.rt_budget import RtBudget, kernel_rt_limit, throttle_hint

STATIONS = ("master", "slave", "channel")
ALL_NODES = {**NODES, **ROBOT_NODES}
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
    run_id: str = ""
    summaries: dict = field(default_factory=dict)   # each node's summary (counts, peak RSS)
    readback: object = None                          # readback.ReadBack
    error: str | None = None                          # the one-line reason of a failure
    timings: dict = field(default_factory=dict)       # phase -> s (Launcher.timings)
    cpu: dict = field(default_factory=dict)           # process -> CPU s (launch_timings.run_cpu)
    rt_cpu_share: float | None = None                 # real time: rt_budget.RtBudget.share

    def no_bag(self, err: BaseException) -> str:
        """The note of a run whose bag cannot be read (``err``): why, and the launcher's
        own one-line reason of the failure if it gave one (e.g. a node that refused its
        parameters before the recorder had created the bag)."""
        note = f"no readable bag ({' '.join(str(err).split())})"
        return note + (f"; {self.error}" if self.error else "")


def ros_environment(env: dict[str, str], domain_id: int | None = None) -> dict[str, str]:
    """The children's environment: loopback discovery and the run's domain id."""
    env = dict(env)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(domain_id)
    env.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 100))
    env["PYTHONUNBUFFERED"] = "1"
    return env


def _die_with_parent() -> None:
    """Child pre-exec: get SIGTERM if the launcher dies (no orphans, even on SIGKILL)."""
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)   # PR_SET_PDEATHSIG
    except OSError:
        pass


class Launcher:
    def __init__(self, scenario, mode: str, bag: Path, timeout: float, quiet: bool,
                 node_params: dict[str, dict] | None = None, view: dict | None = None, *,
                 domain=None, late_bound: float | None = None, late_warn: float = LATE_WARN):
        self.scenario, self.mode, self.bag = scenario, mode, bag
        self.view = view or view_params(mode)
        self.node_params = node_params or {}
        self.timeout, self.quiet = timeout, quiet
        self.domain = domain
        self.rt_budget: RtBudget | None = None     # real time, from _supervise on
        self.late_bound, self.late_warn = late_bound, late_warn
        self.run_id = secrets.token_hex(8)
        self.children: dict[str, Child] = {}
        self._bar_shown = False
        self._signal: int | None = None
        self.diverged_at: float | None = None
        self.result = LaunchResult(Exit.FAILED, bag, run_id=self.run_id)
        self.dds_profiles: dict[str, Path] = {}
        self.marks: dict[str, float] = {}      # wall-clock times of the run's phases
        self.run_dir: Path | None = None

    # -- output ---------------------------------------------------------------------------
    def echo(self, text: str) -> None:
        if self._bar_shown:
            sys.stderr.write("\n")
            self._bar_shown = False
        print(text, file=sys.stderr, flush=True)

    def fail(self, status: int, message: str) -> int:
        """The run's one error line; its status."""
        self.result.error = message
        self.echo(f"{PROG}: error: {message}")
        return status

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
        (teleop_channel.scheduling)."""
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
                "recorder": dds_profile.write_profile(
                    run_dir / "fastdds_recorder.xml", priority, udp_only=realtime,
                    rx_buffer=dds_profile.udp_receive_buffer() if realtime else None)}

    @property
    def child_policy(self) -> str | None:
        """The nodes' scheduling policy: lock-step, SCHED_BATCH unless
        TELEOP_LOCKSTEP_SCHED says otherwise (teleop_bringup.launch.child_sched); real time, none
        (the nodes set their threads' own)."""
        if self.mode != "lockstep":
            return None
        return child_sched.lockstep_policy(os.environ)

    @property
    def robots(self) -> tuple[str, ...]:
        """The teleop-robot processes of this run (external robots on both sides)."""
        from teleop_scenario.hardware import external_sides
        return tuple(f"robot_{s}" for s in external_sides(self.scenario))

    @property
    def robot_topics(self) -> tuple[str, ...]:
        """The external robots' state and command topics (recorded and counted)."""
        from teleop_scenario.hardware import external_robot
        robots = (external_robot(self.scenario.values, s) for s in ("master", "slave"))
        return tuple(t for r in robots if r for t in (r.state_topic, r.command_topic))

    def start(self, name: str, params: Path, env: dict[str, str]) -> None:
        module, node = ALL_NODES[name]
        remap = ["-r", f"__node:={node}"] if name in ROBOT_NODES else []
        proc = subprocess.Popen(
            [sys.executable, "-m", module, "--ros-args", *remap, "--params-file", str(params)],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
            text=True, env=env, start_new_session=True,
            preexec_fn=child_sched.preexec(self.child_policy, _die_with_parent))
        child = Child(name, proc)
        threading.Thread(target=pump, args=(child, self.echo), daemon=True).start()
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
        start, cpu_start = time.monotonic(), time.process_time()
        self.marks["start"] = time.time()
        own_domain = self.domain is None      # not given: take a free one for this run
        if own_domain:
            self.domain = domains.acquire(dict(os.environ))
        try:
            status = int(self._run())
        finally:
            if own_domain:
                self.domain.release()
        self.marks["end"] = time.time()
        self.result.status = status
        self.result.diverged_at = self.diverged_at
        self.result.wall_time = time.monotonic() - start
        self.result.timings = self.timings()
        self.result.cpu = run_cpu(self.result.summaries, time.process_time() - cpu_start)
        return status

    def timings(self) -> dict:
        """Where the wall time went, s per phase (launch_timings.phase_timings)."""
        return phase_timings(self.marks, self.bag)

    def _run(self) -> int:
        env = ros_environment(os.environ, self.domain.id)
        self.bag.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(prefix="teleop-launch-") as tmp:
            run_dir = Path(tmp)
            params = run_dir / "params.yaml"
            write_params(params, self.scenario, self.mode, self.bag, run_dir, self.node_params,
                         self.run_id, self.view)
            self.dds_profiles = self.write_dds_profiles(run_dir)
            self.run_dir = run_dir
            where = self.domain.describe()
            self.echo(f"{PROG}: {self.scenario.case} case, {self.scenario.controller} "
                      f"controller, {self.mode} mode, {self.scenario.duration:g} s; {where}; "
                      f"run id {self.run_id}")
            if self.view["foxglove"]:
                host, port = parse_address(self.view["foxglove"])
                self.echo(f"{PROG}: live view on ws://{host}:{port} while the run lasts "
                          f"(Foxglove: Open connection > Foxglove WebSocket; layout "
                          f"docs/foxglove_layout.json)")
            previous = signal.signal(signal.SIGINT, self._on_signal)
            prev_term = signal.signal(signal.SIGTERM, self._on_signal)
            try:
                status = self._supervise(params, env)
                self.marks["bag_finished"] = time.time()
                self.result.summaries = read_summaries(run_dir, (*SUMMARY_NODES,
                                                                 *self.robots))
                if status == Exit.OK or self.diverged_at is not None:
                    # the bag is finished: read it while the processes shut down
                    status = self._report()
                self.marks["reported"] = time.time()
                status = self._reap(status)
            finally:
                self.stop(STATIONS, grace=5.0)
                # the robots too (an interrupted or failed run did not stop them): a
                # launcher run in-process (a bench, the report) otherwise left them serving
                self.stop(self.robots, sig=signal.SIGTERM, grace=5.0)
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
            if name in ROBOT_NODES and rc in (Exit.INTERRUPTED, Exit.TERMINATED):
                continue          # a robot serves until the launcher stops it (SIGINT)
            if rc not in (0, Exit.DIVERGED) and status == Exit.OK:
                status = self.fail(Exit.FAILED, f"node '{name}' ({ALL_NODES[name][1]}) failed "
                                                f"while shutting down: {c.describe_exit()}")
        return status

    def _on_signal(self, signum, frame) -> None:
        self._signal = signum

    def _supervise(self, params: Path, env: dict[str, str]) -> int:
        for name in ("recorder", *self.robots, *STATIONS):
            self.start(name, params, self.child_env(name, env))
        deadline = time.monotonic() + self.timeout
        # real time: how much of the kernel's real-time budget the nodes use (rt_budget)
        self.rt_budget = (RtBudget([c.proc.pid for c in self.children.values()],
                                   loops=("teleop_step", "teleop_step", "teleop_release"))
                          if self.mode == "realtime" else None)
        while True:
            time.sleep(POLL_S)
            self.show_progress()
            if self.rt_budget is not None:
                self.rt_budget.sample()
            if self._signal is not None:
                return self._interrupted()
            for name, c in self.children.items():
                rc = c.proc.poll()
                if rc is not None and (rc != 0 or name == "recorder"):
                    return self._died(name, c)
            if all(self._finished(n) for n in STATIONS):
                break
            if time.monotonic() > deadline:
                stuck = [n for n in STATIONS if self.children[n].proc.poll() is None]
                return self.fail(Exit.FAILED, f"timed out after {self.timeout:g} s; still "
                                              f"running: {', '.join(stuck)}")
        self.show_progress()
        # the read-back's modules (numpy, mcap: 0.1-0.2 s) load while the recorder finishes
        # the bag, on the core the finished stations left free
        threading.Thread(target=_import_readback, daemon=True, name="prefetch").start()
        # the robots serve until the stations are done; then (SIGTERM: rclpy's context
        # stays up for it) they send their taps' last states and write their summaries
        self.stop(self.robots, sig=signal.SIGTERM, grace=topics.RECORDER_SLACK_S + 10.0)
        # every publisher is done and acknowledged: tell the recorder what was published,
        # so that it finishes as soon as it has all of it, and wait for its summary
        self._write_expected()
        return self._finish_recorder()

    def _write_expected(self) -> None:
        sent: dict[str, int] = {}
        for n in (*STATIONS, *self.robots):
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
            return self._died("recorder", rec)
        return Exit.OK

    def _interrupted(self) -> int:
        sig = self._signal
        what = "terminated" if sig == signal.SIGTERM else "interrupted"
        self.echo(f"{PROG}: {what}; stopping the nodes and finishing the bag")
        self.stop(STATIONS)
        self.stop(["recorder"], grace=15.0)
        self.echo(f"{PROG}: partial bag: {self.bag}")
        return Exit.TERMINATED if sig == signal.SIGTERM else Exit.INTERRUPTED

    def _died(self, name: str, c: Child) -> int:
        """A node ended early: the one line that says why, its status."""
        rc = c.proc.returncode
        others = [n for n in STATIONS if n != name]
        if rc == Exit.DIVERGED and name != "recorder":
            time.sleep(0.2)   # the other side may have diverged too: take the first
            self.diverged_at = min(x.diverged_at for x in self.children.values()
                                   if x.diverged_at is not None)
            self.echo(f"{PROG}: the run diverged at t = {self.diverged_at:.3f} s; "
                      f"stopping and finishing the bag")
            self.stop(others)
            self.stop(["recorder"], grace=15.0)
            return Exit.FAILED
        self.stop(others)
        if name != "recorder":
            self.stop(["recorder"], grace=15.0)
        node = f"node '{name}' ({ALL_NODES[name][1]})"
        if c.error is not None and rc == Exit.BAD_INPUT:
            return self.fail(Exit.BAD_INPUT, f"{node} refused its parameters: {c.error}")
        if c.error is not None:
            return self.fail(Exit.FAILED, f"{node} failed: {c.error}")
        self.echo(f"{PROG}: {node} died: {c.describe_exit()}")
        for line in list(c.tail)[-10:]:
            self.echo(f"  [{name}] {line}")
        return self.fail(Exit.FAILED, f"{node} died ({c.describe_exit()}); bag so far: "
                                      f"{self.bag}")

    def _report(self) -> int:
        summaries = self.result.summaries
        sent: dict[str, int] = {}
        for n in (*STATIONS, *self.robots):
            sent.update(summaries[n].get("sent", {}))
        operator = summaries["recorder"].get("operator")
        sent.update(operator["sent"] if operator else {})
        received = summaries["recorder"].get("received", {})
        self.result.sent, self.result.received = sent, received
        diverged = self.diverged_at is not None
        print(f"bag: {self.bag}")
        counted = (*topics.ALL_TOPICS, *self.robot_topics,
                   *([topics.OPERATOR_TOPIC] if operator else []))
        width = max(34, *map(len, counted))
        print(f"{'topic':{width}s} {'published':>10s} {'recorded':>10s}")
        lost = extra = 0
        for topic in counted:
            s, r = sent.get(topic, 0), received.get(topic, 0)
            lost += max(0, s - r)
            extra += max(0, r - s)
            mark = "  LOST" if r < s else "  EXTRA" if r > s else ""
            print(f"{topic:{width}s} {s:10d} {r:10d}{mark}")
        from teleop_runs.bag.files import BagError
        from teleop_bringup.launch.readback import read_back
        try:
            back = read_back(self.bag, self.scenario, self.mode, self.run_id,
                             late_bound=self.late_bound, late_warn=self.late_warn,
                             diverged=diverged)
        except BagError as err:           # the recorder left no readable bag
            if diverged:                  # diverged before every side's telemetry was out
                return self.fail(Exit.FAILED, describe_divergence(
                    find_divergence(self.bag, self.diverged_at, self.run_id), Exit.FAILED))
            return self.fail(Exit.FAILED, f"cannot read the bag back: {err}")
        self.result.readback, self.result.metrics = back, back.metrics
        view = summaries["recorder"].get("view") or {}
        if view:
            print(f"view: {len(view)} topics (/teleop/view/..., /clock), "
                  f"{min(view.values())}..{max(view.values())} messages each")
        print(back.metrics.summary())
        if operator:
            print(operator_line(operator))
        if self.mode == "realtime":
            print(back.realtime_summary())
            budget = self.rt_budget
            limit, share = kernel_rt_limit(), budget.share() if budget else None
            self.result.rt_cpu_share = share
            if share is not None:
                print(budget.describe(limit=limit))
            if back.late_warning:
                self.echo(f"{PROG}: warning: {back.warning()}{throttle_hint(share, limit)}")
        print(f"export: teleop-bag export {self.bag} --csv run.csv")
        problems = run_problems(self.result.summaries, self.mode, self.scenario.steps, lost,
                                extra, sum(back.foreign.values()), self.domain.id, self.run_id)
        if diverged:
            problems.insert(0, f"the run diverged at t = {self.diverged_at:.3f} s")
        if problems:
            return self.fail(Exit.FAILED, "; ".join(problems))
        return Exit.OK


def _import_readback() -> None:
    from teleop_bringup.launch import readback  # noqa: F401


@command(PROG)
def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    scenario = scenario_from_args(args)
    if args.robots == "external":
        scenario = with_external_robots(scenario)
    try:
        check_mode(scenario, args.mode)
    except ConfigError as err:
        raise BadInput(str(err)) from None
    node_params = parse_node_params(args.node_params)
    try:
        dds_profile.configured_priority(os.environ)
        child_sched.lockstep_policy(os.environ)
    except ValueError as err:
        raise BadInput(str(err)) from None
    if args.late_bound is not None and not args.late_bound > 0:
        raise BadInput(f"--late-bound {args.late_bound!r}: must be > 0 s")
    if not 0.0 <= args.late_warn <= 1.0:
        raise BadInput(f"--late-warn {args.late_warn!r}: must be a fraction in [0, 1]")
    bag = bag_destination(args.bag if args.bag else
                          default_bag_path(scenario.case, scenario.controller, args.mode))
    if args.bag and Path(args.bag).suffix != ".mcap":
        print(f"{PROG}: --bag {args.bag!r} has no .mcap suffix: recording to {str(bag)!r}",
              file=sys.stderr)
    try:
        check_operator(args.operator, scenario, args.mode, args.robots, args.foxglove)
        if args.foxglove is not None:
            check_foxglove(args.foxglove)
    except ValueError as err:
        raise BadInput(str(err)) from None
    try:
        domain = domains.acquire(dict(os.environ))
    except ValueError as err:
        raise BadInput(str(err)) from None
    timeout = args.timeout or (120.0 + (2.0 if args.mode == "realtime" else 1.0)
                               * scenario.duration)
    try:
        launcher = Launcher(scenario, args.mode, bag, timeout, args.quiet, node_params,
                            view_params(args.mode, args.view, args.foxglove,
                                        args.operator), domain=domain,
                            late_bound=args.late_bound, late_warn=args.late_warn)
        status = launcher.run()
    finally:
        domain.release()
    if args.timings:
        print(format_timings(launcher.result.timings), file=sys.stderr, flush=True)
        print(format_cpu(launcher.result.cpu), file=sys.stderr, flush=True)
    return status


if __name__ == "__main__":
    sys.exit(main())
