"""The largest round-trip delay each controller survives, in the time domain, and beside it
what the theory says (Llewellyn for the linear ones, the damping condition for pd).

The bisection runs the reference simulator (``teleop_runs.sim.run_reference``), which is
bit-exact against the lock-step distributed system (tested) and far faster than a launch,
on the full scenario (50 s by default). T1 = T2 = n dt; the round trip is 2 n dt. A run fails
on divergence (or |x| > 10 rad) and on a late-hold contact that is not kept or oscillates
(``measures.failure_mode``). The bisection assumes that the surviving delays form one
interval from one sample up (checked only at its points and against the delay matrix).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from collections.abc import Callable

from teleop_runs.sim import run_reference
from teleop_control import pd, registry

from .measures import failure_mode


@dataclass
class MaxDelay:
    controller: str
    ok_rt: float | None          # s: the largest round trip that passed (None: not even 1 sample)
    fail_rt: float | None        # s: the smallest that failed (None: none up to the limit)
    fail_mode: str               # what failed at fail_rt
    bounded_rt: float | None     # s: the same with divergence as the only failure
    bounded_fail_rt: float | None
    runs: int = 0
    points: dict = field(default_factory=dict)   # round trip (s) -> failure ("" = passed)


def _bisect(passes: Callable[[int], bool], n_max: int, resolution: int
            ) -> tuple[int | None, int | None]:
    """(largest n that passed, smallest that failed) on [1, n_max]."""
    if passes(n_max):
        return n_max, None
    if not passes(1):
        return None, 1
    lo, hi = 1, n_max
    while hi - lo > max(resolution, lo // 50):
        mid = (lo + hi) // 2
        lo, hi = (mid, hi) if passes(mid) else (lo, mid)
    return lo, hi


def _reference_failure(scenario) -> str:
    run = run_reference(scenario)
    return failure_mode(run.trajectory.table(), scenario, run.diverged)


def max_delay(make_scenario: Callable[[float, float], object], controller: str, *,
              max_rt: float = 2.0, resolution_rt: float = 0.01,
              progress: Callable[[str], None] | None = None,
              dt: float | None = None,
              failure: Callable[[object], str] | None = None) -> MaxDelay:
    """Bisect the round trip for ``controller``; ``make_scenario(T1, T2)`` builds the run.
    The delays are whole samples of ``dt`` (s; default: the sample time of the scenario at
    one sample each way, probed at T1 = T2 = 1 ms). ``failure(scenario)`` runs and judges
    one scenario: "" passes, "diverged" is a divergence, any other text another failure
    (default: the reference run judged by ``measures.failure_mode``; the arms' is
    ``teleop_analysis.njoint_stability.run_failure``)."""
    if dt is None:
        dt = make_scenario(0.001, 0.001).dt
    n_max = max(1, int(round(max_rt / (2 * dt))))
    res = max(1, int(round(resolution_rt / (2 * dt))))
    cache: dict[int, str] = {}

    def fate(n: int) -> str:
        if n not in cache:
            sc = make_scenario(n * dt, n * dt)
            cache[n] = (failure or _reference_failure)(sc)
            if progress is not None:
                progress(f"{controller}: round trip {2 * n * dt * 1e3:g} ms: "
                         f"{cache[n] or 'ok'}")
        return cache[n]

    lo, hi = _bisect(lambda n: fate(n) == "", n_max, res)
    b_lo, b_hi = _bisect(lambda n: fate(n) != "diverged", n_max, res)
    rt = lambda n: None if n is None else 2 * n * dt
    return MaxDelay(controller, rt(lo), rt(hi), cache.get(hi, "") if hi else "",
                    rt(b_lo), rt(b_hi), len(cache),
                    {2 * n * dt: f for n, f in sorted(cache.items())})


# a stiff, lightly damped hand and a stiffer, undamped wall: the harsher passive
# terminations of docs/stability.md's time-domain cross-check ("both")
HARSH = ("operator.k_h=500", "operator.b_h=0.5", "wall.k_w=10000", "wall.b_w=0")


@dataclass
class Theory:
    controller: str
    bound_rt: float | None       # s: the largest round trip the theory certifies (inf: any)
    source: str


def theory(scenario, controller: str) -> Theory:
    """What the analysis certifies for ``controller`` on ``scenario``'s parameters."""
    if registry.get(controller).linear:
        from teleop_analysis.hybrid import LoopModel
        from teleop_analysis.llewellyn import max_round_trip_delay
        values = dict(scenario.values, controller=controller)
        r = max_round_trip_delay(LoopModel.from_values(values), "derived")
        if not r.holds_without_delay:
            return Theory(controller, 0.0, f"Llewellyn (teleop-stability, derived form): "
                          f"fails without delay ({r.limiting})")
        return Theory(controller, r.max_round_trip_delay,
                      "Llewellyn (teleop-stability --max-delay, derived form)")
    if controller == "pd":
        return Theory(controller, pd.max_round_trip(scenario.values),
                      "damping condition 4 b_m b_s >= k_m k_s T² (sufficient)")
    if controller == "wave":
        return Theory(controller, math.inf, "wave channel passive at any constant delay")
    if controller == "tdpa":
        return Theory(controller, math.inf, "passivity enforced by the observers and "
                      "controllers at any delay, constant or not")
    return Theory(controller, None, "no analysis")
