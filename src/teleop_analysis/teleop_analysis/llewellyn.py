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

Pole conditions (a)
-------------------
``printed``: h11 = (m̄m s² + c̄m s + k̄m)/s and h22 = s/(m̄s s² + c̄s s + k̄s) are rational;
the roots of the denominators are computed (``np.roots``), those with Re > 0 fail, those on
the axis must be simple with a real positive residue N(p)/D'(p).

``derived`` (and ``ideal``): h11 and h22 are defined with the other port's input held at zero,
so both have the characteristic quasi-polynomial P(s) = det A(s) of
:func:`teleop_analysis.hybrid.characteristic` (V_m = 0, F_e = 0) as denominator, and the
1/s of X_m = V_m/s.  The number Z of zeros of P in Re s > 0 is counted with the argument
principle on the imaginary axis (no Padé approximation): for a quasi-polynomial of retarded
type whose principal part P0 (delays dropped) behaves as c s^k for large |s|,

    Z = (k − q)/2 − Δ_{ω ∈ (0, ∞)} arg P(jω) / π,

q being the order of a zero of P at s = 0 (the contour is indented around it).  Δ arg is
accumulated on a fine grid (linear steps of π/(8(T1+T2)) where the delayed terms still
matter, log steps elsewhere, refined wherever consecutive phases differ by more than π/4)
up to a frequency ω_c beyond which |P/P0 − 1| < 1/2 for every delay phase (checked on the
torus |z1| = |z2| = 1), and from there on with P0 alone up to where its phase has reached the
asymptote arg c + kπ/2.  The result is trusted (``reliable``) only if it comes out within
0.1 of an integer and the loop is of retarded type (|P/P0 − 1| → 0).  A pole at s = 0 of h11
(from k̄m/s) or h22 is checked numerically: it must be simple with a real positive residue.
Limits: zeros of P that cancel in h11 and h22 are still counted (conservative: an unstable
hidden mode is a real instability of the loop); zeros on the imaginary axis at ω > 0 are
only detected when the grid comes within 1e-9 (relative) of them, and are reported as
failing.  ``k`` is found from |P0| on the real axis; the count needs the phase grid to
resolve every zero's phase swing, which the refinement ensures for zeros off the axis.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace
from typing import Any
from collections.abc import Callable, Sequence

import numpy as np

from .hybrid import (FORMS, LoopModel, characteristic, frequency_grid, hybrid_matrix,
                     printed_rational)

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


# ---- pole conditions ---------------------------------------------------------------------
@dataclass(frozen=True)
class PoleCheck:
    """Condition (a): h11 and h22 free of RHP poles, axis poles simple with positive residue."""

    holds: bool
    method: str
    rhp_poles: int | None       # zeros of the common denominator in Re s > 0 (None: unknown)
    reliable: bool
    detail: str


def _rational_poles(num: np.ndarray, den: np.ndarray, name: str,
                    tol: float = 1e-9) -> tuple[bool, int, str]:
    den = np.trim_zeros(np.asarray(den, float), "f")
    if den.size <= 1:
        return True, 0, f"{name}: no poles"
    roots = np.roots(den)
    scale = max(1.0, float(np.max(np.abs(roots)))) if roots.size else 1.0
    rhp = int(np.sum(roots.real > tol * scale))
    notes = []
    ok = rhp == 0
    dden = np.polyder(den)
    for r in roots[np.abs(roots.real) <= tol * scale]:
        mult = int(np.sum(np.abs(roots - r) <= 1e-6 * scale))
        if mult > 1:
            ok = False
            notes.append(f"{name}: pole {r:.4g} on the axis is not simple")
            continue
        res = np.polyval(num, r) / np.polyval(dden, r)
        if abs(res.imag) > 1e-9 * max(1.0, abs(res)) or res.real <= 0:
            ok = False
            notes.append(f"{name}: axis pole {r:.4g} has residue {res:.4g} (not real > 0)")
        else:
            notes.append(f"{name}: simple axis pole {r.imag:+.4g}j, residue {res.real:.4g} > 0")
    if rhp:
        notes.append(f"{name}: {rhp} pole(s) in Re s > 0")
    if not notes:
        notes.append(f"{name}: all poles in Re s < 0")
    return ok, rhp, "; ".join(notes)


