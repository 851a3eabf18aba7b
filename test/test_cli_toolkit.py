"""The CLI toolkit (teleop_scenario.cli): one definition of the scenario options, of --set's
parser, of the exit statuses and of the one-line error handling, used by every command."""
from __future__ import annotations

import argparse
import errno
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from teleop_scenario import cli
from teleop_scenario.config import ConfigError, load_scenario, parse_set
from teleop_scenario.schema import controller_names

SRC = Path(__file__).resolve().parents[1] / "src"


def test_exit_statuses():
    assert [int(e) for e in (cli.Exit.OK, cli.Exit.FAILED, cli.Exit.BAD_INPUT,
                             cli.Exit.STALLED, cli.Exit.DIVERGED, cli.Exit.INTERRUPTED,
                             cli.Exit.TERMINATED)] == [0, 1, 2, 3, 4, 130, 143]


# teleop-report's CLI (teleop_analysis/report/) is another change's to move to the toolkit
NOT_YET: tuple[str, ...] = ()


def _src_files():
    return [p for p in SRC.rglob("*.py")
            if not any(str(p.relative_to(SRC)).startswith(x) for x in NOT_YET)]


def test_exit_codes_are_defined_once():
    """No module of src/ defines its own exit-code constants."""
    pattern = re.compile(r"^\s*EXIT_[A-Z_]+\s*(,|=)", re.M)
    offenders = [str(p.relative_to(SRC)) for p in _src_files()
                 if pattern.search(p.read_text())]
    assert offenders == []


def test_scenario_options_are_written_once():
    """--set/--config/--case/--controller/--duration appear as add_argument calls only in the
    toolkit (teleop-report aside, see above)."""
    pattern = re.compile(r"add_argument\(\s*\"--(set|config|case|controller|duration)\"")
    offenders = [str(p.relative_to(SRC)) for p in _src_files()
                 if pattern.search(p.read_text())
                 and p != SRC / "teleop_scenario" / "teleop_scenario" / "cli.py"]
    assert offenders == []


def _parsers():
    from teleop_analysis import stability_cli
    from teleop_analysis.bag import cli as bag_cli
    from teleop_bringup.launch import cli as launch
    from teleop_runs import sim_cli
    bag = bag_cli.build_parser()
    sub = next(a for a in bag._actions if isinstance(a, argparse._SubParsersAction))
    return {"teleop-sim": sim_cli.build_parser(), "teleop-launch": launch.build_parser(),
            "teleop-stability": stability_cli.build_parser(),
            "teleop-bag metrics": sub.choices["metrics"], "teleop-bag plot": sub.choices["plot"]}


@pytest.mark.parametrize("name", ["teleop-sim", "teleop-launch", "teleop-stability",
                                  "teleop-bag metrics", "teleop-bag plot"])
def test_every_cli_takes_the_scenario_options_of_the_toolkit(name):
    parser = _parsers()[name]
    options = {a.dest: a for a in parser._actions}
    assert options["overrides"].type is cli.set_item          # the one parser of --set
    assert options["config"].option_strings == ["--config"]
    if "controller" in options:
        assert tuple(options["controller"].choices) == controller_names()
    args = parser.parse_args((["BAG", "--out", "x.png"] if name == "teleop-bag plot" else
                              ["BAG"] if name == "teleop-bag metrics" else [])
                             + ["--set", "dt=1e-3", "channel.T1=1e-1", "--set", "wall.x_w=1"])
    assert args.overrides == ["dt=1e-3", "channel.T1=1e-1", "wall.x_w=1"]


def test_set_values_are_yaml_1_2_numbers():
    assert parse_set("dt=1e-7") == ("dt", 1e-7)
    assert parse_set("x=1E3") == ("x", 1000.0)
    assert parse_set("x=-2.5e-3") == ("x", -2.5e-3)
    assert parse_set("x=smc") == ("x", "smc")
    assert parse_set("x=nan")[1] != parse_set("x=nan")[1]      # NaN (refused later)
    sc = load_scenario(overrides=["dt=5e-4"], duration=1.0)
    assert sc.dt == 5e-4 and sc.steps == 2000


def test_config_file_numbers_in_exponent_form(tmp_path):
    from teleop_scenario.config import default_config_path
    text = default_config_path().read_text().replace("dt: 0.001 ", "dt: 1e-3 ")
    assert "dt: 1e-3" in text
    path = tmp_path / "s.yaml"
    path.write_text(text)
    assert load_scenario(path).dt == 1e-3


