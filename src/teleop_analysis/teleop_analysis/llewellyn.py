r"""Llewellyn's absolute-stability criterion on the hybrid matrix, max delay, stability maps.

A linear two-port is absolutely stable (stable for every passive pair of terminations) iff

(a) h11 and h22 have no poles in the open right half-plane, and any pole on the imaginary
    axis is simple with a real, positive residue;
(b) Re h11(jω) ≥ 0 and Re h22(jω) ≥ 0 for every real ω;
(c) η(ω) = −cos(∠h12h21) + 2 Re h11 Re h22 / |h12h21| ≥ 1 for every real ω.

Here (b) and (c) are checked on a log grid over a finite band [ω_min, ω_max] (default
ω_max = π/dt, the Nyquist frequency of the sampled implementation; ω_min = 1e-3 rad/s),
with the minimum of η refined locally around the worst grid point.  (c) is evaluated in the
division-free form 2 Re h11 Re h22 − Re p − |p| ≥ 0, p = h12h21, with |p| + Re p computed
without cancellation (Im(p)²/(|p| − Re p) when Re p < 0), so that η − 1 is accurate even
where η → 1 (ω → 0 with a delay).  A grid point passes within a tolerance relative to the
magnitudes involved (``rtol``·(2|h11||h22| + |p|), ``rtol``·|h|): round-off is not a
violation, a genuine η − 1 ≈ −1e-9 at ω_min is.

The pole conditions (a) are in :mod:`teleop_analysis.llewellyn_poles`.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace
from typing import Any
from collections.abc import Sequence

import numpy as np

from .hybrid import FORMS, LoopModel, frequency_grid, hybrid_matrix
from .llewellyn_poles import PoleCheck, pole_check

DEFAULT_OMEGA_MIN = 1e-3
DEFAULT_POINTS = 4000
RTOL = 1e-10


# ---- η and the frequency conditions --------------------------------------------------------
def one_plus_cos_angle(p: np.ndarray) -> np.ndarray:
    """1 + cos(∠p) without cancellation (0 where p = 0)."""
    p = np.asarray(p, dtype=complex)
    a = np.abs(p)
    re = p.real
    out = np.zeros(p.shape)
    nz = a > 0
    pos = nz & (re >= 0)
    neg = nz & (re < 0)
    out[pos] = (a[pos] + re[pos]) / a[pos]
    out[neg] = p.imag[neg] ** 2 / (a[neg] * (a[neg] - re[neg]))
    return out


def eta(H: np.ndarray) -> np.ndarray:
    """η(ω) = −cos(∠h12h21) + 2 Re h11 Re h22/|h12h21| for H of shape (n, 2, 2).

    +inf where h12h21 = 0 (a unilateral two-port: (c) then reduces to (b)).
    """
    H = np.asarray(H)
    p = H[..., 0, 1] * H[..., 1, 0]
    a = np.abs(p)
    prod = 2.0 * H[..., 0, 0].real * H[..., 1, 1].real
    with np.errstate(divide="ignore", invalid="ignore"):
        e = 1.0 + (prod / a - one_plus_cos_angle(p))
    return np.where(a > 0, e, np.inf)


def eta_margin(H: np.ndarray, rtol: float = RTOL) -> tuple[np.ndarray, np.ndarray]:
    """(2 Re h11 Re h22 − Re p − |p|, tolerance): condition (c) holds where margin ≥ −tol."""
    H = np.asarray(H)
    p = H[..., 0, 1] * H[..., 1, 0]
    a = np.abs(p)
    margin = 2.0 * H[..., 0, 0].real * H[..., 1, 1].real - a * one_plus_cos_angle(p)
    tol = rtol * (2.0 * np.abs(H[..., 0, 0]) * np.abs(H[..., 1, 1]) + a)
    return margin, tol


def frequency_conditions(H: np.ndarray, rtol: float = RTOL) -> dict[str, np.ndarray]:
    """Per-frequency booleans for (b) and (c)."""
    h11, h22 = H[..., 0, 0], H[..., 1, 1]
    m, tol = eta_margin(H, rtol)
    return {"re_h11": h11.real >= -rtol * np.abs(h11),
            "re_h22": h22.real >= -rtol * np.abs(h22),
            "eta": m >= -tol}


# ---- the check -----------------------------------------------------------------------------
@dataclass
class LlewellynResult:
    """Verdict and every condition of Llewellyn's criterion over a band."""

    absolutely_stable: bool
    form: str
    band: tuple[float, float]          # rad/s
    points: int
    re_h11_nonnegative: bool
    re_h22_nonnegative: bool
    eta_at_least_one: bool
    poles_ok: bool
    eta_min: float
    worst_omega: float                 # rad/s, where η is smallest
    re_h11_min: float
    re_h11_min_omega: float
    re_h22_min: float
    re_h22_min_omega: float
    first_violation_omega: float | None   # rad/s: lowest grid frequency failing (b) or (c)
    holds_up_to: float | None          # rad/s: (b), (c) hold on [ω_min, holds_up_to]
    intervals: list[tuple[float, float]]  # sub-bands where (b) and (c) hold
    poles: PoleCheck
    round_trip_delay: float            # s
    omega: np.ndarray = field(repr=False)
    eta: np.ndarray = field(repr=False)
    re_h11: np.ndarray = field(repr=False)
    re_h22: np.ndarray = field(repr=False)

    def to_dict(self) -> dict[str, Any]:
        def clean(v):
            if isinstance(v, float) and not math.isfinite(v):
                return None
            return v
        d = {k: clean(v) for k, v in asdict(self).items()
             if k not in ("omega", "eta", "re_h11", "re_h22", "poles", "intervals")}
        d["band"] = list(self.band)
        d["intervals"] = [list(iv) for iv in self.intervals]
        d["poles"] = asdict(self.poles)
        return d


