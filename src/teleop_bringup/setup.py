import glob
import os
import sys

from setuptools import find_packages, setup

package_name = "teleop_bringup"
_HERE = os.path.dirname(os.path.abspath(__file__))

# The scenario files have ONE source: <repo>/config/*.yaml (paper.yaml), with
# no copy and no symlink under src/.  For a colcon build they are installed as
# install/teleop_bringup/share/teleop_bringup/config/<name>.yaml; the top-level
# pyproject.toml ships the same files for pip installs.  colcon insists on
# data_files sources relative to the package directory (it asserts on absolute
# ones), hence '../../config/<name>.yaml'.  Under `colcon build
# --symlink-install` colcon mirrors data_files sources into the build base, so
# the installed link goes through <build-base>/../../config/<name>.yaml: that
# is the repo's own config/ for the default layout (build/ at the repo root);
# with a build base elsewhere colcon creates that extra link itself.
_CONFIG_DIR = os.path.normpath(os.path.join(_HERE, "..", "..", "config"))
_CONFIG_FILES = [
    os.path.relpath(path, _HERE)
    for path in sorted(glob.glob(os.path.join(_CONFIG_DIR, "*.yaml")))
]
if not _CONFIG_FILES:
    print("teleop_bringup/setup.py: warning: no %s/*.yaml, not installing any"
          % _CONFIG_DIR, file=sys.stderr)


def _console_scripts():
    """This package's console scripts, read from the repository's pyproject.toml
    ([project.scripts], the one list): those whose target is in this package."""
    import tomllib
    here = os.path.dirname(os.path.abspath(__file__))
    with open(os.path.join(here, "..", "..", "pyproject.toml"), "rb") as f:
        scripts = tomllib.load(f)["project"]["scripts"]
    return [f"{name} = {target}" for name, target in sorted(scripts.items())
            if target.startswith(package_name + ".")]


# Per-package setup for `colcon build` (build_type ament_python).  A plain
# `pip install -e .` of the repository uses the top-level pyproject.toml
# instead; the console scripts come from its [project.scripts] (test/test_packaging.py
# checks what colcon installs).
setup(
    name=package_name,
    version="0.1.0",
    # colcon runs setup.py from the package directory (src/<pkg>/).
    packages=find_packages(include=[package_name, package_name + ".*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", _CONFIG_FILES),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="Teleop maintainers",
    maintainer_email="maintainers@example.com",
    description="Scenario configuration, reference simulator, launcher and MCAP recorder.",
    entry_points={"console_scripts": _console_scripts()},
)
