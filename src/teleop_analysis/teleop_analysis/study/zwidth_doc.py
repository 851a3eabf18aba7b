"""The Z-width document: per scheme and round trip, the smallest impedance the operator
feels in free space (the study's ``free_space_impedance`` search: the transparency Bode
with the wall out of reach) and the stiffest wall held in sustained contact
(``max_wall_stiffness``: bisection on log k_w judged by the comparison's criterion).

:func:`cells` turns the study's rows into one :class:`Cell` per (scheme, round trip);
:func:`findings` says per scheme what the study found, with its numbers; :func:`plot`
draws both ends of the range; :func:`write` is the document.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from collections.abc import Sequence

from teleop_runs.criteria import describe

from teleop_analysis.compare.bode import AMPLITUDE, HARMONICS, PERIOD, PERIODS
from teleop_analysis.h1 import COHERENCE_MIN

from .engine import StudyResult
from .impedance import FREE_SPACE_X_W
from .points import BaseScenario
from .spec import StudySpec

FS = "free_space_impedance_"
KW = "max_wall_stiffness_"


@dataclass
class Cell:
    """One (scheme, round trip): the free-space |Z_t| and the stiffest wall held."""

    scheme: str
    round_trip: float             # s
    status: str                   # the row's status ("ok", "failed", "refused")
    reason: str
    z_low: float                  # N·m·s/rad, |Z_t| at the lowest coherent tone (NaN: none)
    low_hz: float                 # Hz, that tone
    z_min: float                  # N·m·s/rad, the smallest |Z_t| over the coherent tones
    z_min_hz: float
    h11_low: float                # N·m·s/rad, the analytic |h11| at low_hz (NaN: no model)
    coherent: int                 # tones with γ² ≥ COHERENCE_MIN
    ok_kw: float | None           # N·m/rad, the stiffest wall that passed (None: not min)
    fail_kw: float | None         # the softest that failed (None: none up to the limit)
    fail_mode: str
    runs: int

    @property
    def width_db(self) -> float:
        """20 log10 of |Z_e| of the stiffest wall held over the free-space |Z_t|, both at
        the lowest coherent tone (dB; NaN if either is missing): the Z-width there."""
        if self.ok_kw is None or not math.isfinite(self.z_low):
            return math.nan
        return 20.0 * math.log10(self.ok_kw / (2 * math.pi * self.low_hz) / self.z_low)


def _f(v) -> float:
    return math.nan if v is None else float(v)


def cells(spec: StudySpec, result: StudyResult) -> list[Cell]:
    """One cell per row, in the spec's order (controller, then round trip)."""
    out = []
    for r in result.rows:
        ok = r["status"] == "ok"
        out.append(Cell(
            r["controller"], float(r["round_trip"]), r["status"], r["reason"] or "",
            _f(r.get(FS + "abs_low")), _f(r.get(FS + "low_hz")), _f(r.get(FS + "abs_min")),
            _f(r.get(FS + "abs_min_hz")), _f(r.get(FS + "h11_abs_low")),
            int(r.get(FS + "coherent") or 0),
            r.get(KW + "ok_kw") if ok else None, r.get(KW + "fail_kw") if ok else None,
            (r.get(KW + "fail_mode") or "") if ok else "", int(r.get(KW + "runs") or 0)))
    return out


def _n(v: float, fmt: str = ".3g") -> str:
    return "—" if v is None or not math.isfinite(v) else f"{v:{fmt}}"


def _ms(rt: float) -> str:
    return f"{rt * 1e3:.0f} ms"


def _held(status: str, ok_kw, fail_kw, fail_mode: str, floor: float) -> str:
    """The stiffest wall held, in words (N·m/rad)."""
    if status != "ok":
        return status
    if ok_kw is None:
        return f"none ≥ {floor:g} ({fail_mode} at {floor:g})"
    if fail_kw is None:
        return f"≥ {ok_kw:g} (the limit)"
    return f"{ok_kw:g} ({fail_mode} at {fail_kw:g})"


