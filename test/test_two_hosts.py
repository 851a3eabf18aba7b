"""Two hosts: the master in one network namespace, the slave, the channel and the recorder in
another, joined by a veth pair; Fast DDS on UDPv4 only, discovery by ROS_STATIC_PEERS with the
range kept at LOCALHOST. The traffic crosses the link (the veth byte counters say so), nothing
is lost, and the lock-step run reproduces the reference simulator bit for bit.

The namespaces, the veth pair and the private /30 exist only for this test (created and
removed here, leftovers of a crashed run removed first); skipped only where namespaces
cannot be created (no root, no iproute2, no CAP_NET_ADMIN).
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path

import pytest

import netns   # test/netns.py

REASON = netns.probe()
pytestmark = [pytest.mark.slow, pytest.mark.skipif(
    REASON is not None, reason=f"network namespaces cannot be created here: {REASON}")]

PY = sys.executable
DOMAIN = 91 + os.getpid() % 9          # 91..99; inside the namespaces in any case
MASTER_TOPICS = ("/teleop/master/to_channel", "/teleop/master/telemetry")


def payload_bytes(bag: Path) -> dict[str, int]:
    """Serialized bytes per topic in the bag."""
    from mcap.reader import make_reader
    out: dict[str, int] = defaultdict(int)
    with open(bag, "rb") as fh:
        for _, channel, message in make_reader(fh).iter_messages(log_time_order=False):
            out[channel.topic] += len(message.data)
    return dict(out)


def tail(path: Path, n: int = 15) -> str:
    try:
        return "\n".join(path.read_text(errors="replace").splitlines()[-n:])
    except OSError:
        return "(no output)"


@pytest.fixture
def hosts():
    h = netns.TwoHosts()
    h.create()
    try:
        yield h
    finally:
        h.destroy()
    assert not any(name in netns.namespaces() for name in h.ns.values())


ORDER = ("master", "recorder", "slave", "channel")   # the master's host comes up first
WHERE = {"recorder": "b", "master": "a", "slave": "b", "channel": "b"}
MODULES = {"recorder": "teleop_bringup.recorder.node", "master": "teleop_master.master_node",
           "slave": "teleop_slave.slave_node", "channel": "teleop_channel.relay_node"}
HEAD_START = 2.0       # s between starting the master's host and the other one
ATTEMPTS = 3           # discovery that never completes is retried (see docs/two_hosts.md)
STALL = 15.0           # s: a node that matched nothing by then stops (exit 3)


class NotDiscovered(Exception):
    pass


def run_once(hosts, sc, run_dir: Path) -> dict:
    """One distributed run across the two hosts; the nodes' summaries and the veth deltas."""
    from teleop_bringup.launch.cli import write_params
    run_dir.mkdir()
    bag = run_dir / "run.mcap"
    params = run_dir / "params.yaml"
    write_params(params, sc, "lockstep", bag, run_dir)
    before = {s: hosts.counters(s) for s in netns.SIDES}
    procs: dict[str, subprocess.Popen] = {}
    logs: dict[str, Path] = {}
    try:
        for name in ORDER:
            side = WHERE[name]
            env = netns.ros_environment(os.environ, hosts.peer(side), DOMAIN)
            logs[name] = run_dir / f"{name}.log"
            extra = [] if name == "recorder" else ["-p", f"stall_timeout:={STALL}"]
            with open(logs[name], "w") as out:
                procs[name] = subprocess.Popen(
                    hosts.argv(side, [PY, "-m", MODULES[name], "--ros-args", "--params-file",
                                      str(params), *extra]),
                    stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=env,
                    cwd=run_dir, start_new_session=True)
            if name == "master":
                time.sleep(HEAD_START)
        deadline = time.monotonic() + 90
        nodes = ("master", "slave", "channel")
        while time.monotonic() < deadline:
            codes = {n: procs[n].poll() for n in nodes}
            bad = {n: c for n, c in codes.items() if c not in (None, 0)}
            if bad and all("waiting for subscribers/publishers to match" in logs[n].read_text()
                           for n in bad):
                raise NotDiscovered(", ".join(bad))
            assert not bad, f"node(s) failed {bad}:\n" + "\n".join(
                f"[{n}]\n{tail(logs[n])}" for n in bad)
            if procs["recorder"].poll() is not None:
                pytest.fail(f"the recorder died:\n{tail(logs['recorder'])}")
            if all(c == 0 for c in codes.values()):
                break
            time.sleep(0.1)
        else:
            pytest.fail("the run did not finish in 90 s:\n" + "\n".join(
                f"[{n}]\n{tail(logs[n])}" for n in nodes))
        procs["recorder"].send_signal(signal.SIGINT)
        assert procs["recorder"].wait(timeout=30) == 0, tail(logs["recorder"])
    finally:
        for p in procs.values():
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)     # our own session, started above
                p.wait()
    after = {s: hosts.counters(s) for s in netns.SIDES}
    sent = {}
    for n in ("master", "slave", "channel"):
        sent.update(json.loads((run_dir / f"{n}.json").read_text())["sent"])
    received = json.loads((run_dir / "recorder.json").read_text())["received"]
    return {"bag": bag, "sent": sent, "received": received, "after": after,
            "tx": {s: after[s]["tx_bytes"] - before[s]["tx_bytes"] for s in netns.SIDES},
            "rx": {s: after[s]["rx_bytes"] - before[s]["rx_bytes"] for s in netns.SIDES}}


