"""Table 2's cases as the scenario file names them (``cases``), never as literals in code.

The report and the stability cross-check read the names from the file; these helpers pick a
case by what it is (the exact model, the largest over-estimate) rather than by its name.
"""
from __future__ import annotations

from collections.abc import Mapping

Cases = Mapping[str, Mapping[str, float]]   # name -> {m_hat_scale, c_hat_scale}


def reference_case(cases: Cases) -> str:
    """The case whose model is exact (both Table 2 scales 1), else the first one."""
    for name, scale in cases.items():
        if scale["m_hat_scale"] == 1.0 and scale["c_hat_scale"] == 1.0:
            return name
    return next(iter(cases))


def heaviest_case(cases: Cases) -> str:
    """The case that over-estimates the slave's mass most (the first one on a tie)."""
    return max(cases, key=lambda name: cases[name]["m_hat_scale"])


def case_label(name: str, scale: Mapping[str, float]) -> str:
    """A legend label: 'over ($\\hat m_s = 3 m_s$, $\\hat c_s = 3 c_s$)'."""
    def term(sym: str, k: float) -> str:
        return f"$\\hat {sym}_s = {sym}_s$" if k == 1.0 else f"$\\hat {sym}_s = {k:g} {sym}_s$"
    return f"{name} ({term('m', scale['m_hat_scale'])}, {term('c', scale['c_hat_scale'])})"
