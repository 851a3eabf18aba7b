"""teleop-study: specs, bad input, the cache and resume, executors equal to the serial run bit
for bit, the spot check on the ROS nodes, the Slurm job script."""
from __future__ import annotations

import errno
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xxhash
import yaml

from teleop_scenario.cli import BadInput, RunFailed

from teleop_analysis.study import cli
from teleop_analysis.study.cache import ResultCache, trajectory_digest
from teleop_analysis.study.cluster import DaskExecutor, local_cluster
from teleop_analysis.study.engine import run_study
from teleop_analysis.study.points import combine
from teleop_analysis.study.spec import load_spec, spec_from_mapping
from teleop_runs.trajectory import Trajectory

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "config" / "paper.yaml"
# a 2 s run that still rises into the wall, holds and leaves it
SHORT = ["duration=2", "path.t_rise=0.1", "path.rise_time=0.8", "path.t_fall=1.5",
         "path.fall_time=0.3"]
PROVENANCE = ("host", "wall_s", "cpu_s", "compute_s", "cached")


def spec_file(tmp_path: Path, **body) -> Path:
    data = {"scenario": str(CONFIG), "set": SHORT, **body}
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def small_spec(**body):
    data = {"scenario": str(CONFIG), "set": SHORT,
            "axes": {"controller": ["smc", "pd"], "round_trip": [0.02, 0.06]},
            "metrics": ["tracking_rms", "peak_penetration", "hold_force_mean"], **body}
    return spec_from_mapping(data)


def results(table) -> list[dict]:
    """The rows without the columns that say where and when they were computed."""
    return [{k: v for k, v in row.items() if k not in PROVENANCE} for row in table.to_pylist()]


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    """The small spec's study run serially, and its cache folder."""
    cache = tmp_path_factory.mktemp("serial")
    return run_study(small_spec(), cache=cache), cache


