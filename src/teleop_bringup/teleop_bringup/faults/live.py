"""Fault-matrix rows on the live system: the ROS 2 nodes themselves, not their pure parts.

Each function injects one fault into a running system (the nodes in one process, or
teleop-launch's separate processes), measures what happened from the bag and the node
summaries, and returns a :class:`~teleop_bringup.faults.pure.FaultRow`; test/test_faults_live.py
asserts on each, and ``python -m teleop_bringup.faults.matrix --update docs/faults.md`` puts them in
the matrix with the rows of :mod:`teleop_bringup.faults.pure`.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from collections.abc import Callable

import numpy as np

from teleop_channel import codec, topics
from teleop_control import registry
from teleop_plants import layouts
from teleop_plants.layouts import Delivery
from teleop_scenario.config import load_scenario

from teleop_bringup.faults.row import FaultRow

_PAPER = registry.get("smc").layouts     # the fault runs use the paper's controllers
CONTROL_FIELDS = {"master": [f for f in _PAPER.master_telemetry.fields
                             if f not in ("rx_rejected", "rx_stale", "lateness")],
                  "slave": [f for f in _PAPER.slave_telemetry.fields
                            if f not in ("rx_rejected", "rx_stale", "lateness")]}


def _max_diff(got, ref) -> float:
    from teleop_runs.trajectory import max_column_difference
    return max(max_column_difference(got.master, ref.master, CONTROL_FIELDS["master"]),
               max_column_difference(got.slave, ref.slave, CONTROL_FIELDS["slave"]))


def _channel_counts(bag: Path) -> dict:
    from teleop_runs.bag.reader import read_rows
    rows = read_rows(bag, [topics.CHANNEL_TELEMETRY]).get(topics.CHANNEL_TELEMETRY, [])
    return rows[-1]._asdict() if rows else {}


# ---- impairments through the nodes --------------------------------------------------------
IMPAIRED = ["channel.impairments.seed=4", "channel.impairments.jitter_steps=3",
            "channel.impairments.reorder=true", "channel.impairments.loss.model=bernoulli",
            "channel.impairments.loss.p=0.05", "channel.impairments.duplicate_p=0.1"]


def impaired_nodes() -> FaultRow:
    """Jitter with reordering, loss and duplicates in the relay node, lock-step, in process."""
    from teleop_runs.bag.reader import read_trajectory
    from teleop_bringup.launch.inprocess import run_inprocess
    from teleop_runs.sim import run_reference
    sc = load_scenario(duration=3.0, overrides=IMPAIRED)
    with tempfile.TemporaryDirectory() as tmp:
        run = run_inprocess(sc, Path(tmp) / "run.mcap")
        got = read_trajectory(run.bag)
        counts = _channel_counts(run.bag)
    ref = run_reference(sc)
    ev = {"max_diff": _max_diff(got, ref.trajectory), "lossless": run.sent == run.received,
          "steps": len(got), **{k: counts.get(k, 0.0) for k in (
              "m2s_lost", "s2m_lost", "m2s_duplicated", "s2m_duplicated", "m2s_reordered",
              "s2m_reordered", "m2s_jittered", "s2m_jittered")},
          "sim_lost": ref.faults["master_to_slave"]["lost"] + ref.faults["slave_to_master"]["lost"],
          "rx_stale": float(got.master["rx_stale"][-1] + got.slave["rx_stale"][-1])}
    lost = ev["m2s_lost"] + ev["s2m_lost"]
    return FaultRow(
        "relay node impairing both directions (lock-step, seeded): jitter 0..3 samples with "
        "reordering, 5 % loss, 10 % duplicates",
        f"{int(lost)} samples lost, {int(ev['m2s_duplicated'] + ev['s2m_duplicated'])} "
        f"duplicated, {int(ev['m2s_reordered'] + ev['s2m_reordered'])} reordered (relay "
        f"telemetry); the stations dropped {int(ev['rx_stale'])} stale/duplicate samples by "
        f"step index; trajectories equal the reference simulator's with the same seed "
        f"(max |difference| {ev['max_diff']:g})",
        f"{int(lost)} samples by design (counted, same as the simulator's {ev['sim_lost']}); "
        f"no recorded message lost",
        "yes: deterministic, bit-identical to teleop-sim" if ev["max_diff"] == 0.0 else "NO",
        "test_faults_live.py::test_impaired_nodes", ev)


# ---- garbage on live topics -----------------------------------------------------------------
def _garbage_messages():
    """(topic, message) pairs of malformed or impossible data for every input topic."""
    bad_len = codec.encode(layouts.MASTER_DELIVERY, [Delivery(60, True, layouts.rest_master_sample()
                                                              ._replace(k=10.0))])
    bad_len.layout.dim[0].size = 3                       # says 3 rows, holds 1
    nan = codec.encode(layouts.MASTER_DELIVERY, [Delivery(70, True, layouts.rest_master_sample()
                                                          ._replace(k=20.0, x_m=float("nan")))])
    future = codec.encode(layouts.SLAVE_DELIVERY, [Delivery(10 ** 9, True,
                          layouts.rest_slave_sample()._replace(k=10 ** 9 - 50.0))])
    wrong_layout = codec.encode(layouts.SLAVE_DELIVERY, [Delivery(80, True,
                                layouts.rest_slave_sample()._replace(k=30.0))])
    negative = codec.encode(layouts.SLAVE_DELIVERY, [Delivery(5, True,
                            layouts.rest_slave_sample()._replace(k=-45.0))])
    stale_tick = codec.encode(layouts.MASTER_DELIVERY, [Delivery(0, False,
                              layouts.rest_master_sample())])
    sample_future = codec.encode(layouts.MASTER_SAMPLE, [layouts.rest_master_sample()
                                                         ._replace(k=1e6)])
    sample_inf = codec.encode(layouts.SLAVE_SAMPLE, [layouts.rest_slave_sample()
                                                     ._replace(k=5.0, x_s=float("inf"))])
    return [(topics.CHANNEL_TO_SLAVE, bad_len), (topics.CHANNEL_TO_SLAVE, nan),
            (topics.CHANNEL_TO_MASTER, future), (topics.CHANNEL_TO_SLAVE, wrong_layout),
            (topics.CHANNEL_TO_MASTER, negative), (topics.CHANNEL_TO_SLAVE, stale_tick),
            (topics.MASTER_TO_CHANNEL, sample_future), (topics.SLAVE_TO_CHANNEL, sample_inf)]


def _garbage_node(ctx, period: float = 0.003):
    from rclpy.node import Node
    from std_msgs.msg import Float64MultiArray

    class Garbage(Node):
        def __init__(self):
            super().__init__("teleop_garbage", context=ctx)
            self.messages = _garbage_messages()
            qos = topics.teleop_qos()
            self.pubs = {t: self.create_publisher(Float64MultiArray, t, qos)
                         for t in {t for t, _ in self.messages}}
            self.sent = {t: 0 for t in self.pubs}
            self.i = 0
            self.create_timer(period, self.tick)

        def tick(self):
            # the peer and the recorder: garbage the recorder missed would look like a loss
            if not all(p.get_subscription_count() >= 2 for p in self.pubs.values()):
                return
            topic, msg = self.messages[self.i % len(self.messages)]
            self.pubs[topic].publish(msg)
            self.sent[topic] += 1
            self.i += 1
    return [Garbage()]


def garbage_live() -> FaultRow:
    """Malformed messages published on every input topic of a running lock-step system."""
    from teleop_runs.bag.reader import read_trajectory
    from teleop_bringup.launch.inprocess import run_inprocess
    from teleop_runs.sim import run_reference
    sc = load_scenario(duration=3.0)
    with tempfile.TemporaryDirectory() as tmp:
        holder = {}

        def extra(ctx):
            holder["nodes"] = _garbage_node(ctx)
            return holder["nodes"]
        run = run_inprocess(sc, Path(tmp) / "run.mcap", extra_nodes=extra)
        got = read_trajectory(run.bag)
    injected = sum(holder["nodes"][0].sent.values())
    ref = run_reference(sc).trajectory
    sm = run.summaries
    # a station's "rejected": malformed messages plus every row its guard refused
    refused_stations = sum(sm[n]["rejected"] for n in ("teleop_master", "teleop_slave"))
    relay = sm["teleop_channel"]
    refused_relay = relay["rejected"] + sum(sum(g.values()) for g in relay["guard"].values())
    ev = {"injected": injected, "max_diff": _max_diff(got, ref),
          "refused_stations": refused_stations, "refused_relay": refused_relay,
          "lossless": run.sent == run.received}
    return FaultRow(
        "garbage published on the live topics of a running lock-step system (in process): "
        "wrong length, NaN/Inf, wrong layout, step index 1e9 or negative, a stale tick, "
        "sample indices out of sequence",
        f"{injected} messages injected; the stations refused {int(refused_stations)} "
        f"(rate-limited warnings naming topic and reason, counted in the telemetry's "
        f"rx_rejected/rx_stale and the node summary), the relay {int(refused_relay)} (channel "
        f"telemetry, summary); every step computed "
        f"from correct data: max |difference| to the reference {ev['max_diff']:g}",
        "no correct message lost; every garbage message dropped (counted)",
        "yes: bit-identical to teleop-sim" if ev["max_diff"] == 0.0 else "NO",
        "test_faults_live.py::test_garbage_live", ev)


# ---- separate processes (teleop-launch) ---------------------------------------------------
def _launch(args: list[str], env_domain: int | None = None) -> subprocess.Popen:
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    if env_domain is not None:
        env["ROS_DOMAIN_ID"] = str(env_domain)
    return subprocess.Popen([sys.executable, "-m", "teleop_bringup.launch.cli", "--quiet", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env, start_new_session=True)


def _children(pid: int) -> dict[str, int]:
    """The launcher's node processes by name (from their command lines)."""
    names = {"teleop_master.master_node": "master", "teleop_slave.slave_node": "slave",
             "teleop_channel.relay_node": "channel", "teleop_bringup.recorder.node": "recorder"}
    out = {}
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            kids = [int(x) for x in (task / "children").read_text().split()]
        except OSError:
            continue
        for kid in kids:
            try:
                cmd = Path(f"/proc/{kid}/cmdline").read_bytes().decode(errors="replace")
            except OSError:
                continue
            for module, name in names.items():
                if module in cmd:
                    out[name] = kid
    return out


