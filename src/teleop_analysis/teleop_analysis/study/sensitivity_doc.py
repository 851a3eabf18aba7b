"""The sensitivity document: every scheme with one parameter varied (one spec per
parameter: the axis ``controller`` crossed with the parameter's axis group), its metrics
and verdict at the scenario's own delays and its largest stable round trip.

A noise study crosses a third group, the *realisations* (:data:`REALISATION`: both sides'
noise seeds, zipped): per scheme and parameter value, the verdict passes only if every
realisation's does, the largest stable round trip is the smallest over the realisations (its
spread, min–max, in the table and the figure), the tracking RMS and held-force std the
largest.

:func:`curves` turns a study's rows into per-scheme series (:class:`Curve`);
:func:`findings` says what a series shows, with its numbers; :func:`plot` draws them;
:func:`write` is the document.
"""
from __future__ import annotations

import dataclasses
import math
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from collections.abc import Sequence

from teleop_runs.criteria import describe

from .engine import StudyResult
from .points import BaseScenario
from .spec import StudySpec

# the specs (studies/sensitivity_<name>.yaml) and what each varies, in words
PARAMETERS = {"observer": "observer gain L (/s), both sides",
              "dt": "sample time dt (s)",
              "master_model": "master model m̂_m (kg·m²), ĉ_m zipped at the same ratio",
              "operator": "operator hand k_h (N·m/rad), b_h zipped, and its tremor (N·m): "
                          "soft, paper, stiff, paper with a tremor of two amplitudes",
              "velocity_noise": "velocity noise σ_v (rad/s), both sides",
              "position_noise": "position noise σ_x (rad), both sides",
              "quantisation": "encoder resolution q_x (rad), both sides, velocity "
                              "differenced"}


PANELS_PER_ROW = 4     # parameters side by side in the figure
# the realisation axis group: the noise seeds of both sides, zipped (a spec without it has
# one realisation per point)
REALISATION = ("master.sensing.seed", "slave.sensing.seed")


@dataclass
class Curve:
    """One scheme's results along the parameter (lists in the axis' order)."""

    scheme: str
    values: list         # the points' labels (str): the value, or the group's values a/b/c
    ok_rt: list          # s, the largest stable round trip (0: not one sample; None: no row)
    capped: list         # passed at the search's limit
    verdict: list        # the criterion at the scenario's own delays ("" passes)
    tracking: list       # rad, free-motion tracking RMS at the scenario's own delays
    hold: list           # (mean, std) N·m of the held contact force
    digests: list        # the trajectory's digest at the own delays
    reasons: dict        # value -> why its point failed or was refused (none: computed)
    own_rt: float = 0.1  # s, the scenario's own round trip (T1 + T2)
    # with realisations (REALISATION), per value over them: ok_rt and capped are the
    # smallest's, verdict counts the failing ones, tracking and the hold std the largest,
    # the hold mean their mean, digests a tuple (one per realisation)
    seeds: int = 1       # realisations per value (1: the spec has no REALISATION group)
    rt_span: list | None = None        # (s, s, capped) smallest, largest ok_rt, largest capped
    tracking_span: list | None = None  # (rad, rad) smallest, largest tracking RMS


PER_VALUE = ("values", "ok_rt", "capped", "verdict", "tracking", "hold", "digests",
             "rt_span", "tracking_span")    # the Curve's lists, one item per value


def _param_group(spec: StudySpec) -> tuple[str, ...]:
    groups = [g for g in spec.groups if g not in (("controller",), REALISATION)]
    if len(groups) != 1:
        raise ValueError("a sensitivity spec crosses controller with one axis group "
                         f"(and optionally the realisations {' = '.join(REALISATION)})")
    return groups[0]


def realisations(spec: StudySpec) -> list[tuple]:
    """The spec's realisations: the :data:`REALISATION` group's points (tuples of seeds),
    or one empty tuple for a spec without that group."""
    if REALISATION not in spec.groups:
        if any(k in spec.axes for k in REALISATION):
            raise ValueError(f"the realisations are the axes {', '.join(REALISATION)} "
                             f"zipped, both or neither")
        return [()]
    seeds = list(zip(*(spec.axes[k] for k in REALISATION)))
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"{' = '.join(REALISATION)}: a realisation twice")
    return seeds


def labels(spec: StudySpec, group: Sequence[str]) -> tuple[list[tuple], list[str]]:
    """The group's points (tuples of its axes' values, in order) and their labels: the first
    axis' value where that names each point alone, else every axis' value, ``a/b/c``."""
    points = list(zip(*(spec.axes[k] for k in group)))
    if len({p[0] for p in points}) == len(points):
        return points, [f"{p[0]:g}" for p in points]
    return points, ["/".join(f"{v:g}" for v in p) for p in points]


