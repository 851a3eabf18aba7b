"""Packaging checks: the pip (pyproject.toml) and colcon (src/<pkg>/) views of
the ROS 2 packages agree, and teleop_plants and teleop_bag stay ROS-free."""

import configparser
import os
import shutil
import subprocess
import sys
import textwrap
import time
import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from helpers import WaitTimeout, wait_for

REPO = Path(__file__).resolve().parents[1]
SRC = REPO / "src"

def _pyproject():
    with open(REPO / "pyproject.toml", "rb") as f:
        return tomllib.load(f)


# The packages and the console scripts: pyproject.toml is the one list of both; each
# src/<pkg>/setup.py reads its scripts from it, and colcon must install exactly those.
PACKAGES = [p for p in _pyproject()["tool"]["setuptools"]["packages"] if "." not in p]
ENTRY_POINTS = {pkg: {name: target for name, target in _pyproject()["project"]["scripts"].items()
                      if target.startswith(pkg + ".")} for pkg in PACKAGES}

# Top-level modules that would mean "the package pulled in ROS".
ROS_MODULE_PREFIXES = ("rclpy", "rcl_interfaces", "std_msgs", "builtin_interfaces",
                       "rosidl_", "rpyutils", "ament_index_python")


# -- teleop_plants and teleop_bag are ROS-free --------------------------------

@pytest.mark.parametrize("pkg", ["teleop_plants", "teleop_bag"])
def test_package_imports_no_ros(pkg):
    """Import the package and every module in it (found with pkgutil, so new
    modules are covered automatically) in a fresh interpreter; none of them may
    pull in rclpy or any other ROS module."""
    code = textwrap.dedent(f"""
        import importlib, pkgutil, sys
        import {pkg}
        # walk_packages swallows ImportErrors of subpackages; importing every
        # name again below re-raises them.
        names = [m.name for m in pkgutil.walk_packages(
            {pkg}.__path__, prefix='{pkg}.')]
        for name in names:
            importlib.import_module(name)
        ros = sorted(m for m in sys.modules
                     if m.split('.')[0].startswith({ROS_MODULE_PREFIXES!r}))
        assert 'rclpy' not in sys.modules, ros
        assert not ros, '{pkg} imported ROS modules: %s' % ros
        print('checked:', ' '.join(['{pkg}'] + names))
    """)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True,
                          text=True, timeout=120, cwd=REPO)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert f"checked: {pkg}" in proc.stdout


# -- pyproject.toml (pip view) ------------------------------------------------

def test_pyproject_maps_all_packages_and_entry_points():
    cfg = _pyproject()
    setuptools_cfg = cfg["tool"]["setuptools"]
    assert set(PACKAGES) <= set(setuptools_cfg["packages"])
    for pkg in PACKAGES:
        rel = setuptools_cfg["package-dir"][pkg]
        assert rel == f"src/{pkg}/{pkg}"
        assert (REPO / rel / "__init__.py").is_file(), rel
    for name, target in cfg["project"]["scripts"].items():
        assert any(target.startswith(pkg + ".") for pkg in PACKAGES), name


def test_teleop_robot_is_a_console_script_of_teleop_bringup():
    assert ENTRY_POINTS["teleop_bringup"]["teleop-robot"] == "teleop_bringup.robot.node:main"
    assert "teleop_bringup.robot" in _pyproject()["tool"]["setuptools"]["packages"]


def test_pyproject_pins_are_exact():
    cfg = _pyproject()
    reqs = list(cfg["project"]["dependencies"])
    for extra in cfg["project"].get("optional-dependencies", {}).values():
        reqs += extra
    loose = [r for r in reqs if "==" not in r]
    assert not loose, f"unpinned requirements in pyproject.toml: {loose}"


# -- package.xml / setup.py / setup.cfg (colcon view) -------------------------

@pytest.mark.parametrize("pkg", PACKAGES)
def test_package_xml_is_format3_ament_python(pkg):
    path = SRC / pkg / "package.xml"
    root = ET.parse(path).getroot()
    assert root.tag == "package"
    assert root.get("format") == "3"
    assert root.findtext("name") == pkg
    assert [e.text for e in root.iter("build_type")] == ["ament_python"]
    # which packages it depends on: test_architecture.py derives them from the imports
    exec_depends = {e.text for e in root.findall("exec_depend")}
    if pkg == "teleop_plants":
        assert not exec_depends & {"rclpy", "std_msgs"}

    # The parser colcon-ros itself uses must accept it, too.
    from catkin_pkg.package import parse_package  # installed with colcon-ros
    parsed = parse_package(str(path))
    assert parsed.package_format == 3
    assert parsed.name == pkg
    assert parsed.get_build_type() == "ament_python"


@pytest.mark.parametrize("pkg", PACKAGES)
def test_setup_cfg_puts_scripts_in_lib_pkg(pkg):
    text = (SRC / pkg / "setup.cfg").read_text()
    assert f"script_dir=$base/lib/{pkg}" in text.replace(" ", "")
    assert f"install_scripts=$base/lib/{pkg}" in text.replace(" ", "")
    assert (SRC / pkg / "resource" / pkg).is_file()