# ---- the spec and bad input ---------------------------------------------------------------
@pytest.mark.parametrize("body, message", [
    ({"axes": {"channel.T9": [0.1]}}, "axis channel.T9 = 0.1: channel.T9: unknown key"),
    ({"axes": {"controller": []}}, "axis controller: no values"),
    ({"axes": {"wall.k_w": ["stiff"]}}, "axis wall.k_w = 'stiff'"),
    ({"axes": {"round_trip": [0.0005]}}, "axis round_trip = 0.0005"),
    ({"axes": {"controller": ["smc"]}, "metrics": ["speed"]}, "metrics: 'speed' is not"),
    ({"axes": {"round_trip": [0.1]}, "search": {"max_round_trip": {}}},
     "drop the axis round_trip"),
    ({"axes": {"case": ["nominal"]}, "zip": [["case", "controller"]]},
     "zip: 'controller' is not an axis"),
    ({"axis": {}}, "spec: unknown key 'axis'"),
])
def test_bad_input_is_one_line_exit_2_before_any_point(tmp_path, capsys, body, message):
    path = spec_file(tmp_path, **body)
    assert cli.main([str(path), "--serial", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("teleop-study: error: "), err
    assert message in err, err
    assert not (tmp_path / "out").exists()          # nothing ran, nothing written


def test_command_line_set_applies_after_the_specs(tmp_path, capsys):
    path = spec_file(tmp_path, axes={"controller": ["smc"]})
    assert cli.main([str(path), "--set", "wall.k_w=-1", "--serial"]) == 2
    assert "wall.k_w" in capsys.readouterr().err


def test_unreachable_scheduler_is_bad_input(tmp_path, capsys):
    with socket.socket() as s:                      # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    path = spec_file(tmp_path, axes={"controller": ["smc"]})
    assert cli.main([str(path), "--scheduler", f"tcp://127.0.0.1:{port}", "--quiet",
                     "--connect-timeout", "2", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith(f"teleop-study: error: --scheduler tcp://127.0.0.1:{port}: "
                              "cannot connect"), err


def test_points_cross_and_zip():
    crossed = small_spec()
    assert len(combine(crossed)) == 4
    zipped = small_spec(zip=[["controller", "round_trip"]])
    assert [p.values for p in combine(zipped)] == [
        {"controller": "smc", "round_trip": 0.02}, {"controller": "pd", "round_trip": 0.06}]


# ---- serial: the table, refused points, the cache -----------------------------------------
def test_serial_table_and_cache(serial):
    first, cache = serial
    rows = first.table.to_pylist()
    assert [r["status"] for r in rows] == ["ok"] * 4 and first.computed == 4
    assert all(r["hold_force_mean"] > 0 for r in rows), rows
    assert len({r["trajectory_digest"] for r in rows}) == 4
    # the same points in a second study: all from the cache, the same numbers
    again = run_study(small_spec(), cache=cache)
    assert (again.computed, again.cached) == (0, 4)
    assert results(again.table) == results(first.table)
    assert all(r["cached"] for r in again.table.to_pylist())


def test_trajectory_digest_is_xxh3_of_names_and_rows():
    rng = np.random.default_rng(1)
    m, s = rng.normal(size=(7, 20)), rng.normal(size=(7, 21))
    views = Trajectory.from_arrays(m, s, "smc")             # columns: views of m and s
    copies = Trajectory({k: v.copy() for k, v in views.master.items()},
                        {k: v.copy() for k, v in views.slave.items()}, "smc")
    h = xxhash.xxh3_128()
    for side, table, cols in (("master", m, views.master), ("slave", s, views.slave)):
        h.update(f"{side}:{','.join(cols)}\0".encode())
        h.update(table.tobytes())
    assert trajectory_digest(views) == trajectory_digest(copies) == h.hexdigest()
    flipped = s.copy()
    flipped.view(np.uint64)[3, 5] ^= 1                      # one bit of one sample
    assert trajectory_digest(Trajectory.from_arrays(m, flipped, "smc")) != h.hexdigest()
    longer = np.vstack([m, m[:1]])                           # one master row more: cut off
    assert trajectory_digest(Trajectory.from_arrays(longer, s, "smc")) == h.hexdigest()


def test_refused_combination_is_a_row(tmp_path):
    spec = spec_from_mapping({"scenario": str(CONFIG), "set": SHORT,
                              "axes": {"controller": ["smc", "wave"], "scale.kp": [1.0, 2.0]},
                              "metrics": ["tracking_rms"]})
    res = run_study(spec, cache=tmp_path)
    rows = res.table.to_pylist()
    assert [r["status"] for r in rows] == ["ok", "ok", "ok", "refused"]
    assert "kp" in rows[3]["reason"] and rows[3]["tracking_rms"] is None
    assert (res.computed, res.refused) == (3, 1)


def test_full_disk_keeps_the_points_done(tmp_path, monkeypatch):
    real_put = ResultCache.put
    calls = []

    def put(self, key, result):
        calls.append(key)
        if len(calls) == 3:
            raise OSError(errno.ENOSPC, "No space left on device")
        real_put(self, key, result)
    monkeypatch.setattr(ResultCache, "put", put)
    with pytest.raises(RunFailed, match="the 2 points stored before are kept"):
        run_study(small_spec(), cache=tmp_path)
    monkeypatch.setattr(ResultCache, "put", real_put)
    res = run_study(small_spec(), cache=tmp_path)
    assert (res.computed, res.cached) == (2, 2)


@pytest.mark.slow
def test_max_round_trip_search_is_the_comparisons_bisection(tmp_path):
    from teleop_analysis.compare.maxdelay import max_delay
    from teleop_scenario.config import load_scenario
    spec = spec_from_mapping({"scenario": str(CONFIG), "set": SHORT,
                              "axes": {"controller": ["pd"]}, "metrics": [],
                              "search": {"max_round_trip": {"max": 0.2, "resolution": 0.04}}})
    row = run_study(spec, cache=tmp_path).table.to_pylist()[0]
    assert row["status"] == "ok" and row["trajectory_digest"] is None   # no plain run
    expected = max_delay(lambda t1, t2: load_scenario(
        CONFIG, controller="pd", overrides=SHORT + [f"channel.T1={t1!r}", f"channel.T2={t2!r}"]),
        "pd", max_rt=0.2, resolution_rt=0.04)
    assert (row["max_round_trip_ok_rt"], row["max_round_trip_fail_rt"],
            row["max_round_trip_fail_mode"], row["max_round_trip_runs"]) == (
        expected.ok_rt, expected.fail_rt, expected.fail_mode, expected.runs)


@pytest.mark.slow
def test_sigkill_mid_study_then_rerun_computes_only_the_missing(tmp_path):
    spec = spec_file(tmp_path, axes={"controller": ["smc", "pd", "impedance"],
                                     "round_trip": [0.02, 0.04, 0.06]},
                     metrics=["tracking_rms"])
    cache = tmp_path / "cache"
    proc = subprocess.Popen([sys.executable, "-m", "teleop_analysis.study.cli", str(spec),
                             "--serial", "--quiet", "--cache", str(cache), "--out",
                             str(tmp_path / "out")], start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120
        while len(ResultCache(cache)) < 2 and time.monotonic() < deadline:
            assert proc.poll() is None, "the study ended before it could be killed"
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    done = len(ResultCache(cache))
    assert 2 <= done < 9
    res = run_study(load_spec(spec), cache=cache)
    assert (res.computed, res.cached) == (9 - done, done)


# ---- executors: bit for bit the serial result ----------------------------------------------
@pytest.mark.slow
def test_local_cluster_equals_serial(serial, tmp_path):
    res = run_study(small_spec(), cache=tmp_path,
                    executor=DaskExecutor(lambda: local_cluster(2)))
    assert res.computed == 4
    assert results(res.table) == results(serial[0].table)
    assert len({r["host"] for r in res.table.to_pylist()}) == 1


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow
def test_scheduler_and_worker_pair_equals_serial(serial, tmp_path):
    dask = str(Path(sys.executable).with_name("dask"))
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)]
    try:
        procs.append(subprocess.Popen([dask, "worker", address, "--host", "127.0.0.1",
                                       "--nthreads", "1", "--no-dashboard"],
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        res = run_study(small_spec(), cache=tmp_path,
                        executor=DaskExecutor(address, connect_timeout=60))
        assert res.computed == 4
        assert results(res.table) == results(serial[0].table)
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in reversed(procs):
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


# ---- the spot check ------------------------------------------------------------------------
@pytest.mark.slow
def test_spot_check_fails_on_a_corrupted_cached_result(tmp_path, capsys):
    spec = spec_file(tmp_path, axes={"controller": ["smc"]})     # every metric
    out = tmp_path / "out"
    assert cli.main([str(spec), "--serial", "--quiet", "--out", str(out)]) == 0
    entry = next((out / "cache").glob("??/*.json"))
    data = json.loads(entry.read_text())
    data["trajectory_digest"] = "0" * 32
    entry.write_text(json.dumps(data))
    capsys.readouterr()
    assert cli.main([str(spec), "--serial", "--quiet", "--out", str(out),
                     "--spot-check", "1"]) == 1
    captured = capsys.readouterr()
    assert "0 computed, 1 from the cache" in captured.out
    assert "the launch's trajectory differs from the study's" in captured.err
    # the launch's metrics equal the study's to the last bit: only the digest differs
    assert "from the launch" not in captured.err, captured.err


# ---- Slurm ---------------------------------------------------------------------------------
def test_slurm_job_script_is_printed_not_submitted(tmp_path, capsys):
    spec = spec_file(tmp_path, axes={"controller": ["smc"]},
                     slurm={"walltime": "00:30:00", "jobs": 3})
    assert cli.main([str(spec), "--cluster", "slurm", "--print-job-script",
                     "--slurm-option", "queue=short", "--slurm-option", "memory=3GB"]) == 0
    script = capsys.readouterr().out
    assert "#SBATCH -p short" in script and "#SBATCH -t 00:30:00" in script
    assert "--mem=3G" in script and "tcp://127.0.0.1:" in script
    assert f"{sys.executable} -m distributed.cli.dask_worker" in script


def test_bad_slurm_option_is_bad_input(tmp_path, capsys):
    spec = spec_file(tmp_path, axes={"controller": ["smc"]})
    assert cli.main([str(spec), "--cluster", "slurm", "--print-job-script",
                     "--slurm-option", "no_such_option=1"]) == 2
    assert "slurm options:" in capsys.readouterr().err


def test_cli_rejects_bad_spec_file(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("axes: [1, 2\n")
    assert cli.main([str(bad), "--serial"]) == 2
    assert "not valid YAML" in capsys.readouterr().err


def test_shipped_spec_loads():
    spec = load_spec(REPO / "studies" / "max_delay.yaml")
    assert len(combine(spec)) == 15 and spec.searches[0].name == "max_round_trip"
    with pytest.raises(BadInput):
        spec_from_mapping({"axes": {"controller": "smc"}})
