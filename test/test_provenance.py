"""No stale document: every generated document's provenance record (teleop_analysis.provenance)
names the scenario it was computed from; a committed document whose recorded scenario hash
differs from the config files as they are now fails here. Documents without a record (written
before the records existed) are not checked: regenerate them with `make docs`."""
from __future__ import annotations

import json
import shutil
import time
from pathlib import Path

from teleop_analysis import provenance

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = [ROOT / "docs" / "report"]


def test_committed_documents_match_the_current_scenario_files():
    for folder in FOLDERS:
        assert provenance.stale(folder, ROOT) == [], (
            f"{folder}: regenerate with `make docs` (the scenario changed since)")


def test_a_changed_parameter_makes_the_document_stale(tmp_path):
    cfg = tmp_path / "paper.yaml"
    shutil.copy(ROOT / "config" / "paper.yaml", cfg)
    docs = tmp_path / "docs"
    docs.mkdir()
    since = time.time() - 1.0
    (docs / "DOC.md").write_text("# a document\n")
    (docs / "sub").mkdir()
    (docs / "sub" / "table.csv").write_text("a,b\n1,2\n")
    names = provenance.stamp_written(docs, since, [cfg], "teleop-report --out docs")
    assert names == ["DOC.md", "sub/table.csv"]
    rec = json.loads((docs / provenance.RECORD).read_text())
    assert rec["DOC.md"]["command"] == "teleop-report --out docs"
    assert rec["DOC.md"]["code_sha256"] == provenance.code_sha256()
    assert provenance.stale(docs, tmp_path) == []
    text = cfg.read_text()
    assert "k_w: 1000.0" in text
    cfg.write_text(text.replace("k_w: 1000.0", "k_w: 1001.0"))      # one parameter changes
    assert provenance.stale(docs, tmp_path) == [f"DOC.md: {cfg}", f"sub/table.csv: {cfg}"]
    cfg.write_text(text + "\n# a comment changes no value\n")
    assert provenance.stale(docs, tmp_path) == []
