"""The one set of thresholds and definitions every metric and verdict uses (pure).

Every document (REPORT.md, COMPARISON.md, NJOINT.md) and the summary line of a run take
their phase windows from :mod:`teleop_runs.phases` and their words from here:

- *diverged*: the simulator stopped the run as divergent, or a state is not finite, or
  |x_m| or |x_s| exceeds :attr:`Criteria.x_bound`;
- *bounded*: not diverged;
- *settled*: from some time on, the contact force stays within ±:attr:`Criteria.settling_band`
  of the held force until the path starts to withdraw, over at least
  :attr:`Criteria.min_settled` of the plateau;
- *sustained contact*: in the held-contact window, f_e > 0 during at least
  :attr:`Criteria.contact_kept` of the time;
- *contact oscillation*: in the held-contact window, std(f_e) exceeds
  :attr:`Criteria.oscillation_cv` of mean(f_e);
- an *impact bounce*: a contact onset after the first one within the contact-onset phase;
  bounces are counted on their own, never as a loss of contact.

:data:`CRITERIA` is the instance in force; :func:`describe` is the paragraph documents
print.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass


@dataclass(frozen=True)
class Criteria:
    """Thresholds of the run analysis.

    Attributes
    ----------
    settling_band : float
        Settled: |f_e - held force| <= this fraction of the held force (dimensionless).
    min_settled : float
        Settled counts only if the force then stays in the band for at least this fraction
        of the plateau [t_rise + rise_time, t_fall) before the path withdraws
        (dimensionless; a zero crossing of an oscillation is not settling).
    margin_factor : float
        The settling margin after the last release is this multiple of the run's own
        contact-onset settling time (s per s); a run that never settles has no free motion
        after its release.
    min_margin : float
        Lower bound of that margin, s (a run settling at once still skips the release step).
    contact_kept : float
        Sustained contact: share of the held-contact window with f_e > 0 (dimensionless).
    oscillation_cv : float
        Contact oscillation: std(f_e) / mean(f_e) over the held-contact window above this
        (dimensionless).
    x_bound : float
        Diverged: |x| beyond this, rad (the paper's path peaks at 2 rad, the wall at 1.5 rad).
    tracking_fraction : float
        Claim 1: free-motion tracking RMS at most this fraction of |x_w| (dimensionless;
        1e-4 of 1.5 rad is 0.15 mrad, ten times the impedance law's nominal 13 µrad, so a
        run that lets the release transient into free motion, about 1 mrad, fails).
    estimation : float
        Claim 5: RMS(f_h - f̂_h) at most this fraction of RMS(f_h) over the run, and
        RMS(f_e - f̂_e) at most this fraction of the held force in the contact-onset window
        and in the held-contact window (dimensionless).
    degradation : float
        Claim 8 (Fig. 4): an off-nominal case's free-motion tracking RMS at least this
        multiple of the nominal run's counts as grown "to a great extent" (dimensionless).
    robust_ratio : float
        Claim 2: the sliding-mode run's deviation from its nominal run at most this multiple
        of the impedance law's.
    arm_tracking : float
        The arm's verdict: free-motion tip tracking RMS at most this, m.
    arm_penetration : float
        The arm's verdict: peak penetration of the tip sphere at most this, m.
    reaching_time : float
        Peak |s| of the sliding variables is taken after this, s (they start at 0).
    """

    settling_band: float = 0.05
    min_settled: float = 0.1
    margin_factor: float = 1.0
    min_margin: float = 0.1
    contact_kept: float = 0.99
    oscillation_cv: float = 0.10
    x_bound: float = 10.0
    tracking_fraction: float = 1e-4
    estimation: float = 0.10
    degradation: float = 10.0
    robust_ratio: float = 0.5
    arm_tracking: float = 0.005
    arm_penetration: float = 0.002
    reaching_time: float = 1.0

    def as_dict(self) -> dict:
        """The thresholds by name (for a provenance record or a CSV)."""
        return asdict(self)


CRITERIA = Criteria()


def relative_to_held(value: float, held_force: float) -> float:
    """``value`` (a force error) as a fraction of the held contact force ``held_force``
    (the same unit): what :attr:`Criteria.estimation` and the arms' force limit bound; NaN
    when there is no held force (NaN, or not > 0)."""
    return value / held_force if held_force > 0 else math.nan


class HeldContactWords:
    """The criteria's words on a run's metrics, for the metrics classes of every robot kind
    (:mod:`teleop_runs.metrics`): they need ``first_contact`` (s, NaN: no contact) and the
    held window's ``hold_contact_fraction``, ``hold_force_mean`` and ``hold_force_std``."""

    @property
    def contact(self) -> bool:
        """The slave touched the wall."""
        return not math.isnan(self.first_contact)

    @property
    def sustained_contact(self) -> bool:
        """Contact force > 0 during at least :attr:`Criteria.contact_kept` of the held
        window."""
        return self.hold_contact_fraction >= CRITERIA.contact_kept

    @property
    def contact_oscillation(self) -> bool:
        """std of the contact force above :attr:`Criteria.oscillation_cv` of its mean in the
        held window (no held window counts as oscillation: nothing held)."""
        return not self.hold_force_std <= CRITERIA.oscillation_cv * self.hold_force_mean

    @property
    def held_contact_failure(self) -> str:
        """The first failure of the held contact: "no contact" (the slave never touched
        the wall, or the run has no held-contact window), "contact lost" (not
        :attr:`sustained_contact`), "contact oscillation" (:attr:`contact_oscillation`);
        "" when the held contact passes."""
        if not self.contact or math.isnan(self.hold_contact_fraction):
            return "no contact"
        if not self.sustained_contact:
            return "contact lost"
        if self.contact_oscillation:
            return "contact oscillation"
        return ""


def describe(c: Criteria = CRITERIA) -> str:
    """The definitions and thresholds as one Markdown paragraph (what documents print)."""
    return (
        "**Definitions** (teleop_runs.criteria, one set for every document). Phase windows "
        "come from the path and the measured contact (f_e > 0): *free motion* from the path's "
        "start to the first contact and from the last release plus a settling margin "
        f"(max({c.min_margin:g} s, {c.margin_factor:g} × the run's own contact-onset settling "
        "time); none if the force never settled) to the end; *contact onset* from the first "
        "contact until the held window; *held contact* from the later of the path's plateau "
        f"and the time the force has *settled* (stays within ±{c.settling_band:.0%} of the "
        "held force, the median of f_e over the second half of the plateau, until the path "
        f"withdraws, for at least {c.min_settled:.0%} of the plateau; if it never "
        "settles, the second half "
        "of the plateau) to the withdrawal; "
        "*release* from the withdrawal to the last release plus the margin. *Impact bounces* "
        "(contact onsets after the first, within the onset phase) are counted on their own. "
        f"*Sustained contact*: f_e > 0 during ≥ {c.contact_kept:.0%} of the held window; "
        f"*contact oscillation*: std f_e > {c.oscillation_cv:.0%} of its mean there; "
        f"*diverged*: stopped as divergent, not finite, or |x| > {c.x_bound:g} rad; "
        "*bounded*: not diverged.")