def curves(spec: StudySpec, result: StudyResult) -> tuple[str, list[Curve]]:
    """(the parameter's label, a curve per controller in the spec's order); with
    realisations each value's items are over all of them (:class:`Curve`)."""
    group = _param_group(spec)
    seeds = realisations(spec)
    seed_keys = REALISATION if seeds != [()] else ()
    ch = BaseScenario(spec.scenario).resolve(spec.overrides)[1].values["channel"]
    points, values = labels(spec, group)
    out = []
    for scheme in spec.axes["controller"]:
        rows = {(points.index(tuple(r[k] for k in group)),
                 seeds.index(tuple(r[k] for k in seed_keys))): r for r in result.rows
                if r["controller"] == scheme}
        c = Curve(scheme, values, [], [], [], [], [], [], {}, ch["T1"] + ch["T2"])
        if seed_keys:
            c.seeds, c.rt_span, c.tracking_span = len(seeds), [], []
        for i in range(len(values)):
            rs = [rows.get((i, j)) for j in range(len(seeds))]
            bad = next((r for r in rs if r is None or r["status"] != "ok"), False)
            if bad is not False:
                c.verdict.append((bad or {}).get("status", "no row"))
                c.reasons[values[i]] = _seed_words(spec, seeds, rs.index(bad)) \
                    + (bad or {}).get("reason", "no row")
                for f in ("ok_rt", "capped", "tracking", "hold", "digests", "rt_span",
                          "tracking_span"):
                    if getattr(c, f) is not None:
                        getattr(c, f).append({"capped": False, "hold": (None, None)}.get(f))
                continue
            _point(c, rs)
        out.append(c)
    return " = ".join(group), out


def _seed_words(spec: StudySpec, seeds: list[tuple], j: int) -> str:
    return "" if seeds == [()] else \
        f"at {' = '.join(REALISATION)} = {'/'.join(f'{s:g}' for s in seeds[j])}: "


def _point(c: Curve, rs: list[dict]) -> None:
    """Append one value's items to ``c`` from its realisations' rows (every one ok)."""
    ok = [0.0 if r.get("max_round_trip_ok_rt") is None else r["max_round_trip_ok_rt"]
          for r in rs]
    capped = [r.get("max_round_trip_fail_rt") is None for r in rs]
    lo = min(range(len(rs)), key=lambda j: (ok[j], capped[j]))
    c.ok_rt.append(ok[lo])
    c.capped.append(capped[lo])
    tr = [r.get("tracking_rms") for r in rs]
    if len(rs) == 1:
        r = rs[0]
        c.verdict.append(r["failure"] or "")
        c.tracking.append(tr[0])
        c.hold.append((r.get("hold_force_mean"), r.get("hold_force_std")))
        c.digests.append(r.get("trajectory_digest"))
        return
    fails = Counter(r["failure"] for r in rs if r["failure"])
    c.verdict.append(", ".join(f"{f} ({n} of {len(rs)} seeds)" for f, n in
                               fails.most_common()))
    c.tracking.append(_worst(tr))
    means = [r.get("hold_force_mean") for r in rs]
    c.hold.append((None if None in means else sum(means) / len(means),
                   _worst([r.get("hold_force_std") for r in rs])))
    digests = tuple(r.get("trajectory_digest") for r in rs)
    c.digests.append(None if None in digests else digests)
    hi = max(range(len(rs)), key=lambda j: (ok[j], capped[j]))
    c.rt_span.append((ok[lo], ok[hi], capped[hi]))
    finite = [t for t in tr if t is not None and math.isfinite(t)]
    c.tracking_span.append((min(finite), max(finite)) if finite else (None, None))


def _worst(xs: list):
    """The largest of the realisations' values; NaN if one is NaN, None if one is None."""
    if None in xs:
        return None
    return math.nan if any(math.isnan(x) for x in xs) else max(xs)


def _ms(v) -> str:
    return "—" if v is None else f"{v * 1e3:.0f}"


def _num(v, scale: float = 1.0, fmt: str = ".3g") -> str:
    return "—" if v is None or (isinstance(v, float) and math.isnan(v)) \
        else f"{v * scale:{fmt}}"


