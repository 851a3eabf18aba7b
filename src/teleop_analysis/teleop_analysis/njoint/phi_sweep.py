"""The boundary-layer sweep on the arms: the criterion (:mod:`.verdict`) over φ.

The sliding-mode law's boundary layer φ (rad/s, both arms, every joint: the scenario keys
``master.sliding.phi`` and ``slave.sliding.phi``) is swept over the values the 1-DOF
report sweeps (teleop_analysis.report.plan.DEFAULT_PHIS), smc in the exact-model case, on
the reference simulator (teleop_runs.sim.run_reference: bit-identical to the lock-step
launch, which the verdict's runs check, and far cheaper). :func:`sentence` states what
the sweep shows, every number computed from its rows.
"""
from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from teleop_runs.criteria import relative_to_held

from teleop_analysis.report.plan import DEFAULT_PHIS

from . import verdict

CONTROLLER = "smc"


@dataclass
class PhiRow:
    """One run of the sweep: φ (rad/s), its ArmMetrics, where it diverged (s; None: it
    did not) and its wall time (s)."""

    phi: float
    metrics: object
    diverged_at: float | None = None
    wall: float = 0.0

    @property
    def ok(self) -> bool:
        """The run meets the criterion (no bit-exact item: a reference run)."""
        return self.diverged_at is None and verdict.passes(self.metrics)


def phi_overrides(phi: float, joints: int) -> list[str]:
    """The scenario items that set φ on both arms, every joint."""
    value = "[" + ", ".join([repr(float(phi))] * joints) + "]"
    return [f"master.sliding.phi={value}", f"slave.sliding.phi={value}"]


def scenario_phi(scenario) -> float | None:
    """The scenario's φ if both sides use one value (on every joint of an arm; rad/s), else
    None."""
    v = scenario.values
    phis = {float(p) for side in ("master", "slave")
            for p in np.atleast_1d(v[side]["sliding"]["phi"])}
    return phis.pop() if len(phis) == 1 else None


def run_sweep(load: Callable[[Sequence[str]], object], phis: Sequence[float] = DEFAULT_PHIS,
              echo: Callable[[str], None] = lambda s: None) -> list[PhiRow]:
    """One reference run per φ; ``load(overrides)`` gives the smc scenario of the
    exact-model case with those extra items."""
    from teleop_runs.kinds import compute_metrics
    from teleop_runs.sim import run_reference
    from teleop_scenario.arm import joints
    rows = []
    for i, phi in enumerate(sorted(set(phis)), 1):
        base = load(())
        sc = load(phi_overrides(phi, len(joints(base))))
        t0 = time.monotonic()
        r = run_reference(sc)
        m = compute_metrics(r.trajectory.table(), sc, diverged=r.diverged)
        row = PhiRow(phi, m, r.diverged_at if r.diverged else None, time.monotonic() - t0)
        rows.append(row)
        echo(f"φ sweep {i}/{len(set(phis))}: φ = {phi:g} rad/s: "
             + verdict.outcome(CONTROLLER, m, row.diverged_at) + f" ({row.wall:.0f} s)")
    return rows


def sentence(rows: Sequence[PhiRow], default: float | None, paper: float | None) -> str:
    """What the sweep shows, in computed sentences: where the criterion holds, how close
    the onset force error is to its limit, and the reason for the default φ."""
    phis = [r.phi for r in rows]
    ok = [r.ok for r in rows]
    onset = [relative_to_held(r.metrics.f_e_error_onset, r.metrics.hold_force_mean)
             for r in rows if r.metrics is not None]
    parts = [f"Over the boundary layer (smc, exact model, reference simulator, "
             f"{len(rows)} runs) the criterion {verdict.holds_for(phis, ok)}."]
    finite = [x for x in onset if x == x]
    if finite:
        limit = verdict.FORCE_LIMIT
        lo, hi = min(finite), max(finite)
        near = lo <= limit < hi and hi - lo <= 0.5 * limit    # both sides, close to it
        parts.append(f"The onset force error is {verdict.percent_range(finite)} of the held "
                     f"force across the sweep, against a {limit:.0%} limit"
                     + (f", within {max(limit - lo, hi - limit) * 100:.1f} points of it on both "
                        "sides: the verdict turns on that threshold more than on φ."
                        if near else "."))
    misses = {c.label for r in rows if r.metrics is not None and not r.ok
              for c in verdict.missed(r.metrics)}
    if misses:
        parts.append("Where it does not hold, the runs miss: " + ", ".join(sorted(misses))
                     + ".")
    if default is not None:
        at = [r for r in rows if r.phi == default]
        where = ("" if not at else " and the criterion holds there" if at[0].ok
                 else " though the criterion does not hold there")
        why = (f"the 1-DOF paper scenario's (config/paper.yaml), so both robots run one "
               f"boundary layer{where}" if paper is not None and paper == default
               else f"the scenario file's assumed value{where}")
        parts.append(f"The default φ = {default:g} rad/s is {why}.")
    return " ".join(parts)
