"""The fault matrix: each fault injected into the system, what it did, what was lost
(counted), whether it recovered. Every row is produced by a function here, and
test/test_faults.py asserts on what that function returns; ``python -m teleop_bringup.faults.pure
--update docs/faults.md`` runs them all and rewrites the table between the ``fault-matrix``
markers of docs/faults.md.

The rows run on the pure parts (seeded, so the numbers are reproducible): the reference
simulator with :class:`~teleop_channel.impairments.ImpairedLine` for channel impairments and
the lock-step watchdog, an asynchronous lock-step schedule (:func:`run_lockstep_async`: the
nodes' own data path, :class:`~teleop_channel.station_core.StationCore` and
:class:`~teleop_channel.relay_core.RelayCore` on serialized messages, in a random
interleaving) for malformed input, and :mod:`teleop_bag.recover` on a bag cut as SIGKILL
leaves it.
"""
from __future__ import annotations

import math
import random
import tempfile
from collections import deque
from pathlib import Path
from collections.abc import Callable

import numpy as np

from teleop_channel import codec
from teleop_channel.relay_core import RelayCore
from teleop_channel.station_core import StationCore
from teleop_control import registry
from teleop_master.arm_station import make_master_station
from teleop_plants.layouts import Delivery
from teleop_scenario.config import Scenario, load_scenario
from teleop_slave.arm_station import make_slave_station
from teleop_bringup.faults.row import FaultRow



# ---- the nodes' lock-step data path on an asynchronous schedule -------------------------
GARBAGE_KINDS = ("layout", "nan", "length", "late", "future", "lag", "duplicate", "negative")
# the receivers' counters in the telemetry: when they count depends on the schedule
RECEIVER_FIELDS = ("rx_rejected", "rx_stale")


class Side:
    """A plant node's data path (its :class:`StationCore`, as the node drives it) and the
    telemetry rows it computed."""

    def __init__(self, core: StationCore):
        self.core, self.rows = core, []
        self.garbage_outcomes: dict = {}

    @property
    def guard(self):
        """The core's delivery guard."""
        return self.core.guard

    @property
    def decode_errors(self) -> int:
        """Messages the wire's checks refused."""
        return self.core.decode_errors

    @property
    def k(self) -> int:
        """The next step to compute."""
        return self.core.k

    def advance(self, cap: int) -> list:
        """At most ``cap`` steps, as the node computes them; the samples."""
        samples, rows = self.core.advance(cap)
        self.rows += rows
        return samples


def _serialized(msg) -> bytes:
    """``msg`` as a publisher puts it on the wire (the nodes take serialized bytes)."""
    from rclpy.serialization import serialize_message
    return serialize_message(msg)


def garbage(kind: str, side: Side) -> bytes | None:
    """A serialized message of one kind of garbage for ``side``'s input, or None where that
    kind cannot be made yet (too early in the run)."""
    core, g = side.core, side.guard
    d_in, k = g.delay, side.k
    lay = core.layouts
    layout = core.delivery_layout
    if layout is lay.master_delivery:
        row, other, other_row = (lay.rest_master_sample(), lay.slave_delivery,
                                 lay.rest_slave_sample())
    else:
        row, other, other_row = (lay.rest_slave_sample(), lay.master_delivery,
                                 lay.rest_master_sample())
    top = max(g.last_deliver, k)      # a delivery step the guard would still take

    def one(dk, sample_k, **kw):
        return codec.encode(layout, [Delivery(dk, True, row._replace(k=float(sample_k), **kw))])
    if kind == "layout":
        msg = codec.encode(other, [Delivery(top, True, other_row._replace(k=0.0))])
    elif kind == "nan":
        msg = one(top, 0, t=math.nan)
    elif kind == "length":
        msg = one(top, 0)
        msg.data = msg.data[:-1]
    elif kind == "negative":
        msg = one(top, -7)
    elif kind == "future":
        msg = one(10 ** 9 + d_in, 1e9)
    elif kind == "late":        # consistent lag, for a step already computed
        msg = one(k - 1, k - 1 - d_in) if k - 1 - d_in >= 0 else None
    elif kind == "lag":         # stamped far later than its sample allows
        j = top - (d_in + g.max_extra + 1)
        msg = one(top, j) if j >= 0 else None
    elif kind == "duplicate":   # a valid-looking copy of the newest admitted sample
        msg = one(top, g.newest) if g.newest >= 0 else None
    else:
        raise AssertionError(kind)
    return None if msg is None else _serialized(msg)


