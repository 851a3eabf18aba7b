"""The stability maps' document: per scheme, the largest stable round trip over a grid of
its two main gains (the study's ``max_round_trip`` search) beside the analysis's certified
bound at the same gains (``theory_round_trip``).

Each map's spec has exactly two groups of axes (a gain, or gains zipped that move
together): the first is the map's x, the second its y. :func:`grid` turns a study's rows
into arrays on that grid (:class:`MapGrid`); :func:`findings` says in numbers what a map
shows; :func:`plot` draws the maps; :func:`write` is the document.
"""
from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from collections.abc import Sequence

import numpy as np

from teleop_runs.criteria import describe

from .engine import StudyResult
from .points import BaseScenario
from .spec import StudySpec

SCHEMES = ("impedance", "smc", "pd", "wave", "tdpa")
MISSING = math.nan


@dataclass
class MapGrid:
    """One scheme's map. Arrays are (len(y), len(x)), in s; NaN where a point has no result.

    ``ok``: the largest round trip that passed (0: not even one sample each way);
    ``capped``: it passed at the search's limit (the true largest is at least ``ok``);
    ``bounded``: the same with divergence as the only failure (``bounded_capped``: bounded
    at the limit); ``fail_mode``: how the
    smallest failing round trip failed ("" if none failed); ``theory``: the certified bound
    (inf: any delay); ``source``: the analysis."""

    scheme: str
    x_label: str
    y_label: str
    x: list
    y: list
    ok: np.ndarray
    capped: np.ndarray
    bounded: np.ndarray
    bounded_capped: np.ndarray
    fail_mode: np.ndarray
    theory: np.ndarray
    source: str
    limit: float
    own_rt: float = math.nan          # s, the scenario's own round trip
    own_pass: np.ndarray | None = None   # 1.0: the run at own_rt passes the criterion


def _label(group: Sequence[str]) -> str:
    return " = ".join(group)


def tick(value) -> str:
    """An axis value as text: a number, or an arm's per-joint list as ``a/b``."""
    if isinstance(value, (list, tuple)):
        return "/".join(f"{v:g}" for v in value)
    return f"{value:g}"


def _value(v) -> float:
    return MISSING if v is None else float(v)


def grid(spec: StudySpec, result: StudyResult) -> MapGrid:
    """The map of one study (its spec's two axis groups as x and y)."""
    if len(spec.groups) != 2:
        raise ValueError(f"a stability map needs two axis groups, the spec has "
                         f"{len(spec.groups)}")
    gx, gy = spec.groups
    xs, ys = list(spec.axes[gx[0]]), list(spec.axes[gy[0]])
    shape = (len(ys), len(xs))
    ok, capped, bounded, bcapped, theory, own = (np.full(shape, MISSING) for _ in range(6))
    fail = np.full(shape, "", dtype=object)
    source = ""
    for row in result.rows:
        i, j = ys.index(row[gy[0]]), xs.index(row[gx[0]])
        if row["status"] != "ok":
            fail[i, j] = row["status"]
            continue
        lo, hi = row["max_round_trip_ok_rt"], row["max_round_trip_fail_rt"]
        ok[i, j] = 0.0 if lo is None else lo
        capped[i, j] = float(hi is None)
        b = row["max_round_trip_bounded_rt"]
        bounded[i, j] = 0.0 if b is None else b
        bcapped[i, j] = float(row["max_round_trip_bounded_fail_rt"] is None)
        own[i, j] = float(row["failure"] == "")
        fail[i, j] = row["max_round_trip_fail_mode"] or ""
        theory[i, j] = _value(row["theory_round_trip_bound_rt"])
        # the analysis, without the per-point detail after its name
        source = (row["theory_round_trip_source"] or source).split(":")[0]
    controller = dict(item.split("=", 1) for item in spec.overrides
                      if item.startswith("controller="))["controller"]
    limit = next(s.params["max"] for s in spec.searches if s.name == "max_round_trip")
    ch = BaseScenario(spec.scenario).resolve(spec.overrides)[1].values["channel"]
    return MapGrid(controller, _label(gx), _label(gy), xs, ys, ok, capped, bounded, bcapped,
                   fail, theory, source, limit, ch["T1"] + ch["T2"], own)


