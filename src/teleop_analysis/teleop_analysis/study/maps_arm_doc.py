"""The stability maps on the 2-DOF arms: a section of the stability maps' document, beside
the 1-DOF maps it is compared with (:func:`write` is the whole document's writer).

An arm map is the 1-DOF map's study on ``config/planar2.yaml`` (studies/
``stability_map_arm_<scheme>.yaml``): the same two gains of each scheme, every joint's
value scaled by the factors the 1-DOF grid applies to its own defaults, the same search
limits. The ``max_round_trip`` search judges an arm point by the arms' criterion
(:func:`teleop_analysis.njoint_stability.verdict`: also at rest at the end) and
``theory_round_trip`` by the arms' analysis (:func:`teleop_analysis.njoint_stability.theory`:
no bound where none applies). :func:`summary` condenses a map into the numbers the
comparison states; :func:`compare` says it in a sentence.
"""
from __future__ import annotations

import dataclasses
import math
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from collections.abc import Sequence

import numpy as np

from teleop_scenario.kinds import ARM, model_kind

from . import maps_doc
from .engine import StudyResult
from .maps_doc import MapGrid
from .points import BaseScenario
from .spec import StudySpec


def arm_schemes() -> list[str]:
    """The controllers that run on the arms (an n-joint form in teleop_control's registry)."""
    from teleop_control import registry
    return [n for n in registry.names() if registry.get(n).make_master_arm is not None]


def is_arm(spec: StudySpec) -> bool:
    """Whether the spec's base scenario (with its ``set`` items) is an arm scenario."""
    return model_kind(BaseScenario(spec.scenario).data(spec.overrides)) == ARM


def arm_grid(spec: StudySpec, result: StudyResult) -> MapGrid:
    """:func:`maps_doc.grid` with the zipped keys' labels joined by "&" (on the arms the
    zipped gains are not equal: each keeps its own per-joint values)."""
    m = maps_doc.grid(spec, result)
    gx, gy = spec.groups
    return dataclasses.replace(m, x_label=" & ".join(gx), y_label=" & ".join(gy))


@dataclass
class Summary:
    """A map in a few numbers (round trips in s)."""

    pairs: int
    at_limit: int                 # pairs passing at the search's limit
    median_ok: float              # median over the pairs (a pair at the limit counts as it)
    lowest_ok: float
    modes: Counter                # first failure above each pair's largest passing round trip
    certified: int                # pairs with a finite bound > 0
    any_delay: int                # pairs certified at any delay (inf)
    no_analysis: int              # pairs with no analysis (NaN)
    own_gains_ok: float | None    # the scenario's own gains' cell, if on the grid
    own_gains_capped: bool = False


def _own_cell(spec: StudySpec, m: MapGrid) -> tuple[int, int] | None:
    """(row, column) of the base scenario's own values of the two gains, if on the grid."""
    values = BaseScenario(spec.scenario).resolve(spec.overrides)[1].values
    gx, gy = spec.groups

    def own(key: str):
        node = values
        for part in key.split("."):
            node = node[part]
        return node
    x, y = own(gx[0]), own(gy[0])
    if x in m.x and y in m.y:
        return m.y.index(y), m.x.index(x)
    return None


def summary(spec: StudySpec, m: MapGrid) -> Summary:
    done = ~np.isnan(m.ok)
    failing = done & (m.capped == 0)
    cell = _own_cell(spec, m)
    theory = m.theory[done]
    return Summary(
        pairs=int(m.ok.size), at_limit=int(np.nansum(m.capped)),
        median_ok=float(np.median(m.ok[done])) if done.any() else math.nan,
        lowest_ok=float(np.min(m.ok[done])) if done.any() else math.nan,
        modes=Counter(str(f) for f in m.fail_mode[failing]),
        certified=int(np.sum(np.isfinite(theory) & (theory > 0))),
        any_delay=int(np.sum(np.isinf(theory))), no_analysis=int(np.sum(np.isnan(theory))),
        own_gains_ok=None if cell is None else float(m.ok[cell]),
        own_gains_capped=cell is not None and bool(m.capped[cell]))


