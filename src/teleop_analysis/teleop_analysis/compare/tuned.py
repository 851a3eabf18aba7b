"""The fairly tuned gains the comparison evaluates every scheme with (pure).

The fair tuning (``make studies``, docs/studies/tuning.md) gives every scheme the same
budget: the same number of evaluations of the same objective on a tuning scenario that is
not the comparison's. It writes the chosen gains to ``studies/tuned_gains.yaml`` (per
controller the ``--set`` items) and one row per evaluation to
``docs/studies/tuning_<controller>.csv``; the tuning scenario is the ``set`` of
``studies/tuning_<controller>.yaml``. :func:`load` reads all three, so the comparison states
the procedure and the budget from the tuning's own files.
"""
from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import yaml

from teleop_scenario.config import ConfigError

from . import document as doc
from .figures import rt_label

DEFAULT = Path("studies") / "tuned_gains.yaml"


@dataclass(frozen=True)
class Tuned:
    """One controller's tuned gains and how they were chosen.

    Attributes
    ----------
    controller : str
        The registered controller.
    items : tuple of str
        The ``section.key=value`` overrides of its gains.
    evaluations : int
        Runs the tuning spent on it (rows of its tuning table; -1: table not found).
    tuning_set : tuple of str
        The tuning scenario's overrides of config/paper.yaml (empty: spec not found).
    """

    controller: str
    items: tuple[str, ...]
    evaluations: int
    tuning_set: tuple[str, ...]


def _rows(path: Path) -> int:
    if not path.exists():
        return -1
    with open(path, newline="") as fh:
        return sum(1 for _ in csv.DictReader(fh))


def _tuning_set(spec: Path) -> tuple[str, ...]:
    if not spec.exists():
        return ()
    data = yaml.safe_load(spec.read_text()) or {}
    return tuple(str(s) for s in data.get("set", []) if not str(s).startswith("controller="))


def load(path: str | Path, controllers) -> dict[str, Tuned]:
    """The tuned gains of ``controllers`` from ``path`` (ConfigError on a malformed file);
    the tuning's tables and specs are looked up beside it (``../docs/studies/``)."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as err:
        raise ConfigError(f"--tuned {path}: cannot be read ({' '.join(str(err).split())})")
    if not isinstance(data, dict):
        raise ConfigError(f"--tuned {path}: must map controller names to lists of "
                          "section.key=value items")
    root = path.resolve().parent.parent
    out = {}
    for c in controllers:
        items = data.get(c)
        if items is None:
            continue
        if not isinstance(items, list) or not all(isinstance(i, str) and "=" in i
                                                  for i in items):
            raise ConfigError(f"--tuned {path}: {c}: must be a list of section.key=value "
                              "items")
        out[c] = Tuned(c, tuple(items), _rows(root / "docs" / "studies" / f"tuning_{c}.csv"),
                       _tuning_set(path.parent / f"tuning_{c}.yaml"))
    return out


def section(gains: dict[str, Tuned], tuned_runs: dict, default_runs: dict, controllers,
            delays) -> list[str]:
    """COMPARISON.md's section on the tuned gains the document is judged on: the procedure
    and budget (from the tuning's files), the gains, the delay matrix with them beside the
    textbook defaults, and which scheme is best with the defaults (each sentence computed
    from the runs; ``default_runs``: every scheme's runs with the file's gains)."""
    if not gains:
        return []
    ctl = [c for c in controllers if c in gains]
    budget = ", ".join(f"{c} {gains[c].evaluations if gains[c].evaluations >= 0 else '?'}"
                       for c in ctl)
    sets = {gains[c].tuning_set for c in ctl}
    where = ("; ".join(", ".join(s) for s in sets if s) or "not found")
    L = ["## Tuned gains (the fair tuning)", "",
         "Every scheme named here is evaluated with the gains the fair tuning chose "
         "(`make studies`, [docs/studies/tuning.md](../studies/tuning.md); "
         "`studies/tuned_gains.yaml`): the same objective for every scheme (the free-motion "
         "tracking RMS among the runs that pass the max-delay criterion), the same budget "
         f"of evaluations (rows of each scheme's tuning table: {budget}), on a tuning "
         "scenario that is not this one (its overrides of config/paper.yaml: "
         f"{where}). The summary, the plain words and every section use these gains; the "
         "textbook defaults' delay matrix is kept for reference (below, and *Delay matrix "
         "with the textbook defaults*).", "",
         "| controller | tuned gains |", "|---|---|"]
    L += [f"| {c} | {', '.join(f'`{i}`' for i in gains[c].items)} |" for c in ctl]
    L += ["", "| run | tracking RMS, default → tuned (mrad) | hold force, default → tuned "
          "(N·m) | f_h / f_e held, default → tuned | verdict, default → tuned |",
          "|---|---|---|---|---|"]
    for c in ctl:
        for d in delays:
            a, b = default_runs.get((c, d)), tuned_runs.get((c, d))
            cells = []
            for key, scale in (("tracking_rms", 1e3), ("hold_force_mean", 1.0),
                               ("force_ratio", 1.0)):
                va, vb = doc._value(a, key) * scale, doc._value(b, key) * scale
                cells.append(f"{doc.fmt(va)} → {doc.fmt(vb)}")
            cells.append(f"{doc._verdict(a)} → {doc._verdict(b)}")
            L.append(f"| {c} @ {rt_label(d)} | " + " | ".join(cells) + " |")
    L += ["", "Tuned against default gains (each sentence computed from the table):", ""]
    for c in ctl:
        better = [d for d in delays if doc._ok(tuned_runs.get((c, d)))
                  and doc._value(tuned_runs.get((c, d)), "tracking_rms")
                  < doc._value(default_runs.get((c, d)), "tracking_rms")]
        lost = [d for d in delays if doc._ok(default_runs.get((c, d)))
                and not doc._ok(tuned_runs.get((c, d)))]
        L.append(f"- {c}: the tuned gains track better than the defaults at "
                 f"{len(better)} of {len(delays)} round trips"
                 + (f"; they fail the criterion where the defaults pass at "
                    f"{', '.join(rt_label(d) for d in lost)}" if lost else "") + ".")
    L += ["", "With every scheme's textbook defaults instead (for reference):", ""]
    L += doc.best_lines(default_runs, list(controllers), delays)[:2]
    return L + [""]
