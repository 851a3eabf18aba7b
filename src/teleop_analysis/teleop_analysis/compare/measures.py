"""The comparison's metrics of one run, from its combined columns (pure numpy).

Phase windows come from the scenario's path (docs/report/COMPARISON.md states them):
free motion (no contact, after the first delivered sample), the hold phase [t_rise +
rise_time, t_fall] in contact, its second half (the "late hold", at least 10 s after the
paper scenario's contact onset: where an oscillation that is still there is *sustained*)
and the final rest [t_fall + fall_time, end]. Units: rad, N·m, J, s.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from collections.abc import Mapping

import numpy as np

from teleop_runs.kinds import compute_metrics

# the failure criterion of the max-delay bisection and of every run's verdict
CONTACT_KEPT = 0.99        # f_e > 0 during >= 99 % of the late hold
OSCILLATION = 0.10         # late-hold std(f_e) <= 10 % of its mean
SETTLE_BAND = 0.10         # settled: f_e within ±10 % of the late-hold mean from then on
X_BOUND = 10.0             # rad: beyond this the run counts as diverged (wall at 1.5 rad)
PASSIVE_TOL = 1e-6         # J: min network energy >= -this counts as no deficit


@dataclass(frozen=True)
class Windows:
    free: np.ndarray
    hold: np.ndarray
    late: np.ndarray
    rest: np.ndarray


def windows(cols: Mapping[str, np.ndarray], scenario) -> Windows:
    t, f_e = np.asarray(cols["t"]), np.asarray(cols["f_e"])
    p = scenario.path
    h0, h1 = p.t_rise + p.rise_time, p.t_fall
    contact = f_e > 0.0
    return Windows(free=~contact & (np.arange(len(t)) >= scenario.d1),
                   hold=(t >= h0) & (t <= h1),
                   late=(t >= 0.5 * (h0 + h1)) & (t <= h1),
                   rest=t >= p.t_fall + p.fall_time)


def displayed_force(cols: Mapping[str, np.ndarray], scenario) -> np.ndarray:
    """The force the master's controller feeds back to the operator (N·m, the sign of f_e):
    f_disp where the controller records it (wave, tdpa), minus the master's coupling torque
    (pd), kf f̂_e^T for the paper's laws (what the master's target displays)."""
    if "f_disp" in cols:
        return np.asarray(cols["f_disp"])
    if "coupling_m" in cols:
        return -np.asarray(cols["coupling_m"])
    return scenario.kf * np.asarray(cols["f_e_hat_T"])


def network_energy(cols: Mapping[str, np.ndarray]) -> np.ndarray:
    """E(k): energy absorbed up to step k by everything between the two robots' actuators
    (both controllers and the channel), exact for the held torques:
    E(k) = -Σ_{j<k} (τ_m[j] (x_m[j+1] - x_m[j]) + τ_s[j] (x_s[j+1] - x_s[j])) (J).
    A passive teleoperator keeps E >= 0 at all times (zero initial storage)."""
    tm, ts = np.asarray(cols["tau_m"]), np.asarray(cols["tau_s"])
    dm, ds = np.diff(np.asarray(cols["x_m"])), np.diff(np.asarray(cols["x_s"]))
    inc = -(tm[:-1] * dm + ts[:-1] * ds)
    return np.concatenate([[0.0], np.cumsum(inc)])


def own_energy_margin(cols: Mapping[str, np.ndarray]) -> float:
    """The scheme's own accounting, min over the run (J): the wave channel's stored energy
    (waves in - waves out) for wave, the lower of the two passivity observers for tdpa;
    NaN for the others."""
    if "e_sent_m" in cols:
        stored = (np.asarray(cols["e_sent_m"]) + np.asarray(cols["e_sent_s"])
                  - np.asarray(cols["e_recv_m"]) - np.asarray(cols["e_recv_s"]))
        return float(stored.min())
    if "e_obs_m" in cols:
        return float(min(np.min(cols["e_obs_m"]), np.min(cols["e_obs_s"])))
    return float("nan")


def _delayed(x: np.ndarray, d: int) -> np.ndarray:
    out = np.full_like(x, np.nan)
    if d < len(x):
        out[d:] = x[:len(x) - d]
    return out


def _rms(x: np.ndarray) -> float:
    x = x[np.isfinite(x)]
    return float(np.sqrt(np.mean(np.square(x)))) if x.size else float("nan")


def _mean(x: np.ndarray) -> float:
    return float(np.mean(x)) if x.size else float("nan")


def target_residuals(cols: Mapping[str, np.ndarray], scenario, controller: str
                     ) -> tuple[float, float]:
    """RMS residuals (N·m) of the paper's targets with the true forces, for the controllers
    that have them (impedance, smc): master m̄ẍ + c̄ẋ + k̄x - (f_h - kf f_e^T), slave
    m̄ x̃'' + c̄ x̃' + k̄ x̃ + f_e, x̃ = x_s - kp x_m^T; accelerations by central differences.
    (NaN, NaN) for the others (no target impedance)."""
    if controller not in ("impedance", "smc"):
        return float("nan"), float("nan")
    dt = scenario.dt
    im, is_ = scenario.values["master"]["impedance"], scenario.values["slave"]["impedance"]
    x_m, v_m, f_h = (np.asarray(cols[c]) for c in ("x_m", "v_m", "f_h"))
    x_s, v_s, f_e = (np.asarray(cols[c]) for c in ("x_s", "v_s", "f_e"))
    a_m, a_s = np.gradient(v_m, dt), np.gradient(v_s, dt)
    r_m = (im["m_bar"] * a_m + im["c_bar"] * v_m + im["k_bar"] * x_m
           - (f_h - scenario.kf * _delayed(f_e, scenario.d2)))
    d1, kp = scenario.d1, scenario.kp
    xt = x_s - kp * _delayed(x_m, d1)
    vt = v_s - kp * _delayed(v_m, d1)
    at = a_s - kp * _delayed(a_m, d1)
    r_s = is_["m_bar"] * at + is_["c_bar"] * vt + is_["k_bar"] * xt + f_e
    skip = np.arange(len(x_m)) > max(d1, scenario.d2) + 2
    return _rms(r_m[skip]), _rms(r_s[skip])


def settling(t: np.ndarray, f_e: np.ndarray, onset: float, ref: float) -> float:
    """Seconds from the first contact onset until f_e stays within ±SETTLE_BAND of ``ref``
    up to the end of the hold (NaN if it never does)."""
    if not (math.isfinite(onset) and math.isfinite(ref) and ref > 0.0):
        return float("nan")
    outside = np.abs(f_e - ref) > SETTLE_BAND * ref
    idx = np.flatnonzero(outside & (t >= onset))
    if not idx.size:
        return 0.0
    last = idx[-1]
    return float(t[last + 1] - onset) if last + 1 < len(t) else float("nan")


@dataclass
class RunMeasures:
    """Everything the comparison reports for one run."""

    tracking_rms: float            # rad, free motion: x_s - kp x_m(t - T1)
    onsets: int                    # contact onsets (first touch plus re-contacts after bounces)
    onset_time: float              # s, first contact
    settling_time: float           # s after the onset (NaN: never settles)
    peak_penetration: float        # rad
    hold_force_mean: float         # N·m, hold phase in contact
    hold_force_std: float          # N·m
    late_contact_fraction: float   # of the late hold
    late_force_cv: float           # std/mean of f_e in the late hold
    force_error_rms: float         # N·m, hold: f_h - kf f_e(t - T2) (what the hand feels)
    force_ratio: float             # mean f_h / mean kf f_e over the hold in contact
    display_error_rms: float       # N·m, hold: displayed force - kf f_e(t - T2)
    hold_offset: float             # rad, hold: mean(x_m - x_s / kp)
    drift: float                   # rad, final rest: mean(x_m - x_s / kp)
    residual_m: float              # N·m, master target (paper's laws only)
    residual_s: float              # N·m, slave target
    energy_min: float              # J, min of the network energy (<0: a deficit)
    energy_final: float            # J
    own_margin: float              # J, the scheme's own accounting (wave, tdpa)
    diverged: bool
    failure: str                   # "" or diverged / no contact / contact oscillation

    def as_dict(self) -> dict:
        return asdict(self)


def failure_mode(cols: Mapping[str, np.ndarray], scenario, diverged: bool) -> str:
    """The max-delay criterion: divergence (or |x| > X_BOUND), no kept contact or a
    sustained contact oscillation in the late hold; "" if the run passes."""
    x = np.concatenate([np.abs(cols["x_m"]), np.abs(cols["x_s"])])
    if diverged or not np.all(np.isfinite(x)) or x.max() > X_BOUND:
        return "diverged"
    w = windows(cols, scenario)
    f = np.asarray(cols["f_e"])[w.late]
    if not f.size or np.mean(f > 0.0) < CONTACT_KEPT:
        return "no contact" if not f.size or np.mean(f > 0.0) == 0.0 else "contact lost"
    if np.std(f) > OSCILLATION * np.mean(f):
        return "contact oscillation"
    return ""


def measure(cols: Mapping[str, np.ndarray], scenario, controller: str,
            diverged: bool = False) -> RunMeasures:
    base = compute_metrics(cols, scenario, diverged=diverged)
    t, f_e, f_h = (np.asarray(cols[c]) for c in ("t", "f_e", "f_h"))
    x_m, x_s = np.asarray(cols["x_m"]), np.asarray(cols["x_s"])
    w = windows(cols, scenario)
    contact = f_e > 0.0
    rises = np.flatnonzero(np.diff(contact.astype(int)) == 1) + 1
    onsets = int(rises.size + (1 if contact.size and contact[0] else 0))
    onset = float(t[np.argmax(contact)]) if contact.any() else float("nan")
    late = f_e[w.late]
    ref = _mean(late) if late.size and np.all(late > 0.0) else float("nan")
    held = w.hold & contact
    kf, kp = scenario.kf, scenario.kp
    fe_T = kf * _delayed(f_e, scenario.d2)
    disp = displayed_force(cols, scenario)
    e = network_energy(cols)
    r_m, r_s = target_residuals(cols, scenario, controller)
    mean_fe = _mean(kf * f_e[held])
    return RunMeasures(
        tracking_rms=base.tracking_rms, onsets=onsets, onset_time=onset,
        settling_time=settling(t[t <= scenario.path.t_fall], f_e[t <= scenario.path.t_fall],
                               onset, ref),
        peak_penetration=base.peak_penetration, hold_force_mean=base.hold_force_mean,
        hold_force_std=base.hold_force_std,
        late_contact_fraction=float(np.mean(late > 0.0)) if late.size else float("nan"),
        late_force_cv=(float(np.std(late) / np.mean(late))
                       if late.size and np.mean(late) > 0 else float("nan")),
        force_error_rms=_rms((f_h - fe_T)[held]),
        force_ratio=_mean(f_h[held]) / mean_fe if mean_fe > 0 else float("nan"),
        display_error_rms=_rms((disp - fe_T)[held]),
        hold_offset=_mean((x_m - x_s / kp)[held]),
        drift=_mean((x_m - x_s / kp)[w.rest]),
        residual_m=r_m, residual_s=r_s,
        energy_min=float(e.min()), energy_final=float(e[-1]),
        own_margin=own_energy_margin(cols), diverged=diverged,
        failure=failure_mode(cols, scenario, diverged))
