"""Real-time delay: a queue that releases each sample T after it was sent (pure).

A sample carries its sender's wall-clock ``stamp``; it is released at ``stamp + T`` (or at
once if it arrived later than that), so the first hop's transport time is absorbed into T
instead of added to it. Release order follows release time (ties keep arrival order).
"""
from __future__ import annotations

import heapq
import itertools
from typing import Any


class ReleaseQueue:
    def __init__(self, delay: float):
        self.delay = float(delay)
        self._heap: list[tuple[float, int, Any]] = []
        self._seq = itertools.count()

    def push(self, sample: Any, arrival: float, extra: float = 0.0) -> float:
        """Queue ``sample`` to be released ``extra`` s after its due time (impairments);
        returns its release time (s, the clock of ``arrival``)."""
        release = max(arrival, sample.stamp + self.delay + extra)
        heapq.heappush(self._heap, (release, next(self._seq), sample))
        return release

    def pop_due(self, now: float) -> list[Any]:
        out = []
        while self._heap and self._heap[0][0] <= now:
            out.append(heapq.heappop(self._heap)[2])
        return out

    def next_release(self) -> float | None:
        return self._heap[0][0] if self._heap else None

    def __len__(self) -> int:
        return len(self._heap)