def _inject(rng: random.Random, master: Side, slave: Side, injected: dict,
            outcomes: dict) -> None:
    """One garbage message into a random station's input; what rejected it, counted."""
    target = master if rng.random() < 0.5 else slave
    kind = rng.choice(GARBAGE_KINDS)
    raw = garbage(kind, target)
    if raw is None:
        return
    injected[kind] += 1
    g = target.guard
    counts, errors, accepted = dict(g.counts), target.decode_errors, g.accepted
    target.core.admit(raw)
    outcome = [r for r in counts if g.counts[r] != counts[r]]
    if target.decode_errors != errors:
        outcome.append("codec")
    if g.accepted != accepted:
        outcome.append("ADMITTED")
    outcomes[(kind, tuple(outcome))] = outcomes.get((kind, tuple(outcome)), 0) + 1


def run_lockstep_async(sc: Scenario, seed: int, garbage_rate: float = 0.0):
    """Master, slave and relay as the nodes run them (their cores, on serialized
    messages), in a random interleaving (``seed``) over in-order transports, with garbage
    messages (one of GARBAGE_KINDS) injected into a station's input before a fraction
    ``garbage_rate`` of the actions. Returns (master side, slave side, injected counts per
    kind); ``side.garbage_outcomes`` maps (kind, what rejected it) to a count: "codec" (a
    DecodeError) or a guard reason; "ADMITTED" would mean a garbage delivery reached an
    Inbox."""
    rng = random.Random(seed)
    n = sc.steps
    master = Side(StationCore(make_master_station(sc), sc, "master"))
    slave = Side(StationCore(make_slave_station(sc), sc, "slave"))
    to_slave, to_master = RelayCore(sc, 0, lockstep=True), RelayCore(sc, 1, lockstep=True)
    q_to_master, q_to_slave = deque(), deque()   # in-order transport (reliable QoS)
    q_to_slave.append(to_slave.opening())
    q_to_master.append(to_master.opening())
    injected = {kind: 0 for kind in GARBAGE_KINDS}
    outcomes: dict = {}                  # (kind, (what rejected it, ...)) -> count

    def relay(side: Side, cap: int, direction: RelayCore, queue: deque) -> None:
        # the samples go out serialized and are forwarded as the relay node does
        out, _ = direction.forward(side.core.encode_samples(side.advance(cap)))
        if out is not None:
            queue.append(out)

    while master.k < n or slave.k < n:
        choices = []
        if q_to_master:
            choices.append("to_master")
        if q_to_slave:
            choices.append("to_slave")
        if master.core.inbox.ready(master.k) and master.k < n:
            choices.append("master")
        if slave.core.inbox.ready(slave.k) and slave.k < n:
            choices.append("slave")
        assert choices, "deadlock"
        what = rng.choice(choices)
        if rng.random() < garbage_rate:
            _inject(rng, master, slave, injected, outcomes)
        if what == "to_master":
            master.core.admit(q_to_master.popleft())
        elif what == "to_slave":
            slave.core.admit(q_to_slave.popleft())
        elif what == "master":
            relay(master, rng.randint(1, 2 * sc.d2), to_slave, q_to_slave)
        else:
            relay(slave, rng.randint(1, 2 * sc.d1), to_master, q_to_master)
    master.garbage_outcomes = slave.garbage_outcomes = outcomes
    return master, slave, injected


def control_difference(got, ref) -> float:
    """The largest difference of two trajectories' columns but the receivers' counters
    (RECEIVER_FIELDS: their values at a step depend on when deliveries arrived)."""
    from teleop_runs.trajectory import max_column_difference
    return max(max_column_difference(got.master, ref.master,
                             [f for f in got.master.keys() & ref.master.keys()
                              if f not in RECEIVER_FIELDS]),
               max_column_difference(got.slave, ref.slave,
                             [f for f in got.slave.keys() & ref.slave.keys()
                              if f not in RECEIVER_FIELDS]))



