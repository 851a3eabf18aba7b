"""The report's metrics: pure functions of a run's recorded table (numpy only).

``cols`` is the combined table of :mod:`teleop_runs.trajectory` (``t``, ``x_m``, ``v_m``,
``x_s``, ``v_s``, ``f_h``, ``f_e``, ...), as read from a bag; :class:`Setting` holds the few
scenario numbers the metrics need.

**Phase windows** (:func:`phase_windows`), from the path and the measured contact
(f_e > 0):

* *free motion*: from the path's start ``t_rise`` to the first contact, and from the last
  release plus :data:`RELEASE_MARGIN` to the end;
* *contact onset*: from the first contact to the time the contact force has settled, i.e.
  after which it stays within ±:data:`SETTLING_BAND` of the held force until the path
  starts to withdraw (``t_fall``); the held force is the median of f_e over the second half
  of [first contact, t_fall);
* *held contact*: from settled to ``t_fall`` (empty if the force never settles);
* *release*: from ``t_fall`` to the last release plus the margin.

**Impedance residuals** (what the controllers are designed to make zero), from the true
signals: I_m = m̄m ẍm + c̄m ẋm + k̄m xm − (f_h − kf f_e(t − T2)) and
I_s = m̄s x̃̈ + c̄s x̃̇ + k̄s x̃ + f_e with x̃ = x_s − kp x_m(t − T1). Velocities are the
recorded states; accelerations are their second-order central differences
(``numpy.gradient``, one-sided at the ends): exact to O(dt²) where the motion is smooth,
the mean of both sides where the zero-order-held torque makes ẍ jump at a sample.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from collections.abc import Mapping

import numpy as np

from .text import ratio

RELEASE_MARGIN = 1.0    # s after the last release before free motion counts again
SETTLING_BAND = 0.05    # settled: |f_e − held force| <= 5 % of the held force
REACHING_TIME = 1.0     # s; peak |s| is taken after it (the sliding variables start at 0)
WINDOWS = ("free_motion", "contact_onset", "held_contact", "release")
WINDOW_TITLES = {"free_motion": "free motion", "contact_onset": "contact onset",
                 "held_contact": "held contact", "release": "release"}
NAN = float("nan")


def rms(x: np.ndarray) -> float:
    """Root mean square over the finite entries; NaN if there are none."""
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    return float(np.sqrt(np.mean(np.square(x)))) if x.size else NAN


def contact_spans(f_e: np.ndarray) -> list[tuple[int, int]]:
    """[(first, end)) sample ranges where f_e > 0."""
    inside = np.concatenate([[False], np.asarray(f_e) > 0.0, [False]])
    edges = np.flatnonzero(np.diff(inside.astype(np.int8)))
    return list(zip(edges[::2].tolist(), edges[1::2].tolist()))


@dataclass(frozen=True)
class Windows:
    """The phase windows of one run: each a tuple of [start, end) intervals (s)."""

    free_motion: tuple[tuple[float, float], ...]
    contact_onset: tuple[tuple[float, float], ...]
    held_contact: tuple[tuple[float, float], ...]
    release: tuple[tuple[float, float], ...]
    first_contact: float = NAN       # s
    settled_at: float = NAN          # s; NaN: never settled before t_fall
    hold_end: float = NAN            # s: the path starts to withdraw (t_fall)
    last_release: float = NAN        # s; NaN: no contact, or still in contact at the end
    held_force: float = NAN          # N·m: the reference of the settling band

    def intervals(self, name: str) -> tuple[tuple[float, float], ...]:
        return getattr(self, name)

    def mask(self, name: str, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t)
        m = np.zeros(t.shape, bool)
        for a, b in self.intervals(name):
            m |= (t >= a) & (t < b)
        return m

    def duration(self, name: str) -> float:
        return float(sum(b - a for a, b in self.intervals(name)))


def _held_force(t: np.ndarray, f_e: np.ndarray, first: float, hold_end: float) -> float:
    half = (t >= 0.5 * (first + hold_end)) & (t < hold_end)
    return float(np.median(f_e[half])) if half.any() else NAN


def _settled_at(t: np.ndarray, f_e: np.ndarray, first: float, hold_end: float,
                force: float, band: float) -> float:
    """The time after which f_e stays within the band until hold_end; NaN if it never does."""
    inside = (t >= first) & (t < hold_end)
    if not inside.any() or not force > 0.0:
        return NAN
    idx = np.flatnonzero(inside)
    out = np.abs(f_e[idx] - force) > band * force
    if not out.any():
        return float(t[idx[0]])
    j = idx[np.flatnonzero(out)[-1]] + 1
    return float(t[j]) if j < len(t) and t[j] < hold_end else NAN


def phase_windows(t: np.ndarray, f_e: np.ndarray, t_rise: float, t_fall: float,
                  margin: float = RELEASE_MARGIN, band: float = SETTLING_BAND) -> Windows:
    """The run's phase windows from the path's t_rise, t_fall (s) and its contact force."""
    t, f_e = np.asarray(t, float), np.asarray(f_e, float)
    n = len(t)
    dt = float(t[1] - t[0]) if n > 1 else 0.0
    t_end = float(t[-1]) + dt if n else 0.0
    spans = contact_spans(f_e)
    if not spans:
        free = ((t_rise, t_end),) if t_end > t_rise else ()
        return Windows(free, (), (), (), hold_end=min(t_fall, t_end))
    first = float(t[spans[0][0]])
    released = spans[-1][1] < n
    last_release = float(t[spans[-1][1]]) if released else NAN
    hold_end = max(first, min(t_fall, t_end))
    force = _held_force(t, f_e, first, hold_end)
    settled = _settled_at(t, f_e, first, hold_end, force, band)
    onset_end = hold_end if np.isnan(settled) else settled
    onset = ((first, onset_end),) if onset_end > first else ()
    held = ((settled, hold_end),) if settled < hold_end else ()
    release_end = min(last_release + margin, t_end) if released else t_end
    release = ((hold_end, release_end),) if release_end > hold_end else ()
    free = []
    if first > t_rise:
        free.append((t_rise, first))
    after = max(hold_end, release_end)
    if released and after < t_end:
        free.append((after, t_end))
    return Windows(tuple(free), onset, held, release, first, settled, hold_end,
                   last_release, force)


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

    @classmethod
    def from_scenario(cls, sc) -> Setting:
        v = sc.values

        def imp(side: str) -> tuple[float, float, float]:
            i = v[side]["impedance"]
            return float(i["m_bar"]), float(i["c_bar"]), float(i["k_bar"])
        return cls(float(v["dt"]), sc.d1, sc.d2, float(v["scale"]["kp"]),
                   float(v["scale"]["kf"]), float(v["wall"]["x_w"]), float(v["path"]["t_rise"]),
                   float(v["path"]["t_fall"]), imp("master"), imp("slave"))


def delayed(x: np.ndarray, d: int) -> np.ndarray:
    """x(t − d·dt): NaN for the first d samples."""
    x = np.asarray(x, float)
    out = np.full_like(x, np.nan)
    if d < len(x):
        out[d:] = x[:len(x) - d] if d else x
    return out


def impedance_residuals(cols: Mapping[str, np.ndarray],
                        st: Setting) -> tuple[np.ndarray, np.ndarray]:
    """(I_m, I_s) per sample, N·m (module docstring); NaN where a delayed signal is missing."""
    x_m, v_m, f_h = (np.asarray(cols[c], float) for c in ("x_m", "v_m", "f_h"))
    x_s, v_s, f_e = (np.asarray(cols[c], float) for c in ("x_s", "v_s", "f_e"))
    mb, cb, kb = st.master
    i_m = (mb * np.gradient(v_m, st.dt) + cb * v_m + kb * x_m
           - (f_h - st.kf * delayed(f_e, st.d2)))
    x_t = x_s - st.kp * delayed(x_m, st.d1)
    v_t = v_s - st.kp * delayed(v_m, st.d1)
    mbs, cbs, kbs = st.slave
    i_s = mbs * np.gradient(v_t, st.dt) + cbs * v_t + kbs * x_t + f_e
    return i_m, i_s


def contact_events(t: np.ndarray, f_e: np.ndarray, x_s: np.ndarray, x_w: float,
                   w: Windows) -> dict[str, float]:
    """Contact onsets, losses, settling, peaks at onset, time in contact."""
    t, f_e, x_s = (np.asarray(a, float) for a in (t, f_e, x_s))
    dt = float(t[1] - t[0]) if len(t) > 1 else 0.0
    starts = [float(t[a]) for a, _ in contact_spans(f_e)]
    onset = w.mask("contact_onset", t)
    held = w.mask("held_contact", t)
    between = (t >= w.first_contact) & (t < w.hold_end)
    return {
        "contact_onsets": float(sum(s < w.hold_end for s in starts)),
        "release_recontacts": float(max(0, sum(s >= w.hold_end for s in starts))),
        "loss_of_contact_s": float(np.count_nonzero(between & (f_e <= 0.0)) * dt),
        "settling_time_s": w.settled_at - w.first_contact,
        "peak_force_onset_Nm": float(f_e[onset].max()) if onset.any() else NAN,
        "peak_penetration_onset_rad": (float(max(0.0, np.max(x_s[onset] - x_w)))
                                       if onset.any() else NAN),
        "time_in_contact_s": float(np.count_nonzero(f_e > 0.0) * dt),
        "held_force_Nm": w.held_force,
        "held_force_mean_Nm": float(np.mean(f_e[held])) if held.any() else NAN,
        "held_force_std_Nm": float(np.std(f_e[held])) if held.any() else NAN,
        "held_contact_fraction": float(np.mean(f_e[held] > 0.0)) if held.any() else NAN,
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


def _whole_run(cols: Mapping[str, np.ndarray], st: Setting) -> dict[str, float]:
    t, f_e, f_h, x_s = (np.asarray(cols[c], float) for c in ("t", "f_e", "f_h", "x_s"))
    after = t > REACHING_TIME
    out = {"f_h_rms_Nm": rms(f_h), "f_e_rms_Nm": rms(f_e),
           "f_h_rms_error_Nm": rms(f_h - np.asarray(cols["f_h_hat"])),
           "f_e_rms_error_Nm": rms(f_e - np.asarray(cols["f_e_hat"])),
           "peak_penetration_rad": float(max(0.0, np.max(x_s - st.x_w))) if len(x_s) else 0.0,
           "peak_s_m_radps": float(np.max(np.abs(np.asarray(cols["s_m"])[after]), initial=0.0)),
           "peak_s_s_radps": float(np.max(np.abs(np.asarray(cols["s_s"])[after]), initial=0.0))}
    out["f_h_rel_error"] = ratio(out["f_h_rms_error_Nm"], out["f_h_rms_Nm"])
    out["f_e_rel_error"] = ratio(out["f_e_rms_error_Nm"], out["f_e_rms_Nm"])
    return out


def run_metrics(cols: Mapping[str, np.ndarray], st: Setting,
                reference: Reference | None = None) -> RunMetrics:
    """Every metric of one run; with REFERENCE also the deviation of x_s from it per window
    (on the reference run's windows)."""
    t, f_e, x_s = (np.asarray(cols[c], float) for c in ("t", "f_e", "x_s"))
    w = phase_windows(t, f_e, st.t_rise, st.t_fall)
    out = {"first_contact_s": w.first_contact, "settled_at_s": w.settled_at,
           "hold_end_s": w.hold_end, "last_release_s": w.last_release}
    out.update(contact_events(t, f_e, x_s, st.x_w, w))
    track = x_s - st.kp * delayed(np.asarray(cols["x_m"], float), st.d1)
    out["tracking_rms_free_motion_rad"] = rms(track[w.mask("free_motion", t)])
    i_m, i_s = impedance_residuals(cols, st)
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
    out.update(_whole_run(cols, st))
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
