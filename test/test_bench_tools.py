"""The benchmark's own measuring tools (bench/), on artefacts built in the test."""
from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))

import ablation  # noqa: E402
from _common import steal_meter  # noqa: E402

EDITED_VARIANTS = {n: v[2] for n, v in {**ablation.VARIANTS_14, **ablation.VARIANTS_7}.items()
                   if v[2]}


def _stat(path: Path, user, idle, steal, guest=0) -> None:
    # user nice system idle iowait irq softirq steal guest guest_nice
    path.write_text(f"cpu  {user} 0 10 {idle} 0 0 0 {steal} {guest} 0\ncpu0 1 2 3\n")


def test_steal_share_is_steal_over_all_cpu_time_while_the_block_ran(tmp_path):
    stat = tmp_path / "stat"
    _stat(stat, user=1000, idle=5000, steal=100)
    with steal_meter(stat) as m:
        # 200 user + 600 idle + 200 steal jiffies pass; guest time is inside user already
        _stat(stat, user=1200, idle=5600, steal=300, guest=150)
    assert m["steal_share"] == 200 / 1000


def test_steal_share_is_none_without_proc(tmp_path):
    with steal_meter(tmp_path / "missing") as m:
        pass
    assert m["steal_share"] is None


@pytest.mark.skipif(len(os.sched_getaffinity(0)) < 2, reason="needs two CPUs")
def test_host_wakeup_measures_both_placements_and_restores_the_affinity():
    import host_wakeup
    before = os.sched_getaffinity(0)
    out = host_wakeup.run(pairs=1, n=50)
    assert os.sched_getaffinity(0) == before
    assert out["roundtrips"] == 50 and out["pairs"] == 1
    for name in ("same_cpu", "cross_cpu"):
        p50, p99 = out[f"{name}_roundtrip_p50_us"], out[f"{name}_roundtrip_p99_us"]
        assert 0 < p50 <= p99 < 1e6, name
    assert out["cross_vs_same"] == out["cross_cpu_roundtrip_p50_us"] / out[
        "same_cpu_roundtrip_p50_us"]


def test_idle_policy_reads_the_haltpoll_setting(tmp_path):
    from host_wakeup import idle_policy
    (tmp_path / "module/haltpoll/parameters").mkdir(parents=True)
    (tmp_path / "module/haltpoll/parameters/guest_halt_poll_ns").write_text("200000\n")
    (tmp_path / "devices/system/cpu/cpuidle").mkdir(parents=True)
    (tmp_path / "devices/system/cpu/cpuidle/current_driver").write_text("haltpoll\n")
    assert idle_policy(tmp_path) == {"cpuidle_driver": "haltpoll", "guest_halt_poll_ns": 200000}
    assert idle_policy(tmp_path / "none") == {"cpuidle_driver": None, "guest_halt_poll_ns": None}


