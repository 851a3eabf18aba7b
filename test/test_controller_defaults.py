"""Controller sections are optional in a scenario file (the controller's defaults), and a
controller is one module: the example of docs/controllers.md, registered here (not in the
product's registry), loads from a file that has no section for it and runs."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

import teleop_control
from teleop_runs.sim import run_reference
from teleop_control import pd, registry, wave
from teleop_scenario.config import load_scenario, read_yaml

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = Path(__file__).resolve().parent / "data" / "controllers"


def _without(tmp_path: Path, name: str, *sections: str) -> Path:
    data = read_yaml(ROOT / "config" / name)
    for section in sections:
        data.pop(section)
    out = tmp_path / name
    out.write_text(yaml.safe_dump(data))
    return out


def test_a_file_without_a_controller_section_takes_its_defaults(tmp_path):
    path = _without(tmp_path, "paper.yaml", "pd", "wave", "tdpa")
    sc = load_scenario(path, controller="pd", overrides=["pd.b_s=2.0"])
    assert sc.values["pd"] == {**pd.DEFAULTS["pd"], "b_s": 2.0}
    assert load_scenario(path, controller="wave").values["wave"] == wave.DEFAULTS["wave"]


def test_an_arm_file_without_a_controller_section_takes_its_defaults_per_joint(tmp_path):
    path = _without(tmp_path, "planar2.yaml", "wave")
    values = load_scenario(path, controller="wave").values["wave"]
    assert values["b"] == [wave.DEFAULTS["wave"]["b"]] * 2
    assert values["matching"] is wave.DEFAULTS["wave"]["matching"]     # a flag stays one


def test_every_product_controller_has_defaults_for_its_sections():
    defaults = registry.section_defaults()
    assert set(defaults) == set(registry.schema_sections())


@pytest.fixture
def example_registered(monkeypatch):
    """The registry with test/data/controllers/ as one more folder of teleop_control."""
    monkeypatch.setattr(teleop_control, "__path__", [*teleop_control.__path__, str(EXAMPLES)])
    registry._specs.cache_clear()
    yield
    registry._specs.cache_clear()
    sys.modules.pop("teleop_control.forward", None)


def test_the_example_controller_is_one_module_and_runs(example_registered):
    assert "forward" in registry.names()
    sc = load_scenario(controller="forward", duration=3.0,      # paper.yaml: no `forward`
                       overrides=["path.t_rise=0.2", "path.rise_time=1.0",
                                  "path.level=1.0"])     # in free space (wall at 1.5)
    assert sc.values["forward"] == {"k_s": 20.0, "b_s": 1.0, "b_m": 0.5}
    result = run_reference(sc)
    cols = result.trajectory.table()
    x_m, x_s, t = cols["x_m"], cols["x_s"], cols["t"]
    after = t > 2.0                         # settled: the slave is where the master is
    assert np.max(np.abs(x_m)) > 0.9
    assert np.max(np.abs(x_s[after] - x_m[after])) < 0.01
    assert np.all(cols["f_e_hat_T"] == cols["f_e_hat_T"])    # echoed, finite