def default_band(model: LoopModel, omega_min: float = DEFAULT_OMEGA_MIN) -> tuple[float, float]:
    """[1e-3 rad/s, π/dt]."""
    if model.dt is None:
        raise ValueError("the model has no sample time dt: give the band explicitly")
    return omega_min, math.pi / model.dt


def _refine_min(model, form, omega, values, i, fn) -> tuple[float, float]:
    """Refine the minimum of fn(H) around grid index i (two passes of 33 points)."""
    lo, hi = omega[max(i - 1, 0)], omega[min(i + 1, len(omega) - 1)]
    best_w, best_v = float(omega[i]), float(values[i])
    for _ in range(2):
        if hi <= lo:
            break
        w = np.geomspace(lo, hi, 33)
        v = fn(hybrid_matrix(model, w, form))
        j = int(np.argmin(v))
        if v[j] < best_v:
            best_w, best_v = float(w[j]), float(v[j])
        lo, hi = w[max(j - 1, 0)], w[min(j + 1, 32)]
    return best_v, best_w


def _intervals(omega: np.ndarray, ok: np.ndarray) -> list[tuple[float, float]]:
    out, start, prev = [], None, None
    for w, good in zip(omega, ok):
        if good and start is None:
            start = w
        if not good and start is not None:
            out.append((float(start), float(prev)))
            start = None
        prev = w
    if start is not None:
        out.append((float(start), float(omega[-1])))
    return out


def check(model: LoopModel, form: str = "derived", band: tuple[float, float] | None = None,
          points: int = DEFAULT_POINTS, *, poles: bool = True, rtol: float = RTOL,
          refine: bool = True) -> LlewellynResult:
    """Llewellyn's criterion for ``model`` in ``form`` over ``band`` (rad/s, log grid)."""
    if form not in FORMS:
        raise ValueError(f"form must be one of {', '.join(FORMS)}, got {form!r}")
    band = default_band(model) if band is None else (float(band[0]), float(band[1]))
    omega = frequency_grid(band[0], band[1], points)
    H = hybrid_matrix(model, omega, form)
    cond = frequency_conditions(H, rtol)
    e = eta(H)
    r11, r22 = H[:, 0, 0].real, H[:, 1, 1].real
    ok_all = cond["re_h11"] & cond["re_h22"] & cond["eta"]
    bad = np.nonzero(~ok_all)[0]
    i_eta = int(np.argmin(e))
    i11, i22 = int(np.argmin(r11)), int(np.argmin(r22))
    if refine:
        eta_min, w_eta = _refine_min(model, form, omega, e, i_eta, eta)
        re11, w11 = _refine_min(model, form, omega, r11, i11, lambda h: h[:, 0, 0].real)
        re22, w22 = _refine_min(model, form, omega, r22, i22, lambda h: h[:, 1, 1].real)
    else:
        eta_min, w_eta = float(e[i_eta]), float(omega[i_eta])
        re11, w11 = float(r11[i11]), float(omega[i11])
        re22, w22 = float(r22[i22]), float(omega[i22])
    if not math.isfinite(eta_min):
        w_eta = float("nan")
    pc = pole_check(model, form) if poles else PoleCheck(True, "not checked", None, False,
                                                         "pole conditions skipped")
    freq_ok = bool(bad.size == 0)
    return LlewellynResult(
        absolutely_stable=bool(freq_ok and pc.holds), form=form, band=band, points=int(points),
        re_h11_nonnegative=bool(cond["re_h11"].all()),
        re_h22_nonnegative=bool(cond["re_h22"].all()),
        eta_at_least_one=bool(cond["eta"].all()), poles_ok=bool(pc.holds),
        eta_min=float(eta_min), worst_omega=float(w_eta), re_h11_min=float(re11),
        re_h11_min_omega=float(w11), re_h22_min=float(re22), re_h22_min_omega=float(w22),
        first_violation_omega=float(omega[bad[0]]) if bad.size else None,
        holds_up_to=(float(omega[-1]) if not bad.size else
                     (float(omega[bad[0] - 1]) if bad[0] > 0 else None)),
        intervals=_intervals(omega, ok_all), poles=pc,
        round_trip_delay=float(model.T1 + model.T2),
        omega=omega, eta=e, re_h11=r11, re_h22=r22)


