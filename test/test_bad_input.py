"""Issue 16's hostile but ordinary inputs: each is one line naming what is wrong and the right
status (2 bad input, 1 a failure during the run, 130/143 signals), checked before the run
where it can be."""
from __future__ import annotations

import contextlib
import json
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

from helpers import wait_for
from teleop_analysis.bag import cli as bag_cli
from teleop_runs import sim_cli
from teleop_bringup.launch.params import parse_node_params
from teleop_bringup.launch.readback import Histogram, ReadBack
from teleop_scenario.cli import BadInput

PY = sys.executable


def run(module, *args, timeout=120, **kw):
    return subprocess.run([PY, "-m", module, *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, **kw)


def one_error_line(err: str, prog: str) -> str:
    lines = [ln for ln in err.splitlines() if ": error: " in ln]
    assert len(lines) == 1, err
    assert lines[0].startswith(f"{prog}: error: ") and "Traceback" not in err, err
    return lines[0]


@contextlib.contextmanager
def tmpfs(size: str, *options: str):
    """A small tmpfs mounted in a temporary folder (root only; the test is skipped else)."""
    with tempfile.TemporaryDirectory(prefix="teleop-tmpfs-") as d:
        opts = ",".join((f"size={size}",) + options)
        proc = subprocess.run(["mount", "-t", "tmpfs", "-o", opts, "tmpfs", d],
                              capture_output=True, text=True)
        if proc.returncode != 0:
            pytest.skip(f"cannot mount a tmpfs here: {proc.stderr.strip()}")
        try:
            yield Path(d)
        finally:
            subprocess.run(["umount", "-l", d], capture_output=True)


# ---- --config -----------------------------------------------------------------------------
@pytest.mark.parametrize("content", [bytes(range(256)) * 4, "dt: 0.001 # é\n".encode("latin-1")])
def test_a_binary_or_non_utf8_config_is_one_line(content, tmp_path, capsys):
    path = tmp_path / "bad.yaml"
    path.write_bytes(content)
    assert sim_cli.main(["--config", str(path)]) == 2
    err = capsys.readouterr().err
    assert "not a text file" in one_error_line(err, "teleop-sim")
    proc = run("teleop_bringup.launch.cli", "--config", path, "--bag", tmp_path / "x.mcap")
    assert proc.returncode == 2
    assert "not a text file" in one_error_line(proc.stderr, "teleop-launch")
    assert not (tmp_path / "x.mcap").exists()


# ---- destinations -------------------------------------------------------------------------
def test_csv_destination_is_checked_before_the_run(capsys):
    # a run of an hour would take a minute: the refusal comes before the first step
    assert sim_cli.main(["--duration", "3600", "--csv", "/no/such/dir/x.csv"]) == 2
    out, err = capsys.readouterr()
    assert "'/no/such/dir/x.csv': its folder '/no/such/dir' does not exist" in \
        one_error_line(err, "teleop-sim")
    assert out == ""


def test_bag_below_a_file_is_refused_before_the_run(tmp_path):
    (tmp_path / "afile").write_text("x")
    proc = run("teleop_bringup.launch.cli", "--bag", tmp_path / "afile" / "run.mcap")
    assert proc.returncode == 2
    assert "cannot create a file in" in one_error_line(proc.stderr, "teleop-launch") or \
        "is not a directory" in proc.stderr
    proc = run("teleop_bringup.launch.cli", "--bag", tmp_path / "afile" / "sub" / "run.mcap")
    assert proc.returncode == 2
    assert "cannot create its folder" in one_error_line(proc.stderr, "teleop-launch")


def test_bag_on_a_read_only_mount_is_refused_before_the_run():
    with tmpfs("1m", "ro") as ro:
        proc = run("teleop_bringup.launch.cli", "--bag", ro / "run.mcap")
        assert proc.returncode == 2
        assert "Read-only file system" in one_error_line(proc.stderr, "teleop-launch")
        proc = run("teleop_bringup.launch.cli", "--bag", ro / "sub" / "run.mcap")
        assert proc.returncode == 2
        assert "Read-only file system" in one_error_line(proc.stderr, "teleop-launch")


@pytest.mark.slow
def test_bag_without_the_mcap_suffix_is_recorded_as_such(tmp_path):
    proc = run("teleop_bringup.launch.cli", "--quiet", "--duration", "1", "--bag", tmp_path / "X")
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "X.mcap").is_file() and not (tmp_path / "X").exists()
    assert f"bag: {tmp_path / 'X.mcap'}" in proc.stdout
    assert "has no .mcap suffix: recording to" in proc.stderr