def _ms(v: float) -> str:
    return "—" if v is None or math.isnan(v) else f"{v * 1e3:.0f}"


def _modes(s: Summary) -> str:
    return ", ".join(f"{mode} {n}" for mode, n in sorted(s.modes.items())) or "none"


def _analysis(s: Summary) -> str:
    if s.no_analysis == s.pairs:
        return "none"
    if s.any_delay == s.pairs:
        return "any delay"
    return f"a delay at {s.certified} of {s.pairs}"


def _own(s: Summary) -> str:
    if s.own_gains_ok is None:
        return "—"
    return ("≥ " if s.own_gains_capped else "") + _ms(s.own_gains_ok)


def compare(scheme: str, one: Summary | None, arm: Summary) -> str:
    """The arm's map against the 1-DOF map of the same scheme, in one sentence."""
    text = (f"On the arms {arm.at_limit} of {arm.pairs} gain pairs pass up to the limit "
            f"(median {_ms(arm.median_ok)} ms, lowest {_ms(arm.lowest_ok)} ms; at "
            f"planar2.yaml's own gains {_own(arm)} ms)")
    if one is None:
        return text + "; there is no 1-DOF map of this scheme."
    text += (f", against {one.at_limit} of {one.pairs} on the 1-DOF map (median "
             f"{_ms(one.median_ok)} ms, lowest {_ms(one.lowest_ok)} ms)")
    if arm.median_ok < one.median_ok:
        text += ": the arms hold a shorter round trip"
    elif arm.median_ok > one.median_ok:
        text += ": the arms hold a longer round trip"
    else:
        text += ": the same median"
    return text + (f". First failures on the arms: {_modes(arm)}; on the 1-DOF map: "
                   f"{_modes(one)}.")


def comparison_table(rows: Sequence[tuple[str, Summary | None, Summary]]) -> list[str]:
    lines = ["| scheme | 1-DOF: pairs at the limit | 1-DOF: median (ms) | arms: pairs at "
             "the limit | arms: median (ms) | arms: own gains (ms) | arms: first failures "
             "| analysis, 1-DOF | analysis, arms |", "|---" * 9 + "|"]
    for scheme, one, arm in rows:
        o = (f"{one.at_limit} of {one.pairs} | {_ms(one.median_ok)}" if one else "— | —")
        lines.append(f"| {scheme} | {o} | {arm.at_limit} of {arm.pairs} | "
                     f"{_ms(arm.median_ok)} | {_own(arm)} | {_modes(arm)} | "
                     f"{_analysis(one) if one else '—'} | {_analysis(arm)} |")
    return lines


def overview(maps: Sequence[MapGrid], sums: Sequence[Summary],
             ones: dict[str, Summary]) -> str:
    """What the table shows across the schemes, in sentences with its numbers."""
    pairs = [(m.scheme, s, ones[m.scheme]) for m, s in zip(maps, sums) if m.scheme in ones]
    shorter = [k for k, a, o in pairs if a.median_ok < o.median_ok]
    longer = [k for k, a, o in pairs if a.median_ok > o.median_ok]
    failing = sum(sum(s.modes.values()) for s in sums)
    rest = sum(s.modes.get("not at rest", 0) for s in sums)
    out = []
    if pairs:
        out.append(f"The arms' median largest stable round trip is below the 1-DOF map's for "
                   f"{', '.join(shorter) or 'no scheme'} and above it for "
                   f"{', '.join(longer) or 'no scheme'}.")
    out.append(f"Of the {failing} arm pairs that fail below the limit, {rest} fail first by "
               f"the arms' own condition (not at rest at the end).")
    return " ".join(out)


