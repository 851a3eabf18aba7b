"""What every figure module of the report shares: the resolution, the Agg backend, labels."""
from __future__ import annotations

from .results import RunOutcome
from .text import ms

DPI = 90


def plt_agg():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def delay_text(r: RunOutcome) -> str:
    if r.t1_ms == r.t2_ms:
        return f"T1 = T2 = {ms(r.t1_ms)} ms"
    return f"T1 = {ms(r.t1_ms)} ms, T2 = {ms(r.t2_ms)} ms"


def legend_unique(ax, **kw) -> None:
    handles, labels = ax.get_legend_handles_labels()
    uniq = dict(zip(labels, handles))
    ax.legend(uniq.values(), uniq.keys(), **kw)