def _wall(c: Cell, floor: float) -> str:
    return _held(c.status, c.ok_kw, c.fail_kw, c.fail_mode, floor)


def findings(scheme: str, cs: Sequence[Cell], floor: float) -> str:
    """What the study found for one scheme, in one paragraph with its numbers."""
    bad = [c for c in cs if c.status != "ok"]
    cs = [c for c in cs if c.status == "ok"]
    why = "".join(f" At {_ms(c.round_trip)} the point {c.status}: {c.reason}." for c in bad)
    if not cs:
        return f"- **{scheme}**: no point computed.{why}"
    parts = []
    z = [c for c in cs if math.isfinite(c.z_low)]
    if z:
        same = len({(f"{c.z_low:.3g}", c.low_hz) for c in z}) == 1 and len(z) > 1
        parts.append("free-space |Z_t| at the lowest coherent tone " + (
            f"{z[0].z_low:.3g} N·m·s/rad ({z[0].low_hz:g} Hz) at every round trip" if same
            else ", ".join(f"{c.z_low:.3g} N·m·s/rad at {_ms(c.round_trip)} ({c.low_hz:g} Hz)"
                           for c in z)))
        lo = min(z, key=lambda c: c.z_min)
        parts.append(f"the smallest over the coherent tones {lo.z_min:.3g} N·m·s/rad "
                     f"({lo.z_min_hz:g} Hz, {_ms(lo.round_trip)})")
        model = [c for c in z if math.isfinite(c.h11_low)]
        if model:
            err = max(abs(c.z_low - c.h11_low) / c.h11_low for c in model)
            parts.append(f"the analytic |h11| of the linear loop agrees within "
                         f"{err * 100:.2g} % at that tone")
        else:
            parts.append("no analytic h11 (the project's linear two-port model covers "
                         "impedance and smc only)")
    missing = [c for c in cs if not math.isfinite(c.z_low)]
    if missing:
        parts.append("no free-space tone with γ² ≥ "
                     f"{COHERENCE_MIN:g} at " + ", ".join(_ms(c.round_trip) for c in missing))
    walls = "; ".join(f"{_ms(c.round_trip)}: {_wall(c, floor)}" for c in cs)
    parts.append(f"stiffest wall held (N·m/rad): {walls}")
    ws = [c for c in cs if math.isfinite(c.width_db)]
    if ws:
        parts.append("Z-width at the lowest coherent tone " + ", ".join(
            f"{c.width_db:.0f} dB at {_ms(c.round_trip)}" for c in ws))
    return f"- **{scheme}**: " + "; ".join(parts) + "." + why


def table(cs: Sequence[Cell], floor: float) -> list[str]:
    lines = ["| scheme | round trip | free-space \\|Z_t\\| (tone) | smallest \\|Z_t\\| (tone) "
             "| analytic \\|h11\\| | stiffest wall held (N·m/rad) | Z-width | runs |",
             "|---|---|---|---|---|---|---|---|"]
    for c in cs:
        lines.append(
            f"| {c.scheme} | {_ms(c.round_trip)} | {_n(c.z_low)} ({_n(c.low_hz, 'g')} Hz) | "
            f"{_n(c.z_min)} ({_n(c.z_min_hz, 'g')} Hz) | {_n(c.h11_low)} | "
            f"{_wall(c, floor)} | {_n(c.width_db, '.0f')} dB | {c.runs} |")
    return lines


