"""The launcher's start-up trims and ``--timings`` (issue 14): what the processes import
before they can start, the phases' arithmetic, the bag span without the view's chunks."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from teleop_bag.writer import DEFAULT_CHUNK_SIZE
from teleop_bringup.launch import timings as launch_timings
from teleop_bringup.launch.params import RECORDER_PARAMS

HEAVY = ("numpy", "mujoco", "mcap.writer")


def _imported(module: str, call: str = "") -> set[str]:
    code = (f"import sys, json, {module}\n{call}\n"
            f"print(json.dumps(sorted(m for m in {list(HEAVY)!r} if m in sys.modules)))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=60).stdout
    return set(json.loads(out.strip().splitlines()[-1]))


def test_the_launcher_starts_the_nodes_before_it_imports_numpy_or_mcap():
    call = ("from teleop_scenario.config import load_scenario\n"
            "teleop_bringup.launch.cli.build_parser()\n"
            "load_scenario(None)")
    assert _imported("teleop_bringup.launch.cli", call) == set()


@pytest.mark.parametrize("module", ["teleop_master.master_node", "teleop_slave.slave_node",
                                    "teleop_channel.relay_node"])
def test_a_1dof_node_never_imports_mujoco(module):
    """(numpy: rclpy's own service messages import it when the node is created)"""
    call = ("from teleop_scenario.config import load_scenario\n"
            "from teleop_master.arm_station import make_master_station\n"
            "from teleop_slave.arm_station import make_slave_station\n"
            "from teleop_scenario.arm import layouts_for\n"
            "s = load_scenario(None)\n"
            "make_master_station(s); make_slave_station(s); layouts_for(s)")
    assert "mujoco" not in _imported(module, call)


def test_an_arm_scenario_still_builds_its_mujoco_side():
    call = ("from teleop_scenario.config import load_scenario, default_config_path\n"
            "from teleop_slave.arm_station import make_slave_station\n"
            "make_slave_station(load_scenario(default_config_path('planar2.yaml')))")
    assert {"numpy", "mujoco"} <= _imported("teleop_slave.slave_node", call)


def test_the_recorder_default_chunk_size_is_the_writer_s():
    assert RECORDER_PARAMS["chunk_size"] == DEFAULT_CHUNK_SIZE


def test_phase_timings_add_up(monkeypatch, tmp_path):
    monkeypatch.setattr(launch_timings, "bag_span", lambda bag: (102.0, 105.0))
    monkeypatch.setattr(launch_timings, "process_start_time", lambda: 100.5)
    marks = {"start": 101.0, "bag_finished": 105.25, "reported": 105.5, "end": 105.75}
    t = launch_timings.phase_timings(marks, tmp_path / "x.mcap")
    assert t == pytest.approx({"process": 0.5, "startup": 1.0, "stepping": 3.0,
                               "finishing": 0.25, "report": 0.25, "reaping": 0.25,
                               "total": 5.25})
    assert sum(t[k] for k in launch_timings.ORDER[:-1]) == pytest.approx(t["total"])
    line = launch_timings.format_timings(t)
    assert line.startswith("timings: process 0.500 s, startup 1.000 s, stepping 3.000 s")


def test_no_bag_no_span(tmp_path):
    assert launch_timings.bag_span(tmp_path / "none.mcap") is None
    (tmp_path / "bad.mcap").write_bytes(b"not an mcap file")
    assert launch_timings.bag_span(tmp_path / "bad.mcap") is None


def test_bag_span_leaves_the_view_out(tmp_path):
    """The view's messages are stamped on the simulated time axis (50 s after the first
    raw message for a 50 s run): the span is the raw messages' receive times."""
    from mcap.writer import Writer
    bag = Path(tmp_path / "v.mcap")
    with open(bag, "wb") as fh:
        w = Writer(fh, chunk_size=64)
        w.start()
        sid = w.register_schema("s", "ros2msg", b"")
        raw = w.register_channel("/teleop/master/telemetry", "cdr", sid)
        view = w.register_channel("/clock", "cdr", sid)
        for t in (10.0, 11.0, 12.5):
            w.add_message(raw, log_time=int(t * 1e9), data=b"x" * 100,
                          publish_time=int(t * 1e9))
        w.add_message(view, log_time=int(60e9), data=b"y" * 100, publish_time=int(60e9))
        w.finish()
    assert launch_timings.bag_span(bag) == pytest.approx((10.0, 12.5))


def test_run_cpu_sums_the_nodes_summaries_and_the_launcher():
    summaries = {"master": {"cpu_s": 2.0}, "slave": {"cpu_s": 1.5}, "channel": {},
                 "recorder": {"cpu_s": 1.25}}          # the channel died: no figure
    cpu = launch_timings.run_cpu(summaries, 0.5)
    assert cpu == {"master": 2.0, "slave": 1.5, "recorder": 1.25, "launcher": 0.5,
                   "all": 5.25}
    line = launch_timings.format_cpu(cpu)
    assert line == ("cpu: master 2.000 s, slave 1.500 s, recorder 1.250 s, launcher 0.500 s, "
                    "all 5.250 s")
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
    from bench_lockstep import launcher_timings
    assert launcher_timings("x\n" + line + "\n", "cpu: ") == cpu