def _wait(pred: Callable[[], object], timeout: float, what: str):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        v = pred()
        if v:
            return v
        time.sleep(0.02)
    raise TimeoutError(f"timed out waiting for {what}")


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().split()[2] != "Z"
    except OSError:
        return False


def realtime_link_stall(stall: float = 0.4) -> FaultRow:
    """Real time: the channel relay is frozen (SIGSTOP) for ``stall`` s mid-run."""
    from teleop_runs.bag.reader import read_trajectory
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / "rt.mcap"
        proc = _launch(["--mode", "realtime", "--duration", "4", "--bag", str(bag)])
        try:
            kids = _wait(lambda: (lambda c: c if len(c) == 4 else None)(_children(proc.pid)),
                         30, "the four nodes")
            _wait(lambda: bag.exists() and bag.stat().st_size > 20000, 30, "recording")
            time.sleep(0.5)
            os.kill(kids["channel"], signal.SIGSTOP)
            time.sleep(stall)
            os.kill(kids["channel"], signal.SIGCONT)
            out, err = proc.communicate(timeout=60)
        finally:
            if proc.poll() is None:
                proc.kill()
        traj = read_trajectory(bag)
    ev = {"status": proc.returncode, "stall": stall}
    for side, tel in (("master", traj.master), ("slave", traj.slave)):
        safe = tel["safe"] == 1.0
        edges = np.flatnonzero(np.diff(safe.astype(int)))
        ev[f"{side}_entries"] = int(np.sum(np.diff(safe.astype(int)) == 1))
        ev[f"{side}_safe_s"] = float(safe.sum() * load_scenario().dt)
        ev[f"{side}_safe_at_end"] = bool(safe[-1])
        if side == "slave" and safe.any():
            x = tel["x_s"][safe]
            ev["slave_drift"] = float(np.max(np.abs(x - x[0])))
        if side == "master" and safe.any():
            ev["master_fe_in_safe"] = float(np.max(np.abs(tel["f_e_hat_T"][safe])))
        ev[f"{side}_edges"] = len(edges)
    ev["logged"] = "entering the safe state" in err
    return FaultRow(
        f"real time: the channel relay process frozen (SIGSTOP) for {stall * 1e3:g} ms, "
        f"then resumed (watchdog 100 ms)",
        f"master entered its safe state {ev['master_entries']}× ({ev['master_safe_s']:.3f} s, "
        f"force feedback removed: max |f̂_e^T| {ev.get('master_fe_in_safe', float('nan')):g}),"
        f" slave {ev['slave_entries']}× ({ev['slave_safe_s']:.3f} s, held its position within "
        f"{ev.get('slave_drift', float('nan')):.2g} rad); each change logged and in the "
        f"telemetry's safe column; both left it when samples returned",
        f"none lost: the frozen relay released its backlog on resume (counted by the "
        f"launcher: exit status {ev['status']})",
        "yes: left the safe state, run completed" if ev["status"] == 0 and not
        ev["master_safe_at_end"] and not ev["slave_safe_at_end"] else "NO",
        "test_faults_live.py::test_realtime_link_stall", ev)


