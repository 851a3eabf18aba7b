"""The sensitivity document: every scheme with one parameter varied (one spec per
parameter: the axis ``controller`` crossed with the parameter's axis group), its metrics
and verdict at the scenario's own delays and its largest stable round trip.

:func:`curves` turns a study's rows into per-scheme series (:class:`Curve`);
:func:`findings` says what a series shows, with its numbers; :func:`plot` draws them;
:func:`write` is the document.
"""
from __future__ import annotations

import math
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


def _param_group(spec: StudySpec) -> tuple[str, ...]:
    groups = [g for g in spec.groups if g != ("controller",)]
    if len(groups) != 1:
        raise ValueError("a sensitivity spec crosses controller with one axis group")
    return groups[0]


def labels(spec: StudySpec, group: Sequence[str]) -> tuple[list[tuple], list[str]]:
    """The group's points (tuples of its axes' values, in order) and their labels: the first
    axis' value where that names each point alone, else every axis' value, ``a/b/c``."""
    points = list(zip(*(spec.axes[k] for k in group)))
    if len({p[0] for p in points}) == len(points):
        return points, [f"{p[0]:g}" for p in points]
    return points, ["/".join(f"{v:g}" for v in p) for p in points]


def curves(spec: StudySpec, result: StudyResult) -> tuple[str, list[Curve]]:
    """(the parameter's label, a curve per controller in the spec's order)."""
    group = _param_group(spec)
    ch = BaseScenario(spec.scenario).resolve(spec.overrides)[1].values["channel"]
    points, values = labels(spec, group)
    out = []
    for scheme in spec.axes["controller"]:
        rows = {points.index(tuple(r[k] for k in group)): r for r in result.rows
                if r["controller"] == scheme}
        c = Curve(scheme, values, [], [], [], [], [], [], {}, ch["T1"] + ch["T2"])
        for i in range(len(values)):
            r = rows.get(i)
            ok = r is not None and r["status"] == "ok"
            lo = r.get("max_round_trip_ok_rt") if ok else None
            c.ok_rt.append((0.0 if lo is None else lo) if ok else None)
            c.capped.append(ok and r.get("max_round_trip_fail_rt") is None)
            c.verdict.append((r["failure"] or "") if ok else (r or {}).get("status", "no row"))
            if not ok:
                c.reasons[values[i]] = (r or {}).get("reason", "no row")
            c.tracking.append(r.get("tracking_rms") if ok else None)
            c.hold.append((r.get("hold_force_mean"), r.get("hold_force_std")) if ok
                          else (None, None))
            c.digests.append(r.get("trajectory_digest") if ok else None)
        out.append(c)
    return " = ".join(group), out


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
        c = Curve(c.scheme, *([getattr(c, f)[i] for i in done] for f in (
            "values", "ok_rt", "capped", "verdict", "tracking", "hold", "digests")), {},
            c.own_rt)
        if not c.values:
            return f"- **{c.scheme}**: no point computed.{why}"
    return _findings(label, c) + why


def _findings(label: str, c: Curve) -> str:
    if None not in c.digests and len(set(c.digests)) == 1:
        return (f"- **{c.scheme}**: every value gives the same run, bit for bit (one "
                f"trajectory digest): the scheme does not use this parameter.")
    same = {(o, cap, v, t, h) for o, cap, v, t, h in zip(c.ok_rt, c.capped, c.verdict,
                                                         c.tracking, c.hold)}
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
            parts.append("stable up to the limit at every value")
        else:
            lo = min(oks, key=lambda t: t[1])
            hi = max(oks, key=lambda t: t[1])
            parts.append(f"largest stable round trip {_ms(lo[1])} ms at {lo[0]} to "
                         f"{'≥ ' if hi[2] else ''}{_ms(hi[1])} ms at {hi[0]}")
    fails = [f"{v}: {f}" for v, f in zip(c.values, c.verdict) if f]
    own = f"{c.own_rt * 1e3:.0f} ms"
    parts.append(f"at the {own} round trip " + ("passes at every value" if not fails else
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
        parts.append(_span("free-motion tracking RMS", tr, lambda t: f"{t * 1e3:.3g} mrad"))
    sd = [(v, h[1]) for v, h in zip(c.values, c.hold) if h[1] is not None
          and math.isfinite(h[1])]
    if sd:
        parts.append(_span("held-force std", sd, lambda f: f"{f:.2g} N·m"))
    return f"- **{c.scheme}**: " + "; ".join(parts) + "."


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
    return (f"Every value from 0 up to this one passes at {own} and holds to the search's "
            f"limit: " + ", ".join(parts) + ".")


def table(label: str, cs: Sequence[Curve]) -> list[str]:
    vals = cs[0].values
    lines = [f"| scheme \\ {label} | " + " | ".join(vals) + " |",
             "|---" * (len(vals) + 1) + "|"]
    for c in cs:
        cells = []
        for i in range(len(vals)):
            ge = "≥ " if c.capped[i] else ""
            mean, std = c.hold[i]
            cells.append(f"{ge}{_ms(c.ok_rt[i])} ms; {c.verdict[i] or 'ok'}; "
                         f"{_num(c.tracking[i], 1e3)} mrad; "
                         f"{_num(mean, 1, '.3g')} ± {_num(std, 1, '.2g')} N·m")
        lines.append(f"| {c.scheme} | " + " | ".join(cells) + " |")
    return lines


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
            top.plot(x, [math.nan if o is None else o for o in c.ok_rt], "o-", ms=3,
                     label=c.scheme)
            bottom.plot(x, [math.nan if t is None else t * 1e3 for t in c.tracking], "o-",
                        ms=3, label=c.scheme)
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
        "resolution q_x/dt). Both sides get the same σ or q, each its own noise stream (the "
        "scenario's seed 0: one realisation per point, so a verdict near its threshold may "
        "turn with the seed); the verdicts, tracking and forces are of the true states (the "
        "telemetry). A point of the operator study is labelled k_h/b_h/A. An active "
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
        lines += ["", "Per cell: largest stable round trip; verdict at 100 ms; tracking "
                  "RMS; held force:", ""]
        lines += table(label, cs) + [""]
    return "\n".join(lines)