def findings(label: str, c: Curve) -> str:
    """One sentence or three: what the parameter does to the scheme, with the numbers."""
    why = "".join(f" At {v} the point {c.verdict[c.values.index(v)]}: {r}."
                  for v, r in c.reasons.items())
    if why:
        done = [i for i, d in enumerate(c.digests) if d is not None]
        c = dataclasses.replace(c, reasons={}, **{
            f: [getattr(c, f)[i] for i in done] for f in PER_VALUE
            if getattr(c, f) is not None})
        if not c.values:
            return f"- **{c.scheme}**: no point computed.{why}"
    return _findings(label, c) + why


def _findings(label: str, c: Curve) -> str:
    if None not in c.digests and len(set(c.digests)) == 1:
        return (f"- **{c.scheme}**: every value gives the same run, bit for bit (one "
                f"trajectory digest): the scheme does not use this parameter.")
    spans = c.rt_span or [None] * len(c.values)
    same = set(zip(c.ok_rt, c.capped, c.verdict, c.tracking, c.hold, spans))
    if len(same) == 1:
        return (f"- **{c.scheme}**: the trajectories differ (in columns beyond these "
                f"measures), but the largest stable round trip, the verdict, the tracking and "
                f"the held force are the same at every value: {_ms(c.ok_rt[0])} ms"
                f"{' (the limit)' if c.capped[0] else ''}, "
                f"{c.verdict[0] or 'ok'}, {_num(c.tracking[0], 1e3)} mrad.")
    parts = []
    oks = [(v, o, cap) for v, o, cap in zip(c.values, c.ok_rt, c.capped) if o is not None]
    if oks:
        if all(cap for _, _, cap in oks):
            parts.append("stable up to the limit at every value" + _and_seed(c))
        else:
            lo = min(oks, key=lambda t: t[1])
            hi = max(oks, key=lambda t: t[1])
            parts.append(f"largest stable round trip{_of_seeds(c, 'smallest')} "
                         f"{_ms(lo[1])} ms at {lo[0]} to "
                         f"{'≥ ' if hi[2] else ''}{_ms(hi[1])} ms at {hi[0]}")
    fails = [f"{v}: {f}" for v, f in zip(c.values, c.verdict) if f]
    own = f"{c.own_rt * 1e3:.0f} ms"
    parts.append(f"at the {own} round trip " + ("passes at every value" + _and_seed(c)
                                                if not fails else
                                                "fails at " + "; ".join(fails)))
    odd = [v for v, cap, f in zip(c.values, c.capped, c.verdict) if cap and f]
    if odd:
        parts.append(f"at {', '.join(odd)} it fails at {own} but passes at the search's "
                     f"limit (the passing round trips are not one interval there: "
                     f"\"stable up to the limit\" is the bisection's, not the run's at "
                     f"{own})")
    gaps = [v for v, o, f in zip(c.values, c.ok_rt, c.verdict)
            if o is not None and not f and o < c.own_rt]
    if gaps:
        parts.append(f"at {', '.join(f'{v}' for v in gaps)} it passes at {own} but the "
                     f"bisection found a failure below (the passing round trips are not one "
                     f"interval from one sample up there, and the bisection's number is not "
                     f"the largest that passes)")
    tr = [(v, t) for v, t in zip(c.values, c.tracking) if t is not None and math.isfinite(t)]
    if tr:
        parts.append(_span("free-motion tracking RMS" + _of_seeds(c, "largest"), tr,
                           lambda t: f"{t * 1e3:.3g} mrad"))
    sd = [(v, h[1]) for v, h in zip(c.values, c.hold) if h[1] is not None
          and math.isfinite(h[1])]
    if sd:
        parts.append(_span("held-force std" + _of_seeds(c, "largest"), sd,
                           lambda f: f"{f:.2g} N·m"))
    return f"- **{c.scheme}**: " + "; ".join(parts) + "."


def _of_seeds(c: Curve, which: str) -> str:
    """`` (the <which> of the N seeds)`` for a curve over realisations, else nothing."""
    return f" (the {which} of the {c.seeds} seeds)" if c.seeds > 1 else ""


def _and_seed(c: Curve) -> str:
    return " and seed" if c.seeds > 1 else ""


def _span(label: str, pairs: list, text) -> str:
    """``label`` from its smallest to its largest value over (axis value, value) pairs."""
    lo = min(pairs, key=lambda t: t[1])
    hi = max(pairs, key=lambda t: t[1])
    return (f"{label} {text(lo[1])} at {lo[0]}"
            + (f" to {text(hi[1])} at {hi[0]}" if hi[1] != lo[1] else " at every value"))


