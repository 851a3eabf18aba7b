"""The committed documents agree with each other: one run, one number.

REPORT.md (docs/report/metrics.csv) and COMPARISON.md (docs/report/comparison/runs.csv) share
the nominal impedance and smc runs at T1 = T2 = 50 ms (the comparison's 100 ms round trip);
every metric both CSVs carry under the same name (teleop_runs.metrics.one_dof.COLUMNS) must be
the same number. Every generated document has a provenance record."""
from __future__ import annotations

import csv
import json
import math
from pathlib import Path

from teleop_analysis import provenance
from teleop_runs.metrics.one_dof import COLUMNS

ROOT = Path(__file__).resolve().parents[1]
REPORT = ROOT / "docs" / "report"
SHARED_RUNS = {("nominal", "impedance"): ("nominal_impedance_T50ms", "nominal_impedance_rt100ms"),
               ("nominal", "smc"): ("nominal_smc_T50ms", "nominal_smc_rt100ms")}
DOCUMENTS = ("REPORT.md", "COMPARISON.md", "NJOINT.md", "metrics.csv", "comparison/runs.csv")


def _rows(path: Path, key: str) -> dict[str, dict[str, str]]:
    with open(path, newline="") as fh:
        return {row[key]: row for row in csv.DictReader(fh)}


def _number(text: str) -> float:
    if text in ("", "nan"):
        return math.nan
    if text in ("True", "False"):
        return float(text == "True")
    return float(text)


def test_the_shared_runs_have_the_same_numbers_in_report_and_comparison():
    report = _rows(REPORT / "metrics.csv", "name")
    compare = _rows(REPORT / "comparison" / "runs.csv", "run")
    names = set(COLUMNS.values()) - {"diverged"}
    for (case, ctrl), (in_report, in_compare) in SHARED_RUNS.items():
        a, b = report[in_report], compare[in_compare]
        both = sorted(names & a.keys() & b.keys())
        assert len(both) >= 12, both          # the shared vocabulary is in both files
        for col in both:
            x, y = _number(a[col]), _number(b[col])
            assert (math.isnan(x) and math.isnan(y)) or x == y, (ctrl, col, a[col], b[col])


def test_every_generated_document_has_a_provenance_record():
    records = json.loads((REPORT / provenance.RECORD).read_text())
    for name in DOCUMENTS:
        assert name in records, name
        rec = records[name]
        assert rec["scenarios"] and rec["code_sha256"] and rec["command"], name


def test_the_2dof_section_of_the_report_is_njoint_md():
    """REPORT.md embeds the same 2-DOF section NJOINT.md is made of (one run, one text)."""
    njoint = (REPORT / "NJOINT.md").read_text()
    report = (REPORT / "REPORT.md").read_text()
    table = next(line for line in njoint.splitlines() if line.startswith("| impedance, nominal"))
    assert table in report
