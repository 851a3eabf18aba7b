"""teleop-bag: info / export / plot / metrics on a real bag, and the error paths."""
from __future__ import annotations

import math

import numpy as np
import pytest

from teleop_analysis.bag import cli as bag_cli
from teleop_analysis.bag.export import topic_file_stem
from teleop_runs import sim_cli
from teleop_runs.bag.reader import read_trajectory
from teleop_bringup.launch.inprocess import run_inprocess
from teleop_runs.kinds import compute_metrics
from teleop_runs.trajectory import csv_columns, read_csv
from teleop_channel import topics
from teleop_control import registry

LAYOUTS = {lay.name: lay for lay in registry.get("smc").layouts.all()}
from teleop_scenario.config import load_scenario

# A 1 s run that reaches the wall (at 0.3 rad) and holds against it, so that every metric
# (the hold-phase ones included) has a value.
SCENARIO_ARGS = ["--duration", "1", "--case", "over", "--controller", "smc",
                 "--set", "channel.T1=0.01", "--set", "channel.T2=0.02",
                 "--set", "path.t_rise=0.05", "--set", "path.rise_time=0.3",
                 "--set", "path.level=0.4", "--set", "path.t_fall=0.7",
                 "--set", "path.fall_time=0.2", "--set", "wall.x_w=0.3"]
OVERRIDES = [a for a in SCENARIO_ARGS[6:] if a != "--set"]


@pytest.fixture(scope="module")
def scenario():
    return load_scenario(case="over", controller="smc", duration=1.0, overrides=OVERRIDES)


@pytest.fixture(scope="module")
def bag(tmp_path_factory, scenario):
    path = tmp_path_factory.mktemp("bag") / "run.mcap"
    run = run_inprocess(scenario, path)
    assert run.received == run.sent
    return path


def run_cli(capsys, *argv):
    rc = bag_cli.main([str(a) for a in argv])
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_info_describes_every_topic(bag, capsys):
    rc, out, err = run_cli(capsys, "info", bag)
    assert rc == 0, err
    assert "Status:            finished" in out
    for key in ("Files:", "Bag size:", "Storage id:", "Duration:", "Start:", "End:",
                "Messages:", "Topic information:"):
        assert key in out
    assert "Simulated time:    0.000 .. 0.999 s (1000 steps of dt = 1 ms" in out
    for topic in topics.ALL_TOPICS:
        assert f"Topic: {topic}" in out
    # field names come from the labels: the telemetry layouts, in full
    for lay in ("master_telemetry", "slave_telemetry", "master_delivery", "slave_sample"):
        assert f"Layout: {lay}, {LAYOUTS[lay].width} fields: " \
               f"{', '.join(LAYOUTS[lay].fields)}" in out
    assert out.count("QoS: reliability reliable, durability transient_local") == len(topics.ALL_TOPICS)
    assert "Type: std_msgs/msg/Float64MultiArray | Count: " in out and "msg/s" in out


def test_export_combined_csv_is_the_trajectory(bag, tmp_path, capsys):
    out_csv = tmp_path / "run.csv"
    rc, out, err = run_cli(capsys, "export", bag, "--csv", out_csv)
    assert rc == 0, err
    cols = read_csv(out_csv)
    assert list(cols) == list(csv_columns("smc"))
    traj = read_trajectory(bag)
    np.testing.assert_array_equal(cols["x_s"], traj.column("x_s"))
    assert len(cols["t"]) == 1000


def test_export_per_topic_csv_and_npz(bag, tmp_path, capsys):
    d = tmp_path / "tables"
    rc, out, err = run_cli(capsys, "export", bag, "--csv", d)
    assert rc == 0, err
    files = sorted(p.name for p in d.iterdir())
    assert files == sorted(topic_file_stem(t) + ".csv" for t in topics.ALL_TOPICS)
    tel = read_csv(d / "teleop_slave_telemetry.csv")
    assert list(tel) == ["log_time_ns"] + list(LAYOUTS["slave_telemetry"].fields)
    np.testing.assert_array_equal(tel["k"], np.arange(1000))
    dl = read_csv(d / "teleop_channel_to_slave.csv")
    assert list(dl)[:3] == ["log_time_ns", "deliver_k", "valid"]

    npz = tmp_path / "two.npz"
    rc, out, err = run_cli(capsys, "export", bag, "--topics", "master/telemetry",
                           topics.SLAVE_TO_CHANNEL, "--npz", npz)
    assert rc == 0, err
    z = np.load(npz)
    assert list(z["_topics"]) == [topics.MASTER_TELEMETRY, topics.SLAVE_TO_CHANNEL]
    assert list(z["_layouts"]) == ["master_telemetry", "slave_sample"]
    traj = read_trajectory(bag)
    np.testing.assert_array_equal(z["teleop_master_telemetry.x_m"], traj.master["x_m"])
    assert z["teleop_slave_to_channel.x_s"].shape == (1000,)
    assert not any(k.startswith("teleop_channel_") for k in z.files)


@pytest.mark.parametrize("argv,message", [
    (["--topics", "master/telemetry", "--csv", "x.csv"], "--topics selects per-topic tables"),
    (["--topics", "telemetry", "--csv", "dir"], "matches several topics"),
    (["--topics", "/nope", "--npz", "x.npz"], "no such topic"),
])
def test_export_refuses_ambiguous_requests(bag, tmp_path, capsys, monkeypatch, argv, message):
    monkeypatch.chdir(tmp_path)
    rc, out, err = run_cli(capsys, "export", bag, *argv)
    assert rc == 2
    assert message in err and len(err.strip().splitlines()) == 1