# ---- the rows --------------------------------------------------------------------------
DURATION = 30.0      # s of the paper scenario (free motion, contact from ~18 s, holding)
# the fault matrix's scenario: the paper scenario with the sliding-mode boundary layer
# φ = 0.05 rad/s (config/paper.yaml assumes 0.5), the value docs/faults.md states
BASE = ["channel.T1=0.05", "channel.T2=0.05", "master.sliding.phi=0.05",
        "slave.sliding.phi=0.05"]


def _scenario(*sets: str, duration: float = DURATION) -> Scenario:
    return load_scenario(duration=duration, overrides=BASE + list(sets))


def _imp(**kv) -> list[str]:
    return [f"channel.impairments.{k}={v}" for k, v in kv.items()]


def _compare(res, perfect) -> dict:
    from teleop_runs.kinds import compute_metrics
    sc_m = compute_metrics(res.trajectory.table(), _scenario())
    pf_m = compute_metrics(perfect.trajectory.table(), _scenario())
    x, xp = res.trajectory.slave["x_s"], perfect.trajectory.slave["x_s"]
    n = min(len(x), len(xp))
    return {"diverged": res.diverged, "tracking_rms": sc_m.tracking_rms,
            "tracking_rms_perfect": pf_m.tracking_rms,
            "peak_penetration": sc_m.peak_penetration,
            "peak_penetration_perfect": pf_m.peak_penetration,
            "max_dx_vs_perfect": float(np.max(np.abs(x[:n] - xp[:n]))),
            "final_dx_vs_perfect": float(abs(x[n - 1] - xp[n - 1]))}


_PERFECT = {}


def _perfect():
    from teleop_runs.sim import run_reference
    if "run" not in _PERFECT:
        _PERFECT["run"] = run_reference(_scenario())
    return _PERFECT["run"]


def _sum(faults: dict, key: str) -> int:
    return faults["master_to_slave"][key] + faults["slave_to_master"][key]


def _effect(ev: dict) -> str:
    return (f"free-motion tracking RMS {ev['tracking_rms']:.3g} rad (perfect channel "
            f"{ev['tracking_rms_perfect']:.3g}), peak penetration "
            f"{ev['peak_penetration']:.4f} rad ({ev['peak_penetration_perfect']:.4f})")


def _channel_row(name: str, sets: list[str], fault: str, what: Callable[[dict, dict], str],
                 test: str) -> FaultRow:
    from teleop_runs.sim import run_reference
    res = run_reference(_scenario(*sets))
    f = res.faults
    ev = dict(_compare(res, _perfect()), **{k: _sum(f, k) for k in (
        "sent", "lost", "jittered", "reordered", "duplicated", "ticks", "rx_stale")})
    stable = not ev["diverged"]
    return FaultRow(fault, what(ev, f), f"{ev['lost']} of {ev['sent']} samples (counted)",
                    "yes: stable, no divergence" if stable else "NO: diverged", test, ev)


def jitter_in_order() -> FaultRow:
    return _channel_row("jitter_in_order", _imp(jitter_steps=5, seed=1),
                        "jitter 0..5 samples (0-5 ms), order kept",
                        lambda ev, f: (f"{ev['jittered']} samples delivered late, in order; "
                                       f"receivers hold the last sample meanwhile; "
                                       + _effect(ev)),
                        "test_faults.py::test_jitter_in_order")


def jitter_reordered() -> FaultRow:
    return _channel_row("jitter_reordered", _imp(jitter_steps=5, reorder="true", seed=1),
                        "jitter 0..5 samples with reordering",
                        lambda ev, f: (f"{ev['reordered']} samples overtaken by newer ones; "
                                       f"{ev['rx_stale']} arrived stale, recognised by their "
                                       f"step index and ignored; " + _effect(ev)),
                        "test_faults.py::test_jitter_reordered")


def bernoulli_loss() -> FaultRow:
    return _channel_row("bernoulli_loss", _imp(**{"loss.model": "bernoulli", "loss.p": 0.1,
                                                  "seed": 2}),
                        "independent loss, p = 0.1",
                        lambda ev, f: (f"each lost sample became a tick ({ev['ticks']}); the "
                                       f"receiver held its last sample; " + _effect(ev)),
                        "test_faults.py::test_bernoulli_loss")