# ---- --node-param -------------------------------------------------------------------------
def test_node_params_are_checked_and_converted():
    assert parse_node_params(["master:stall_timeout=5", "recorder:flush_period=1",
                              "slave:max_batch=10"]) == {
        "teleop_master": {"stall_timeout": 5.0}, "teleop_recorder": {"flush_period": 1.0},
        "teleop_slave": {"max_batch": 10}}
    assert isinstance(parse_node_params(["master:stall_timeout=5"])["teleop_master"]
                      ["stall_timeout"], float)          # rclpy refuses an int for a double
    for item, message in [
            ("master:stall_timeout=abc", "stall_timeout = 'abc': expected a number"),
            ("slave:max_batch=1.5", "max_batch = 1.5: expected an integer"),
            ("master:stall_timout=5", "master has no parameter 'stall_timout'"),
            ("master:dt=0.002", "dt is a scenario key: use --set dt=0.002"),
            ("master:run_id=x", "run_id is set by the launcher"),
            ("robot:mode=x", "expected NODE:NAME=VALUE")]:
        with pytest.raises(BadInput, match=message):
            parse_node_params([item])


def test_a_bad_node_param_is_refused_before_any_node_starts(tmp_path):
    proc = run("teleop_bringup.launch.cli", "--node-param", "master:stall_timeout=abc", "--bag",
               tmp_path / "x.mcap")
    assert proc.returncode == 2
    assert one_error_line(proc.stderr, "teleop-launch") == (
        "teleop-launch: error: --node-param master:stall_timeout = 'abc': expected a number "
        "(default 30.0)")
    assert not (tmp_path / "x.mcap").exists()
    assert "ROS_DOMAIN_ID" not in proc.stderr          # nothing was started


def test_a_node_started_by_hand_with_a_bad_parameter_is_one_line():
    proc = run("teleop_master.master_node", "--ros-args", "-p", "stall_timeout:=abc",
               timeout=60)
    assert proc.returncode == 2
    line = one_error_line(proc.stderr, "teleop-master")
    assert "stall_timeout" in line and "DOUBLE" in line


# ---- a full disk while recording ----------------------------------------------------------
@pytest.mark.slow
def test_a_full_disk_stops_the_run_with_what_was_kept(tmp_path):
    from teleop_bag.recover import bag_health, recover
    with tmpfs("1m") as disk:
        bag = disk / "run.mcap"
        proc = run("teleop_bringup.launch.cli", "--quiet", "--duration", "30", "--bag", bag,
                   timeout=180)
        assert proc.returncode == 1, proc.stderr
        line = one_error_line(proc.stderr, "teleop-launch")
        assert "No space left on device (ENOSPC)" in line
        assert "message(s) recorded before" in line and "MiB on disk" in line
        assert f"the partial bag {bag} is kept and recoverable: `teleop-bag recover" in line
        stats = recover(bag, tmp_path / "recovered.mcap")
    assert stats.messages > 0
    assert bag_health(tmp_path / "recovered.mcap").finished


# ---- teleop-bag ---------------------------------------------------------------------------
def test_recover_onto_an_existing_file_names_the_flag(tmp_path, capsys):
    src, dst = tmp_path / "a.mcap", tmp_path / "b.mcap"
    src.write_bytes(b"\x89MCAP0\r\n")
    dst.write_text("keep me")
    assert bag_cli.main(["recover", str(src), str(dst)]) == 2
    assert f"{dst}: exists; pass --force to overwrite it" in \
        one_error_line(capsys.readouterr().err, "teleop-bag")
    assert dst.read_text() == "keep me"


def _json_bag(path: Path) -> None:
    from mcap.writer import Writer
    with open(path, "wb") as fh:
        w = Writer(fh)
        w.start(profile="", library="test")
        sid = w.register_schema(name="Telemetry", encoding="jsonschema", data=b"{}")
        for topic in ("/teleop/master/telemetry", "/teleop/slave/telemetry"):
            cid = w.register_channel(topic=topic, message_encoding="json", schema_id=sid)
            w.add_message(channel_id=cid, log_time=1, publish_time=1,
                          data=json.dumps({"k": 0, "x_m": 0.1}).encode())
        w.finish()


@pytest.mark.parametrize("verb", [["export", "--csv", "o.csv"], ["metrics"],
                                  ["export", "--csv", "tables"]])
def test_a_json_channel_on_a_teleop_topic_is_named_not_damaged(verb, tmp_path, capsys,
                                                                monkeypatch):
    monkeypatch.chdir(tmp_path)
    _json_bag(tmp_path / "j.mcap")
    assert bag_cli.main([verb[0], str(tmp_path / "j.mcap"), *verb[1:]]) == 2
    line = one_error_line(capsys.readouterr().err, "teleop-bag")
    assert "json-encoded Telemetry messages, not the cdr std_msgs/msg/Float64MultiArray" in line
    assert "damaged" not in line


