"""The stability claim: Llewellyn's criterion for Table 1, as printed (eq. 36) and derived.

For each form (and, for the derived loop, each controller) at the scenario's delays: the
verdict, the conditions that fail, and the largest round-trip delay T1 + T2 (T1 = T2) the
criterion certifies, over the full band [10⁻³ rad/s, π/dt] and over :data:`LOW_BAND`, the
band of the paper's path. A certified delay is run in the time domain at the largest whole
number of samples it allows (T1 = T2 ≥ dt); a smaller one cannot be run by a sampled
channel. Pure: :mod:`teleop_analysis.llewellyn` on :class:`LoopModel`; no ROS.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..hybrid import LoopModel
from ..llewellyn import check, default_band, max_round_trip_delay

LOW_BAND = (1e-3, 1.0)      # rad/s: the minimum-jerk path's motion lies below ~1 rad/s
BANDS = ("full", "low")


@dataclass
class FormFinding:
    """One form of the criterion over one band."""

    form: str                      # printed | derived
    controller: str                # the derived loop's controller (printed: none)
    band_name: str                 # full | low
    band: tuple[float, float]      # rad/s
    round_trip: float              # s: the scenario's T1 + T2
    absolutely_stable: bool        # at the scenario's delays
    eta_min: float
    worst_omega: float             # rad/s
    re_h11_min: float
    re_h11_min_omega: float
    re_h22_min: float
    re_h22_min_omega: float
    failing: list[str]             # the conditions that fail at the scenario's delays
    max_round_trip: float          # s; 0.0 if it fails already without delay
    holds_without_delay: bool
    limiting: str                  # what fails just above the maximum
    runnable_ms: float | None      # the largest whole-sample T1 = T2 (ms) within it


def _failing(r) -> list[str]:
    out = []
    if not r.re_h11_nonnegative:
        out.append(f"Re h11 < 0 (min {r.re_h11_min:.3g} at {r.re_h11_min_omega:.3g} rad/s)")
    if not r.re_h22_nonnegative:
        out.append(f"Re h22 < 0 (min {r.re_h22_min:.3g} at {r.re_h22_min_omega:.3g} rad/s)")
    if not r.eta_at_least_one:
        out.append(f"η < 1 (min {r.eta_min:.3g} at {r.worst_omega:.3g} rad/s)")
    if not r.poles_ok:
        out.append(f"poles ({r.poles.detail})")
    return out


def runnable_delay_ms(max_round_trip: float, dt: float) -> float | None:
    """The largest T1 = T2 (ms), whole samples of dt, with T1 + T2 <= max_round_trip; None
    if even one sample each way is too long."""
    n = math.floor(max_round_trip / (2.0 * dt) * (1.0 + 1e-9))
    return n * dt * 1e3 if n >= 1 else None


def finding(model: LoopModel, form: str, band_name: str, points: int = 4000) -> FormFinding:
    band = default_band(model) if band_name == "full" else LOW_BAND
    r = check(model, form, band, points)
    md = max_round_trip_delay(model, form, band=band)
    return FormFinding(
        form, model.controller if form == "derived" else "", band_name, band,
        model.round_trip, r.absolutely_stable, r.eta_min, r.worst_omega, r.re_h11_min,
        r.re_h11_min_omega, r.re_h22_min, r.re_h22_min_omega, _failing(r),
        md.max_round_trip_delay, md.holds_without_delay, md.limiting,
        runnable_delay_ms(md.max_round_trip_delay, model.dt))


def analyse(scenario, controllers) -> list[FormFinding]:
    """The printed form once, the derived form per controller, over both bands."""
    from dataclasses import replace
    base = LoopModel.from_scenario(scenario)
    out = [finding(base, "printed", b) for b in BANDS]
    for ctrl in controllers:
        out += [finding(replace(base, controller=ctrl), "derived", b) for b in BANDS]
    return out


def delays_to_run(findings: list[FormFinding], controller: str) -> list[float]:
    """T1 = T2 (ms) to run in the time domain: each certified maximum (printed, and the
    derived form of CONTROLLER), in whole samples, over every band (sorted, unique)."""
    ds = {f.runnable_ms for f in findings
          if f.runnable_ms is not None and f.form in ("printed", "derived")
          and f.controller in ("", controller)}
    return sorted(ds)
