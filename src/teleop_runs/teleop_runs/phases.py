"""The phase windows of a run, defined once from the path and the measured contact.

Every metric and every document takes its windows from :func:`phase_windows` (the words are
those of :mod:`teleop_runs.criteria`). From the path's start ``t_rise``, its plateau
``t_rise + rise_time`` and its withdrawal ``t_fall`` (s), and the contact force f_e (an
arm's: the normal tip force; its path's times: :meth:`PathTimes.of_task_path`):

- *free motion*: [t_rise, first contact) and [last release + margin, end); the margin is
  :func:`release_margin` of the run's own onset settling time (no free motion after the
  release if the force never settled);
- *contact onset*: [first contact, held start);
- *held contact*: [held start, t_fall) with held start = max(plateau, settled); if the force
  never settles, the second half of the plateau (where a sustained oscillation shows);
- *release*: [t_fall, last release + margin).

:func:`hold_segment` decides the onset and hold from the samples of [first contact, t_fall)
alone, so a streamed computation (:class:`teleop_runs.window_stream.WindowStream`) keeps
only that segment and gets the same windows.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from teleop_runs.criteria import CRITERIA, Criteria

NAN = float("nan")
Intervals = tuple[tuple[float, float], ...]


@dataclass(frozen=True)
class PathTimes:
    """The path's times the windows need (s)."""

    t_rise: float
    plateau: float
    t_fall: float

    @classmethod
    def of(cls, scenario) -> PathTimes:
        """The times of a scenario's path: a 1-DOF path's start, plateau and withdrawal; an
        arm's task path's (:meth:`of_task_path`)."""
        from teleop_scenario.kinds import ARM, kind
        if kind(scenario) == ARM:
            from teleop_scenario.arm import task_path
            return cls.of_task_path(task_path(scenario))
        p = scenario.path
        return cls(float(p.t_rise), float(p.t_rise + p.rise_time), float(p.t_fall))

    @classmethod
    def of_task_path(cls, path) -> PathTimes:
        """The times of an arm's task path (teleop_plants.task_path.TaskPath): its first
        move (the start of the first segment whose waypoints differ), and the start and the
        end of its ``hold`` segment (without one: the path's end, so no held window)."""
        moves = [a for a, x0, x1, y0, y1 in zip(path.times, path.x, path.x[1:], path.y,
                                               path.y[1:]) if (x0, y0) != (x1, y1)]
        t_rise = float(moves[0]) if moves else float(path.times[-1])
        hold = path.windows().get("hold", (path.times[-1], path.times[-1]))
        return cls(t_rise, float(hold[0]), float(hold[1]))


@dataclass(frozen=True)
class Hold:
    """The onset and hold decided on [first contact, hold end) (times in s, force N·m)."""

    held_force: float = NAN       # median of f_e over the second half of the plateau
    settled_at: float = NAN       # NaN: never settled before hold end
    held_start: float = NAN       # NaN: no held window
    bounces: int = 0              # contact onsets after the first, before held start
    margin: float = math.inf      # s after the last release before free motion counts


@dataclass(frozen=True)
class Windows:
    """The phase windows of one run: each a tuple of [start, end) intervals (s)."""

    free_motion: Intervals
    contact_onset: Intervals
    held_contact: Intervals
    release: Intervals
    first_contact: float = NAN    # s; NaN: no contact
    hold_end: float = NAN         # s: t_fall, or the end of a shorter run
    last_release: float = NAN     # s; NaN: no contact, or in contact at the end
    hold: Hold = Hold()

    @property
    def contact(self) -> bool:
        """The slave touched the wall."""
        return not math.isnan(self.first_contact)

    @property
    def settled_at(self) -> float:
        """The time the force settled (s; NaN: never)."""
        return self.hold.settled_at

    @property
    def held_force(self) -> float:
        """The reference of the settling band (N·m)."""
        return self.hold.held_force

    @property
    def settling_time(self) -> float:
        """Seconds from the first contact until the force settled (NaN: never)."""
        return self.hold.settled_at - self.first_contact

    def intervals(self, name: str) -> Intervals:
        return getattr(self, name)

    def mask(self, name: str, t: np.ndarray) -> np.ndarray:
        """The samples of ``t`` inside window ``name``."""
        t = np.asarray(t)
        m = np.zeros(t.shape, bool)
        for a, b in self.intervals(name):
            m |= (t >= a) & (t < b)
        return m

    def duration(self, name: str) -> float:
        return float(sum(b - a for a, b in self.intervals(name)))