def _colcon_executable():
    # colcon comes from the venv (the `test` extra of pyproject.toml); look next
    # to the running interpreter first so that a stray system colcon is not used.
    candidate = Path(sys.executable).parent / "colcon"
    if candidate.is_file():
        return str(candidate)
    found = shutil.which("colcon")
    assert found, ("colcon not found: install the test extra "
                   "(`pip install -e .[test]`, done by `make venv`)")
    return found


@pytest.mark.slow
@pytest.mark.parametrize("symlink", [False, True], ids=["copy", "symlink-install"])
def test_colcon_build_installs_entry_points(tmp_path, symlink):
    """`colcon build` (and `colcon build --symlink-install`) of src/ with no ROS installation.

    Nothing ROS-specific is needed: colcon-ros recognizes the packages from
    package.xml (parsed by catkin_pkg) and builds the ament_python ones with
    plain setuptools (`setup.py ... install`), generating the ament index /
    AMENT_PREFIX_PATH hooks itself; it needs neither a sourced ROS underlay
    nor AMENT_PREFIX_PATH.  For a hermetic run:
      * COLCON_HOME points into tmp_path, so a developer's ~/.colcon
        defaults.yaml (e.g. symlink-install, other bases) is not picked up;
      * build, install and log bases all live in tmp_path, and colcon passes
        --egg-base into the build base, so the source tree is left untouched.
    """
    build, install, log = tmp_path / "build", tmp_path / "install", tmp_path / "log"
    env = dict(os.environ)
    env["COLCON_HOME"] = str(tmp_path / "colcon_home")
    env.pop("COLCON_DEFAULTS_FILE", None)
    cmd = [_colcon_executable(), "--log-base", str(log), "build",
           "--base-paths", str(SRC),
           "--build-base", str(build), "--install-base", str(install),
           "--event-handlers", "console_cohesion+", "desktop_notification-",
           *(["--symlink-install"] if symlink else [])]
    started = time.monotonic()
    proc = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True,
                          text=True, timeout=300)
    elapsed = time.monotonic() - started
    assert proc.returncode == 0, (
        f"colcon build failed ({elapsed:.1f} s)\n{proc.stdout}\n{proc.stderr}")

    for pkg in PACKAGES:
        share = install / pkg / "share"
        assert (share / pkg / "package.xml").is_file(), pkg
        assert (share / "ament_index" / "resource_index" / "packages" / pkg).is_file()
        for name, target in ENTRY_POINTS[pkg].items():
            exe = install / pkg / "lib" / pkg / name
            assert exe.is_file(), f"{exe} missing\n{proc.stdout}"
            assert os.access(exe, os.X_OK), f"{exe} not executable"
        # The scripts are setuptools' EASY-INSTALL-ENTRY-SCRIPT wrappers that
        # look the target up in the installed egg-info: check the targets there.
        # (--symlink-install: `setup.py develop` leaves the egg-info in the build folder)
        egg_infos = (list((build / pkg).glob(f"{pkg}.egg-info")) if symlink else list(
            (install / pkg / "lib").glob(f"python3*/site-packages/{pkg}-*.egg-info")))
        assert len(egg_infos) == 1, egg_infos
        parser = configparser.ConfigParser(delimiters=("=",))
        parser.optionxform = str
        parser.read(egg_infos[0] / "entry_points.txt")
        installed = (dict(parser["console_scripts"])
                     if parser.has_section("console_scripts") else {})
        assert installed == ENTRY_POINTS[pkg], pkg
        installed_scripts = {p.name for p in (install / pkg / "lib" / pkg).glob("*")} \
            if (install / pkg / "lib" / pkg).is_dir() else set()
        assert installed_scripts == set(ENTRY_POINTS[pkg]), pkg

    # The scenario file(s): single source <repo>/config/*.yaml.
    for src_yaml in sorted((REPO / "config").glob("*.yaml")):
        dst = install / "teleop_bringup" / "share" / "teleop_bringup" / "config" / src_yaml.name
        assert dst.is_file(), f"{dst} missing"
        assert dst.read_bytes() == src_yaml.read_bytes()

    # colcon must not have written build products into the source tree.
    assert not list(SRC.glob("*/*.egg-info")), list(SRC.glob("*/*.egg-info"))
    assert not list(SRC.glob("*/build")), list(SRC.glob("*/build"))


# -- the environment conftest.py sets up ----------------------------------------

def test_ros_environment_is_isolated(ros_domain_id):
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert os.environ["ROS_DOMAIN_ID"] == str(ros_domain_id)
    assert 0 <= ros_domain_id <= 101


def test_wait_for_returns_value_and_times_out():
    calls = []

    def ready():
        calls.append(None)
        return len(calls) >= 3 and "ok"

    assert wait_for(ready, timeout=2.0, interval=0.001) == "ok"

    started = time.monotonic()
    with pytest.raises(WaitTimeout, match="never"):
        wait_for(lambda: False, timeout=0.05, message="never")
    assert 0.04 <= time.monotonic() - started < 1.0
    assert wait_for(lambda: 0, timeout=0.01, raise_on_timeout=False) == 0

    spins = []
    assert wait_for(lambda: len(spins) >= 2, timeout=2.0,
                    spin=lambda: spins.append(None))