def _ms(v: float) -> str:
    if math.isnan(v):
        return "—"
    if math.isinf(v):
        return "∞"
    return f"{v * 1e3:.0f}"


def _at(m: MapGrid, i: int, j: int) -> str:
    return f"{m.x_label} = {tick(m.x[j])}, {m.y_label} = {tick(m.y[i])}"


def findings(m: MapGrid) -> list[str]:
    """What the map shows, in sentences with its numbers."""
    n = m.ok.size
    done = ~np.isnan(m.ok)
    out = []
    at_cap = int(np.nansum(m.capped))
    out.append(f"{at_cap} of {n} gain pairs pass up to the {m.limit * 1e3:.0f} ms limit.")
    zero = done & (m.ok == 0)
    if zero.any():
        modes = sorted({str(f) for f in m.fail_mode[zero] if f})
        out.append(f"{int(zero.sum())} fail already at one sample each way "
                   f"({', '.join(modes) or 'failure'}).")
    inner = done & (m.ok > 0) & (m.capped == 0)
    if inner.any():
        i, j = np.unravel_index(np.nanargmin(np.where(inner, m.ok, np.inf)), m.ok.shape)
        k, l_ = np.unravel_index(np.nanargmax(np.where(inner, m.ok, -np.inf)), m.ok.shape)
        if m.ok[i, j] == m.ok[k, l_]:
            out.append(f"The other {int(inner.sum())} hold to {_ms(m.ok[i, j])} ms.")
        else:
            out.append(f"The others hold to between {_ms(m.ok[i, j])} ms ({_at(m, i, j)}) "
                       f"and {_ms(m.ok[k, l_])} ms ({_at(m, k, l_)}).")
    if m.own_pass is not None:
        gap = done & (m.own_pass == 1) & (m.ok < m.own_rt)
        if gap.any():
            out.append(f"**At {int(gap.sum())} pairs the run at the scenario's own "
                       f"{m.own_rt * 1e3:.0f} ms passes although the bisection found a "
                       f"failure below it**: there the passing round trips are not one "
                       f"interval from one sample up, and the number shown is not the "
                       f"largest that passes.")
    failing = done & (m.capped == 0)
    diverged = failing & (m.fail_mode == "diverged")
    lost = failing & ~diverged
    if lost.any():
        always = bool(not diverged.any() and (m.bounded_capped[failing] == 1).all())
        counts = Counter(str(f) for f in m.fail_mode[lost])
        modes = ", ".join(f"{mode}: {n}" for mode, n in sorted(counts.items()))
        out.append(f"At {int(lost.sum())} of the {int(failing.sum())} failing pairs the first "
                   f"failure is not divergence ({modes})"
                   + (": every run stays bounded up to the limit." if always else "."))
    elif failing.any():
        out.append("Where a pair fails, it fails by diverging.")
    odd = diverged & (m.bounded_capped == 1)
    if odd.any():
        i, j = np.argwhere(odd)[0]
        where = ("diverges at one sample each way" if m.ok[i, j] == 0 else
                 f"passes to {_ms(m.ok[i, j])} ms, diverges within the bisection's "
                 f"resolution above it")
        out.append(f"**At {int(odd.sum())} pairs the first failure is a divergence, yet the "
                   f"run at the limit stays bounded** (e.g. {_at(m, i, j)}: {where}): there "
                   f'the bounded round trips are not one interval, and "bounded" reads the '
                   f"limit.")
    return out + _theory_findings(m, done, at_cap)