def contact_spans(f_e: np.ndarray) -> list[tuple[int, int]]:
    """[(first, end)) sample ranges where f_e > 0."""
    inside = np.concatenate([[False], np.asarray(f_e) > 0.0, [False]])
    edges = np.flatnonzero(np.diff(inside.astype(np.int8)))
    return list(zip(edges[::2].tolist(), edges[1::2].tolist()))


def release_margin(settling_time: float, c: Criteria = CRITERIA) -> float:
    """Seconds after the last release before free motion counts again (inf: never settled)."""
    if math.isnan(settling_time):
        return math.inf
    return max(c.min_margin, c.margin_factor * settling_time)


def hold_segment(t: np.ndarray, f_e: np.ndarray, path: PathTimes, hold_end: float,
                 c: Criteria = CRITERIA) -> Hold:
    """The onset and hold from the samples of [first contact, hold end) (t[0]: the first
    contact); empty input: no contact before the hold end."""
    t, f_e = np.asarray(t, float), np.asarray(f_e, float)
    if not len(t):
        return Hold()
    first = float(t[0])
    a = max(path.plateau, first)
    late = (t >= 0.5 * (a + hold_end)) & (t < hold_end)
    force = float(np.median(f_e[late])) if late.any() else NAN
    settled = NAN
    if force > 0.0:
        out = np.flatnonzero(np.abs(f_e - force) > c.settling_band * force)
        if not out.size:
            settled = first
        elif out[-1] + 1 < len(t):
            settled = float(t[out[-1] + 1])
        if settled > hold_end - c.min_settled * (path.t_fall - path.plateau):
            settled = NAN
    if math.isnan(settled):
        start = 0.5 * (a + hold_end) if a < hold_end else NAN
    else:
        start = max(path.plateau, settled)
    starts = [float(t[i]) for i, _ in contact_spans(f_e)]
    limit = start if not math.isnan(start) else hold_end
    bounces = sum(1 for s in starts[1:] if s < limit)
    return Hold(force, settled, start, bounces, release_margin(settled - first, c))


def phase_windows(t: np.ndarray, f_e: np.ndarray, path: PathTimes,
                  c: Criteria = CRITERIA) -> Windows:
    """The run's phase windows (module docstring) from its times and contact force."""
    t, f_e = np.asarray(t, float), np.asarray(f_e, float)
    n = len(t)
    dt = float(t[1] - t[0]) if n > 1 else 0.0
    t_end = float(t[-1]) + dt if n else 0.0
    hold_end = min(path.t_fall, t_end)
    spans = contact_spans(f_e)
    if not spans:
        return assemble(path, t_end, hold_end)
    i0 = spans[0][0]
    seg = slice(i0, i0 + int(np.count_nonzero(t[i0:] < hold_end)))
    hold = hold_segment(t[seg], f_e[seg], path, hold_end, c)
    last_release = float(t[spans[-1][1]]) if spans[-1][1] < n else NAN
    return assemble(path, t_end, hold_end, float(t[i0]), hold, last_release)


def assemble(path: PathTimes, t_end: float, hold_end: float, first: float = NAN,
             hold: Hold = Hold(), last_release: float = NAN) -> Windows:
    """The windows from the run's end ``t_end``, the hold's end, the first contact (NaN:
    none), the hold (:func:`hold_segment`) and the last release (NaN: in contact at the
    end), all in s: what :func:`phase_windows` and a streamed computation share."""
    if math.isnan(first):
        free = ((path.t_rise, t_end),) if t_end > path.t_rise else ()
        return Windows(free, (), (), (), hold_end=hold_end)
    released = not math.isnan(last_release)
    start = hold.held_start
    onset_end = hold_end if math.isnan(start) else start
    onset = ((first, onset_end),) if onset_end > first else ()
    held = ((start, hold_end),) if start < hold_end else ()
    release_end = min(last_release + hold.margin, t_end) if released else t_end
    release = ((hold_end, release_end),) if release_end > hold_end else ()
    free = [(path.t_rise, first)] if first > path.t_rise else []
    after = max(hold_end, release_end)
    if released and after < t_end:
        free.append((after, t_end))
    return Windows(tuple(free), onset, held, release, first, hold_end, last_release, hold)
