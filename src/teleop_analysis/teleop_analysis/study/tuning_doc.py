"""The fair-tuning document: every scheme's two main gains on the same budget (one spec per
scheme, the same number of points, each point one run of the tuning scenario) and the same
objective, the free-motion tracking RMS among the runs that pass the criterion.

:func:`choose` picks a scheme's gains from its study (:class:`Choice`); :func:`gains_file`
is the YAML of the chosen gains (``studies/tuned_gains.yaml``: per controller the
``--set`` items that give them); :func:`plot` draws each scheme's objective over its grid;
:func:`write` is the document.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from collections.abc import Sequence

import numpy as np
import yaml

from teleop_runs.criteria import describe

from .engine import StudyResult
from .points import BaseScenario
from .spec import StudySpec

OBJECTIVE = "tracking_rms"


@dataclass
class Choice:
    """One scheme's tuning: the grid, every point's objective and verdict, the chosen point
    and the default's (the point whose gains are the scenario's own)."""

    scheme: str
    groups: tuple[tuple[str, ...], ...]
    x: list
    y: list
    objective: np.ndarray        # rad, (len(y), len(x)); NaN: no result
    passed: np.ndarray           # bool
    chosen: tuple[int, int] | None
    default: tuple[int, int] | None
    evaluations: int
    gains: dict                  # the chosen point's axis values, key -> value
    axes: dict                   # key -> its values (a zipped key beside its group's first)


def _controller(spec: StudySpec) -> str:
    return dict(o.split("=", 1) for o in spec.overrides if o.startswith("controller="))[
        "controller"]


def choose(spec: StudySpec, result: StudyResult) -> Choice:
    """The point of least objective among those that pass (ties: the first in point order);
    None if none passes."""
    gx, gy = spec.groups
    xs, ys = list(spec.axes[gx[0]]), list(spec.axes[gy[0]])
    obj = np.full((len(ys), len(xs)), math.nan)
    passed = np.zeros(obj.shape, dtype=bool)
    best, best_row = None, None
    for row in result.rows:
        i, j = ys.index(row[gy[0]]), xs.index(row[gx[0]])
        if row["status"] != "ok":
            continue
        obj[i, j] = row[OBJECTIVE]
        passed[i, j] = row["failure"] == "" and math.isfinite(row[OBJECTIVE])
        if passed[i, j] and (best is None or row[OBJECTIVE] < obj[best]):
            best, best_row = (i, j), row
    base = BaseScenario(spec.scenario).resolve(spec.overrides)[1].values
    default = None
    for i in range(len(ys)):
        for j in range(len(xs)):
            if all(_lookup(base, k) == spec.axes[k][j] for k in gx) and \
                    all(_lookup(base, k) == spec.axes[k][i] for k in gy):
                default = (i, j)
    gains = {k: best_row[k] for k in spec.axes} if best_row is not None else {}
    return Choice(_controller(spec), (gx, gy), xs, ys, obj, passed, best, default,
                  len(result.rows), gains, {k: list(v) for k, v in spec.axes.items()})


def _lookup(values: dict, key: str):
    out = values
    for part in key.split("."):
        out = out[part]
    return out


def gains_file(choices: Sequence[Choice]) -> str:
    """The chosen gains as YAML: per controller its ``--set`` items (none: kept default)."""
    data = {c.scheme: [f"{k}={v!r}" for k, v in c.gains.items()] for c in choices}
    head = ("# Written by `python -m teleop_analysis.study.documents tuning` (docs/studies/"
            "tuning.md):\n# per controller the --set items of the gains the fair tuning "
            "chose (studies/tuning_*.yaml).\n")
    return head + yaml.safe_dump(data, sort_keys=False, allow_unicode=True)


def _gain_text(c: Choice, at: tuple[int, int] | None) -> str:
    if at is None:
        return "—"
    i, j = at
    return ", ".join([f"{k} = {c.axes[k][j]:g}" for k in c.groups[0]]
                     + [f"{k} = {c.axes[k][i]:g}" for k in c.groups[1]])


def _axis_label(group: tuple[str, ...]) -> str:
    return group[0] if len(group) == 1 else f"{group[0]} ({', '.join(group[1:])} with it)"


def _mrad(v: float) -> str:
    return "—" if math.isnan(v) else f"{v * 1e3:.3g}"


def plot(choices: Sequence[Choice], path: Path) -> None:
    """Per scheme: log10 of the objective over its grid; failing points crossed out, the
    chosen one circled, the default squared."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    cols = 3
    rows = math.ceil(len(choices) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.6 * rows), dpi=90,
                             squeeze=False)
    for ax, c in zip(axes.flat, choices):
        with np.errstate(divide="ignore", invalid="ignore"):
            image = ax.imshow(np.log10(c.objective * 1e3), origin="lower", cmap="viridis_r",
                              aspect="auto")
        fy, fx = np.nonzero(~c.passed)
        ax.plot(fx, fy, "x", color="red", ms=8, ls="")
        if c.chosen is not None:
            ax.plot(c.chosen[1], c.chosen[0], "o", mfc="none", mec="white", ms=14, mew=2)
        if c.default is not None:
            ax.plot(c.default[1], c.default[0], "s", mfc="none", mec="orange", ms=14, mew=2)
        ax.set_xticks(range(len(c.x)), [f"{v:g}" for v in c.x])
        ax.set_yticks(range(len(c.y)), [f"{v:g}" for v in c.y])
        ax.set_xlabel(_axis_label(c.groups[0]), fontsize=8)
        ax.set_ylabel(_axis_label(c.groups[1]), fontsize=8)
        ax.set_title(c.scheme, fontsize=9)
        fig.colorbar(image, ax=ax).set_label("log10 tracking RMS (mrad)", fontsize=7)
    for ax in list(axes.flat)[len(choices):]:
        ax.axis("off")
    fig.suptitle("tuning objective; x: fails the criterion, ○ chosen, □ default", fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def write(specs: Sequence[StudySpec], results: Sequence[StudyResult], figure: Path,
          gains_path: Path | None = None) -> str:
    """The document (Markdown); draws ``figure`` and writes the chosen gains to
    ``gains_path`` (default: ``tuned_gains.yaml`` beside the figure)."""
    choices = [choose(s, r) for s, r in zip(specs, results)]
    plot(choices, figure)
    gains_path = gains_path or figure.with_name("tuned_gains.yaml")
    gains_path.write_text(gains_file(choices), encoding="utf-8")
    budget = sorted({c.evaluations for c in choices})
    lines = [
        "# Fair tuning: the same budget and objective for every scheme",
        "",
        "Generated by `python -m teleop_analysis.study.documents tuning` (`make studies`) "
        "from `studies/tuning_<scheme>.yaml`; the tables are `tuning_<scheme>.csv` beside "
        f"this file, the chosen gains `{gains_path.name}` (in `studies/`).",
        "",
        "## Procedure and budget",
        "",
        f"Every scheme gets {' or '.join(str(b) for b in budget)} evaluations: its two main "
        "gains (the gain pairs of the stability maps), each at 1/4, 1/2, 1, 2 and 4 times "
        "its default, crossed; each evaluation is one run of the reference simulator. The "
        "objective is the same for all: the free-motion tracking RMS (`tracking_rms`, "
        "`teleop_runs.phases`' free-motion window), minimised over the runs that pass the "
        "comparison's criterion (bounded, contact sustained and not oscillating in the "
        "held window; `teleop_runs.criteria`). A scheme none of whose runs passes keeps "
        "its defaults.",
        "",
        "The tuning scenario is not the test scenario: `"
        + " ".join(o for o in specs[0].overrides if not o.startswith("controller="))
        + "` on `config/paper.yaml` (a nearer, stiffer wall, a lower path, a 200 ms round "
        "trip), so that the gains are not chosen on the runs they are judged by.",
        "",
        "Criteria in force: " + describe(),
        "",
        f"![tuning]({figure.name})",
        "",
        "| scheme | evaluations | passing | chosen gains | tracking RMS, chosen (mrad) | "
        "default gains | tracking RMS, default (mrad) |",
        "|---|---|---|---|---|---|---|",
    ]
    for c in choices:
        chosen = c.objective[c.chosen] if c.chosen is not None else math.nan
        default = c.objective[c.default] if c.default is not None else math.nan
        ok_default = c.default is not None and bool(c.passed[c.default])
        lines.append(f"| {c.scheme} | {c.evaluations} | {int(c.passed.sum())} | "
                     f"{_gain_text(c, c.chosen)} | {_mrad(chosen)} | "
                     f"{_gain_text(c, c.default)} | {_mrad(default)}"
                     f"{'' if ok_default else ' (fails)'} |")
    lines += ["", "## Per scheme", ""]
    for c in choices:
        if c.chosen is None:
            lines.append(f"- **{c.scheme}**: none of its {c.evaluations} runs passes the "
                         f"criterion on the tuning scenario; its defaults are kept.")
            continue
        d = c.objective[c.default] if c.default is not None else math.nan
        ratio = (f"{d / c.objective[c.chosen]:.3g}× lower than the default's"
                 if math.isfinite(d) and c.objective[c.chosen] > 0 else "")
        edge = (c.chosen[0] in (0, len(c.y) - 1) or c.chosen[1] in (0, len(c.x) - 1))
        lines.append(f"- **{c.scheme}**: {int(c.passed.sum())} of {c.evaluations} runs pass; "
                     f"the best, {_gain_text(c, c.chosen)}, tracks to "
                     f"{_mrad(c.objective[c.chosen])} mrad"
                     + (f", {ratio}" if ratio else "")
                     + (". It lies on the grid's edge: a wider grid may find better gains."
                        if edge else "."))
    return "\n".join(lines) + "\n"
