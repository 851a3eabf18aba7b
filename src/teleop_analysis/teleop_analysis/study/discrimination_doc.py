"""The stiffness-discrimination document: does the operator feel a change of wall
stiffness? Per scheme, |Z_t| felt in held contact (the study's ``wall_impedance`` search:
the transparency Bode against the point's wall) over a sweep of k_w, and its slope
d log|Z_t| / d log k_w (1: the felt impedance follows the wall's, perfect
discrimination; 0: the operator feels the same whatever the wall).

:func:`series` turns a study's rows into one :class:`Series` per scheme, read at one tone
(the lowest tone coherent at every wall); :func:`slope` is the least-squares slope;
:func:`findings` says per scheme what the study found; :func:`plot` and :func:`write`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from collections.abc import Sequence

import numpy as np

from teleop_runs.criteria import describe

from teleop_analysis.compare.bode import AMPLITUDE, HARMONICS, PERIOD, PERIODS
from teleop_analysis.h1 import COHERENCE_MIN

from .engine import StudyResult
from .impedance import TONES_HZ
from .points import BaseScenario
from .spec import StudySpec

KEY = "wall.k_w"
WZ = "wall_impedance_"
# slope -> words (the lower bound of each band)
WORDS = ((0.8, "feels a change of wall stiffness nearly as the wall changes"),
         (0.3, "feels a change of wall stiffness, attenuated"),
         (0.05, "feels a change of wall stiffness only faintly"),
         (-math.inf, "does not feel a change of wall stiffness"))
# the scheme's slave-side coupling spring (N·m/rad), for the series-spring comparison
SLAVE_SPRING = {"impedance": ("slave", "impedance", "k_bar"),
                "smc": ("slave", "impedance", "k_bar"),
                "pd": ("pd", "k_s"), "wave": ("wave", "k_s"), "tdpa": ("tdpa", "k_s")}


def slope(k_w: Sequence[float], z: Sequence[float]) -> float:
    """The least-squares slope of log|Z_t| on log k_w (NaN with fewer than two points)."""
    x, y = np.log(np.asarray(k_w, float)), np.log(np.asarray(z, float))
    if len(x) < 2:
        return math.nan
    return float(np.polyfit(x, y, 1)[0])


def _s3(v: float) -> str:
    """A slope to three decimals (a flat line's -1e-17 is 0.000, not -0.000)."""
    return f"{round(v, 3) + 0.0:.3f}"


def words(s: float) -> str:
    return next(w for lo, w in WORDS if s >= lo)


@dataclass
class Series:
    """One scheme along the sweep of k_w (lists in the axis' order)."""

    scheme: str
    k_w: list                     # N·m/rad
    hz: float                     # the tone read (NaN: none coherent at every wall)
    z_t: list                     # N·m·s/rad, |Z_t| at hz (NaN where not read)
    z_e: list                     # N·m·s/rad, |Z_e| = |b_w + k_w/(jω)| at hz
    coherence: list               # γ² at hz (at the lowest tone if hz is NaN)
    in_contact: list              # the slave stayed on the wall through the averaged periods
    reasons: dict                 # k_w -> why its point failed or was refused
    spring: float = math.nan      # N·m/rad, the slave's coupling spring (NaN: unknown)

    @property
    def slope(self) -> float:
        ok = [(k, z) for k, z in zip(self.k_w, self.z_t) if math.isfinite(z)]
        return slope(*zip(*ok)) if len(ok) >= 2 else math.nan

    @property
    def ideal_slope(self) -> float:
        """The same slope of |Z_e| (what perfect transparency would give)."""
        return slope(self.k_w, self.z_e) if math.isfinite(self.hz) else math.nan


def _spring(spec: StudySpec, scheme: str) -> float:
    if scheme not in SLAVE_SPRING:
        return math.nan
    v = BaseScenario(spec.scenario).resolve((*spec.overrides, f"controller={scheme}"))[1].values
    for part in SLAVE_SPRING[scheme]:
        v = v[part]
    return float(v)


def series(spec: StudySpec, result: StudyResult) -> list[Series]:
    """One series per controller, in the spec's order."""
    b_w = BaseScenario(spec.scenario).resolve(spec.overrides)[1].values["wall"]["b_w"]
    walls = [float(k) for k in spec.axes[KEY]]
    out = []
    for scheme in spec.axes["controller"]:
        rows = {float(r[KEY]): r for r in result.rows if r["controller"] == scheme}
        good = {k: r for k, r in rows.items() if r["status"] == "ok"}
        reasons = {k: f"{r['status']}: {r['reason']}" for k, r in rows.items()
                   if r["status"] != "ok"}
        hz = next((f for f in TONES_HZ if good and len(good) == len(walls) and all(
            (r.get(f"{WZ}coh_{f:g}hz") or 0.0) >= COHERENCE_MIN for r in good.values())),
            math.nan)
        read = hz if math.isfinite(hz) else TONES_HZ[0]
        z_t, z_e, coh, contact = [], [], [], []
        for k in walls:
            r = good.get(k)
            coh.append(math.nan if r is None else float(r.get(f"{WZ}coh_{read:g}hz")))
            z_t.append(float(r[f"{WZ}abs_{hz:g}hz"]) if r is not None and math.isfinite(hz)
                       else math.nan)
            z_e.append(abs(b_w + k / (1j * 2 * math.pi * read)))
            contact.append(None if r is None else bool(r.get(f"{WZ}in_contact")))
        out.append(Series(scheme, walls, hz, z_t, z_e, coh, contact, reasons,
                          _spring(spec, scheme)))
    return out


def findings(s: Series) -> str:
    """What the sweep shows for one scheme, with its numbers."""
    why = "".join(f" At k_w = {k:g} the point {r}." for k, r in s.reasons.items())
    lost = [k for k, c in zip(s.k_w, s.in_contact) if c is False]
    lost_txt = (f" The slave left the wall during the averaged periods at k_w = "
                f"{', '.join(f'{k:g}' for k in lost)}." if lost else "")
    if not math.isfinite(s.hz):
        best = max((c for c in s.coherence if math.isfinite(c)), default=math.nan)
        return (f"- **{s.scheme}**: no tone has γ² ≥ {COHERENCE_MIN:g} at every wall (at "
                f"{TONES_HZ[0]:g} Hz γ² is at most {best:.2f}): the force felt is not a "
                f"linear, periodic response to the hand's motion there, so Z_t is not read "
                f"and the study cannot say whether the operator feels the change."
                + lost_txt + why)
    i, j = int(np.argmin(s.k_w)), int(np.argmax(s.k_w))
    return (f"- **{s.scheme}**: slope {_s3(s.slope)} at {s.hz:g} Hz (|Z_e| itself: "
            f"{_s3(s.ideal_slope)}): the operator {words(s.slope)}. From k_w = {s.k_w[i]:g} to "
            f"{s.k_w[j]:g} N·m/rad ({s.k_w[j] / s.k_w[i]:.3g}×) the felt |Z_t| goes from "
            f"{s.z_t[i]:.3g} to {s.z_t[j]:.3g} N·m·s/rad ({s.z_t[j] / s.z_t[i]:.3g}×), "
            f"against the wall's |Z_e| of {s.z_e[i]:.3g} to {s.z_e[j]:.3g}." + _spring_txt(s)
            + lost_txt + why)


def _spring_txt(s: Series) -> str:
    """The felt |Z_t| as a spring, ω|Z_t|, beside the slave's coupling spring k in series
    with the wall, k k_w / (k + k_w)."""
    w = 2 * math.pi * s.hz
    felt = [w * z for z in s.z_t if math.isfinite(z)]
    if not felt or not math.isfinite(s.spring):
        return ""
    series_k = [s.spring * k / (s.spring + k) for k in s.k_w]
    return (f" As a spring, ω|Z_t| = {min(felt):.3g} to {max(felt):.3g} N·m/rad; the slave's "
            f"coupling spring ({s.spring:g} N·m/rad) in series with the wall would give "
            f"{min(series_k):.3g} to {max(series_k):.3g}.")


def table(ss: Sequence[Series]) -> list[str]:
    walls = ss[0].k_w
    lines = ["| scheme | tone | " + " | ".join(f"k_w = {k:g}" for k in walls)
             + " | slope |", "|---" * (len(walls) + 3) + "|"]
    for s in ss:
        cells = [("—" if not math.isfinite(z) else f"{z:.3g}") + f" (γ² {c:.3f})"
                 for z, c in zip(s.z_t, s.coherence)]
        tone = f"{s.hz:g} Hz" if math.isfinite(s.hz) else "none coherent"
        sl = "—" if not math.isfinite(s.slope) else _s3(s.slope)
        lines.append(f"| {s.scheme} | {tone} | " + " | ".join(cells) + f" | {sl} |")
    ref = next((s for s in ss if math.isfinite(s.hz)), None)
    if ref is not None:
        lines.append(f"| wall \\|Z_e\\| | {ref.hz:g} Hz | "
                     + " | ".join(f"{z:.3g}" for z in ref.z_e)
                     + f" | {_s3(ref.ideal_slope)} |")
    return lines


def plot(ss: Sequence[Series], path: Path) -> None:
    """|Z_t| felt against k_w per scheme (log-log), with the wall's |Z_e|."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(5.6, 4.0), dpi=90)
    for s in ss:
        if math.isfinite(s.hz):
            ax.plot(s.k_w, s.z_t, "o-", ms=3, label=f"{s.scheme} ({s.hz:g} Hz)")
    ref = next((s for s in ss if math.isfinite(s.hz)), None)
    if ref is not None:
        ax.plot(ref.k_w, ref.z_e, "k:", lw=1, label=f"wall |Z_e| ({ref.hz:g} Hz)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("wall stiffness k_w (N·m/rad)", fontsize=8)
    ax.set_ylabel("|Z_t| felt in held contact (N·m·s/rad)", fontsize=8)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def write(specs: Sequence[StudySpec], results: Sequence[StudyResult], figure: Path) -> str:
    """The document (Markdown); draws ``figure``."""
    spec, result = specs[0], results[0]
    ss = series(spec, result)
    plot(ss, figure)
    sc = BaseScenario(spec.scenario).resolve(spec.overrides)[1].values
    rt = sc["channel"]["T1"] + sc["channel"]["T2"]
    bands = "; ".join(f"≥ {lo:g}: {w}" for lo, w in WORDS if math.isfinite(lo))
    lines = [
        "# Stiffness discrimination: does the operator feel a change of wall stiffness?",
        "",
        "Generated by `python -m teleop_analysis.study.documents stiffness_discrimination` "
        "(`make studies`) from `studies/stiffness_discrimination.yaml`; the table is "
        "`stiffness_discrimination.csv` beside this file.",
        "",
        "## Method",
        "",
        "Per scheme and wall stiffness k_w, on `config/paper.yaml` with the path compressed "
        f"to {sc['duration']:g} s and the file's own round trip ({rt * 1e3:.0f} ms), the "
        "impedance the operator feels with the slave held against the wall: the "
        "transparency Bode of the comparison (`teleop_analysis.compare.bode.measure_bode`: "
        f"a periodic force multisine of {len(HARMONICS)} tones, "
        f"{HARMONICS[0] / PERIOD:g}–{HARMONICS[-1] / PERIOD:g} Hz, {AMPLITUDE:g} N·m each, "
        f"added to the hand; Z_t = F_h/V_m by H1 over {PERIODS} periods of {PERIOD:g} s, γ² "
        f"per tone). Each scheme is read at the lowest tone whose γ² ≥ {COHERENCE_MIN:g} "
        "at every wall; its slope is the least-squares slope of log|Z_t| on log k_w over "
        "the sweep, beside the same slope of the wall's own |Z_e| = |b_w + k_w/(jω)| (what "
        "a perfectly transparent teleoperator would transmit). In words: " + bands
        + "; below: does not feel it.",
        "",
        "Criteria in force: " + describe(),
        "",
        f"![stiffness_discrimination]({figure.name})",
        "",
        "## Per scheme",
        "",
        *(findings(s) for s in ss),
        "",
        "## Table",
        "",
        "|Z_t| (N·m·s/rad) at the scheme's tone, with γ² there:",
        "",
        *table(ss),
        "",
    ]
    return "\n".join(lines)