def plot(cs: Sequence[Cell], dts, path: Path, limit: float) -> None:
    """Per scheme over the round trip: the free-space |Z_t| and the stiffest wall held;
    and the stiffest wall held against dt (the sample-time study, if any)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    n = 3 if dts else 2
    fig, axes = plt.subplots(1, n, figsize=(4.3 * n, 3.6), dpi=90)
    left, mid = axes[0], axes[1]
    markers = "osD^v"
    for m, scheme in enumerate(dict.fromkeys(c.scheme for c in cs)):
        mine = [c for c in cs if c.scheme == scheme]
        x = [c.round_trip * 1e3 for c in mine]
        style = dict(marker=markers[m % len(markers)], ms=4, mfc="none", label=scheme)
        left.plot(x, [c.z_low for c in mine], "-", **style)
        mid.plot(x, [math.nan if c.ok_kw is None else c.ok_kw for c in mine], "-", **style)
    left.set_ylabel("free-space |Z_t| at the lowest\ncoherent tone (N·m·s/rad)", fontsize=8)
    mid.set_ylabel("stiffest wall held k_w (N·m/rad)", fontsize=8)
    mid.axhline(limit, color="0.6", ls=":", lw=1)
    for ax in (left, mid):
        ax.set_xlabel("round trip (ms)", fontsize=8)
    if dts:
        right = axes[2]
        for m, scheme in enumerate(dict.fromkeys(d[0] for d in dts)):
            mine = [d for d in dts if d[0] == scheme and d[2] == "ok" and d[3] is not None]
            right.plot([d[1] * 1e3 for d in mine], [d[3] for d in mine], "-",
                       marker=markers[m % len(markers)], ms=4, mfc="none", label=scheme)
        right.set_xscale("log")
        right.set_xlabel("sample time dt (ms), the file's own round trip", fontsize=8)
        right.set_ylabel("stiffest wall held k_w (N·m/rad)", fontsize=8)
        right.legend(fontsize=7)
    for ax in axes:
        ax.set_yscale("log")
        ax.grid(alpha=0.3, which="both")
    left.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


DT_SPREAD = 1.25        # max/min of k_w dt² over dt read as "scales as 1/dt²"


def dt_rows(result: StudyResult) -> list[tuple]:
    """(scheme, dt, status, ok_kw, fail_kw, fail_mode) of the sample-time study's rows."""
    return [(r["controller"], float(r["dt"]), r["status"], r.get(KW + "ok_kw"),
             r.get(KW + "fail_kw"), r.get(KW + "fail_mode") or "") for r in result.rows]


def upper_end(cs: Sequence[Cell], dts, floor: float) -> list[str]:
    """What sets the upper end: the same wall at every point, and how it moves with dt."""
    held = {c.ok_kw for c in cs if c.status == "ok"}
    out = []
    if len(held) == 1 and None not in held:
        k = held.pop()
        out.append(f"The stiffest wall held is the same, {k:g} N·m/rad, at every scheme and "
                   f"round trip of the table: the scheme and the delay do not set it.")
    else:
        out.append("The stiffest wall held differs between the points (table above).")
    if not dts:
        return out
    by_dt: dict[float, set] = {}
    for _, dt, status, ok, _, _ in dts:
        by_dt.setdefault(dt, set()).add(ok if status == "ok" else None)
    lines = [f"- dt = {dt * 1e3:g} ms: " + "; ".join(
        f"{scheme} {_held(status, ok, fail, mode, floor)}"
        for scheme, d, status, ok, fail, mode in dts if d == dt) for dt in sorted(by_dt)]
    out += ["", "With the sample time varied at the file's own round trip "
            "(`studies/z_width_dt.yaml`, table `z_width_dt.csv`):", "", *lines, ""]
    one = all(len(v) == 1 and None not in v for v in by_dt.values())
    if one:
        prod = [next(iter(v)) * dt ** 2 for dt, v in by_dt.items()]
        spread = max(prod) / min(prod)
        txt = (f"At each dt every scheme of that study holds the same wall, and k_w·dt² stays within "
               f"{min(prod):.3g} to {max(prod):.3g} N·m·s²/rad")
        out.append(txt + (f" (a spread of {spread:.2f}×): the upper end scales as 1/dt². It "
                          f"is the limit of the sampled slave against the wall, not of the "
                          f"scheme; the Z-width's scheme-dependent end here is the lower "
                          f"one." if spread <= DT_SPREAD else
                          f" (a spread of {spread:.2f}×): it moves with dt, not as 1/dt²."))
    else:
        out.append("At some dt the schemes hold different walls: the upper end is not "
                   "only the sampled slave's.")
    return out


