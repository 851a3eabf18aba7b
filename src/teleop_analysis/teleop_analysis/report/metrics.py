"""The report's metrics: pure functions of a run's recorded table (numpy only).

``cols`` is the combined table of :mod:`teleop_runs.trajectory` (``t``, ``x_m``, ``v_m``,
``x_s``, ``v_s``, ``f_h``, ``f_e``, ...), as read from a bag; :class:`Setting` holds the few
scenario numbers the metrics need.

**Phase windows** are :func:`teleop_runs.phases.phase_windows` (free motion, contact
onset, held contact, release), the thresholds :data:`teleop_runs.criteria.CRITERIA`.

**Impedance residuals** I_m, I_s per window are RMS values of
:func:`teleop_runs.metrics.residuals.impedance_residuals`.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from collections.abc import Mapping

import numpy as np

from teleop_runs.kinds import compute_metrics
from teleop_runs.metrics.residuals import impedance_residuals
from teleop_runs.phases import PathTimes, Windows, contact_spans, phase_windows

from .text import ratio

WINDOWS = ("free_motion", "contact_onset", "held_contact", "release")
WINDOW_TITLES = {"free_motion": "free motion", "contact_onset": "contact onset",
                 "held_contact": "held contact", "release": "release"}
NAN = float("nan")


def rms(x: np.ndarray) -> float:
    """Root mean square over the finite entries; NaN if there are none."""
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    return float(np.sqrt(np.mean(np.square(x)))) if x.size else NAN


@dataclass(frozen=True)
class Setting:
    """The scenario numbers the metrics need (plain floats: no scenario object inside)."""

    dt: float
    d1: int                      # T1 in samples
    d2: int                      # T2 in samples
    kp: float
    kf: float
    x_w: float                   # rad
    t_rise: float                # s
    t_fall: float                # s
    master: tuple[float, float, float]   # m̄m, c̄m, k̄m
    slave: tuple[float, float, float]    # m̄s, c̄s, k̄s
    plateau: float               # s: t_rise + rise_time

    @classmethod
    def from_scenario(cls, sc) -> Setting:
        v = sc.values

        def imp(side: str) -> tuple[float, float, float]:
            i = v[side]["impedance"]
            return float(i["m_bar"]), float(i["c_bar"]), float(i["k_bar"])
        return cls(float(v["dt"]), sc.d1, sc.d2, float(v["scale"]["kp"]),
                   float(v["scale"]["kf"]), float(v["wall"]["x_w"]), float(v["path"]["t_rise"]),
                   float(v["path"]["t_fall"]), imp("master"), imp("slave"),
                   float(v["path"]["t_rise"]) + float(v["path"]["rise_time"]))

    @property
    def path(self) -> PathTimes:
        """The path's times of the phase windows."""
        return PathTimes(self.t_rise, self.plateau, self.t_fall)


def contact_events(t: np.ndarray, f_e: np.ndarray, x_s: np.ndarray, x_w: float,
                   w: Windows) -> dict[str, float]:
    """The report's own contact figures (the shared ones are
    :meth:`teleop_runs.metrics.one_dof.Metrics.columns`): re-contacts after the withdrawal,
    time out of contact after the first, peaks in the onset window, time in contact."""
    t, f_e, x_s = (np.asarray(a, float) for a in (t, f_e, x_s))
    dt = float(t[1] - t[0]) if len(t) > 1 else 0.0
    starts = [float(t[a]) for a, _ in contact_spans(f_e)]
    onset = w.mask("contact_onset", t)
    between = (t >= w.first_contact) & (t < w.hold_end)
    return {
        "release_recontacts": float(max(0, sum(s >= w.hold_end for s in starts))),
        "loss_of_contact_s": float(np.count_nonzero(between & (f_e <= 0.0)) * dt),
        "peak_force_onset_Nm": float(f_e[onset].max()) if onset.any() else NAN,
        "peak_penetration_onset_rad": (float(max(0.0, np.max(x_s[onset] - x_w)))
                                       if onset.any() else NAN),
        "time_in_contact_s": float(np.count_nonzero(f_e > 0.0) * dt),
        "held_force_Nm": w.held_force,
    }


@dataclass
class Reference:
    """The reference-case run of the same controller: its slave path and its windows."""

    x_s: np.ndarray
    windows: Windows


