"""teleop-sim: the six combinations, the CSV, divergence, and refused configurations."""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from teleop_runs import sim_cli
from teleop_runs.trajectory import read_csv

REQUIRED = ["t", "x_d", "x_m", "v_m", "x_s", "v_s", "f_h", "f_h_hat", "f_e", "f_e_hat",
            "tau_m", "tau_s", "s_m", "s_s"]


@pytest.mark.parametrize("case", ["nominal", "over", "under"])
@pytest.mark.parametrize("controller", ["impedance", "smc"])
def test_six_combinations_run_and_write_csv(case, controller, tmp_path, capsys):
    out = tmp_path / "run.csv"
    assert sim_cli.main(["--case", case, "--controller", controller, "--csv", str(out)]) == 0
    text = capsys.readouterr().out
    assert "tracking RMS" in text and "peak penetration" in text
    cols = read_csv(out)
    assert all(c in cols for c in REQUIRED)
    assert len(cols["t"]) == 50000
    assert np.all(np.isfinite(cols["x_s"]))
    assert cols["x_s"].max() > 1.5   # the slave reaches the wall


def test_diverging_run_stops_with_status_1(capsys):
    rc = sim_cli.main(["--duration", "15", "--controller", "impedance",
                       "--set", "slave.observer.gain=2000"])
    assert rc == 1
    assert "diverged at t =" in capsys.readouterr().err


BAD = [
    (["--set", "master.plant.m=0"], "master.plant.m = 0: must be > 0"),
    (["--set", "slave.plant.m=-0.1"], "slave.plant.m = -0.1: must be > 0"),
    (["--set", "dt=0"], "dt = 0: must be > 0"),
    (["--set", "channel.T1=0.0005"], "channel.T1 = 0.0005: shorter than one sample"),
    (["--set", "channel.T2=0.0025"], "channel.T2 = 0.0025: not a whole number of samples"),
    (["--set", "wall.k_w=nan"], "wall.k_w = nan: must be finite"),
    (["--set", "operator.speed=3"], "operator.speed: unknown key"),
    (["--case", "sideways"], "case = 'sideways': must be one of nominal, over, under"),
    (["--set", "dt=1e-7"], "is 5e+08 steps, above the limit of 10,000,000"),
    (["--duration", "1e9"], "pass --max-steps N to raise it"),
]


@pytest.mark.parametrize("argv,message", BAD)
def test_invalid_configuration_is_refused(argv, message, capsys):
    assert sim_cli.main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1
    assert err.startswith("teleop-sim: error: ")


@pytest.mark.parametrize("argv,message", [
    (["--controller", "pid"], "argument --controller: invalid choice: 'pid'"),
    (["--set", "noequals"], "argument --set: 'noequals': expected section.key=value"),
    (["--max-steps", "zero"], "argument --max-steps"),
])
def test_usage_error_is_one_line(argv, message, capsys):
    with pytest.raises(SystemExit) as exc:
        sim_cli.main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1, err


@pytest.mark.parametrize("text,message", [
    ("unknown_section: 1\n", "unknown_section: unknown key"),
    ("master:\n  plant: {m: .nan}\n", "master.plant.m = nan: must be finite"),
    ("master:\n  plant: {mass: 1}\n", "master.plant.mass: unknown key"),
])
def test_invalid_file_is_refused(text, message, tmp_path, capsys):
    import yaml
    from teleop_scenario.config import default_config_path
    data = yaml.safe_load(default_config_path().read_text())
    patch = yaml.safe_load(text)
    for key, value in patch.items():
        if isinstance(value, dict) and isinstance(data.get(key), dict):
            for k2, v2 in value.items():
                data[key][k2] = v2
        else:
            data[key] = value
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    assert sim_cli.main(["--config", str(path)]) == 2
    assert message in capsys.readouterr().err


def test_console_script_exit_status_is_2():
    proc = subprocess.run([sys.executable, "-m", "teleop_runs.sim_cli", "--set", "dt=-1"],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.strip() == "teleop-sim: error: dt = -1: must be > 0"