def section(specs: Sequence[StudySpec], results: Sequence[StudyResult],
            one_dof: dict[str, tuple[StudySpec, MapGrid]], figure: Path) -> list[str]:
    """The arms' section (Markdown lines); draws ``figure``."""
    maps = [arm_grid(s, r) for s, r in zip(specs, results)]
    maps_doc.plot(maps, figure)
    sums = [summary(s, m) for s, m in zip(specs, maps)]
    ones = {k: summary(s, m) for k, (s, m) in one_dof.items()}
    none = [m.scheme for m, s in zip(maps, sums) if s.no_analysis == s.pairs]
    runs = sum(int(r.get("max_round_trip_runs") or 0) for res in results for r in res.rows)
    base = BaseScenario(specs[0].scenario).resolve(specs[0].overrides)[1].values
    limit = max(m.limit for m in maps)
    set_items = [o for o in specs[0].overrides if not o.startswith("controller=")]
    lines = [
        "## The same maps on the 2-DOF arms",
        "",
        "From `studies/stability_map_arm_<scheme>.yaml` (tables `stability_map_arm_<scheme>"
        f".csv`). The schemes with an n-joint form: {', '.join(arm_schemes())}; mapped "
        f"here: {', '.join(m.scheme for m in maps)}. The base is "
        f"`config/planar2.yaml` (two 2-link arms, MuJoCo contact) with its path compressed "
        f"to {base['duration']:g} s (`{' '.join(set_items)}`). Each axis value is a list, "
        "one gain per joint (shoulder/elbow); the grid scales planar2.yaml's own gains by "
        "the factors the 1-DOF grid applies to paper.yaml's (the observers at planar2's "
        "L = 10 /s on every map, where the 1-DOF maps of impedance and smc have L = 2 /s).",
        "",
        f"The bisection is the 1-DOF maps' (up to {limit * 1e3:.0f} ms), but a run is judged "
        "by the arms' criterion (`teleop_analysis.njoint_stability.verdict`, the arms' "
        "max-delay bisection's): bounded, sustained contact in the held window without "
        f"contact oscillation, and every joint of both arms slower than "
        "0.05 rad/s over the last 3 s (*not at rest* otherwise). "
        f"{runs} runs in all.",
        "",
        "The analysis on the arms (`teleop_analysis.njoint_stability.theory`): Llewellyn "
        "per joint for impedance and smc where the linearised loop decouples at the held "
        "push; pd's damping condition per joint (docs/derivation.md §14.5, of the loop "
        "linearised about rest); passivity per joint for wave and tdpa (any delay: ∞). "
        f"**No analysis bounds the round trip on the arms for: {', '.join(none) or 'none'}** "
        "(the cells' brackets read —; each section says why).",
        "",
        f"![stability maps on the arms]({figure.name})",
        "",
        "### Arms against the 1-DOF maps",
        "",
        "Median of the largest stable round trip over the grid (a pair passing at the "
        "limit counts as the limit); *first failures*: how the smallest failing round "
        "trip failed, over the pairs that fail below the limit.",
        "",
    ]
    lines += comparison_table([(m.scheme, ones.get(m.scheme), s)
                               for m, s in zip(maps, sums)]) + ["", overview(maps, sums, ones), ""]
    for m, s in zip(maps, sums):
        lines += [f"### arms: {m.scheme}", "", " ".join(maps_doc.findings(m)), "",
                  compare(m.scheme, ones.get(m.scheme), s), "",
                  'Largest stable round trip (ms; ≥: passed at the limit; "bounded": the '
                  "largest without divergence where it differs) [certified, ms]; gains "
                  "per joint, shoulder/elbow:", ""]
        lines += maps_doc.table(m) + [""]
    return lines


def write(specs: Sequence[StudySpec], results: Sequence[StudyResult], figure: Path) -> str:
    """The stability maps' document: the 1-DOF maps (:func:`maps_doc.write`), then the arms'
    section, whose figure is ``<figure>_arm.png`` beside ``figure``."""
    arm = [is_arm(s) for s in specs]
    one = [(s, r) for s, r, a in zip(specs, results, arm) if not a]
    arms = [(s, r) for s, r, a in zip(specs, results, arm) if a]
    text = maps_doc.write([s for s, _ in one], [r for _, r in one], figure)
    if not arms:
        return text
    one_maps = {}
    for s, r in one:
        m = maps_doc.grid(s, r)
        one_maps[m.scheme] = (s, m)
    lines = section([s for s, _ in arms], [r for _, r in arms], one_maps,
                    figure.with_name(f"{figure.stem}_arm{figure.suffix}"))
    return text.rstrip("\n") + "\n\n" + "\n".join(lines)