def test_ablation_refuses_an_unknown_variant_and_builds_only_those_asked(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        ablation.main(["--variants", "normal_sched", "nope"])
    assert exc.value.code == 2
    assert "--variants: no such variant: nope" in capsys.readouterr().err
    # an environment-only variant needs no tree; no baseline unless asked
    table = {n: v for n, v in ablation.VARIANTS_14.items() if n == "normal_sched"}
    variants = ablation.build_variants(tmp_path, table, None)
    assert set(variants) == {"current", "normal_sched"}
    what, env, tree, sections = variants["normal_sched"]
    assert env == {"TELEOP_LOCKSTEP_SCHED": "other"} and tree is None
    assert sections == ("lockstep",)


@pytest.mark.parametrize("name", sorted(EDITED_VARIANTS))
def test_every_ablation_edit_still_applies_to_this_tree(tmp_path, name):
    """A variant whose edit no longer matches the code is skipped by the ablation: three
    had gone stale when their code moved (quiet_drain, python_yaml, no_batch_cap)."""
    assert ablation.patched_tree(tmp_path, EDITED_VARIANTS[name]) is not None


def test_a_failed_real_time_run_is_counted_and_kept_in_the_medians():
    """A real-time run whose launch failed is a result, not the end of the section (a
    make bench lost its whole real-time section to one such run): counted, its figures
    in the medians where its bag had them."""
    import bench_realtime as br
    err = ("[slave] [WARN] ... dropped 1 row(s)\nteleop-launch: error: the slave refused "
           "37809 of its deliveries (future 37809) in 60000 steps: it did not run with its "
           "peer\n\n")
    assert br.launch_error(1, err) == ("exit status 1: teleop-launch: error: the slave "
                                       "refused 37809 of its deliveries (future 37809) in "
                                       "60000 steps: it did not run with its peer")
    assert br.launch_error(1, "Traceback\nKeyError: x\n") == "exit status 1: KeyError: x"
    ok = {"failed": None, "loop": {"jitter_p99_us": 100.0}, "messages_lost": 0}
    late = {"failed": "exit status 1: ...", "loop": {"jitter_p99_us": 900.0},
            "messages_lost": 0}
    nobag = {"failed": "exit status 1: ...", "messages_lost": 2, "messages_published": 9}
    s = br.summarise([nobag, ok, late])
    assert s["repeats"] == 3 and s["failed_runs"] == 2
    assert s["loop_jitter_p99_us"] == 500.0          # the median of the two with a bag
    assert s["messages_lost"] == 0                   # median of 2, 0, 0
    assert s["messages_published"] == 9


def test_udp_meter_counts_datagrams_and_receive_buffer_drops(tmp_path):
    from _common import udp_counters, udp_meter
    snmp = tmp_path / "snmp"
    head = "Udp: InDatagrams NoPorts InErrors OutDatagrams RcvbufErrors SndbufErrors\n"
    snmp.write_text("Ip: 1 2\nIp: 3 4\n" + head + "Udp: 100 5 7 90 7 0\n")
    assert udp_counters(snmp)["RcvbufErrors"] == 7
    with udp_meter(snmp) as m:
        snmp.write_text(head + "Udp: 1100 5 50 95 50 0\n")
    assert m == {"udp_in": 1000, "udp_rcvbuf_errors": 43}
    with udp_meter(tmp_path / "missing") as m:
        pass
    assert m == {"udp_in": None, "udp_rcvbuf_errors": None}


# a perf script excerpt: a loop woken twice by its timer (once on an idle CPU, once
# preempting another task), and once finding a lock held (a 5 us run, asleep, woken by
# the holder)
def _waking(task, tid, cpu, t, pid, comm="teleop_step"):
    return (f"{task:>14} {tid:5d} [{cpu:03d}] {t:12.6f}: sched:sched_waking: comm={comm} "
            f"pid={pid} prio=79 target_cpu=000")


def _switch(task, tid, cpu, t, state, nxt, npid):
    return (f"{task:>14} {tid:5d} [{cpu:03d}] {t:12.6f}: sched:sched_switch: "
            f"prev_comm={task} prev_pid={tid} prev_prio=120 prev_state={state} ==> "
            f"next_comm={nxt} next_pid={npid} next_prio=79")


PERF_SCRIPT = [
    _waking("swapper/0", 0, 0, 100.0, 7),
    _switch("swapper/0", 0, 0, 100.000010, "R", "teleop_step", 7),
    _switch("teleop_step", 7, 0, 100.000210, "S", "python", 9),
    _waking("python", 9, 0, 100.001, 7),
    _switch("python", 9, 0, 100.001040, "R", "teleop_step", 7),
    _switch("teleop_step", 7, 0, 100.001045, "S", "python", 9),
    _waking("python", 9, 1, 100.0011, 7),
    _switch("python", 9, 0, 100.001120, "R", "teleop_step", 7),
    "not an event line",
]


def test_trace_wakeups_measures_each_wakeup_and_finds_the_lock_wait():
    import trace_wakeups
    s = trace_wakeups.summarise(PERF_SCRIPT, "teleop_step")
    assert s.wakeups == 3
    assert s.latency_max_us == pytest.approx(40.0)
    assert s.by_before["swapper"]["n"] == 1 and s.by_before["python"]["n"] == 2
    assert s.by_before["swapper"]["p50_us"] == pytest.approx(10.0)
    assert s.from_idle_share == pytest.approx(1 / 3)
    assert s.runs == 2 and s.short_runs == 1          # 200 us of work; a 5 us lock wait
    with pytest.raises(ValueError):
        trace_wakeups.summarise(PERF_SCRIPT, "teleop_release")


def test_the_table_says_what_the_kernels_rt_throttling_was():
    from _table import _throttle_note
    assert _throttle_note({"throttling": {"kernel_sched_rt_runtime_us": 950000}}) == \
        "(kernel throttles at 0.95 of each CPU)"
    assert "no RT throttling" in _throttle_note(
        {"throttling": {"kernel_sched_rt_runtime_us": 1000000}})
    assert "no RT throttling" in _throttle_note(
        {"throttling": {"kernel_sched_rt_runtime_us": -1}})
    assert _throttle_note({"throttling": {"skipped": "not root"}}) == ""


def test_the_committed_performance_table_is_what_results_json_generates():
    import json
    import re

    import _table
    text = _table.DOC.read_text()
    block = re.search(re.escape(_table.BEGIN) + r"\n(.*)\n" + re.escape(_table.END), text, re.S)
    assert block, "docs/performance.md lacks the bench-table markers"
    assert block.group(1) == _table.markdown(json.loads(_table.RESULTS.read_text())), (
        "docs/performance.md's table is stale: run `.venv/bin/python bench/_table.py`")


def test_a_run_appends_its_headline_line_to_the_history(tmp_path):
    import json

    import run
    res = {"started": "2026-12-24 10:00:00", "quick": False,
           "machine": {"cores": 2, "cpu": "Some CPU", "kernel": "7.3"},
           "headline": {"reference_steps_per_s": 30000.0, "lockstep_realtime_factor": 25.5,
                        "recorder_msgs_per_s": 30000, "unlisted_key": 1}}
    path = tmp_path / "history.jsonl"
    path.write_text('{"date": "earlier"}\n')
    entry = run.append_history(res, "abc1234", path)
    lines = [json.loads(line) for line in path.read_text().splitlines()]
    assert lines == [{"date": "earlier"}, entry]
    assert entry["date"] == "2026-12-24 10:00:00" and entry["commit"] == "abc1234"
    assert entry["host"] == "2 x Some CPU, Linux 7.3" and entry["quick"] is False
    assert entry["lockstep_realtime_factor"] == 25.5
    assert entry["lockstep_end_to_end_factor"] is None          # a section that did not run
    assert "unlisted_key" not in entry
    assert set(entry) == {"date", "commit", "host", "quick", *run.HISTORY_KEYS}


def test_the_history_has_a_line_per_committed_run_and_ends_with_results_json():
    import json

    import run
    lines = [json.loads(line) for line in run.HISTORY.read_text().splitlines()]
    assert lines and all(set(line) >= {"date", "commit", "host"} for line in lines)
    results = json.loads((run.HERE / "results.json").read_text())
    assert lines[-1]["date"] == results["started"]
    assert lines[-1]["reference_steps_per_s"] == results["reference_steps_per_s"]