@dataclass
class RunMetrics:
    """A run's windows and its metrics by name (the names are the CSV columns)."""

    windows: Windows
    values: dict[str, float] = field(default_factory=dict)


def sliding_disturbance(cols: Mapping[str, np.ndarray], scenario) -> tuple[float, float]:
    """Peak |α(t)| of each side after the reaching time (N·m), from the recorded sliding
    variables: the closed loop on the surface is m ṡ + α + K_g sat(s/φ) = 0 (eqs. 28, 31),
    so α = −(m ṡ + K_g sat(s/φ)) with m the true inertia and ṡ the central difference of the
    recorded s (``numpy.gradient``); K_g = 0 for the impedance law (no switching term).
    (NaN, NaN) for a run without sliding variables."""
    if "s_m" not in cols or "s_s" not in cols:
        return NAN, NAN
    from teleop_runs.criteria import CRITERIA
    t = np.asarray(cols["t"], float)
    after = t > CRITERIA.reaching_time
    out = []
    for side, col in (("master", "s_m"), ("slave", "s_s")):
        v = scenario.values[side]
        m, phi = float(v["plant"]["m"]), float(v["sliding"]["phi"])
        k_g = float(v["sliding"]["k_g"]) if scenario.controller == "smc" else 0.0
        s = np.asarray(cols[col], float)
        alpha = -(m * np.gradient(s, scenario.dt) + k_g * np.clip(s / phi, -1.0, 1.0))
        out.append(float(np.max(np.abs(alpha[after]), initial=0.0)) if after.any() else NAN)
    return out[0], out[1]


def run_metrics(cols: Mapping[str, np.ndarray], scenario,
                reference: Reference | None = None, diverged: bool = False) -> RunMetrics:
    """Every metric of one run: the shared ones (:func:`teleop_runs.kinds.compute_metrics`,
    under :meth:`~teleop_runs.metrics.one_dof.Metrics.columns`' names, the same numbers as
    every other document), then the report's own (contact events, residuals per window, the
    relative estimation errors); with REFERENCE also the deviation of x_s from it per window
    (on the reference run's windows)."""
    st = Setting.from_scenario(scenario)
    t, f_e, x_s = (np.asarray(cols[c], float) for c in ("t", "f_e", "x_s"))
    w = phase_windows(t, f_e, st.path)
    out = compute_metrics(cols, scenario, diverged).columns()
    out.pop("diverged")
    out.update({"settled_at_s": w.settled_at, "hold_end_s": w.hold_end,
                "last_release_s": w.last_release})
    out.update(contact_events(t, f_e, x_s, st.x_w, w))
    i_m, i_s = impedance_residuals(cols, scenario)
    for name in WINDOWS:
        m = w.mask(name, t)
        out[f"{name}_duration_s"] = w.duration(name)
        out[f"impedance_residual_master_rms_{name}_Nm"] = rms(i_m[m])
        out[f"impedance_residual_slave_rms_{name}_Nm"] = rms(i_s[m])
    if reference is not None:
        n = min(len(x_s), len(reference.x_s))
        dev = x_s[:n] - np.asarray(reference.x_s[:n], float)
        for name in WINDOWS:
            out[f"x_s_deviation_{name}_rad"] = rms(dev[reference.windows.mask(name, t[:n])])
    out["peak_alpha_m_Nm"], out["peak_alpha_s_Nm"] = sliding_disturbance(cols, scenario)
    out["f_h_rms_Nm"], out["f_e_rms_Nm"] = rms(cols["f_h"]), rms(cols["f_e"])
    out["f_h_rel_error"] = ratio(out["f_h_rms_error_Nm"], out["f_h_rms_Nm"])
    out["f_e_rel_error"] = ratio(out["f_e_rms_error_Nm"], out["f_e_rms_Nm"])
    return RunMetrics(w, out)


def peak_deviation(pairs) -> float:
    """Largest |x_s − x_s(reference)| over (x_s, reference x_s) pairs with finite values."""
    peak = 0.0
    for x, x_ref in pairs:
        n = min(len(x), len(x_ref))
        d = np.abs(np.asarray(x[:n]) - np.asarray(x_ref[:n]))
        if d.size and np.isfinite(d).all():
            peak = max(peak, float(d.max()))
    return peak