def tolerance(cs: Sequence[Curve]) -> str:
    """For an axis that starts at the ideal (every value 0: no noise, no quantum): per
    scheme, the largest value up to which every value passes at the scenario's own round
    trip and holds to the search's limit."""
    own = f"{cs[0].own_rt * 1e3:.0f} ms"
    parts = []
    for c in cs:
        good = None
        for v, cap, f in zip(c.values, c.capped, c.verdict):
            if not cap or f:
                break
            good = v
        parts.append(f"{c.scheme} " + ("none" if good is None else
                                       "every value" if good == c.values[-1] else good))
    seeds = f" at every one of the {cs[0].seeds} seeds" if cs[0].seeds > 1 else ""
    return (f"Every value from 0 up to this one passes at {own} and holds to the search's "
            f"limit{seeds}: " + ", ".join(parts) + ".")


def table(label: str, cs: Sequence[Curve]) -> list[str]:
    vals = cs[0].values
    lines = [f"| scheme \\ {label} | " + " | ".join(vals) + " |",
             "|---" * (len(vals) + 1) + "|"]
    for c in cs:
        cells = []
        for i in range(len(vals)):
            mean, std = c.hold[i]
            cells.append(f"{_rt_cell(c, i)} ms; {c.verdict[i] or 'ok'}; "
                         f"{_num(c.tracking[i], 1e3)} mrad; "
                         f"{_num(mean, 1, '.3g')} ± {_num(std, 1, '.2g')} N·m")
        lines.append(f"| {c.scheme} | " + " | ".join(cells) + " |")
    return lines


def _rt_cell(c: Curve, i: int) -> str:
    """The largest stable round trip (ms) at value ``i``: over realisations the smallest,
    ``min–max`` where they differ."""
    text = f"{'≥ ' if c.capped[i] else ''}{_ms(c.ok_rt[i])}"
    span = c.rt_span[i] if c.rt_span else None
    if span is None or (span[1], span[2]) == (c.ok_rt[i], c.capped[i]):
        return text
    return f"{text}–{'≥ ' if span[2] else ''}{_ms(span[1])}"


def table_words(spec: StudySpec) -> str:
    """What a cell of the spec's table holds."""
    n = len(realisations(spec))
    if n == 1:
        return "Per cell: largest stable round trip; verdict at 100 ms; tracking RMS; held force:"
    return (f"Per cell, over the {n} seeds: largest stable round trip, the smallest (min–max "
            f"where the seeds differ); verdict at 100 ms, failing if one seed fails (how "
            f"many of {n}); tracking RMS, the largest; held force, the seeds' mean ± the "
            f"largest std:")


