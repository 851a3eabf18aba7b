"""teleop-compare: the paper's controllers against the delay-robust baselines.

Modules: :mod:`.cli` (the command), :mod:`.plan` (every run and analysis point, each scheme
with its tuned gains, :mod:`.tuned`), :mod:`.points` (a point's evaluation on a study
worker and its JSON-able result), :mod:`.compute` (the points through the study engine's
cache and executors), :mod:`.runs` (a run's result, from a reference point or a lock-step
launch), :mod:`.spotcheck` (drawn runs launched through the nodes), :mod:`.measures`
(metrics, energy balance), :mod:`.maxdelay` (bisection and the theory beside it),
:mod:`.bode` (measured transparency), :mod:`.figures`, :mod:`.write`, :mod:`.document`,
:mod:`.method` and :mod:`.markdown` (COMPARISON.md and its csv files).
"""
