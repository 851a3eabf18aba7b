"""RelayCore, the one data path of a channel direction (ROS-free): a batch forwarded at once
is byte for byte what row-by-row forwarding sends; impaired forwarding is the delay line's;
refused samples are counted; real time releases each sample at its stamp + T."""
from __future__ import annotations

import pytest

from teleop_channel.impairments import ImpairedLine, impairment_params
from teleop_channel.relay_core import RelayCore
from teleop_channel.wire import wire_decode, wire_encode_rows
from teleop_plants.layouts import Delivery
from teleop_scenario.config import load_scenario

SETS = ["channel.T1=0.004", "channel.T2=0.007"]
IMPAIRED = ["channel.impairments.jitter_steps=3", "channel.impairments.reorder=true",
            "channel.impairments.duplicate_p=0.2", "channel.impairments.loss.model=bernoulli",
            "channel.impairments.loss.p=0.1", "channel.impairments.seed=5"]


def samples(core: RelayCore, ks, **kw):
    return [core.rest._replace(k=float(k), **kw) for k in ks]


def test_a_batch_is_forwarded_as_row_by_row_would_send_it():
    sc = load_scenario(duration=0.1, overrides=SETS)
    fast, rows = RelayCore(sc, 1, lockstep=True), RelayCore(sc, 1, lockstep=True)
    assert fast.opening() == wire_encode_rows(fast.out_layout, rows.opening_rows())
    for first in (0, 4, 8):
        batch = samples(fast, range(first, first + (4 if first < 8 else 1)))
        out, n = fast.forward(wire_encode_rows(fast.in_layout, batch))
        assert n == len(batch)
        assert out == wire_encode_rows(rows.out_layout, rows.send(batch))
        assert [d.deliver_k for d in wire_decode(fast.out_layout, out)] == [
            int(s.k) + sc.d2 for s in batch]
    assert fast.stats() == rows.stats() == (9.0, 9.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert fast.last_k == rows.last_k == 8


def test_impaired_forwarding_is_the_delay_lines():
    sc = load_scenario(duration=0.1, overrides=SETS + IMPAIRED)
    core = RelayCore(sc, 0, lockstep=True)
    line = ImpairedLine(sc.d1, impairment_params(sc), 0, core.rest)
    got, want = [], []
    for first in range(0, 60, 6):
        batch = samples(core, range(first, first + 6))
        out, n = core.forward(wire_encode_rows(core.in_layout, batch))
        assert n == 6
        got += wire_decode(core.out_layout, out) if out is not None else []
        want += [d for s in batch for d in line.send(s)]
    assert got == want and core.counts.lost == line.counts.lost > 0
    assert core.forwarded == sum(d.valid for d in want)


def test_stale_duplicate_and_malformed_samples_are_refused_and_counted():
    sc = load_scenario(duration=0.1, overrides=SETS)
    core = RelayCore(sc, 0, lockstep=True, run_id="r")
    raw = wire_encode_rows(core.in_layout, samples(core, range(3)), "r")
    assert core.forward(raw)[1] == 3
    assert core.forward(raw) == (None, 0)                      # the same message again
    assert core.guard.counts == {"stale": 2, "duplicate": 1, "future": 0}
    assert core.forward(wire_encode_rows(core.in_layout, samples(core, [5]), "r")) == (None, 0)
    assert core.guard.counts["future"] == 1                    # 3 and 4 are missing
    bad = wire_encode_rows(core.in_layout, samples(core, [3], x_m=float("inf")), "r")
    assert core.forward(bad) == (None, 0) and core.rejected == 1
    theirs = wire_encode_rows(core.in_layout, samples(core, [3]), "other")
    assert core.forward(theirs) == (None, 0) and core.foreign == 1
    assert core.stats()[-1] == 5.0 and core.received == 3      # 1 malformed + 4 refused


def test_real_time_releases_each_sample_at_its_stamp_plus_t():
    sc = load_scenario(duration=0.1, overrides=SETS)
    core = RelayCore(sc, 0, lockstep=False)
    t1 = sc.values["channel"]["T1"]
    raw = wire_encode_rows(core.in_layout, [
        s._replace(stamp=10.0 + s.k * 1e-3) for s in samples(core, range(3))])
    admitted = core.admit(raw)
    assert len(admitted) == 3
    core.queue(admitted, arrival=10.001)
    assert core.next_release() == pytest.approx(10.0 + t1)
    assert core.release(10.0 + t1 - 1e-6) == (None, 0)
    out, n = core.release(10.0 + t1 + 1e-3 + 1e-9)
    assert n == 2 and core.forwarded == 2
    assert wire_decode(core.out_layout, out) == [Delivery(-1, True, s) for s in admitted[:2]]
    assert core.admit(raw) == [] and core.guard.counts["duplicate"] == 1