# ---- maximum delay -------------------------------------------------------------------------
@dataclass(frozen=True)
class MaxDelayResult:
    """Largest round-trip delay T1 + T2 (s) for which the criterion holds."""

    max_round_trip_delay: float   # s; 0.0 if it fails without delay
    holds_without_delay: bool
    bracket: tuple[float, float]  # s: holds at the first, fails at the second (inf: never)
    split: float
    evaluations: int
    limiting: str                 # which condition fails just above the maximum


def max_round_trip_delay(model: LoopModel, form: str = "derived", *,
                         split: float = 0.5, band: tuple[float, float] | None = None,
                         points: int = 2000, t_max: float = 10.0, rtol_delay: float = 1e-3,
                         t_start: float = 1e-6) -> MaxDelayResult:
    """Bisect T = T1 + T2 (T1 = split·T) for the largest delay that keeps the criterion.

    Assumes the stable set is an interval [0, T*] (checked only at the bisection points):
    grows T from ``t_start`` by factors of 4 until the criterion fails (or ``t_max``), then
    bisects to a relative width ``rtol_delay``.
    """
    if not 0.0 <= split <= 1.0:
        raise ValueError(f"split must lie in [0, 1], got {split!r}")
    band = default_band(model) if band is None else band
    n = 0

    def holds(T: float) -> LlewellynResult:
        nonlocal n
        n += 1
        return check(model.with_round_trip(T, split), form, band, points, refine=False)

    r0 = holds(0.0)
    if not r0.absolutely_stable:
        return MaxDelayResult(0.0, False, (0.0, 0.0), split, n, _limiting(r0))
    lo, hi, hi_res = 0.0, t_start, None
    while hi <= t_max:
        r = holds(hi)
        if not r.absolutely_stable:
            hi_res = r
            break
        lo, hi = hi, hi * 4.0
    if hi_res is None:
        return MaxDelayResult(lo, True, (lo, math.inf), split, n, "none up to t_max")
    while hi - lo > rtol_delay * hi:
        mid = 0.5 * (lo + hi)
        r = holds(mid)
        if r.absolutely_stable:
            lo = mid
        else:
            hi, hi_res = mid, r
    return MaxDelayResult(lo, True, (lo, hi), split, n, _limiting(hi_res))


def _limiting(r: LlewellynResult) -> str:
    names = []
    if not r.re_h11_nonnegative:
        names.append(f"Re h11 < 0 (min {r.re_h11_min:.3g} at {r.re_h11_min_omega:.4g} rad/s)")
    if not r.re_h22_nonnegative:
        names.append(f"Re h22 < 0 (min {r.re_h22_min:.3g} at {r.re_h22_min_omega:.4g} rad/s)")
    if not r.eta_at_least_one:
        names.append(f"eta < 1 (min 1 {r.eta_min - 1:+.3g} at {r.worst_omega:.4g} rad/s)")
    if not r.poles_ok:
        names.append(f"poles ({r.poles.detail})")
    return "; ".join(names) or "none"


# ---- stability maps ------------------------------------------------------------------------
DELAY_KEYS = ("channel.T1", "channel.T2", "channel.round_trip")
_SIDE_KEYS = {"plant.m": "m", "plant.c": "c", "nominal.m_hat": "m_hat",
              "nominal.c_hat": "c_hat", "observer.gain": "L", "observer.m_hat": "obs_m_hat",
              "observer.c_hat": "obs_c_hat", "impedance.m_bar": "m_bar",
              "impedance.c_bar": "c_bar", "impedance.k_bar": "k_bar", "sliding.k_g": "k_g",
              "sliding.phi": "phi"}
