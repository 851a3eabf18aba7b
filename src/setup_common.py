"""The one setup() of every ament_python package under src/, for `colcon build`.

Each ``src/<pkg>/setup.py`` is these lines::

    import os
    import sys

    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.realpath(__file__))))
    from setup_common import package_setup  # noqa: E402

    package_setup(__file__)

Name, version, description and maintainer come from the package's ``package.xml``; the
console scripts from the repository's ``pyproject.toml`` ([project.scripts], the one list:
those whose target is in this package); the data files are the ament index marker
``resource/<pkg>``, ``package.xml`` and any ``extra_data_files`` the caller passes. The
package's ``setup.cfg`` (scripts into ``lib/<pkg>/``) is read by setuptools itself, as
before. A plain ``pip install -e .`` of the repository uses the top-level pyproject.toml
instead (test/test_packaging.py checks what colcon installs).

``__file__`` is resolved through symlinks: ``colcon build --symlink-install`` runs a link
to setup.py from its build folder.
"""
from __future__ import annotations

import os
import tomllib
import xml.etree.ElementTree as ET

SRC = os.path.dirname(os.path.realpath(__file__))
PYPROJECT = os.path.join(os.path.dirname(SRC), "pyproject.toml")


def package_info(package_xml: str) -> dict[str, str]:
    """The setup() fields that package.xml holds.

    Parameters
    ----------
    package_xml : str
        Path of a package.xml (format 3).

    Returns
    -------
    dict
        ``name``, ``version``, ``description``, ``maintainer``, ``maintainer_email``.
    """
    root = ET.parse(package_xml).getroot()
    maintainer = root.find("maintainer")
    return {"name": root.findtext("name").strip(),
            "version": root.findtext("version").strip(),
            "description": " ".join(root.findtext("description").split()),
            "maintainer": maintainer.text.strip(),
            "maintainer_email": maintainer.get("email", "")}


def console_scripts(package: str, pyproject: str = PYPROJECT) -> list[str]:
    """The package's console scripts, ``name = module:function``, from pyproject.toml.

    Parameters
    ----------
    package : str
        The package's name; a script belongs to it when its target is in it.
    pyproject : str
        Path of the repository's pyproject.toml.

    Returns
    -------
    list of str
        Entry-point lines, sorted by script name.
    """
    with open(pyproject, "rb") as f:
        scripts = tomllib.load(f)["project"]["scripts"]
    return [f"{name} = {target}" for name, target in sorted(scripts.items())
            if target.startswith(package + ".")]


def package_setup(setup_py: str, extra_data_files: tuple[tuple[str, list[str]], ...] = ()) -> None:
    """Run setuptools' setup() for the package whose setup.py is ``setup_py``.

    Parameters
    ----------
    setup_py : str
        The calling setup.py's ``__file__``; colcon runs it from the package folder, so
        data file paths are relative to that folder.
    extra_data_files : tuple of (str, list of str)
        More ``data_files`` entries (install folder, source paths relative to the package
        folder), after the ament index marker and package.xml.
    """
    from setuptools import find_packages, setup

    here = os.path.dirname(os.path.abspath(setup_py))
    info = package_info(os.path.join(here, "package.xml"))
    name = info["name"]
    setup(
        **info,
        packages=find_packages(include=[name, name + ".*"]),
        data_files=[
            ("share/ament_index/resource_index/packages", ["resource/" + name]),
            ("share/" + name, ["package.xml"]),
            *extra_data_files,
        ],
        install_requires=["setuptools"],
        zip_safe=True,
        entry_points={"console_scripts": console_scripts(name)},
    )
