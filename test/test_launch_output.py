"""The launcher reads a node's output whatever the node writes (child_output)."""
from __future__ import annotations

import subprocess
import sys

from teleop_bringup.launch.child_output import Child, pump, split_line


def test_a_control_line_alone():
    assert split_line("PROGRESS 341 30000") == ([("progress", (341, 30000))], "")
    assert split_line("DIVERGED 12.5") == ([("diverged", 12.5)], "")
    assert split_line("DIVERGED nan")[0][0][0] == "diverged"


def test_glued_control_lines_are_all_read():
    """Two threads' prints: 'PROGRESS a b' + 'PROGRESS c d' + two newlines."""
    assert split_line("PROGRESS 341 30000PROGRESS 342 30000") == (
        [("progress", (341, 30000)), ("progress", (342, 30000))], "")


def test_text_glued_to_a_control_line_is_kept_as_text():
    records, text = split_line("PROGRESS 5 10teleop-recorder: error: cannot write the bag")
    assert records == [("progress", (5, 10))]
    assert text == "teleop-recorder: error: cannot write the bag"


def test_text_is_left_as_it_is():
    assert split_line("  File 'x.py', line 3") == ([], "  File 'x.py', line 3")
    assert split_line("a PROGRESS report") == ([], "a PROGRESS report")
    assert split_line("PROGRESS x y") == ([], "PROGRESS x y")


def test_the_pump_reads_to_the_end_whatever_comes():
    script = ("import sys\n"
              "sys.stdout.write('PROGRESS 1 4PROGRESS 2 4\\n\\n')\n"
              "sys.stdout.write('PROGRESS 3 4 5 6\\n')\n"
              "sys.stdout.write('[WARN] late\\n')\n"
              "sys.stdout.write('teleop-x: error: broken\\n')\n"
              "sys.stdout.write('PROGRESS 4 4\\n')\n")
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    child, echoed = Child("x", proc), []
    pump(child, echoed.append)
    proc.wait()
    assert child.progress == (4, 4)
    assert child.error == "broken"
    assert echoed == ["[x] [WARN] late"]
    assert "5 6" in child.tail


def test_a_finished_runs_problems_are_one_line_each(tmp_path):
    """launch_checks.run_problems: another run on the domain, refused deliveries (real time
    only), lost and extra messages; a clean run has none; summaries read back."""
    from teleop_bringup.launch.checks import read_summaries, run_problems
    (tmp_path / "master.json").write_text('{"foreign": {"/a": 2, "/b": 1}}')
    (tmp_path / "slave.json").write_text("not json")
    summaries = read_summaries(tmp_path)
    assert summaries["master"] == {"foreign": {"/a": 2, "/b": 1}}
    assert summaries["slave"] == {} and summaries["recorder"] == {}
    clean = run_problems({}, "realtime", 100, 0, 0, 0, 7, "r1")
    assert clean == []
    lines = run_problems(summaries, "lockstep", 100, 3, 1, 5, 7, "r1")
    assert len(lines) == 3
    assert lines[0].startswith("another run shares ROS_DOMAIN_ID=7")
    assert "master 3 dropped by the nodes, 5 in the bag" in lines[0] and "run id r1" in lines[0]
    assert lines[1:] == ["the recorder lost 3 message(s)",
                         "the bag holds 1 message(s) more than were published"]
    refused = {"slave": {"guard": {"future": 90}}}
    assert run_problems(refused, "lockstep", 100, 0, 0, 0, 7, "r1") == []
    assert len(run_problems(refused, "realtime", 100, 0, 0, 0, 7, "r1")) == 1
