"""The README states the two commands and its interface table is the code's."""
from __future__ import annotations

import re
from pathlib import Path

from teleop_bringup import interface_doc

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_has_the_two_commands():
    text = README.read_text()
    assert "make demo" in text and "make test" in text


def test_interface_table_is_current():
    text = README.read_text()
    block = re.search(re.escape(interface_doc.BEGIN) + r"\n(.*)\n" + re.escape(interface_doc.END),
                      text, re.S)
    assert block, "README lacks the interface-table markers"
    assert block.group(1) == interface_doc.table(), (
        "README's interface table is stale: run "
        "`.venv/bin/python -m teleop_bringup.interface_doc --update README.md`")
