"""The fault matrix of docs/faults.md: each row's run function, and what it must show."""
from __future__ import annotations

import pytest

from teleop_bringup.faults import matrix as fault_matrix

from teleop_bringup.faults import pure as faults


@pytest.fixture(scope="module")
def rows():
    cache = {}

    def get(name):
        if name not in cache:
            cache[name] = faults.FAULTS[name]()
        return cache[name]
    return get


# Free-motion tracking RMS (teleop_runs.phases' window) under jitter: the receivers hold a
# sample up to 5 steps old, which costs thousands of times the perfect channel's ~2e-7 rad
# (smc, phi = 0.05), yet stays within 0.05 % of the path's 2 rad motion. A run that
# oscillates or drifts is far above it.
TRACKING_BOUND = 1e-3     # rad


def test_jitter_in_order(rows):
    ev = rows("jitter_in_order").evidence
    assert ev["lost"] == ev["reordered"] == ev["duplicated"] == 0
    assert ev["jittered"] > 0.5 * ev["sent"]
    assert not ev["diverged"]
    assert ev["tracking_rms"] < TRACKING_BOUND
    assert ev["final_dx_vs_perfect"] < 0.01


def test_jitter_reordered(rows):
    ev = rows("jitter_reordered").evidence
    assert ev["lost"] == 0 and ev["reordered"] > 0.2 * ev["sent"]
    assert ev["rx_stale"] >= 0.9 * ev["reordered"]
    assert not ev["diverged"] and ev["tracking_rms"] < TRACKING_BOUND


def test_bernoulli_loss(rows):
    ev = rows("bernoulli_loss").evidence
    assert 0.08 * ev["sent"] < ev["lost"] < 0.12 * ev["sent"]
    assert ev["ticks"] == ev["lost"]                 # each loss became a tick
    assert not ev["diverged"] and ev["final_dx_vs_perfect"] < 0.01


def test_bursty_loss(rows):
    ev = rows("bursty_loss").evidence
    assert 0.06 * ev["sent"] < ev["lost"] < 0.12 * ev["sent"]
    assert not ev["diverged"] and ev["final_dx_vs_perfect"] < 0.01


def test_duplicates(rows):
    row = rows("duplicates")
    ev = row.evidence
    assert ev["lost"] == 0 and ev["duplicated"] > 0.15 * ev["sent"]
    assert ev["max_dx_vs_perfect"] == 0.0            # copies change nothing at all
    assert row.lost.startswith("0")


def test_link_outage(rows):
    row = rows("link_outage")
    ev = row.evidence
    assert ev["slave_entries"] >= 2 and ev["master_entries"] >= 2
    assert ev["free_entries"] >= 1 and ev["max_hold_drift"] < 0.01
    assert ev["contact_entries"] and all(end < 0.5 * start
                                         for start, _, end in ev["contact_entries"])
    assert ev["master_force_in_safe"] == 0.0
    assert ev["left_every_time"] and not ev["diverged"]
    assert row.recovered.startswith("yes")


def test_malformed_input(rows):
    row = rows("malformed_input")
    ev = row.evidence
    assert sum(ev["injected"].values()) > 100 and all(ev["injected"].values())
    assert ev["max_diff"] == 0.0
    assert ev["rejected_once"]                       # each by exactly one check
    assert ev["decode_errors"] == sum(ev["injected"][k] for k in
                                      ("layout", "nan", "length", "negative"))
    assert sum(ev["guard_rejections"].values()) == sum(
        ev["injected"][k] for k in ("late", "future", "lag", "duplicate"))
    assert ev["guard_rejections"]["future"] == ev["injected"]["future"]
    assert row.recovered.startswith("yes")


def test_recorder_killed(rows):
    row = rows("recorder_killed")
    ev = row.evidence
    assert not ev["finished"] and ev["reason"]
    assert 0 < ev["lost"] < 0.1 * ev["written"]
    assert ev["recovered"] == ev["readable"] and ev["recovered_finished"]


def test_the_table_lists_every_row(rows, tmp_path):
    doc = tmp_path / "faults.md"
    doc.write_text(f"# x\n\n{fault_matrix.BEGIN}\nold\n{fault_matrix.END}\n\nafter\n")
    picked = [rows(n) for n in ("duplicates", "recorder_killed")]
    assert fault_matrix.update(doc, picked)
    text = doc.read_text()
    assert text.startswith("# x\n") and text.endswith("\nafter\n") and "old" not in text
    assert text.count("\n| ") == 1 + len(picked) and "\n|---" in text
    assert not fault_matrix.update(doc, picked)            # already current
