"""The link-loss watchdog (pure): when a side has had no new remote sample for too long.

A side feeds the watchdog whenever the sample it holds changes to a newer one (a larger
step index) and asks it once per control step whether it is in the safe state; the station's
``step(k, remote, safe=...)`` then applies the safe state (teleop_master.station,
teleop_slave.station, docs/faults.md). The watchdog enters the safe state when more than
``timeout`` passed since the last new sample (or since it was armed, if none came yet) and
leaves it at the first new sample.

The clock is the caller's: wall seconds in real-time mode (``time.monotonic()``), or the step
index in lock-step mode (:meth:`Watchdog.for_lockstep`: integer steps, so the decisions are
exact and the distributed run and the reference simulator agree bit for bit).
"""
from __future__ import annotations

from typing import NamedTuple


class Transition(NamedTuple):
    """A change of state: at ``time`` the side entered (safe True) or left the safe state;
    ``silence`` is how long nothing new had arrived (entering) or the time spent safe
    (leaving)."""

    time: float
    safe: bool
    silence: float


class Watchdog:
    """``observe(now, remote_k) -> safe`` once per step (see module doc)."""

    MAX_TRANSITIONS = 10000    # kept in ``transitions`` (counters go on beyond)

    def __init__(self, timeout: float, start: float = 0.0):
        """Nothing new before ``start`` counts as silence only from ``start`` on (arm it
        when the first sample can arrive: one channel delay after the start)."""
        if not timeout > 0:
            raise ValueError(f"watchdog timeout must be > 0, got {timeout!r}")
        self.timeout = timeout
        self.safe = False
        self.entries = 0            # times the safe state was entered
        self.safe_steps = 0         # observe() calls answered True
        self.transitions: list[Transition] = []
        self._last_feed = start
        self._last_k = float("-inf")
        self._entered_at = start

    @classmethod
    def for_lockstep(cls, timeout: float, dt: float, delay_steps: int) -> Watchdog:
        """A watchdog on the step clock: ``timeout`` rounded to whole steps (at least one),
        armed at step D, when the first remote sample is delivered."""
        steps = max(1, int(round(timeout / dt)))
        return cls(steps, start=delay_steps)

    def feed(self, now: float) -> None:
        """A new remote sample arrived at ``now``."""
        self._last_feed = now
        if self.safe:
            self.safe = False
            self._record(Transition(now, False, now - self._entered_at))

    def update(self, now: float) -> bool:
        """The state at ``now`` (enters the safe state on a timeout)."""
        if not self.safe and now - self._last_feed > self.timeout:
            self.safe = True
            self.entries += 1
            self._entered_at = now
            self._record(Transition(now, True, now - self._last_feed))
        return self.safe

    def observe(self, now: float, remote_k: float) -> bool:
        """Feed if ``remote_k`` is newer than any seen before, then update; the state."""
        if remote_k > self._last_k:
            if remote_k >= 0:           # the rest sample (k = -1) is not news
                self.feed(now)
            self._last_k = remote_k
        safe = self.update(now)
        if safe:
            self.safe_steps += 1
        return safe

    def silence(self, now: float) -> float:
        """Time since the last new sample (or since arming)."""
        return now - self._last_feed

    def _record(self, t: Transition) -> None:
        if len(self.transitions) < self.MAX_TRANSITIONS:
            self.transitions.append(t)