def write(specs: Sequence[StudySpec], results: Sequence[StudyResult], figure: Path) -> str:
    """The document (Markdown); draws ``figure``."""
    spec, result = specs[0], results[0]
    kw = next(s.params for s in spec.searches if s.name == "max_wall_stiffness")
    cs = cells(spec, result)
    dts = dt_rows(results[1]) if len(results) > 1 else []
    plot(cs, dts, figure, kw["max"])
    sc = BaseScenario(spec.scenario).resolve(spec.overrides)[1].values
    runs = sum(c.runs for c in cs) + sum(int(r.get(KW + "runs") or 0)
                                         for res in results[1:] for r in res.rows)
    lines = [
        "# Z-width: the free-space impedance and the stiffest wall, per scheme and delay",
        "",
        "Generated by `python -m teleop_analysis.study.documents z_width` (`make studies`) "
        "from `studies/z_width.yaml` and `studies/z_width_dt.yaml`; the tables are "
        "`z_width.csv` and `z_width_dt.csv` beside this file.",
        "",
        "## Method",
        "",
        "The Z-width of a haptic interface is the range of impedances it can render: from "
        "what the operator feels moving it in free space (the lower end: the smaller, the "
        "more transparent) to the stiffest environment it displays stably (the upper end). "
        "Per scheme and round trip (T1 = T2 = half of it), on `config/paper.yaml` with the "
        f"path compressed to {sc['duration']:g} s:",
        "",
        "- **free-space |Z_t|, measured**: the transparency Bode of the comparison "
        "(`teleop_analysis.compare.bode.measure_bode`: a periodic force multisine of "
        f"{len(HARMONICS)} tones, {HARMONICS[0] / PERIOD:g}–{HARMONICS[-1] / PERIOD:g} Hz, "
        f"{AMPLITUDE:g} N·m each, added to the hand while it holds the path's level; Z_t = "
        f"F_h/V_m by H1 over {PERIODS} periods of {PERIOD:g} s, γ² per tone) with the wall "
        f"moved to x_w = {FREE_SPACE_X_W:g} rad, out of reach of any bounded run. A tone is "
        f"read only where γ² ≥ {COHERENCE_MIN:g}. Stated: |Z_t| at the lowest coherent "
        "tone and the smallest |Z_t| over the coherent tones; beside them the analytic "
        "h11 of the derived linear loop (`teleop_analysis.report.transparency`, Z_t = h11 "
        "in free space) where the project has that model (impedance and smc).",
        f"- **stiffest wall held**: the largest k_w in [{kw['min']:g}, {kw['max']:g}] "
        "N·m/rad whose run passes the comparison's criterion, by bisection on log10 k_w "
        f"to {kw['resolution']:g} decade (k_w rounded to three figures; ≥: passed at the "
        "limit). The bisection tries the limit, then the floor, then halves, and assumes "
        f"the passing walls form one interval from the floor up. {runs} runs of the "
        f"bisection and {len(cs)} Bode runs in all.",
        "- **Z-width** (dB): |Z_e| = k_w/ω of the stiffest wall held over the free-space "
        "|Z_t|, both at the lowest coherent tone.",
        "",
        "Criteria in force: " + describe(),
        "",
        f"![z_width]({figure.name})",
        "",
        "## Per scheme",
        "",
    ]
    for scheme in dict.fromkeys(c.scheme for c in cs):
        lines.append(findings(scheme, [c for c in cs if c.scheme == scheme], kw["min"]))
    lines += ["", "## Table", "", *table(cs, kw["min"]), ""]
    lines += ["## What sets the upper end", "",
              *upper_end(cs, dts, kw["min"]), ""]
    return "\n".join(lines)
