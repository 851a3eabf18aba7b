"""Metrics of one 1-DOF run, computed from its trajectory columns (pure numpy).

The same accumulator serves the reference simulator, the launcher, the bag tools and the
documents; the phase windows are those of :mod:`teleop_runs.phases`, the words and the
thresholds those of :mod:`teleop_runs.criteria`. Units: rad, N·m, s.

- ``tracking_rms``: RMS of x_s(t) - kp x_m(t - T1) over the free-motion window;
- ``peak_penetration``: max(x_s - x_w, 0) over the run;
- ``first_contact``, ``settling_time``, ``bounces``, ``contact_onsets``: the contact onset
  (NaN: no contact), seconds until the force settled (NaN: never), impact bounces in the
  onset phase, and every contact onset before the path withdraws (the first included);
- ``hold_force_mean`` / ``hold_force_std`` / ``hold_contact_fraction``: f_e over the
  held-contact window (all its samples: a loss of contact counts as zero force);
- ``force_ratio`` / ``force_rms``: force transmission in held contact, mean f_h over mean
  kf f_e(t - T2), and RMS(f_h - kf f_e(t - T2));
- ``f_e_error_onset`` / ``f_e_error_held``: RMS(f_e - f̂_e) in the onset and held windows;
- ``f_h_rms_error``, ``f_e_rms_error``: RMS of f - f̂ over the run;
- ``peak_s_m`` / ``peak_s_s``: max |s| of each side after the reaching time (NaN for a
  controller without sliding variables).

:meth:`Metrics.columns` names each with its unit (:data:`COLUMNS`): the one vocabulary of
every document's tables and CSVs (``tracking_rms_free_motion_rad``, ``held_force_mean_Nm``, ...).

:class:`MetricsAccumulator` takes them a block of :data:`BLOCK` steps at a time, whatever
the pieces it is fed; it keeps sums, maxima, the last max(d1, d2) steps for the delayed
signals, and the samples of [first contact, t_fall) only (five columns: the windows of the
onset and hold are decided on them, :class:`teleop_runs.window_stream.WindowStream`), so its
memory does not grow with the run's length beyond that segment. :func:`compute_metrics` is the
same accumulator fed the whole table.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass
from collections.abc import Mapping

import numpy as np

from teleop_scenario.config import Scenario

from teleop_runs.blocks import BlockQueue
from teleop_runs.criteria import CRITERIA, HeldContactWords
from teleop_runs.metrics.held import held_numbers
from teleop_runs.phases import Hold, PathTimes
from teleop_runs.window_stream import Delay, SumSq, WindowStream

NAN = float("nan")


@dataclass(frozen=True)
class Metrics(HeldContactWords):
    tracking_rms: float
    peak_penetration: float
    first_contact: float
    settling_time: float
    bounces: int
    contact_onsets: int
    hold_force_mean: float
    hold_force_std: float
    hold_contact_fraction: float
    force_ratio: float
    force_rms: float
    f_e_error_onset: float
    f_e_error_held: float
    f_h_rms_error: float
    f_e_rms_error: float
    peak_s_m: float
    peak_s_s: float
    diverged: bool

    def as_dict(self) -> dict:
        return asdict(self)

    def columns(self) -> dict[str, float | int | bool]:
        """The metrics under their document names (:data:`COLUMNS`), in that order."""
        d = asdict(self)
        return {col: d[field] for field, col in COLUMNS.items()}


    def summary(self) -> str:
        if self.contact:
            settled = (f"settled {self.settling_time:.2f} s after contact at "
                       f"{self.first_contact:.2f} s" if self.settling_time == self.settling_time
                       else f"never settled after contact at {self.first_contact:.2f} s")
            contact = (f"held contact force {self.hold_force_mean:.3f} ± "
                       f"{self.hold_force_std:.2g} N·m ({settled}, {self.bounces} bounce(s)), "
                       f"hand/wall {self.force_ratio:.4f}")
        else:
            contact = "no contact"
        return (f"tracking RMS (free motion) {self.tracking_rms:.3g} rad | peak penetration "
                f"{self.peak_penetration:.5f} rad | {contact} | "
                f"RMS error f_h {self.f_h_rms_error:.4f} N·m, f_e {self.f_e_rms_error:.4f} N·m"
                + (f" | peak |s| m {self.peak_s_m:.4f}, s {self.peak_s_s:.4f}"
                   if self.peak_s_m == self.peak_s_m else "")
                + (" | DIVERGED" if self.diverged else ""))


# field -> the name every table, CSV and document uses for it (unit suffix: rad, N·m, s)
COLUMNS = {
    "tracking_rms": "tracking_rms_free_motion_rad",
    "peak_penetration": "peak_penetration_rad",
    "first_contact": "first_contact_s",
    "settling_time": "settling_time_s",
    "bounces": "impact_bounces",
    "contact_onsets": "contact_onsets",
    "hold_force_mean": "held_force_mean_Nm",
    "hold_force_std": "held_force_std_Nm",
    "hold_contact_fraction": "held_contact_fraction",
    "force_ratio": "force_ratio",
    "force_rms": "force_rms_error_Nm",
    "f_e_error_onset": "f_e_error_onset_Nm",
    "f_e_error_held": "f_e_error_held_Nm",
    "f_h_rms_error": "f_h_rms_error_Nm",
    "f_e_rms_error": "f_e_rms_error_Nm",
    "peak_s_m": "peak_s_m_radps",
    "peak_s_s": "peak_s_s_radps",
    "diverged": "diverged",
}

BLOCK = 65536        # steps per block; the sums are taken block by block
NEEDED = ("t", "x_s", "x_m", "f_e", "f_h", "f_h_hat", "f_e_hat")
SLIDING = ("s_m", "s_s")      # only controllers with sliding variables have them
SEGMENT = ("f_h", "f_e_hat", "f_e_T")    # kept over [first contact, t_fall), with t and f_e


def _summarise(seg: dict[str, np.ndarray], hold: Hold, first: float) -> dict:
    """The onset and hold numbers from the contact segment (``f``: f_e)."""
    return held_numbers(seg["t"], seg["f"], np.square(seg["f"] - seg["f_e_hat"]), seg["f_h"],
                        seg["f_e_T"], hold, first)


class MetricsAccumulator:
    """The :class:`Metrics` of a run fed in step order, a piece at a time (:meth:`add`);
    the windows are streamed by :class:`teleop_runs.window_stream.WindowStream`."""

    def __init__(self, scenario: Scenario):
        self.d1, self.kp, self.kf = scenario.d1, scenario.kp, scenario.kf
        self.path = PathTimes.of(scenario)
        self.x_w = scenario.wall.x_w
        self.steps = 0
        self._queue = BlockQueue()
        self._x_m = Delay(scenario.d1)
        self._f_e = Delay(scenario.d2)
        self._sq = {k: SumSq() for k in ("f_h", "f_e")}
        self._peak_pen: float | None = None
        self._peak_s: dict[str, float] | None = None   # set by the first piece
        self._windows = WindowStream(self.path, ("track",), SEGMENT, _summarise)

    def add(self, cols: Mapping[str, np.ndarray]) -> None:
        """The next steps of the run: the columns of :data:`NEEDED` and those of
        :data:`SLIDING` it has (the first piece decides which; others are ignored)."""
        if self._peak_s is None:
            self._peak_s = {c: 0.0 for c in SLIDING if c in cols}
        piece = {c: np.asarray(cols[c], dtype=float) for c in (*NEEDED, *self._peak_s)}
        n = len(piece["t"])
        if not n:
            return
        self._queue.put(piece, n)
        while self._queue.n >= BLOCK:
            self._block(self._queue.take(BLOCK))

    def _block(self, b: dict[str, np.ndarray]) -> None:
        n, t, f_e = len(b["t"]), b["t"], b["f_e"]
        track = b["x_s"] - self.kp * self._x_m(b["x_m"])
        f_e_t = self.kf * self._f_e(f_e)
        self._sq["f_h"].add(b["f_h"] - b["f_h_hat"])
        self._sq["f_e"].add(f_e - b["f_e_hat"])
        pen = float(np.max(b["x_s"] - self.x_w))
        self._peak_pen = pen if self._peak_pen is None else max(self._peak_pen, pen)
        after = t > CRITERIA.reaching_time
        for c in self._peak_s:
            self._peak_s[c] = max(self._peak_s[c],
                                  float(np.max(np.abs(b[c][after]), initial=0.0)))
        valid = np.arange(self.steps, self.steps + n) >= self.d1
        self._windows.block(t, f_e, {"track": track}, valid,
                            {"f_h": b["f_h"], "f_e_hat": b["f_e_hat"], "f_e_T": f_e_t})
        self.steps += n

    def result(self, diverged: bool = False) -> Metrics:
        """The metrics of everything added so far."""
        if self._queue.n:
            self._block(self._queue.take(self._queue.n))
        w = self._windows
        w.finish()
        sq, h = self._sq, w.held or {}
        peaks = self._peak_s or {}
        return Metrics(
            tracking_rms=w.free_rms("track"),
            peak_penetration=max(0.0, self._peak_pen) if self._peak_pen is not None else 0.0,
            first_contact=w.first, settling_time=h.get("settling_time", NAN),
            bounces=h.get("bounces", 0), contact_onsets=h.get("contact_onsets", 0),
            **{k: h.get(k, NAN) for k in ("hold_force_mean", "hold_force_std",
                                          "hold_contact_fraction", "force_ratio", "force_rms",
                                          "f_e_error_onset", "f_e_error_held")},
            f_h_rms_error=sq["f_h"].rms, f_e_rms_error=sq["f_e"].rms,
            peak_s_m=peaks.get("s_m", NAN), peak_s_s=peaks.get("s_s", NAN),
            diverged=diverged)
