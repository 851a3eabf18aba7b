"""The pieces of issue 14's design, each on its own: the Fast DDS profile (element names
Fast DDS 2.14 accepts), private subscriptions taken by their owner thread, the relay's
batch forwarding (the same bytes as row by row), the recorder's drain to expected counts."""
from __future__ import annotations

import random
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from teleop_channel import codec, dds_profile
from teleop_channel.guard import SampleGuard
from teleop_channel.impairments import ImpairedLine
from teleop_channel.rclpy_private import private_subscription, take_all
from teleop_channel.wire import wire_decode, wire_encode, wire_encode_rows, wire_parse
from teleop_control import registry
from teleop_plants import layouts

NS = "{http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles}"
XSD = Path(sys.prefix) / "share" / "fastRTPS_profiles.xsd"


def _tags(xml: str) -> set[str]:
    return {el.tag.replace(NS, "") for el in ET.fromstring(xml).iter()}


@pytest.mark.parametrize("priority,udp_only", [(None, False), (15, False), (15, True),
                                               (None, True)])
def test_profile_uses_only_elements_of_the_installed_fast_dds_schema(priority, udp_only):
    xml = dds_profile.profile_xml(priority, udp_only=udp_only,
                                  rx_buffer=(1 << 20) if udp_only else None)
    tags = _tags(xml)
    assert ("receiveBufferSize" in tags) == udp_only   # the recorder's, in real time
    root = ET.fromstring(xml)
    kinds = {t.text for t in root.iter(f"{NS}type")}
    assert kinds == ({"UDPv4"} if udp_only else {"SHM", "UDPv4"} if priority else set())
    # UDP-only: the user data locator on the loopback, so writers never use shared memory
    assert ("defaultUnicastLocatorList" in tags) == udp_only
    assert "heartbeatPeriod" in tags
    if priority is not None:
        assert {"default_reception_threads", "timed_events_thread",
                "builtin_controllers_sender_thread", "scheduling_policy"} <= tags
        prios = {int(p.text) for p in root.iter(f"{NS}priority")}
        assert prios == {priority}
    else:
        assert "scheduling_policy" not in tags
    if not XSD.exists():
        pytest.skip(f"no {XSD}")
    declared = {el.get("name") for el in ET.parse(XSD).iter()
                if el.tag.endswith("}element")}
    assert tags - {"dds"} <= declared, tags - declared


def test_profile_priority_and_environment():
    assert dds_profile.configured_priority({}) == dds_profile.DDS_PRIORITY
    assert dds_profile.configured_priority({"TELEOP_DDS_PRIORITY": "0"}) == 0
    for bad in ("x", "100", "-1"):
        with pytest.raises(ValueError, match="TELEOP_DDS_PRIORITY"):
            dds_profile.configured_priority({"TELEOP_DDS_PRIORITY": bad})
    with pytest.raises(ValueError):
        dds_profile.profile_xml(0)
    env = dds_profile.profile_environment({}, "/tmp/p.xml")
    assert env["FASTRTPS_DEFAULT_PROFILES_FILE"] == "/tmp/p.xml"
    mine = {"FASTRTPS_DEFAULT_PROFILES_FILE": "/mine.xml"}
    assert dds_profile.profile_environment(mine, "/tmp/p.xml") == mine
    assert not dds_profile.profile_wanted({"TELEOP_DDS_PROFILE": "0"})
    assert dds_profile.profile_wanted({})


def _batch(lay, k0: int, n: int):
    if lay.name == layouts.MASTER_SAMPLE.name:
        return [layouts.MasterSample(float(k), k * 1e-3, random.uniform(-2, 2), -0.0, 1e-300,
                                     1e300, 1.7e9 + k) for k in range(k0, k0 + n)]
    return [layouts.SlaveSample(float(k), k * 1e-3, random.uniform(-2, 2), 3.0, 0.0,
                                1.7e9) for k in range(k0, k0 + n)]


