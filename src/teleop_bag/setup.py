import os

from setuptools import find_packages, setup

package_name = "teleop_bag"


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
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="Teleop maintainers",
    maintainer_email="maintainers@example.com",
    description="rosbag2-exact MCAP bags without ROS: writer, batch CDR chunks, crash recovery.",
    entry_points={"console_scripts": _console_scripts()},
)