def plot(panels: Sequence[tuple[str, list[Curve]]], path: Path, limit: float) -> None:
    """Per parameter: the largest stable round trip and the tracking RMS per scheme."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    cols = min(PANELS_PER_ROW, len(panels))
    rows = -(-len(panels) // cols)
    fig, axes = plt.subplots(2 * rows, cols, figsize=(4.2 * cols, 6.4 * rows), dpi=90,
                             squeeze=False)
    for k in range(len(panels), rows * cols):       # the last row's empty places
        axes[2 * (k // cols), k % cols].set_visible(False)
        axes[2 * (k // cols) + 1, k % cols].set_visible(False)
    for k, (label, cs) in enumerate(panels):
        top, bottom = axes[2 * (k // cols), k % cols], axes[2 * (k // cols) + 1, k % cols]
        for c in cs:
            x = list(range(len(c.values)))
            line, = top.plot(x, [math.nan if o is None else o for o in c.ok_rt], "o-",
                             ms=3, label=c.scheme)
            bottom.plot(x, [math.nan if t is None else t * 1e3 for t in c.tracking], "o-",
                        ms=3, label=c.scheme)
            if c.rt_span is not None:       # the realisations' spread
                _band(top, x, [s and (s[0], s[1]) for s in c.rt_span], 1.0, line)
                _band(bottom, x, c.tracking_span, 1e3, line)
        for ax in (top, bottom):
            ax.set_xticks(range(len(cs[0].values)), list(cs[0].values))
            ax.grid(alpha=0.3)
        top.axhline(limit, color="0.6", ls=":", lw=1)
        top.set_ylabel("largest stable round trip (s)", fontsize=8)
        bottom.set_ylabel("free-motion tracking RMS (mrad)", fontsize=8)
        bottom.set_yscale("log")
        bottom.set_xlabel(label, fontsize=8)
        top.set_title(label, fontsize=9)
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def _band(ax, x: list, spans: list, scale: float, line) -> None:
    lo = [math.nan if s is None or s[0] is None else s[0] * scale for s in spans]
    hi = [math.nan if s is None or s[1] is None else s[1] * scale for s in spans]
    ax.fill_between(x, lo, hi, color=line.get_color(), alpha=0.2, lw=0)


def _realisation_words(specs: Sequence[StudySpec]) -> str:
    """How many noise realisations the specs run and what the document says over them."""
    seeded = [(name, realisations(s)) for s, name in zip(specs, PARAMETERS)
              if len(realisations(s)) > 1]
    if not seeded:
        return ("(the scenario's seed 0: one realisation per point, so a verdict near its "
                "threshold may turn with the seed)")
    studies = " and ".join(f"`{name}` ({len(seeds)} seeds, master/slave: "
                           f"{', '.join('/'.join(f'{v:g}' for v in s) for s in seeds)})"
                           for name, seeds in seeded)
    return (f"(`<side>.sensing.seed`; the two sides' streams differ at the same seed, the "
            f"side's name being part of the stream's: `stream_seed`). The studies {studies} "
            f"run every point at each seed of the axis group `{' = '.join(REALISATION)}` "
            f"and state what holds at all of them: a value passes at the 100 ms round trip "
            f"only if every seed does (else the failure and how many seeds failed); its "
            f"largest stable round trip is the smallest over the seeds (the spread min–max "
            f"in the table; in the figure the line is the smallest, the band the spread); "
            f"its tracking RMS and held-force std the largest (the figure's tracking line, "
            f"its band the spread). The other studies are deterministic, one run per point")


def write(specs: Sequence[StudySpec], results: Sequence[StudyResult], figure: Path) -> str:
    """The document (Markdown); draws ``figure``."""
    panels = [curves(s, r) for s, r in zip(specs, results)]
    limit = next(s.params["max"] for s in specs[0].searches if s.name == "max_round_trip")
    plot(panels, figure, limit)
    duration = BaseScenario(specs[0].scenario).resolve(specs[0].overrides)[1].values["duration"]
    runs = sum(int(r.get("max_round_trip_runs") or 0) + 1 for res in results
               for r in res.rows)
    lines = [
        "# Sensitivity: observer gain, sample time, master-side model error, operator, "
        "measurement noise and quantisation",
        "",
        "Generated by `python -m teleop_analysis.study.documents sensitivity` (`make "
        "studies`) from `studies/sensitivity_<parameter>.yaml`; the tables are "
        "`sensitivity_<parameter>.csv` beside this file.",
        "",
        "## Method",
        "",
        "Each spec varies one parameter about the paper's value for every scheme, the rest "
        f"as in `config/paper.yaml` with the path compressed to {duration:g} s (as the "
        f"stability maps). Per point: the run at the file's own delays (T1 = T2 = 50 ms, a 100 ms round "
        "trip): its verdict (the comparison's criterion on `teleop_runs.criteria`: bounded, "
        "contact sustained and not oscillating in the held window), its free-motion tracking "
        "RMS and held contact force (`teleop_runs.phases` windows); and the largest round "
        f"trip that passes, by bisection up to {limit * 1e3:.0f} ms (≥: passed at the "
        f"limit). {runs} runs in all.",
        "",
        "Measurement (`<side>.sensing`, `teleop_plants.sensing`; docs/sampled_data.md): "
        "each station's controller, observer and wire sample see its robot's state with "
        "white Gaussian noise of std σ_x (rad), σ_v (rad/s) added, then rounded to the "
        "nearest multiple of the quantum; in the quantisation study the velocity is the "
        "backward difference of the quantised position (an encoder alone: a velocity "
        "resolution q_x/dt). Both sides get the same σ or q, each its own noise stream "
        f"{_realisation_words(specs)}; the verdicts, tracking and forces are of the true "
        "states (the telemetry). A point of the operator study is labelled k_h/b_h/A. An active "
        "operator (`operator.active`, `teleop_plants.operator`): the "
        "hand adds a force of its own, f_a = A sin(2π f t) with f = 8 Hz (a physiological "
        "tremor), to its spring-damper; the criterion's contact-oscillation test (std f_e > "
        "10 % of the held force) does not tell a force the hand injects from one the loop "
        "makes, so a tremor that the loop transmits to the wall fails it.",
        "",
        "Criteria in force: " + describe(),
        "",
        f"![sensitivity]({figure.name})",
        "",
    ]
    for spec, (name, words), (label, cs) in zip(specs, PARAMETERS.items(), panels):
        lines += [f"## {words}", "", f"Axis `{label}`; `studies/sensitivity_{name}.yaml`.",
                  ""]
        points, _ = labels(spec, _param_group(spec))
        if all(v == 0 for v in points[0]):
            lines += [tolerance(cs), ""]
        lines += [findings(label, c) for c in cs]
        lines += ["", table_words(spec), ""]
        lines += table(label, cs) + [""]
    return "\n".join(lines)
