"""What analysing a run does per robot kind: the one table (metrics and figure).

A scenario's robot kind is :func:`teleop_scenario.kinds.kind` (``one_dof``: the paper's
mass-damper pair, ``arm``: n-link planar arms). :data:`RUN_KINDS` maps each kind to the
metrics accumulator and the figure of its runs; everything that reads a run asks the
functions below, never the kind itself. The modules of a kind load on first use, so a
1-DOF run never imports the arm's.
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Any
from collections.abc import Mapping

import numpy as np

from teleop_scenario.kinds import ARM, ONE_DOF, kind


@dataclass(frozen=True)
class RunKind:
    """Where one robot kind's run analysis lives (``module:attribute``).

    Attributes
    ----------
    accumulator : str
        The metrics accumulator class: ``cls(scenario)``, ``.add(columns)`` in step order,
        ``.result(diverged)`` -> its metrics.
    plot : str
        The figure of a run: ``f(columns, scenario, out, title)``.
    """

    accumulator: str
    plot: str


RUN_KINDS: dict[str, RunKind] = {
    ONE_DOF: RunKind("teleop_runs.metrics.one_dof:MetricsAccumulator",
                     "teleop_runs.plots.one_dof:plot_run"),
    ARM: RunKind("teleop_runs.metrics.arm:ArmMetricsAccumulator",
                 "teleop_runs.plots.arm:plot_arm_run"),
}


def _load(target: str) -> Any:
    module, _, name = target.partition(":")
    return getattr(importlib.import_module(module), name)


def metrics_accumulator(scenario) -> Any:
    """A new metrics accumulator for the runs of ``scenario`` (its kind's class)."""
    return _load(RUN_KINDS[kind(scenario)].accumulator)(scenario)


def compute_metrics(cols: Mapping[str, np.ndarray], scenario, diverged: bool = False) -> Any:
    """The metrics of a whole run's columns: its kind's accumulator fed them once, so the
    streamed and the whole-run metrics agree to the last bit."""
    acc = metrics_accumulator(scenario)
    acc.add(cols)
    return acc.result(diverged)


def plot_run(cols: Mapping[str, np.ndarray], scenario, out: str, title: str = "") -> None:
    """The figure of a run (its kind's) written to ``out``."""
    return _load(RUN_KINDS[kind(scenario)].plot)(cols, scenario, out, title)
