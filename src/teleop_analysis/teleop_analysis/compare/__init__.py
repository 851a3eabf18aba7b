"""teleop-compare: the paper's controllers against the delay-robust baselines.

Modules: :mod:`.cli` (the command), :mod:`.runs` (the launch matrix), :mod:`.measures`
(metrics, energy balance), :mod:`.maxdelay` (bisection on the reference simulator and the
theory beside it), :mod:`.bode` (measured transparency), :mod:`.figures`,
:mod:`.document` and :mod:`.markdown` (COMPARISON.md and its csv files).
"""
