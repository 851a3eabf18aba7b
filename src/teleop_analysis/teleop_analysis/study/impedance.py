"""The Z-width searches of a study point: the impedance the operator feels (the
transparency Bode, :func:`teleop_analysis.compare.bode.measure_bode`, in free space or in
held contact) and the stiffest wall the point holds (a bisection on log k_w judged by the
comparison's criterion, :func:`teleop_analysis.compare.measures.failure_mode`).

- :func:`free_space_impedance`: the Bode with the wall moved to :data:`FREE_SPACE_X_W` rad,
  out of the reach of any bounded run (|x| > 10 rad is divergence), so that the operator
  moves the master in free space: Z_t = F_h/V_m measured (H1, γ² per tone), beside the
  analytic h11 of the linear loop where the project has one (impedance, smc:
  :func:`teleop_analysis.report.transparency.analytic_for`; NaN for the others).
- :func:`wall_impedance`: the same Bode against the point's own wall (its k_w, b_w, x_w).
- :func:`max_wall_stiffness`: the largest k_w in [min, max] N·m/rad whose run passes the
  criterion (bounded, contact sustained in the held window and not oscillating), to
  ``resolution`` decades; it tries ``max`` first, then ``min``, then halves log k_w, and
  assumes the passing walls form one interval from ``min`` up (checked only at its points).

Each result is a flat mapping of numbers (NaN: no coherent tone) and strings, the columns
of the study's table (:data:`BODE_FIELDS`, :data:`KW_FIELDS`). Units: N·m·s/rad for
impedances, N·m/rad for k_w, Hz.
"""
from __future__ import annotations

import copy
import math
from typing import Any
from collections.abc import Mapping

import numpy as np

from teleop_scenario.config import apply_override, scenario_from_values
from teleop_runs.sim import run_reference

from teleop_analysis.compare.bode import HARMONICS, PERIOD, measure_bode
from teleop_analysis.compare.measures import failure_mode
from teleop_analysis.report.transparency import analytic_for

FREE_SPACE_X_W = 100.0          # rad: the wall of the free-space Bode, 50 x the path's level
TONES_HZ = tuple(k / PERIOD for k in HARMONICS)
TONE_FIELDS = tuple(f for hz in TONES_HZ for f in (f"abs_{hz:g}hz", f"coh_{hz:g}hz"))
BODE_FIELDS = ("in_contact", "coherent", "low_hz", "abs_low", "deg_low", "abs_min",
               "abs_min_hz", "ze_abs_low", "h11_abs_low", *TONE_FIELDS)
KW_FIELDS = ("ok_kw", "fail_kw", "fail_mode", "runs")


def _with(data: Mapping[str, Any], **items: float):
    d = copy.deepcopy(dict(data))
    for key, value in items.items():
        apply_override(d, key.replace("__", "."), value)
    return scenario_from_values(d)


def summarize(bode, analytic_h11=None) -> dict[str, Any]:
    """The table's fields of a measured Bode: per tone |Z_t| and γ²; over the coherent
    tones (γ² ≥ COHERENCE_MIN) the lowest one, |Z_t| and ∠Z_t (°) there, |Z_e| there, the
    analytic |h11| there (``analytic_h11(omega)``; None: NaN) and the smallest |Z_t|."""
    z, coh, ok = np.asarray(bode.z_t), np.asarray(bode.coherence), bode.coherent
    ok = ok & np.isfinite(z)
    out: dict[str, Any] = {"in_contact": bool(bode.in_contact), "coherent": int(ok.sum())}
    for hz, zi, ci in zip(TONES_HZ, z, coh):
        out[f"abs_{hz:g}hz"] = float(abs(zi))
        out[f"coh_{hz:g}hz"] = float(ci)
    nan = math.nan
    out.update(low_hz=nan, abs_low=nan, deg_low=nan, abs_min=nan, abs_min_hz=nan,
               ze_abs_low=nan, h11_abs_low=nan)
    if ok.any():
        i = int(np.flatnonzero(ok)[0])
        j = int(np.flatnonzero(ok)[np.argmin(np.abs(z[ok]))])
        out.update(low_hz=float(bode.hz[i]), abs_low=float(abs(z[i])),
                   deg_low=float(np.degrees(np.angle(z[i]))), abs_min=float(abs(z[j])),
                   abs_min_hz=float(bode.hz[j]), ze_abs_low=float(abs(bode.z_e[i])))
        if analytic_h11 is not None:
            out["h11_abs_low"] = float(abs(analytic_h11(2 * math.pi * bode.hz[i])))
    return out


def free_space_impedance(data: Mapping[str, Any]) -> dict[str, Any]:
    """The free-space Bode of the point (its wall moved to FREE_SPACE_X_W)."""
    scenario = _with(data, wall__x_w=FREE_SPACE_X_W)
    bode = measure_bode(scenario)
    try:
        analytic_for(scenario, "free_space", np.array([1.0]))
    except ValueError:                     # no linear two-port model of this controller
        h11 = None
    else:
        def h11(omega: float) -> complex:
            return complex(analytic_for(scenario, "free_space", np.array([omega]))[0])
    return summarize(bode, h11)


def wall_impedance(data: Mapping[str, Any]) -> dict[str, Any]:
    """The Bode of the point against its own wall, in held contact."""
    return summarize(measure_bode(_with(data)))


def _kw(log_k: float) -> float:
    return float(f"{10.0 ** log_k:.3g}")            # three significant figures


def max_wall_stiffness(data: Mapping[str, Any], params: Mapping[str, float]
                       ) -> dict[str, Any]:
    """The stiffest wall (N·m/rad) that passes the criterion, by bisection on log k_w."""
    seen: dict[float, str] = {}

    def failure(k: float) -> str:
        if k not in seen:
            sc = _with(data, wall__k_w=k)
            run = run_reference(sc)
            seen[k] = failure_mode(run.trajectory.table(), sc, run.diverged)
        return seen[k]
    lo_k, hi_k = float(params["min"]), float(params["max"])
    res = float(params["resolution"])
    if failure(hi_k) == "":
        return {"ok_kw": hi_k, "fail_kw": None, "fail_mode": "", "runs": len(seen)}
    if failure(lo_k) != "":
        return {"ok_kw": None, "fail_kw": lo_k, "fail_mode": seen[lo_k], "runs": len(seen)}
    lo, hi = math.log10(lo_k), math.log10(hi_k)
    while hi - lo > res:
        mid = (lo + hi) / 2
        k = _kw(mid)
        if k in (lo_k, hi_k):
            break
        if failure(k) == "":
            lo, lo_k = mid, k
        else:
            hi, hi_k = mid, k
    return {"ok_kw": lo_k, "fail_kw": hi_k, "fail_mode": seen[hi_k], "runs": len(seen)}