def test_plot_writes_a_png(bag, tmp_path, capsys):
    png = tmp_path / "run.png"
    rc, out, err = run_cli(capsys, "plot", bag, "--out", png, "--set", "wall.x_w=0.3")
    assert rc == 0, err
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    import matplotlib.image
    img = matplotlib.image.imread(png)
    assert img.shape[0] > 300 and img.shape[1] > 300


def _same(a: dict, b: dict) -> bool:
    return all(a[k] == b[k] or (isinstance(a[k], float) and math.isnan(a[k])
                                and math.isnan(b[k])) for k in a)


def test_metrics_from_the_bag_equal_metrics_from_teleop_sim_csv(bag, scenario, tmp_path,
                                                                capsys):
    sim_csv = tmp_path / "sim.csv"
    assert sim_cli.main(SCENARIO_ARGS + ["--csv", str(sim_csv)]) == 0
    capsys.readouterr()
    from_sim = compute_metrics(read_csv(sim_csv), scenario).as_dict()
    from_bag = compute_metrics(read_trajectory(bag).table(), scenario).as_dict()
    assert from_bag == from_sim or _same(from_bag, from_sim)
    # this 1 s run's force never settles (its plateau is 0.35 s): settling time NaN
    assert all(math.isfinite(v) for k, v in from_bag.items()
               if k not in ("diverged", "settling_time")), from_bag
    assert from_bag["hold_force_mean"] > 0      # the run touched the wall and held
    # ... and `teleop-bag metrics` prints the same numbers
    rc, out, err = run_cli(capsys, "metrics", bag, "--json", *SCENARIO_ARGS)
    assert rc == 0, err
    import json
    printed = json.loads(out)
    assert printed == {k: (None if isinstance(v, float) and math.isnan(v) else v)
                       for k, v in from_sim.items()}


# ---- error paths: one line on stderr, exit status 2, for every subcommand -----------------
def _bad_files(tmp_path, bag):
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    text = tmp_path / "notes.mcap"
    text.write_text("this is not a bag\n" * 20)
    data = bag.read_bytes()
    half = tmp_path / "half.mcap"
    half.write_bytes(data[:len(data) // 2])
    return {
        "missing": (tmp_path / "nothing_here.mcap", "no such file"),
        "empty": (empty, "empty file"),
        "not_mcap": (text, "not an MCAP file"),
        "truncated": (half, "truncated bag: no footer (the recording did not finish)"),
    }


@pytest.mark.parametrize("kind", ["missing", "empty", "not_mcap", "truncated"])
@pytest.mark.parametrize("sub", ["info", "export", "plot", "metrics"])
def test_bad_bag_is_one_line_and_status_2(bag, tmp_path, capsys, kind, sub):
    path, message = _bad_files(tmp_path, bag)[kind]
    extra = {"info": [], "export": ["--csv", tmp_path / "o.csv"],
             "plot": ["--out", tmp_path / "o.png"], "metrics": []}[sub]
    rc, out, err = run_cli(capsys, sub, path, *extra)
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("teleop-bag: error: ") and message in lines[0]
    assert "Traceback" not in err
    assert not (tmp_path / "o.csv").exists() and not (tmp_path / "o.png").exists()


def _small_chunk_copy(bag, dst):
    """The same bag rewritten with 4 KiB chunks, as a recorder flushing often would leave it."""
    from mcap.reader import make_reader
    from teleop_bag.writer import Ros2McapWriter
    with open(bag, "rb") as fh, Ros2McapWriter(dst, chunk_size=4096) as w:
        reader = make_reader(fh)
        seen = set()
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            if channel.topic not in seen:
                w.add_topic(channel.topic, schema.name,
                            channel.metadata.get("offered_qos_profiles"),
                            channel.metadata.get("topic_type_hash"))
                seen.add(channel.topic)
            w.write(channel.topic, message.data, message.log_time, message.publish_time)
    return dst


def _cut_in_half(src, dst):
    data = src.read_bytes()
    dst.write_bytes(data[:len(data) // 2])
    return dst


def test_truncated_bag_says_how_much_is_readable(bag, tmp_path, capsys):
    path = _cut_in_half(_small_chunk_copy(bag, tmp_path / "small.mcap"), tmp_path / "cut.mcap")
    rc, out, err = run_cli(capsys, "info", path)
    assert rc == 2
    assert "complete message(s) on" in err and "are readable" in err
    # and stdout still reports what the truncated bag holds
    import re
    assert "TRUNCATED" in out and re.search(r"/teleop/\S+: [1-9]\d*", out)
    assert "teleop-bag recover" in out


def test_recover_writes_a_finished_copy(bag, tmp_path, capsys):
    path = _cut_in_half(_small_chunk_copy(bag, tmp_path / "small.mcap"), tmp_path / "cut.mcap")
    out_bag = tmp_path / "recovered.mcap"
    rc, out, err = run_cli(capsys, "recover", path, out_bag)
    assert rc == 0, err
    assert "truncated" in out
    rc, out, err = run_cli(capsys, "info", out_bag)
    assert rc == 0, err
    assert "finished" in out
    from teleop_runs.bag.reader import read_rows
    recovered = read_rows(out_bag)
    full = read_rows(bag)
    for topic, rows in recovered.items():     # a prefix of what the whole bag holds
        assert rows == full[topic][:len(rows)]
    assert sum(map(len, recovered.values())) > 0
    rc, out, err = run_cli(capsys, "recover", path, out_bag)   # never overwrites silently
    assert rc == 2 and "exists" in err


def test_every_subcommand_has_help(capsys):
    for sub in ("info", "export", "plot", "metrics", "recover"):
        with pytest.raises(SystemExit) as exc:
            bag_cli.main([sub, "--help"])
        assert exc.value.code == 0
        assert f"usage: teleop-bag {sub}" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        bag_cli.main(["export", "--help"])
    assert "OUT.csv" in capsys.readouterr().out