def poles_printed(model: LoopModel) -> PoleCheck:
    """Analytic pole check of eq. (36)'s h11 and h22 (roots of their denominators)."""
    ok, rhp, notes = True, 0, []
    for name, (num, den) in printed_rational(model).items():
        o, r, d = _rational_poles(num, den, name)
        ok &= o
        rhp += r
        notes.append(d)
    return PoleCheck(bool(ok), "roots of the rational h11, h22 of eq. (36)", rhp, True,
                     "; ".join(notes))


def _unwrapped_delta(phase: np.ndarray) -> float:
    return float(np.sum(np.angle(np.exp(1j * np.diff(phase)))))


def _refine(omega: np.ndarray, f: Callable[[np.ndarray], np.ndarray], passes: int = 12,
            max_points: int = 4_000_000) -> tuple[np.ndarray, np.ndarray]:
    """Evaluate f on omega, inserting points where the phase jumps by more than π/4."""
    vals = f(omega)
    for _ in range(passes):
        jump = np.abs(np.angle(vals[1:] / vals[:-1]))
        bad = np.nonzero(jump > math.pi / 4)[0]
        if bad.size == 0 or omega.size + 3 * bad.size > max_points:
            break
        new = (omega[bad, None] + (omega[bad + 1] - omega[bad])[:, None]
               * np.array([0.25, 0.5, 0.75])[None, :]).ravel()
        nv = f(new)
        omega = np.concatenate([omega, new])
        vals = np.concatenate([vals, nv])
        order = np.argsort(omega, kind="stable")
        omega, vals = omega[order], vals[order]
    return omega, vals


def _asymptotic_degree(P0: Callable[[np.ndarray], np.ndarray]) -> tuple[int, float, float]:
    """(k, sign of c, R) with P0(s) ≈ c s^k for real s ≥ R."""
    R = 10.0 ** np.arange(0, 16)
    v = P0(R.astype(complex))
    with np.errstate(divide="ignore"):
        lv = np.log10(np.abs(v))
    slopes = np.diff(lv)
    for i in range(len(slopes) - 2):
        w = slopes[i:i + 3]
        k = round(float(w[-1]))
        if np.all(np.isfinite(w)) and np.all(np.abs(w - k) < 2e-3):
            return int(k), float(np.sign(v[i + 3].real) or 1.0), float(R[i + 1])
    raise ArithmeticError("the characteristic function has no clean power-law asymptote")