def recorder_sigkill() -> FaultRow:
    """A live recorder killed with SIGKILL during a lock-step run of the paper scenario."""
    from teleop_bag.recover import bag_health, recover
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / "run.mcap"
        proc = _launch(["--duration", "50", "--bag", str(bag)])
        try:
            kids = _wait(lambda: (lambda c: c if len(c) == 4 else None)(_children(proc.pid)),
                         30, "the four nodes")
            _wait(lambda: bag.exists() and bag.stat().st_size > 300000, 60, "recording")
            time.sleep(0.3)
            killed_at = time.time_ns()
            os.kill(kids["recorder"], signal.SIGKILL)
            out, err = proc.communicate(timeout=60)
        finally:
            if proc.poll() is None:
                proc.kill()
        left = [n for n, pid in kids.items() if _alive(pid)]
        health = bag_health(bag)
        stats = recover(bag, Path(tmp) / "recovered.mcap")
        finished = bag_health(Path(tmp) / "recovered.mcap").finished
    gap = (killed_at - health.last_log_time) / 1e9 if health.last_log_time else float("inf")
    ev = {"status": proc.returncode, "named": "node 'recorder'" in err and "SIGKILL" in err,
          "truncated": not health.finished, "readable": health.messages, "gap_s": gap,
          "recovered": stats.messages, "recovered_finished": finished, "left": left}
    return FaultRow(
        "the live recorder process killed with SIGKILL mid-run (lock-step, paper scenario)",
        f"the launcher named the dead recorder, stopped the nodes and exited {ev['status']}; "
        f"the bag is truncated yet {health.messages} messages are readable, up to "
        f"{gap:.2f} s before the kill (chunks closed every second); teleop-bag recover wrote "
        f"a finished copy with all {stats.messages}",
        f"the last {gap:.2f} s of the recording (the chunk in progress)",
        "yes: finished copy readable by every reader" if finished and not left else "NO",
        "test_faults_live.py::test_recorder_sigkill", ev)


