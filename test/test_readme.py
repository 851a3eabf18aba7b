"""The README states the two commands and every command; docs/interfaces.md is the code's."""
from __future__ import annotations

import sys
import tomllib
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
README = REPO / "README.md"
sys.path.insert(0, str(REPO / "tools"))

import interface_doc  # noqa: E402  (tools/interface_doc.py)


def test_readme_has_the_two_commands():
    text = README.read_text()
    assert "make demo" in text and "make test" in text


def test_readme_lists_every_console_script():
    with open(REPO / "pyproject.toml", "rb") as f:
        scripts = tomllib.load(f)["project"]["scripts"]
    text = README.read_text()
    missing = [name for name in scripts if f"`{name}" not in text]
    assert not missing, f"README's commands table lacks {missing}"


def test_readme_links_the_interface_document():
    assert "docs/interfaces.md" in README.read_text()


def test_interface_document_is_current():
    assert interface_doc.DOC.read_text() == interface_doc.document(), (
        "docs/interfaces.md is stale: run `.venv/bin/python tools/interface_doc.py`")