def count_rhp_zeros(model: LoopModel, *, omega_lo: float = 1e-7) -> PoleCheck:
    """Argument-principle count of the zeros of det A(s) in Re s > 0 (see module doc)."""
    P = lambda w: characteristic(model, 1j * w)                       # noqa: E731
    P0 = lambda w: characteristic(model, 1j * w, delays=False)        # noqa: E731
    try:
        k, c_sign, R = _asymptotic_degree(lambda s: characteristic(model, s, delays=False))
    except ArithmeticError as err:
        return PoleCheck(False, "argument principle", None, False, str(err))
    # order of a zero at s = 0
    w0 = np.array([omega_lo, 10 * omega_lo])
    v0 = np.abs(P(w0))
    if np.any(v0 == 0):
        return PoleCheck(False, "argument principle", None, False,
                         "det A vanishes identically near s = 0")
    q = int(round(math.log10(v0[1] / v0[0])))
    q = max(q, 0)
    T = model.T1 + model.T2
    # ω_c: beyond it |P/P0 − 1| < 1/2 for every delay phase (torus sampled 8 x 8)
    w_env = np.geomspace(omega_lo, 1e3 * R, int(60 * (np.log10(1e3 * R / omega_lo))) + 2)
    if T > 0:
        ph = np.exp(2j * np.pi * np.arange(8) / 8)
        z1, z2 = np.meshgrid(ph if model.T1 > 0 else np.ones(1), ph if model.T2 > 0 else np.ones(1))
        z1, z2 = z1.ravel(), z2.ravel()
        s = 1j * np.repeat(w_env, z1.size)
        zz1, zz2 = np.tile(z1, w_env.size), np.tile(z2, w_env.size)
        det_t = characteristic(model, s, z1=zz1, z2=zz2).reshape(w_env.size, z1.size)
        p0 = P0(w_env)
        dev = np.max(np.abs(det_t / p0[:, None] - 1.0), axis=1)
        above = dev >= 0.5
        if above[-1]:
            return PoleCheck(False, "argument principle", None, False,
                             f"not of retarded type: |P/P0 - 1| = {dev[-1]:.3g} at "
                             f"{w_env[-1]:.3g} rad/s (neutral delay loop), count unreliable")
        idx = np.nonzero(above)[0]
        w_c = float(w_env[idx[-1] + 1]) if idx.size else omega_lo
    else:
        w_c = omega_lo
    w_c = max(w_c, omega_lo)
    # part 1: P itself on [omega_lo, w_c]
    delta = 0.0
    if w_c > omega_lo:
        step = math.pi / (8 * T)
        n_lin = int(math.ceil((w_c - omega_lo) / step)) + 1
        if n_lin > 4_000_000:
            return PoleCheck(False, "argument principle", None, False,
                             f"delay terms matter up to {w_c:.3g} rad/s: grid too large")
        grid = np.union1d(np.linspace(omega_lo, w_c, max(n_lin, 2)),
                          np.geomspace(omega_lo, w_c, 400))
        g1, v1 = _refine(grid, P)
        delta += _unwrapped_delta(np.angle(v1))
        tail_g = v1[-1] / P0(np.array([w_c]))[0]
        delta += -float(np.angle(tail_g))          # arg g goes to 0 at infinity
    # part 2: P0 from w_c until its phase reaches the asymptote c (j w)^k
    w_hi = max(1e3 * R, 10 * w_c)
    grid = np.geomspace(w_c, w_hi, int(200 * np.log10(w_hi / w_c)) + 2)
    g2, v2 = _refine(grid, P0)
    delta += _unwrapped_delta(np.angle(v2))
    asym = math.atan2(0.0, c_sign) + k * math.pi / 2
    rest = float(np.angle(np.exp(1j * (asym - np.angle(v2[-1])))))
    delta += rest
    z = (k - q) / 2 - delta / math.pi
    zi = int(round(z))
    reliable = abs(z - zi) < 0.1 and abs(rest) < 0.2
    # zeros on the axis at w > 0: relative dips of |P|
    dips = ""
    if w_c > omega_lo:
        mags = np.abs(v1)
        rel = mags / np.maximum(np.abs(P0(g1)), 1e-300)
        if np.any(rel < 1e-9):
            dips = f"; |P(jω)| ≈ 0 near {g1[np.argmin(rel)]:.4g} rad/s (axis zero)"
            reliable = False
    detail = (f"det A: degree {k}, zero of order {q} at s = 0, {zi} zero(s) in Re s > 0 "
              f"(argument principle, count {z:.3f}, delay terms resolved up to "
              f"{w_c:.3g} rad/s){dips}")
    holds = reliable and zi == 0
    return PoleCheck(bool(holds), "argument principle on det A(jω)", max(zi, 0), bool(reliable),
                     detail)


def _origin_pole_ok(model: LoopModel, form: str) -> tuple[bool, str]:
    """A pole of h11/h22 at s = 0 must be simple with a real positive residue."""
    eps = np.array([1e-6, 1e-7])
    H = hybrid_matrix(model, eps, form)
    notes, ok = [], True
    for name, (i, j) in (("h11", (0, 0)), ("h22", (1, 1))):
        h = H[:, i, j]
        ratio = abs(h[1]) / abs(h[0]) if abs(h[0]) > 0 else 0.0
        if ratio < 3.0:
            continue                                    # bounded at 0: no pole
        if ratio > 30.0:
            ok = False
            notes.append(f"{name}: pole of order > 1 at s = 0")
            continue
        res = 1j * eps[1] * h[1]
        if res.real <= 0 or abs(res.imag) > 1e-3 * abs(res):
            ok = False
            notes.append(f"{name}: pole at s = 0 with residue {res:.4g} (not real > 0)")
        else:
            notes.append(f"{name}: simple pole at s = 0, residue {res.real:.4g} > 0")
    return ok, "; ".join(notes)


def pole_check(model: LoopModel, form: str = "derived") -> PoleCheck:
    """Condition (a) for the named form."""
    if form == "printed":
        return poles_printed(model)
    if form not in FORMS:
        raise ValueError(f"form must be one of {', '.join(FORMS)}, got {form!r}")
    pc = count_rhp_zeros(model) if form == "derived" else _ideal_poles(model)
    ok0, note0 = _origin_pole_ok(model, form)
    return replace(pc, holds=bool(pc.holds and ok0),
                   detail=pc.detail + (f"; {note0}" if note0 else ""))


def _ideal_poles(model: LoopModel) -> PoleCheck:
    sl = model.slave
    ok, rhp, d = _rational_poles(np.array([1.0, 0.0]), np.array([sl.m_bar, sl.c_bar, sl.k_bar]),
                                 "h22")
    return PoleCheck(ok, "roots of the ideal h22's denominator", rhp, True, d)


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