def test_step_limit_and_raising_it():
    with pytest.raises(ConfigError, match=r"5e\+08 steps, above the limit of 10,000,000"):
        load_scenario(overrides=["dt=1e-7"])
    sc = load_scenario(overrides=["dt=1e-7"], max_steps=int(1e9))   # allowed, not run
    assert sc.steps == 500_000_000
    p = argparse.ArgumentParser()
    cli.add_scenario_arguments(p)
    args = p.parse_args(["--set", "dt=1e-7", "--max-steps", "1e9"])
    assert cli.scenario_from_args(args).steps == 500_000_000


@pytest.mark.parametrize("error,status,text", [
    (ConfigError("dt = 0: must be > 0"), 2, "dt = 0: must be > 0"),
    (cli.BadInput("--bag 'x': exists"), 2, "--bag 'x': exists"),
    (cli.RunFailed("the recorder lost 3 message(s)"), 1, "the recorder lost 3 message(s)"),
    (FileNotFoundError(errno.ENOENT, "No such file or directory", "/no/x"), 2,
     "/no/x: No such file or directory (ENOENT)"),
    (OSError(errno.ENOSPC, "No space left on device", "/full/x"), 1,
     "/full/x: No space left on device (ENOSPC)"),
])
def test_known_errors_are_one_line_and_their_status(error, status, text, capsys):
    def main():
        raise error
    assert cli.run_command("teleop-x", main) == status
    assert capsys.readouterr().err == f"teleop-x: error: {text}\n"


def test_bag_error_is_a_known_error(capsys):
    from teleop_runs.bag.reader import BagError

    @cli.command("teleop-x")
    def main():
        raise BagError("run.mcap: not an MCAP file")
    assert main() == 2
    assert capsys.readouterr().err == "teleop-x: error: run.mcap: not an MCAP file\n"


def test_an_unknown_error_keeps_its_traceback():
    def main():
        raise ZeroDivisionError("a bug")
    with pytest.raises(ZeroDivisionError):
        cli.run_command("teleop-x", main)


def test_ctrl_c_is_130_and_sigterm_143(capsys):
    def interrupted():
        raise KeyboardInterrupt
    assert cli.run_command("teleop-x", interrupted) == 130
    assert capsys.readouterr().err == "teleop-x: interrupted\n"

    def terminated():
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(5)             # the handler raises before this ends
        return 0
    before = signal.getsignal(signal.SIGTERM)
    assert cli.run_command("teleop-x", terminated) == 143
    assert capsys.readouterr().err == "teleop-x: terminated\n"
    assert signal.getsignal(signal.SIGTERM) is before       # restored


def test_usage_errors_are_one_line(capsys):
    p = cli.ArgumentParser(prog="teleop-x")
    cli.add_scenario_arguments(p)
    with pytest.raises(SystemExit) as exc:
        p.parse_args(["--set", "dt"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err == ("teleop-x: error: argument --set: 'dt': expected section.key=value "
                   "(see teleop-x --help)\n")


def test_check_output_path(tmp_path):
    assert cli.check_output_path("--csv", tmp_path / "a.csv") == tmp_path / "a.csv"
    with pytest.raises(cli.BadInput, match="its folder .* does not exist"):
        cli.check_output_path("--csv", tmp_path / "no" / "a.csv")
    (tmp_path / "file").write_text("x")
    with pytest.raises(cli.BadInput, match="cannot create its folder"):
        cli.check_output_path("--bag", tmp_path / "file" / "sub" / "a.mcap", make_folder=True)
    with pytest.raises(cli.BadInput, match="is a directory"):
        cli.check_output_path("--csv", tmp_path)
    assert (cli.check_output_path("--bag", tmp_path / "new" / "a.mcap", make_folder=True)
            .parent.is_dir())


@pytest.mark.parametrize("module", [
    "teleop_runs.sim_cli", "teleop_bringup.launch.cli", "teleop_analysis.stability_cli",
    "teleop_analysis.bag.cli", "teleop_master.master_node", "teleop_slave.slave_node",
    "teleop_channel.relay_node", "teleop_bringup.recorder.node"])
def test_every_command_has_help(module):
    proc = subprocess.run([sys.executable, "-m", module, "--help"], capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    text = " ".join(proc.stdout.split())
    assert text.startswith("usage: teleop-") and "Exit status" in text