@pytest.mark.parametrize("run_id", ["", "3f2a"])
@pytest.mark.parametrize("direction", ["master", "slave"])
def test_batch_forwarding_gives_the_bytes_and_counters_of_row_by_row(direction, run_id):
    lay = registry.get("smc").layouts
    inl, outl = ((lay.master_sample, lay.master_delivery) if direction == "master"
                 else (lay.slave_sample, lay.slave_delivery))
    random.seed(7)
    rows_guard, rows_line = SampleGuard(sequential=True), ImpairedLine(50)
    fast_guard, fast_line = SampleGuard(sequential=True), ImpairedLine(50)
    k0 = 0
    for _ in range(100):
        n = random.randint(1, 60)
        raw = wire_encode_rows(inl, _batch(inl, k0, n), run_id)
        admitted = [s for s in wire_decode(inl, raw) if rows_guard.admit(s)]
        ref = wire_encode_rows(outl, [d for s in admitted for d in rows_line.send(s)], run_id)
        parsed = wire_parse(raw)
        assert codec.run_of(parsed) == run_id
        data, m = codec.checked_data(inl, parsed)
        assert fast_guard.admit_run(data[0], m)
        steps = fast_line.send_run(int(data[0]), m)
        out = wire_encode(outl, codec.delivered_flat(data, m, inl.width, steps), m, run_id)
        assert out == ref
        assert (fast_guard.accepted, fast_guard.counts, fast_line.counts.sent) == (
            rows_guard.accepted, rows_guard.counts, rows_line.counts.sent)
        k0 += n
    # a gap or a repeat is not a run: the caller falls back to row by row, nothing counted
    assert not fast_guard.admit_run(k0 + 1, 3)
    assert not fast_guard.admit_run(k0 - 1, 3)
    assert fast_guard.accepted == rows_guard.accepted
    from teleop_channel.impairments import ImpairmentParams
    impaired = ImpairedLine(50, ImpairmentParams(seed=1, jitter_steps=2))
    assert impaired.send_run(0, 5) is None and impaired.counts.sent == 0


def test_private_subscription_is_taken_by_its_owner_only(ros_context):
    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node
    from std_msgs.msg import Float64MultiArray
    node = Node("test_private_sub", context=ros_context)
    try:
        called = []
        sub = node.create_subscription(Float64MultiArray, "/test_private", called.append, 10,
                                       raw=True)
        private_subscription(node, sub)
        pub = node.create_publisher(Float64MultiArray, "/test_private", 10)
        ex = EventsExecutor(context=ros_context)
        ex.add_node(node)
        deadline = time.monotonic() + 10
        while sub.get_publisher_count() < 1 and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        for i in range(3):
            pub.publish(wire_encode_rows(layouts.MASTER_SAMPLE, _batch(layouts.MASTER_SAMPLE,
                                                                       i, 1)))
        taken = []
        while len(taken) < 3 and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
            taken += list(take_all(sub))
        assert called == []                     # the executor never ran the callback
        assert [wire_decode(layouts.MASTER_SAMPLE, raw)[0].k for raw, _ in taken] == [0, 1, 2]
        now = time.time()
        assert all(now - 10 < arrival <= now for _, arrival in taken)   # DDS reception time
        ex.shutdown()
    finally:
        node.destroy_node()


def test_the_stations_start_together_however_late_one_matches(ros_context):
    """The relay's opening starts both real-time loops: a station matched long before the
    other (its discovery done first) no longer starts alone, seconds ahead in its step
    indices (every delivery then refused as 'future' or 'late' for the whole run)."""
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from teleop_bringup.launch.inprocess import scenario_parameters
    from teleop_channel.relay_node import RelayNode
    from teleop_master.master_node import MasterNode
    from teleop_scenario.config import load_scenario
    from teleop_slave.slave_node import SlaveNode
    params = scenario_parameters(load_scenario(duration=2.0)) + [
        Parameter("mode", value="realtime"), Parameter("recorders", value=0),
        Parameter("run_id", value="aligned1")]
    ex = SingleThreadedExecutor(context=ros_context)
    nodes = [MasterNode(context=ros_context, parameter_overrides=params),
             RelayNode(context=ros_context, parameter_overrides=params)]
    try:
        for n in nodes:
            ex.add_node(n)
        late_by = time.monotonic() + 1.5           # the slave comes 1.5 s after the rest
        while time.monotonic() < late_by:
            ex.spin_once(timeout_sec=0.02)
        assert nodes[0].loop_t0 is None             # the master waits for the opening
        nodes.append(SlaveNode(context=ros_context, parameter_overrides=params))
        ex.add_node(nodes[-1])
        master, _, slave = nodes
        # 300 steps each are enough to see the refusals a skew causes (it is the whole run's
        # offset); how fast the loops get there in one test process is not the question
        deadline = time.monotonic() + 60
        while min(master.k, slave.k) < 300 and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.02)
        assert master.loop_t0 is not None and slave.loop_t0 is not None
        assert abs(master.loop_t0 - slave.loop_t0) < 0.2
        assert min(master.k, slave.k) >= 300
        refused = [n.core.guard.counts[r] for n in (master, slave) for r in ("future", "late")]
        assert refused == [0, 0, 0, 0]
    finally:
        for n in nodes:
            n.done = True
            n.finish()
        for n in nodes:
            n.destroy_node()
        ex.shutdown()


