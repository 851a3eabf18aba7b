r"""Llewellyn's condition (a): the poles of h11 and h22, for :mod:`teleop_analysis.llewellyn`.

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
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from .hybrid import FORMS, LoopModel, characteristic, hybrid_matrix, printed_rational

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
