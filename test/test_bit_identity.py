"""Every run stays bit-identical: teleop-sim's CSV for each case x controller of the paper
equals, byte for byte, the one recorded before the controller interface (test/data)."""

import hashlib
import json
from pathlib import Path

import pytest

from teleop_runs.sim_cli import main as sim_main

PINS = json.loads((Path(__file__).parent / "data" / "reference_csv_sha256.json").read_text())


@pytest.mark.slow
@pytest.mark.parametrize("run", sorted(PINS["runs"]))
def test_reference_csv_unchanged(run, tmp_path, capsys):
    case, controller = run.split("/")
    out = tmp_path / "run.csv"
    argv = ["--case", case, "--controller", controller, "--csv", str(out)]
    for item in PINS["overrides"]:
        argv += ["--set", item]
    assert sim_main(argv) == 0
    assert hashlib.sha256(out.read_bytes()).hexdigest() == PINS["runs"][run]