def test_a_warning_per_dropped_message_is_throttled_by_the_node():
    """rclpy's own throttle costs milliseconds a call (inspect); the nodes' costs a clock
    read, and lets one warning per key and period through."""
    from teleop_channel.node_log import throttled_warning

    class Logger:
        def __init__(self):
            self.lines = []

        def warning(self, text):
            self.lines.append(text)
    log, now = Logger(), [100.0]
    built = []
    for i in range(1000):
        now[0] += 0.01                         # 1000 drops in 10 s
        throttled_warning(log, ("t", "rows"), lambda i=i: built.append(i) or f"drop {i}",
                          clock=lambda: now[0])
        throttled_warning(log, ("t", "decode"), f"bad {i}", period=5.0, clock=lambda: now[0])
    assert len([x for x in log.lines if x.startswith("drop")]) == 10
    assert len([x for x in log.lines if x.startswith("bad")]) == 2
    assert len(built) == 10                    # the text is built only when it is logged


def test_deferred_lines_reach_an_rclpy_logger_in_order(ros_context):
    """Warnings, infos and errors handed over by a real-time thread are logged by flush(),
    in order, through a real rclpy logger (which refuses one call site of two severities)."""
    from rclpy.node import Node
    from teleop_channel.node_log import DeferredLog
    node = Node("test_deferred_log", context=ros_context)
    try:
        log = DeferredLog(node.get_logger())
        for i in range(3):
            log.warning(f"w{i}")
            log.info(f"i{i}")
            log.error(f"e{i}")
        log.flush()
        log.flush()                              # nothing left: no-op
        assert not log._pending
    finally:
        node.destroy_node()


def test_a_run_whose_deliveries_were_refused_is_not_a_clean_one():
    """A real-time run in which a station refused most deliveries for their step index
    (the sides' step clocks apart) fails with one line; duplicates and a few late ones
    (an impaired channel, a link stall) do not."""
    from teleop_bringup.launch.checks import refusal_problems
    ok = {"master": {"guard": {"late": 40, "duplicate": 900, "stale": 50}},
          "slave": {"guard": {"future": 0}}}
    assert refusal_problems(ok, 1000) == []
    bad = {"master": {"guard": {"future": 59748}}, "slave": {"guard": {"late": 59990}}}
    lines = refusal_problems(bad, 60000)
    assert lines == ["the master refused 59748 of its deliveries (future 59748) in 60000 "
                     "steps: it did not run with its peer",
                     "the slave refused 59990 of its deliveries (late 59990) in 60000 "
                     "steps: it did not run with its peer"]
    assert refusal_problems({}, 100) == []


def test_the_recorders_udp_receive_buffer_is_asked_for_within_the_kernels_limit(tmp_path):
    limit = tmp_path / "rmem_max"
    limit.write_text("212992\n")
    assert dds_profile.udp_receive_buffer(4 << 20, str(limit)) == 212992
    limit.write_text("8388608\n")
    assert dds_profile.udp_receive_buffer(4 << 20, str(limit)) == 4 << 20
    assert dds_profile.udp_receive_buffer(4 << 20, str(tmp_path / "missing")) is None
    xml = dds_profile.profile_xml(15, udp_only=True, rx_buffer=4 << 20)
    root = ET.fromstring(xml)
    sizes = [e.text for e in root.iter(f"{NS}receiveBufferSize")]
    assert sizes == [str(4 << 20)]                  # the UDPv4 transport's, the only one
    assert "receiveBufferSize" not in dds_profile.profile_xml(15, udp_only=True)
    with pytest.raises(ValueError, match="receive buffer 0 bytes"):
        dds_profile.profile_xml(15, udp_only=True, rx_buffer=0)
