"""The live rows of the fault matrix (docs/faults.md): faults injected into running nodes."""
from __future__ import annotations

import pytest

from teleop_bringup.faults import live as faults_live


@pytest.mark.slow
def test_impaired_nodes():
    ev = faults_live.impaired_nodes().evidence
    assert ev["max_diff"] == 0.0 and ev["lossless"]
    assert ev["m2s_lost"] + ev["s2m_lost"] == ev["sim_lost"] > 0
    assert ev["m2s_duplicated"] + ev["s2m_duplicated"] > 0
    assert ev["m2s_reordered"] + ev["s2m_reordered"] > 0
    assert ev["rx_stale"] > 0


@pytest.mark.slow
def test_garbage_live():
    ev = faults_live.garbage_live().evidence
    assert ev["injected"] >= 16
    assert ev["max_diff"] == 0.0 and ev["lossless"]
    assert ev["refused_stations"] > 0 and ev["refused_relay"] > 0
    assert ev["refused_stations"] + ev["refused_relay"] == ev["injected"]   # each one counted


@pytest.mark.slow
@pytest.mark.realtime_host
def test_realtime_link_stall():
    ev = faults_live.realtime_link_stall().evidence
    assert ev["status"] == 0
    for side in ("master", "slave"):
        assert ev[f"{side}_entries"] >= 1
        assert 0.05 < ev[f"{side}_safe_s"] < 2.0
        assert not ev[f"{side}_safe_at_end"]
    assert ev["master_fe_in_safe"] == 0.0
    assert ev["slave_drift"] < 0.05
    assert ev["logged"]


@pytest.mark.slow
def test_recorder_sigkill():
    ev = faults_live.recorder_sigkill().evidence
    assert ev["status"] != 0 and ev["named"]
    assert ev["truncated"] and ev["readable"] > 0
    assert ev["gap_s"] < 3.0                 # about a second (chunks closed every 1 s)
    assert ev["recovered"] == ev["readable"] and ev["recovered_finished"]
    assert ev["left"] == []


@pytest.mark.slow
def test_node_fails_at_start():
    ev = faults_live.node_fails_at_start().evidence
    assert ev["status"] == 2 and ev["named"]      # bad input
    assert ev["error_lines"] == 1
    assert ev["elapsed_s"] < 20.0
