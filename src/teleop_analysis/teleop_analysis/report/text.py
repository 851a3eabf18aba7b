"""Number formatting shared by the report's tables, verdicts and document (pure)."""
from __future__ import annotations

import math

NUMBER_WORDS = {1: "one", 2: "two", 3: "three", 4: "four", 5: "five", 6: "six"}


def ms(x: float) -> str:
    """A number as short as it prints (delays in ms, φ in rad/s): 50, 0.05, 1."""
    return f"{x:g}"


def fmt(v: float | None, digits: int = 4) -> str:
    """``digits`` significant digits; 'n/a' for None or NaN."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "n/a"
    return f"{v:.{digits}g}"


def pct(v: float | None) -> str:
    """A fraction as a percentage with one decimal; 'n/a' for None or NaN."""
    return "n/a" if v is None or math.isnan(v) else f"{100 * v:.1f} %"


def ratio(a: float, b: float) -> float:
    """a / b, NaN unless both are finite and b > 0."""
    return a / b if b > 0 and math.isfinite(a) and math.isfinite(b) else float("nan")


def count_word(n: int) -> str:
    """'three' for 3 (up to six), else the digits."""
    return NUMBER_WORDS.get(n, str(n))


# the figures' captions in REPORT.md
CAPTIONS = {
    "fig3": "Fig. 3: master and slave position, nominal case, sliding-mode controller (shaded: "
            "the phase windows).",
    "fig4": "Fig. 4: slave position under the impedance controller, the Table 2 cases "
            "superposed (bottom: difference from the nominal case).",
    "fig5": "Fig. 5: the same under the sliding-mode controller (same scale).",
    "fig6": "Fig. 6: true against estimated operator force f_h and environment force "
            "f_e (nominal case, sliding-mode controller).",
    "contact": "Contact transients: the wall force at first contact and at release, every "
               "case, both controllers.",
    "sweep": "Delay sweep: the metrics of the verdicts against T1 = T2 (nominal case).",
    "phi_sweep": "Boundary-layer sweep: the verdicts' metrics against φ_m = φ_s, with the "
                 "thresholds (dashed) and the impedance controller's nominal run (grey).",
    "transparency": "Transparency: measured (markers) and analytic (lines) Z_t, the wall's "
                    "Z_e, and the coherence of each estimate.",
}