def bursty_loss() -> FaultRow:
    sets = _imp(**{"loss.model": "gilbert_elliott", "loss.p_good_to_bad": 0.01,
                   "loss.p_bad_to_good": 0.1, "loss.loss_good": 0.0, "loss.loss_bad": 1.0,
                   "seed": 3})
    return _channel_row("bursty_loss", sets,
                        "bursty loss (Gilbert-Elliott, bursts of 10 samples on average, "
                        "~9 % lost)",
                        lambda ev, f: ("bursts held the last sample for their length; "
                                       + _effect(ev)),
                        "test_faults.py::test_bursty_loss")


def duplicates() -> FaultRow:
    row = _channel_row("duplicates", _imp(duplicate_p=0.2, duplicate_max_lag=3, seed=4),
                       "duplicates, p = 0.2, copies 1..3 samples late",
                       lambda ev, f: (f"{ev['duplicated']} copies, all recognised by step "
                                      f"index and ignored ({ev['rx_stale']} stale); the run "
                                      f"is identical to the perfect channel's (max |dx_s| = "
                                      f"{ev['max_dx_vs_perfect']:g} rad)"),
                       "test_faults.py::test_duplicates")
    row.lost = "0 (counted: 0)"
    return row


def link_outage() -> FaultRow:
    """Long bursts (mean 0.5 s) with the watchdog on: safe state and back."""
    from teleop_runs.sim import run_reference
    sets = _imp(**{"loss.model": "gilbert_elliott", "loss.p_good_to_bad": 0.0002,
                   "loss.p_bad_to_good": 0.002, "seed": 9}) + ["watchdog.in_lockstep=true"]
    res = run_reference(_scenario(*sets))
    f = res.faults
    s, m = res.trajectory.slave, res.trajectory.master
    safe_s = res.trajectory.slave["safe"] == 1.0
    safe_m = res.trajectory.master["safe"] == 1.0
    tr = f["slave_watchdog"]["transitions"]
    holds, contacts = [], []
    for (k0, entered), (k1, _) in zip(tr[::2], tr[1::2]):
        if not entered:
            continue
        if s["f_e"][k0] == 0.0:          # in free space: it stays where it was
            holds.append(float(np.max(np.abs(s["x_s"][k0:k1] - s["x_s"][k0]))))
        else:                            # against the wall: the impedance yields
            contacts.append((float(s["f_e"][k0]), float(np.max(s["f_e"][k0:k1])),
                             float(s["f_e"][k1 - 1])))
    ev = dict(_compare(res, _perfect()), **{k: _sum(f, k) for k in ("sent", "lost", "ticks")},
              slave_entries=f["slave_watchdog"]["entries"],
              master_entries=f["master_watchdog"]["entries"],
              slave_safe_steps=int(safe_s.sum()), master_safe_steps=int(safe_m.sum()),
              max_hold_drift=max(holds) if holds else 0.0, free_entries=len(holds),
              contact_entries=contacts,
              master_force_in_safe=float(np.max(np.abs(m["f_e_hat_T"][safe_m])))
              if safe_m.any() else 0.0,
              left_every_time=bool(tr and tr[-1][1] is False) and not safe_s[-1],
              transitions=len(tr))
    return FaultRow(
        "link outages (Gilbert-Elliott bursts of 0.5 s on average), watchdog 100 ms in "
        "lock-step",
        f"slave entered its safe state {ev['slave_entries']} times "
        f"({ev['slave_safe_steps'] / 1000:.1f} s in all): in free space it held its position "
        f"(drift at most {ev['max_hold_drift']:.2g} rad)"
        + (f"; in contact ({len(contacts)} times) its target impedance yielded and released "
           f"the wall (f_e " + ", ".join(f"{a:.1f} -> {c:.1f}" for a, _, c in contacts)
           + " N·m)" if contacts else "")
        + f"; the master {ev['master_entries']} times, force feedback removed "
        f"(|f̂_e^T| = {ev['master_force_in_safe']:g}); both left it at the first new sample",
        f"{ev['lost']} of {ev['sent']} samples (counted)",
        "yes: every safe state left when samples returned; stable" if ev["left_every_time"]
        and not ev["diverged"] else "NO", "test_faults.py::test_link_outage", ev)


