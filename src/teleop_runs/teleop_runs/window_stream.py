"""The phase windows of a run streamed block by block, in bounded memory (pure numpy).

:func:`teleop_runs.phases.phase_windows` decides the windows from the whole run; a
:class:`WindowStream` gets the same windows from the run fed in step order, a block at a
time, for both robot kinds (:mod:`teleop_runs.metrics.one_dof`, :mod:`teleop_runs.metrics.arm`):

- free-motion sums: per block, the errors whose RMS is taken over the free-motion window
  (``[t_rise, first contact)`` and ``[last release + margin, end)``), summed as they come;
  the sums after the path's withdrawal restart at every new contact;
- the contact segment: the columns its owner needs over ``[first contact, t_fall)`` are
  kept (that segment only); at ``t_fall`` (or the end of a shorter run)
  :func:`teleop_runs.phases.hold_segment` decides the onset and the hold on them, the
  owner's ``summarise(segment, hold)`` turns them into numbers, and the segment is dropped.

So memory is that segment plus one block, whatever the run's length.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from teleop_runs.phases import Hold, PathTimes, Windows, assemble, hold_segment

NAN = float("nan")


class Delay:
    """x(step - d) of a signal fed block by block (NaN before the run's start); the rows
    may be scalars (1-D) or vectors (2-D)."""

    def __init__(self, d: int):
        self.d, self.tail, self.steps = d, None, 0

    def __call__(self, x: np.ndarray) -> np.ndarray:
        n, d = len(x), self.d
        if self.tail is None:
            self.tail = np.empty((0,) + x.shape[1:])
        both = np.concatenate([self.tail, x])
        out = np.full(x.shape, np.nan)
        lo = max(0, d - self.steps)
        if lo < n:
            base = len(self.tail)
            out[lo:] = both[base - d + lo:base - d + n]
        self.tail = both[len(both) - d:] if d else both[:0]
        self.steps += n
        return out


class SumSq:
    """A running sum of squares and its count of rows (an RMS of the rows' norms)."""

    def __init__(self):
        self.total, self.count = 0.0, 0

    def add(self, x: np.ndarray) -> None:
        self.total += float(np.sum(np.square(x)))
        self.count += len(x)

    def merged(self, other: SumSq) -> SumSq:
        out = SumSq()
        out.total, out.count = self.total + other.total, self.count + other.count
        return out

    @property
    def rms(self) -> float:
        return float(np.sqrt(self.total / self.count)) if self.count else NAN


def rms(x: np.ndarray) -> float:
    """RMS of x (1-D) or of its rows' norms (2-D); NaN when empty."""
    if not len(x):
        return NAN
    sq = np.square(x)
    return float(np.sqrt(np.mean(sq if sq.ndim == 1 else np.sum(sq, axis=1))))


class WindowStream:
    """The windows of one run fed block by block (module docstring).

    Parameters
    ----------
    path : PathTimes
        The path's times (s).
    free : sequence of str
        The names of the free-motion errors fed to :meth:`block`.
    keep : sequence of str
        The columns kept over the contact segment (``t`` and ``f`` are always kept).
    summarise : callable
        ``summarise(segment, hold, first_contact) -> dict``: the owner's numbers of the
        onset and hold, from the kept columns (arrays over [first contact, hold end)).
    """

    def __init__(self, path: PathTimes, free: Sequence[str], keep: Sequence[str],
                 summarise: Callable[[dict, Hold, float], dict]):
        self.path, self.summarise = path, summarise
        self.keep = ("t", "f", *[k for k in keep if k not in ("t", "f")])
        self.names = tuple(free)
        self._pre = {k: SumSq() for k in self.names}
        self._post = {k: SumSq() for k in self.names}
        self.first = NAN                 # s, the first contact
        self.hold: Hold | None = None    # decided at t_fall (or the end)
        self.held: dict | None = None    # summarise's numbers, once decided
        self._segment: list[dict[str, np.ndarray]] | None = None
        self._in_contact, self._release = False, NAN
        self.dt, self.t_last, self.hold_end = NAN, NAN, NAN

    def block(self, t: np.ndarray, f: np.ndarray, free: Mapping[str, np.ndarray],
              valid: np.ndarray, keep: Mapping[str, np.ndarray]) -> None:
        """The next block: times ``t`` (s), contact force ``f`` (contact: f > 0), the
        free-motion errors (rows), where they are defined (``valid``), the kept columns."""
        n = len(t)
        if math.isnan(self.dt) and n > 1:
            self.dt = float(t[1] - t[0])
        if n:
            self.t_last = float(t[-1])
        i = 0
        if math.isnan(self.first):          # free motion before the first contact
            touch = np.flatnonzero(f > 0.0)
            i = int(touch[0]) if touch.size else n
            pre = (t[:i] >= self.path.t_rise) & valid[:i]
            for k in self.names:
                self._pre[k].add(free[k][:i][pre])
            if i < n:
                self.first, self._segment = float(t[i]), []
        if self._segment is not None and i < n:   # in [first contact, t_fall)
            j = i + int(np.count_nonzero(t[i:] < self.path.t_fall))
            cols = {"t": t, "f": f, **keep}
            self._segment.append({c: cols[c][i:j] for c in self.keep})
            if j < n:
                self._decide(self.path.t_fall)
            i = j
        if self.hold is not None and i < n:
            self._after_hold(t[i:], f[i:] > 0.0, {k: free[k][i:] for k in self.names},
                             valid[i:])

    def _decide(self, hold_end: float) -> None:
        """The onset and hold from the kept segment; then the segment is dropped."""
        seg = {c: np.concatenate([p[c] for p in self._segment]) for c in self.keep}
        self._segment, self.hold_end = None, hold_end
        t, f = seg["t"], seg["f"]
        self.hold = hold_segment(t, f, self.path, hold_end) if len(t) else Hold()
        self.held = self.summarise(seg, self.hold, self.first)
        contacts = np.flatnonzero(f > 0.0)
        self._in_contact = bool(len(f)) and f[-1] > 0.0
        if contacts.size and not self._in_contact:
            self._release = float(t[contacts[-1] + 1])

    def _after_hold(self, t: np.ndarray, contact: np.ndarray, free: Mapping[str, np.ndarray],
                    valid: np.ndarray) -> None:
        """Samples from t_fall on: the free motion after the last release plus the margin."""
        touch = np.flatnonzero(contact)
        k = 0
        if touch.size:
            self._post = {name: SumSq() for name in self.names}
            k = int(touch[-1]) + 1
            self._in_contact = k == len(t)
            self._release = NAN if self._in_contact else float(t[k])
        elif self._in_contact:
            self._in_contact, self._release = False, float(t[0])
        if not self._in_contact and not math.isnan(self._release):
            late = (t[k:] >= self._release + self.hold.margin) & valid[k:]
            for name in self.names:
                self._post[name].add(free[name][k:][late])

    def finish(self) -> None:
        """The run ended: decide the hold if it was still open."""
        if self._segment is not None:
            last = self._segment[-1]["t"] if self._segment[-1]["t"].size else [NAN]
            self._decide(min(self.path.t_fall, float(last[-1]) + self.dt))

    def free_rms(self, name: str) -> float:
        """RMS of the error ``name`` over the free-motion window (NaN: no sample)."""
        return self._pre[name].merged(self._post[name]).rms

    @property
    def last_release(self) -> float:
        """s; NaN: no contact, or in contact at the end."""
        return NAN if self._in_contact else self._release

    def windows(self) -> Windows:
        """The windows of the run fed so far (after :meth:`finish`), those
        :func:`teleop_runs.phases.phase_windows` gives on the whole run."""
        dt = 0.0 if math.isnan(self.dt) else self.dt
        t_end = self.t_last + dt if not math.isnan(self.t_last) else 0.0
        if self.hold is None:
            return assemble(self.path, t_end, min(self.path.t_fall, t_end))
        return assemble(self.path, t_end, self.hold_end, self.first, self.hold,
                        self.last_release)