def _theory_findings(m: MapGrid, done: np.ndarray, at_cap: int) -> list[str]:
    """What the map shows against the analysis's bound, in sentences."""
    n = m.ok.size
    out: list[str] = []
    finite = done & np.isfinite(m.theory)
    if done.any() and np.isnan(m.theory[done]).all():
        out.append(f"No analysis bounds the round trip here: {m.source}.")
    elif np.isinf(m.theory[done]).all():
        out.append(f"The analysis ({m.source}) certifies any delay at every pair; the runs "
                   f"stay bounded up to the limit at {int(np.nansum(m.bounded_capped))} of "
                   f"{n} and pass the whole criterion at {at_cap}.")
        unbounded = done & (m.bounded_capped == 0)
        if unbounded.any():
            i, j = np.argwhere(unbounded)[0]
            out.append(f"**At {int(unbounded.sum())} pairs a run diverges although the "
                       f"analysis certifies any delay** (e.g. {_at(m, i, j)}: bounded to "
                       f"{_ms(m.bounded[i, j])} ms).")
    elif finite.any():
        certified = finite & (m.theory > 0)
        top = f" (up to {_ms(np.nanmax(m.theory[finite]))} ms)" if certified.any() else ""
        out.append(f"The analysis ({m.source}) certifies a delay at {int(certified.sum())} "
                   f"of {n} pairs{top}.")
        tol = 2 * m.limit / 50                   # the bisection's resolution, at most
        unbounded_below = done & (m.bounded_capped == 0) & (m.bounded < m.theory - tol)
        below = done & (m.capped == 0) & (m.ok < m.theory - tol)
        if unbounded_below.any():
            i, j = np.argwhere(unbounded_below)[0]
            out.append(f"**At {int(unbounded_below.sum())} pairs a run diverges below the "
                       f"certified bound** (e.g. {_at(m, i, j)}: bounded to "
                       f"{_ms(m.bounded[i, j])} ms against {_ms(m.theory[i, j])} ms).")
        else:
            out.append("No run diverges below the certified bound.")
        if below.any():
            i, j = np.argwhere(below)[0]
            out.append(f"At {int(below.sum())} pairs the contact fails below it (e.g. "
                       f"{_at(m, i, j)}: {_ms(m.ok[i, j])} ms against {_ms(m.theory[i, j])} "
                       f"ms): the bound is about stability, not about keeping contact.")
    return out


def table(m: MapGrid) -> list[str]:
    """The map as a Markdown table: per cell the largest stable round trip (ms; ≥: at the
    limit), bounded to, and the certified bound in brackets."""
    head = f"| {m.y_label} \\ {m.x_label} | " + " | ".join(tick(v) for v in m.x) + " |"
    lines = [head, "|---" * (len(m.x) + 1) + "|"]
    for i, yv in enumerate(m.y):
        cells = []
        for j in range(len(m.x)):
            if math.isnan(m.ok[i, j]):
                cells.append(str(m.fail_mode[i, j]) or "—")
                continue
            ge = "≥ " if m.capped[i, j] else ""
            b = "" if m.bounded[i, j] == m.ok[i, j] else f", bounded {_ms(m.bounded[i, j])}"
            cells.append(f"{ge}{_ms(m.ok[i, j])}{b} [{_ms(m.theory[i, j])}]")
        lines.append(f"| {tick(yv)} | " + " | ".join(cells) + " |")
    return lines