MODEL_KEYS = DELAY_KEYS + ("scale.kp", "scale.kf", "dt") + tuple(
    f"{side}.{k}" for side in ("master", "slave") for k in _SIDE_KEYS)


def apply_key(model: LoopModel, key: str, value: float, split: float = 0.5) -> LoopModel:
    """The model with one scenario key set (pure: no config file involved).

    Keys are the scenario's dotted names (``master.impedance.c_bar``, ``slave.observer.gain``,
    ``scale.kf``, ``channel.T1``...) plus ``channel.round_trip`` (T1 + T2, split as
    ``split``).  Delays are continuous here (the sampled implementation needs whole samples).
    Setting ``*.nominal.m_hat`` does not move the observer's model: set
    ``*.observer.m_hat`` too, or use a config-backed source
    (:class:`teleop_analysis.stability_cli.ScenarioSource`), which resolves it as the
    scenario file does.
    """
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{key} = {value!r}: must be finite")
    if key in DELAY_KEYS and value < 0:
        raise ValueError(f"{key} = {value!r}: a delay must be >= 0")
    if key == "channel.T1":
        return replace(model, T1=value)
    if key == "channel.T2":
        return replace(model, T2=value)
    if key == "channel.round_trip":
        return model.with_round_trip(value, split)
    if key in ("scale.kp", "scale.kf"):
        return replace(model, **{key.split(".")[1]: value})
    if key == "dt":
        return replace(model, dt=value)
    side, _, rest = key.partition(".")
    if side in ("master", "slave") and rest in _SIDE_KEYS:
        part = getattr(model, side)
        return replace(model, **{side: replace(part, **{_SIDE_KEYS[rest]: value})})
    raise ValueError(f"{key}: not a parameter of the linear loop (known: {', '.join(MODEL_KEYS)})")


@dataclass
class StabilityMap:
    """Absolute stability over a grid of two scenario keys (rows: y, columns: x)."""

    param_x: str
    values_x: np.ndarray
    param_y: str
    values_y: np.ndarray
    stable: np.ndarray        # bool (ny, nx)
    eta_min: np.ndarray       # (ny, nx)
    poles_ok: np.ndarray      # bool (ny, nx)
    freq_ok: np.ndarray       # bool (ny, nx): conditions (b) and (c) over the band
    form: str
    band: tuple[float, float]

    def to_dict(self) -> dict[str, Any]:
        return {"param_x": self.param_x, "values_x": self.values_x.tolist(),
                "param_y": self.param_y, "values_y": self.values_y.tolist(),
                "form": self.form, "band": list(self.band), "stable": self.stable.tolist(),
                "eta_min": [[v if math.isfinite(v) else None for v in row]
                            for row in self.eta_min.tolist()],
                "poles_ok": self.poles_ok.tolist(),
                "stable_fraction": float(self.stable.mean()) if self.stable.size else 0.0}


def stability_map(param_x: str, values_x: Sequence[float], param_y: str,
                  values_y: Sequence[float], *, source: Any, form: str = "derived",
                  band: tuple[float, float] | None = None, points: int = 1000,
                  split: float = 0.5) -> StabilityMap:
    """Grid two parameters and record the verdict of :func:`check` at each point.

    ``source`` is either a :class:`LoopModel` (keys applied with :func:`apply_key`) or an
    object with a ``model(extra: dict) -> LoopModel`` method (e.g. the CLI's
    ``ScenarioSource``, which applies scenario keys through the config's validation).
    """
    vx, vy = np.asarray(values_x, float), np.asarray(values_y, float)
    if isinstance(source, LoopModel):
        def model_for(extra):
            m = source
            for k, v in extra.items():
                m = apply_key(m, k, v, split)
            return m
    else:
        model_for = source.model
    stable = np.zeros((vy.size, vx.size), bool)
    emin = np.full((vy.size, vx.size), np.nan)
    pok = np.zeros((vy.size, vx.size), bool)
    fok = np.zeros((vy.size, vx.size), bool)
    used_band = None
    for iy, y in enumerate(vy):
        for ix, x in enumerate(vx):
            m = model_for({param_x: float(x), param_y: float(y)})
            r = check(m, form, band, points, refine=False)
            used_band = r.band
            stable[iy, ix], emin[iy, ix], pok[iy, ix] = r.absolutely_stable, r.eta_min, r.poles_ok
            fok[iy, ix] = r.re_h11_nonnegative and r.re_h22_nonnegative and r.eta_at_least_one
    return StabilityMap(param_x, vx, param_y, vy, stable, emin, pok, fok, form,
                        used_band if used_band is not None else (math.nan, math.nan))