def test_master_and_slave_on_two_hosts_reproduce_the_reference(hosts, tmp_path):
    from teleop_runs.bag.reader import message_counts, read_trajectory
    from teleop_runs.sim import run_reference
    from teleop_runs.trajectory import max_column_difference
    from teleop_scenario.config import load_scenario

    sc = load_scenario(duration=1.5, case="under", controller="smc",
                       overrides=["channel.T1=0.004", "channel.T2=0.007"])
    failures = []
    for attempt in range(1, ATTEMPTS + 1):
        try:
            run = run_once(hosts, sc, tmp_path / f"attempt{attempt}")
            break
        except NotDiscovered as err:
            failures.append(str(err))
            print(f"attempt {attempt}: the hosts did not discover each other ({err} stalled)")
    else:
        pytest.fail(f"no discovery across the link in {ATTEMPTS} attempts: {failures}")
    print(f"attempts: {attempt}")
    bag, sent = run["bag"], run["sent"]
    assert run["received"] == sent, "the recorder lost messages"
    from teleop_bringup.view.builder import is_view_topic
    counts = message_counts(bag)
    assert {t: n for t, n in counts.items() if not is_view_topic(t)} == sent
    assert {n for t, n in counts.items() if is_view_topic(t)} == {sc.steps}   # the view

    # the traffic crossed the veth: everything the master published reached the other
    # host at least once, and what the channel sent the master came back over the link
    tx, rx, after = run["tx"], run["rx"], run["after"]
    sizes = payload_bytes(bag)
    print(f"veth bytes: master host tx {tx['a']} rx {rx['a']}; slave host tx {tx['b']} "
          f"rx {rx['b']}; payload per topic {sizes}")
    assert tx["a"] >= sum(sizes[t] for t in MASTER_TOPICS) > 0, (tx, sizes)
    assert tx["b"] >= sizes["/teleop/channel/to_master"] > 0, (tx, sizes)
    assert rx["b"] == tx["a"] and rx["a"] == tx["b"]             # one link, nothing else
    if hosts.ipv6_off:
        assert after["a"]["multicast"] == after["b"]["multicast"] == 0   # no multicast

    got = read_trajectory(bag)
    ref = run_reference(sc).trajectory
    assert len(got) == len(ref) == sc.steps
    assert max_column_difference(got.master, ref.master) == 0.0
    assert max_column_difference(got.slave, ref.slave) == 0.0


def test_without_a_static_peer_localhost_discovery_does_not_reach_the_other_host(hosts,
                                                                                  tmp_path):
    """The control: with the range at LOCALHOST and no ROS_STATIC_PEERS nothing is
    discovered across the link (so the test above works because of the static peer)."""
    code = ("import rclpy, time\n"
            "from std_msgs.msg import Float64MultiArray as M\n"
            "rclpy.init(); n = rclpy.create_node('probe_%s')\n"
            "p = n.create_publisher(M, '/t2h_probe', 1); s = n.create_subscription(M, "
            "'/t2h_probe', lambda m: None, 1)\n"
            "end = time.monotonic() + %f\n"
            "while time.monotonic() < end: rclpy.spin_once(n, timeout_sec=0.1)\n"
            "print(p.get_subscription_count(), s.get_publisher_count())\n")
    procs = []
    try:
        for side in netns.SIDES:
            env = netns.ros_environment(os.environ, "", DOMAIN)
            env.pop("ROS_STATIC_PEERS")
            procs.append(subprocess.Popen(hosts.argv(side, [PY, "-c", code % (side, 4.0)]),
                                          stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                          text=True, env=env, start_new_session=True))
        outs = [p.communicate(timeout=60) for p in procs]
    finally:
        for p in procs:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait()
    for out, err in outs:
        assert out.split() == ["1", "1"], err     # only its own publisher/subscription


def test_leftovers_of_a_crashed_run_are_removed():
    dead = subprocess.Popen(["true"])
    dead.wait()                                  # a pid that no longer runs
    stale = f"{netns.PREFIX}-{dead.pid}-a"
    subprocess.run(["ip", "netns", "add", stale], check=True)
    try:
        with netns.TwoHosts() as h:
            assert stale not in netns.namespaces()
            assert set(h.ns.values()) <= set(netns.namespaces())
        assert not set(h.ns.values()) & set(netns.namespaces())
    finally:
        subprocess.run(["ip", "netns", "del", stale], capture_output=True)