def plot(maps: Sequence[MapGrid], path: Path) -> None:
    """One panel per scheme: colour the largest stable round trip, each cell's text that
    value (ms) over the certified bound in brackets."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    cols = 3
    rows = math.ceil(len(maps) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.4 * cols, 3.9 * rows), dpi=90,
                             squeeze=False, layout="constrained")
    vmax = max(m.limit for m in maps)
    image = None
    for ax, m in zip(axes.flat, maps):
        image = ax.imshow(m.ok, origin="lower", cmap="viridis", vmin=0.0, vmax=vmax,
                          aspect="auto")
        for i in range(len(m.y)):
            for j in range(len(m.x)):
                ge = "≥" if m.capped[i, j] == 1 else ""
                ax.text(j, i, f"{ge}{_ms(m.ok[i, j])}\n[{_ms(m.theory[i, j])}]",
                        ha="center", va="center", fontsize=7,
                        color="white" if not m.ok[i, j] > 0.6 * vmax else "black")
        ax.set_xticks(range(len(m.x)), [tick(v) for v in m.x])
        ax.set_yticks(range(len(m.y)), [tick(v) for v in m.y])
        ax.set_xlabel(m.x_label, fontsize=8)
        ax.set_ylabel(m.y_label, fontsize=8)
        ax.set_title(f"{m.scheme}", fontsize=9)
    for ax in list(axes.flat)[len(maps):]:
        ax.axis("off")
    if image is not None:
        bar = fig.colorbar(image, ax=axes.ravel().tolist(), shrink=0.8)
        bar.set_label("largest stable round trip (s)")
    fig.suptitle("largest stable round trip, ms (≥: at the limit); [certified bound, ms]",
                 fontsize=9)
    fig.savefig(path)
    plt.close(fig)


def write(specs: Sequence[StudySpec], results: Sequence[StudyResult], figure: Path) -> str:
    """The document (Markdown); draws ``figure``."""
    maps = [grid(s, r) for s, r in zip(specs, results)]
    plot(maps, figure)
    limit = max(m.limit for m in maps)
    resolution = next(s.params["resolution"] for s in specs[0].searches
                      if s.name == "max_round_trip")
    base = " ".join(specs[0].overrides)
    duration = BaseScenario(specs[0].scenario).resolve(specs[0].overrides)[1].values["duration"]
    shape = " × ".join(sorted({f"{len(m.x)} × {len(m.y)}" for m in maps}))
    runs = sum(int(r.get("max_round_trip_runs") or 0) for res in results for r in res.rows)
    lines = [
        "# Stability maps: the largest stable round trip over each scheme's gains",
        "",
        "Generated by `python -m teleop_analysis.study.documents stability_maps` (`make "
        "studies`) from `studies/stability_map_<scheme>.yaml`; the tables are "
        "`stability_map_<scheme>.csv` beside this file, one row per gain pair.",
        "",
        "## Method",
        "",
        f"For every pair of gains on a {shape} grid, the study bisects the round trip "
        f"(T1 = T2, whole samples, from one sample each way up to {limit * 1e3:.0f} ms, to "
        f"{resolution * 1e3:.0f} ms or 2 %) on the reference simulator, which the lock-step "
        f"distributed system reproduces bit for bit. A run *passes* when it is bounded and "
        f"its contact in the held window is sustained and does not oscillate (the "
        f"comparison's criterion, `teleop_analysis.compare.measures.failure_mode`, on the "
        f"thresholds of `teleop_runs.criteria`); *bounded* repeats the bisection with "
        f"divergence as the only failure. The bisection assumes the passing round trips "
        f"form one interval from one sample up; a map cell is what it found under that "
        f"assumption. {runs} runs in all.",
        "",
        f"The scenario is `config/paper.yaml` with a path compressed to {duration:g} s (each "
        f"spec's "
        f"`set`: `{base}` for the first map): the stability question needs the contact "
        f"and the hold, not the paper's 50 s.",
        "",
        "Beside each cell, in brackets: the round trip the analysis certifies at the same "
        "gains (`teleop_analysis.compare.maxdelay.theory`): Llewellyn's absolute stability "
        "on the derived loop model for the impedance and sliding-mode laws, the damping "
        "condition 4 b_m b_s ≥ k_m k_s T² for pd (sufficient), passivity for wave and tdpa "
        "(any delay: ∞). A certified bound of 0 means the analysis certifies no delay.",
        "",
        "Criteria in force: " + describe(),
        "",
        f"![stability maps]({figure.name})",
        "",
    ]
    for spec, m in zip(specs, maps):
        extra = [o for o in spec.overrides if "observer" in o]
        lines += [f"## {m.scheme}", ""]
        if extra:
            lines += [f"Observers: `{' '.join(extra)}`.", ""]
        lines += [" ".join(findings(m)), "",
                  'Largest stable round trip (ms; ≥: passed at the limit; "bounded": the '
                  "largest without divergence where it differs) [certified, ms]:", ""]
        lines += table(m) + [""]
    return "\n".join(lines)
