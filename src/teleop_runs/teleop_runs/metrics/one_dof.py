"""Metrics of one run, computed from its trajectory columns (pure numpy).

The same function serves the reference simulator, the launcher and the report, and takes
the combined columns of :mod:`trajectory` (from a run, a CSV or a bag).

- ``tracking_rms``: RMS of x_s(t) - kp x_m(t - T1) over free motion (no contact, f_e = 0,
  and t >= T1 so the delayed master exists), rad;
- ``peak_penetration``: max(x_s - x_w, 0), rad;
- ``hold_force_mean`` / ``hold_force_std``: mean and standard deviation of f_e while the
  path holds its level and the slave is in contact (the contact-force oscillation), N·m;
- ``f_h_rms_error``, ``f_e_rms_error``: RMS of f - f̂ over the run, N·m;
- ``peak_s_m`` / ``peak_s_s``: max |s| of each side after the reaching phase (t > 1 s), rad/s
  (NaN for a controller without sliding variables).

:class:`MetricsAccumulator` computes them from the columns a piece at a time (sums, maxima
and a merged mean/variance over blocks of :data:`BLOCK` steps, whatever the pieces it is
fed), so a run of any length needs constant memory; :func:`compute_metrics` is the same
accumulator fed the whole table, so the two agree to the last bit.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass
from collections.abc import Mapping

import numpy as np

from teleop_scenario.config import Scenario

from teleop_runs.blocks import BlockQueue

REACHING_TIME = 1.0   # s; the sliding variables start at 0, so this only skips start-up


@dataclass(frozen=True)
class Metrics:
    tracking_rms: float
    peak_penetration: float
    hold_force_mean: float
    hold_force_std: float
    f_h_rms_error: float
    f_e_rms_error: float
    peak_s_m: float
    peak_s_s: float
    diverged: bool

    def as_dict(self) -> dict:
        return asdict(self)

    def summary(self) -> str:
        return (f"tracking RMS (free motion) {self.tracking_rms:.5f} rad | peak penetration "
                f"{self.peak_penetration:.5f} rad | hold-phase contact force "
                f"{self.hold_force_mean:.3f} ± {self.hold_force_std:.3f} N·m | "
                f"RMS error f_h {self.f_h_rms_error:.4f} N·m, f_e {self.f_e_rms_error:.4f} N·m"
                + (f" | peak |s| m {self.peak_s_m:.4f}, s {self.peak_s_s:.4f}"
                   if self.peak_s_m == self.peak_s_m else "")
                + (" | DIVERGED" if self.diverged else ""))


BLOCK = 65536        # steps per block; the sums are taken block by block
NEEDED = ("t", "x_s", "x_m", "f_e", "f_h", "f_h_hat", "f_e_hat")
SLIDING = ("s_m", "s_s")      # only controllers with sliding variables have them


class MetricsAccumulator:
    """The :class:`Metrics` of a run fed in step order, a piece at a time (:meth:`add`)."""

    def __init__(self, scenario: Scenario):
        self.d1 = scenario.d1
        self.kp = scenario.values["scale"]["kp"]
        path = scenario.path
        self.hold_from, self.hold_to = path.t_rise + path.rise_time, path.t_fall
        self.x_w = scenario.wall.x_w
        self.steps = 0
        self._queue = BlockQueue()
        self._x_m_tail = np.empty(0)          # the last d1 values of x_m (the delayed master)
        self._sq = {"track": [0.0, 0], "f_h": [0.0, 0], "f_e": [0.0, 0]}
        self._hold = [0, 0.0, 0.0]            # count, mean, M2 (merged block by block)
        self._peak_pen: float | None = None
        self._peak_s: dict[str, float] | None = None   # set by the first piece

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
        n, d1 = len(b["t"]), self.d1
        x_m_all = np.concatenate([self._x_m_tail, b["x_m"]])
        x_m_delayed = np.full(n, np.nan)
        # step i of the block is step steps + i of the run; it needs x_m of step - d1
        start = self.steps - d1
        lo = max(0, -start)
        if lo < n:
            base = len(self._x_m_tail)
            x_m_delayed[lo:] = x_m_all[base - d1 + lo:base - d1 + n]
        self._x_m_tail = x_m_all[-d1:] if d1 else np.empty(0)
        f_e, t = b["f_e"], b["t"]
        free = (f_e == 0.0) & (np.arange(self.steps, self.steps + n) >= d1)
        self._square("track", (b["x_s"] - self.kp * x_m_delayed)[free])
        self._square("f_h", b["f_h"] - b["f_h_hat"])
        self._square("f_e", f_e - b["f_e_hat"])
        pen = float(np.max(b["x_s"] - self.x_w))
        self._peak_pen = pen if self._peak_pen is None else max(self._peak_pen, pen)
        hold = f_e[(t >= self.hold_from) & (t <= self.hold_to) & (f_e > 0.0)]
        if hold.size:
            cnt, mean, m2 = self._hold
            bm = float(np.mean(hold))
            bm2 = float(np.sum(np.square(hold - bm)))
            tot = cnt + hold.size
            delta = bm - mean
            self._hold = [tot, mean + delta * hold.size / tot,
                          m2 + bm2 + delta * delta * cnt * hold.size / tot]
        after = t > REACHING_TIME
        for c in self._peak_s:
            self._peak_s[c] = max(self._peak_s[c],
                                  float(np.max(np.abs(b[c][after]), initial=0.0)))
        self.steps += n

    def _square(self, key: str, x: np.ndarray) -> None:
        acc = self._sq[key]
        acc[0] += float(np.sum(np.square(x)))
        acc[1] += x.size

    def _rms(self, key: str) -> float:
        total, count = self._sq[key]
        return float(np.sqrt(total / count)) if count else float("nan")

    def result(self, diverged: bool = False) -> Metrics:
        """The metrics of everything added so far."""
        if self._queue.n:
            self._block(self._queue.take(self._queue.n))
        cnt, mean, m2 = self._hold
        peaks = self._peak_s or {}
        return Metrics(
            tracking_rms=self._rms("track"),
            peak_penetration=max(0.0, self._peak_pen) if self._peak_pen is not None else 0.0,
            hold_force_mean=mean if cnt else float("nan"),
            hold_force_std=float(np.sqrt(m2 / cnt)) if cnt else float("nan"),
            f_h_rms_error=self._rms("f_h"), f_e_rms_error=self._rms("f_e"),
            peak_s_m=peaks.get("s_m", float("nan")), peak_s_s=peaks.get("s_s", float("nan")),
            diverged=diverged)