# ---- signals ------------------------------------------------------------------------------
def _term_after(cmd, ready, timeout=60):
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_for(lambda: ready(proc), timeout=timeout)
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    return proc.returncode, out, err


def _catches_sigterm(proc) -> bool:
    """The process has installed its SIGTERM handler (SigCgt in /proc: bit 15 - 1), so the
    signal tests do not depend on how fast a loaded machine starts Python."""
    try:
        for line in Path(f"/proc/{proc.pid}/status").read_text().splitlines():
            if line.startswith("SigCgt:"):
                return bool(int(line.split()[1], 16) >> (signal.SIGTERM - 1) & 1)
    except OSError:
        pass
    return False


def test_sigterm_ends_teleop_sim_with_143():
    rc, out, err = _term_after([PY, "-m", "teleop_runs.sim_cli", "--duration", "3600"],
                               lambda p: _catches_sigterm(p) and (time.sleep(0.5) or True))
    assert rc == 143
    assert err.strip().splitlines()[-1] == "teleop-sim: terminated"


@pytest.mark.slow
def test_sigterm_ends_a_node_with_143():
    rc, out, err = _term_after([PY, "-m", "teleop_slave.slave_node"],
                               lambda p: _catches_sigterm(p) and (time.sleep(0.5) or True))
    assert rc == 143 and "teleop-slave: terminated" in err


@pytest.mark.slow
def test_sigterm_ends_a_launch_with_143_and_a_finished_bag(tmp_path):
    from teleop_runs.bag.reader import message_counts
    bag = tmp_path / "rt.mcap"
    rc, out, err = _term_after(
        [PY, "-m", "teleop_bringup.launch.cli", "--quiet", "--mode", "realtime", "--duration", "30",
         "--bag", str(bag)], lambda p: bag.exists() and bag.stat().st_size > 20000)
    assert rc == 143, err
    assert "terminated; stopping the nodes and finishing the bag" in err
    assert message_counts(bag)              # finished: it has its summary


# ---- the deadline report ------------------------------------------------------------------
def test_histogram_quantiles_to_one_bin():
    h = Histogram(0.0, 0.2, 1e-6)
    rng = np.random.default_rng(1)
    x = rng.exponential(2e-4, 100_000)
    x[:10] = 0.5                             # beyond the range: still counted, max exact
    for part in np.array_split(x, 7):
        h.add(part)
    assert h.n == x.size and h.max == 0.5
    for q in (50, 99, 99.9):
        assert abs(h.quantile(q) - np.percentile(x, q)) <= 1.5e-6


def test_late_steps_are_counted_and_warned_about():
    back = ReadBack(lateness=Histogram(0, 0.2, 1e-6), delay_error=Histogram(-0.05, 0.2, 1e-6),
                    late_bound=1e-3, late_warn=0.001)
    late = np.full(60_000, 2e-4)
    late[:300] = 6e-3                        # the "hundreds of steps over 5 ms late"
    back.lateness.add(late)
    back.late_steps = int(np.count_nonzero(late > back.late_bound))
    back.delay_error.add(np.zeros(10))
    assert back.late_steps == 300 and back.late_warning
    text = back.realtime_summary()
    assert "deadlines: 300 of 60000 steps (0.5 %) started more than 1 ms late" in text
    assert back.warning().startswith("300 of 60000 steps (0.50 %) started more than 1 ms late")
    back.late_steps = 50
    assert not back.late_warning             # 0.083 %: below the 0.1 % warning


def test_the_launchers_parameter_tables_are_what_the_nodes_declare():
    """--node-param is checked against teleop_bringup.launch.params.PARAMS: the very names and
    defaults the nodes declare (and each has a descriptor's description)."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))
    from interface_doc import node_parameters
    from teleop_bringup.launch.params import NODES, PARAMS
    from teleop_channel.parameters import NODE_PARAMETERS
    declared = node_parameters()
    for name, (_module, ros_name) in NODES.items():
        assert set(declared[ros_name]) == set(PARAMS[name]), name
        for param, default in PARAMS[name].items():
            assert param in NODE_PARAMETERS, param
            shown = declared[ros_name][param]
            if isinstance(shown, str) and shown.startswith("("):   # required / unset
                continue
            if name in ("master", "slave") and param.endswith("_topic"):
                continue                                           # per side, not checked
            assert shown == default, (name, param)