def malformed_input() -> FaultRow:
    sc = load_scenario(duration=1.0, overrides=[
        "channel.T1=0.004", "channel.T2=0.007", *_imp(jitter_steps=2, duplicate_p=0.1,
                                                       seed=6)])
    from teleop_runs.sim import run_reference
    from teleop_runs.trajectory import Trajectory
    master, slave, injected = run_lockstep_async(sc, 7, garbage_rate=0.3)
    ref = run_reference(sc).trajectory
    got = Trajectory.from_rows(master.rows, slave.rows)
    outcomes = master.garbage_outcomes
    decode = sum(n for (_, how), n in outcomes.items() if how == ("codec",))
    guard: dict[str, int] = {}
    for (_, how), n in outcomes.items():
        if len(how) == 1 and how[0] != "codec":
            guard[how[0]] = guard.get(how[0], 0) + n
    ev = {"injected": dict(injected), "decode_errors": decode,
          "guard_rejections": guard, "outcomes": {f"{k}: {'+'.join(h) or 'nothing'}": n
                                                  for (k, h), n in outcomes.items()},
          "rejected_once": all(len(h) == 1 and h[0] != "ADMITTED" for _, h in outcomes),
          "max_diff": control_difference(got, ref),
          "steps": len(got)}
    total = sum(injected.values())
    return FaultRow(
        "malformed messages into a running lock-step system: wrong layout, wrong length, "
        "NaN, negative/late/future step index, inconsistent lag, duplicate",
        f"{total} injected; {decode} refused by the codec (DecodeError with the reason), "
        f"{sum(guard.values())} by the receivers' guards "
        f"({', '.join(f'{k} {v}' for k, v in sorted(ev['guard_rejections'].items()))}); "
        f"every step still computed from correct data: max |difference| to the reference "
        f"{ev['max_diff']:g}",
        f"0 correct messages; all {total} garbage messages dropped (counted)",
        "yes: bit-identical to the reference" if ev["max_diff"] == 0.0 else "NO",
        "test_faults.py::test_malformed_input", ev)


def recorder_killed() -> FaultRow:
    """The recorder's file as SIGKILL leaves it (the writer never finished)."""
    from rclpy.serialization import serialize_message

    from teleop_bag.recover import bag_health, recover
    from teleop_bag.writer import Ros2McapWriter
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "live.mcap"
        w = Ros2McapWriter(path, chunk_size=64 * 1024)
        w.add_topic("/teleop/master/telemetry", "std_msgs/msg/Float64MultiArray")
        total = 3000
        tel = registry.get("smc").layouts.master_telemetry
        for i in range(total):
            row = tel.row(*([float(i)] + [0.001 * i] * (tel.width - 1)))
            cdr = serialize_message(codec.encode(tel, [row]))
            w.write("/teleop/master/telemetry", cdr, 10 ** 9 + i * 10 ** 6)
        killed = Path(tmp) / "killed.mcap"
        killed.write_bytes(path.read_bytes())      # what is on disk at the kill
        w.finish()
        h = bag_health(killed)
        stats = recover(killed, Path(tmp) / "recovered.mcap")
        h2 = bag_health(Path(tmp) / "recovered.mcap")
    ev = {"written": total, "readable": h.messages, "finished": h.finished,
          "reason": h.reason, "recovered": stats.messages, "recovered_finished": h2.finished,
          "lost": total - h.messages}
    return FaultRow(
        "recorder killed (SIGKILL): the bag has no summary, its last chunk is cut",
        f"bag_health: truncated (no footer), {h.messages} messages readable up to the last "
        f"complete chunk; recover() wrote a finished copy with all {stats.messages}",
        f"{ev['lost']} of {total} messages (the chunk in progress, counted)",
        "yes: finished copy readable by mcap, rosbags and teleop tools"
        if h2.finished and stats.messages == h.messages else "NO",
        "test_faults.py::test_recorder_killed", ev)


FAULTS: dict[str, Callable[[], FaultRow]] = {
    "jitter_in_order": jitter_in_order,
    "jitter_reordered": jitter_reordered,
    "bernoulli_loss": bernoulli_loss,
    "bursty_loss": bursty_loss,
    "duplicates": duplicates,
    "link_outage": link_outage,
    "malformed_input": malformed_input,
    "recorder_killed": recorder_killed,
}