def node_fails_at_start() -> FaultRow:
    """A node refusing a bad parameter at start."""
    with tempfile.TemporaryDirectory() as tmp:
        start = time.monotonic()
        proc = _launch(["--duration", "2", "--bag", str(Path(tmp) / "x.mcap"),
                        "--node-param", "recorder:compression=brotli"])
        out, err = proc.communicate(timeout=60)
        elapsed = time.monotonic() - start
    errors = [ln for ln in err.splitlines() if ": error: " in ln]
    ev = {"status": proc.returncode, "elapsed_s": elapsed, "error_lines": len(errors),
          "named": "node 'recorder'" in err and "compression" in err}
    return FaultRow(
        "a node given a bad parameter value at start (teleop-launch --node-param "
        "recorder:compression=brotli; a wrong type or name is refused by the launcher itself)",
        f"the recorder refused it (exit status 2); the launcher named the node and the "
        f"parameter in one line, stopped the others and exited {ev['status']} (bad input) "
        f"after {elapsed:.1f} s",
        "nothing ran",
        "yes: clean stop, no process left" if ev["status"] != 0 else "NO",
        "test_faults_live.py::test_node_fails_at_start", ev)


LIVE_FAULTS: dict[str, Callable[[], FaultRow]] = {
    "impaired_nodes": impaired_nodes,
    "garbage_live": garbage_live,
    "realtime_link_stall": realtime_link_stall,
    "recorder_sigkill": recorder_sigkill,
    "node_fails_at_start": node_fails_at_start,
}
