"""The criterion of the paper's n-DOF statement on the arms, and its sentences (pure).

One criterion (:func:`checks`), fixed before the runs and applied to every arm run the
documents state a result for (the nominal runs of the verdict, Table 2's cases, the φ
sweep): the run stays *bounded* (teleop_runs.criteria), keeps *sustained contact* in the
held-contact window (teleop_runs.phases), its tip-force estimation RMS error is at most
:data:`FORCE_LIMIT` of the held normal force in the held window and in the contact-onset
window, the tips track within :data:`TRACK_LIMIT` RMS in free motion, the slave penetrates
the wall at most :data:`PENETRATION_LIMIT`, and (a distributed run) it equals the
reference simulator bit for bit. Every number in a sentence here is computed from the
metrics it is given.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from teleop_runs.criteria import CRITERIA, relative_to_held

FORCE_LIMIT = CRITERIA.estimation          # tip-force RMS error / held normal force
TRACK_LIMIT = CRITERIA.arm_tracking        # m, free-motion tip tracking RMS
PENETRATION_LIMIT = CRITERIA.arm_penetration   # m


@dataclass(frozen=True)
class Check:
    """One item of the criterion: its label, whether it passes, the measured value."""

    label: str
    ok: bool
    measured: str


def pct(x: float) -> str:
    """A fraction as a percentage to three significant figures (9.98%: no rounding onto
    the 10 % limit)."""
    return f"{x * 100:.3g}%"


def checks(m, bit_exact: bool | None = None) -> list[Check]:
    """The criterion's items for one run's ArmMetrics ``m`` (``bit_exact`` None: a
    reference-simulator run, the item is left out)."""
    onset = relative_to_held(m.f_e_error_onset, m.hold_force_mean)
    held = relative_to_held(m.f_e_error_held, m.hold_force_mean)
    share = m.hold_contact_fraction
    why = "no contact" if not m.contact else "no held window"
    out = [Check("bounded", not m.diverged, "diverged" if m.diverged else "bounded"),
           Check("sustained contact", bool(m.sustained_contact),
                 why if share != share else f"{pct(share)} of the held window"),
           Check(f"held force error ≤ {FORCE_LIMIT:.0%}", held <= FORCE_LIMIT,
                 f"held force error {pct(held)}" if held == held else why),
           Check(f"onset force error ≤ {FORCE_LIMIT:.0%}", onset <= FORCE_LIMIT,
                 f"onset force error {pct(onset)}" if onset == onset else why),
           Check(f"free tracking ≤ {TRACK_LIMIT * 1e3:g} mm", m.task_tracking_rms <= TRACK_LIMIT,
                 f"tips {m.task_tracking_rms * 1e3:.3g} mm"),
           Check(f"penetration ≤ {PENETRATION_LIMIT * 1e3:g} mm",
                 m.peak_penetration <= PENETRATION_LIMIT,
                 f"penetration {m.peak_penetration * 1e3:.3f} mm")]
    if bit_exact is not None:
        out.append(Check("bit-exact", bool(bit_exact), "bit-exact" if bit_exact else "differs"))
    return out


def passes(m, bit_exact: bool | None = None) -> bool:
    """The run meets the criterion (False without metrics)."""
    return m is not None and all(c.ok for c in checks(m, bit_exact))


def check_row(m, bit_exact: bool | None = None) -> str:
    """'bounded ✓, ... (measured values)': one run's items as one line."""
    cs = checks(m, bit_exact)
    return (", ".join(f"{c.label} {'✓' if c.ok else '✗'}" for c in cs)
            + " (" + ", ".join(dict.fromkeys(c.measured for c in cs if not c.label.startswith(
                ("bounded", "bit-exact")))) + ")")


def missed(m, bit_exact: bool | None = None) -> list[Check]:
    return [c for c in checks(m, bit_exact) if not c.ok]


def outcome(controller: str, m, diverged_at: float | None, bit_exact=None,
            note: str = "") -> str:
    """One run's result in the criterion's words: 'smc meets the criterion', 'smc
    diverges at 0.757 s', 'smc stays bounded but misses onset force error ≤ 10 % (onset
    force error 54.0 %)'."""
    if diverged_at is not None:
        return f"{controller} diverges at {diverged_at:.3f} s"
    if m is None:
        return f"{controller} has no run ({note})"
    bad = missed(m, bit_exact)
    if not bad:
        return f"{controller} meets the criterion"
    if not m.contact and not m.diverged:
        return f"{controller} stays bounded but never touches the wall"
    return (f"{controller} stays bounded but misses " if not m.diverged
            else f"{controller} misses ") + "; ".join(
                f"{c.label} ({c.measured})" for c in bad if c.label != "bounded")


def set_text(values: Sequence[float]) -> str:
    """{0.2, 0.5}: a set of values as the sentences print them."""
    return "{" + ", ".join(f"{v:g}" for v in values) + "}"


def holds_for(phis: Sequence[float], ok: Sequence[bool], unit: str = "rad/s") -> str:
    """The verdict over a sweep: 'holds for every φ ∈ {...}', 'holds for φ ∈ {...} (not
    for φ ∈ {...})' or 'holds for no φ ∈ {...}' (ValueError on an empty sweep)."""
    if not phis:
        raise ValueError("an empty sweep")
    good = [p for p, k in zip(phis, ok) if k]
    bad = [p for p, k in zip(phis, ok) if not k]
    if not bad:
        return f"holds for every φ ∈ {set_text(good)} {unit}"
    if not good:
        return f"holds for no φ ∈ {set_text(bad)} {unit}"
    return (f"holds for φ ∈ {set_text(good)} {unit} (not for φ ∈ {set_text(bad)} {unit})")


def percent_range(values: Sequence[float]) -> str:
    """'8.7–10.8 %' of finite fractions ('n/a' if none)."""
    v = [x for x in values if x == x and math.isfinite(x)]
    if not v:
        return "n/a"
    lo, hi = min(v), max(v)
    return f"{lo:.1%}" if f"{lo:.1%}" == f"{hi:.1%}" else f"{lo * 100:.1f}–{hi:.1%}"
