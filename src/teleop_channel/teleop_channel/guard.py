"""Receiver-side checks of step indices: what a node drops before it reaches the Inbox (pure).

:mod:`codec` already refuses rows that cannot be right in any run (wrong layout, NaN/Inf,
non-integral or negative indices, a delivery not after its sample). The guards here know the
run: the channel delay D, how late impairments may make a delivery, how far the peer can be
ahead, and what arrived before. Each rejection is counted by reason; nothing raises.

:class:`DeliveryGuard` (plant nodes, on channel -> station deliveries), reasons:

* ``mode``: a lock-step delivery (deliver_k >= 0) in real-time mode or the reverse, or a
  tick in real-time mode;
* ``order``: deliver_k below one already admitted (the Inbox needs nondecreasing order);
* ``late``: stamped for a step the receiver has already computed (lock-step), or older than
  any delay and jitter explain (real-time; e.g. the backlog after an outage);
* ``future``: stamped further ahead than the peer can be (``max_ahead`` steps past the
  receiver's next step), e.g. a garbage k = 1e9 that would otherwise end the run at once;
* ``lag``: a valid delivery whose deliver_k - k is outside D .. D + max_extra_steps;
* ``duplicate`` / ``stale``: the sample index equals / is below the newest admitted one.
  (The Inbox would ignore these too; the guard drops them first so that each is counted
  once, here. Since deliveries arrive in delivery order this changes no result.)

In lock-step mode a side can be at most D_out - 1 steps ahead of what it received, so a
correct delivery never has deliver_k > k_now - 1 + D_in + D_out: ``max_ahead = D_in +
D_out`` (what :func:`lockstep_guard` uses) never rejects a correct delivery. In real-time
mode the two sides step on their own clocks; ``max_ahead`` is then the tolerated skew (in
steps) between them, e.g. one second's worth.

:class:`SampleGuard` (the relay, on station -> channel samples): in lock-step mode the
samples must come as 0, 1, 2, ... (the channel stamps them by index), in real-time mode
only newer than the last one and not absurdly far ahead; reasons ``stale``, ``duplicate``,
``future``.
"""
from __future__ import annotations

import operator
from typing import Any
from collections.abc import Iterable, Sequence

from teleop_plants.layouts import Delivery

GUARD_REASONS = ("mode", "order", "late", "future", "lag", "duplicate", "stale")


class DeliveryGuard:
    """Admits or rejects each delivery for a receiver currently about to compute ``k_now``."""

    def __init__(self, delay_steps: int, *, max_ahead: int, max_extra_steps: int = 0,
                 mode: str = "lockstep"):
        if mode not in ("lockstep", "realtime"):
            raise ValueError(f"mode = {mode!r}: lockstep or realtime")
        if delay_steps < 1 or max_ahead < 0 or max_extra_steps < 0:
            raise ValueError("delay_steps >= 1, max_ahead >= 0 and max_extra_steps >= 0")
        self.delay = int(delay_steps)
        self.max_ahead = int(max_ahead)
        self.max_extra = int(max_extra_steps)
        self.lockstep = mode == "lockstep"
        self.counts = {r: 0 for r in GUARD_REASONS}
        self.accepted = 0
        self.last_reason: str | None = None
        self.last_reasons: list[str] = []     # of the last filter() call
        self._last_deliver = -1
        self._newest = -1.0             # newest admitted sample index (rest sample: -1)

    @property
    def rejected(self) -> int:
        return sum(self.counts.values())

    @property
    def newest(self) -> float:
        """The newest admitted sample index (-1: none yet)."""
        return self._newest

    @property
    def last_deliver(self) -> int:
        """The largest deliver_k admitted (-1: none yet)."""
        return self._last_deliver

    def check(self, d: Delivery, k_now: int) -> str | None:
        """The reason ``d`` would be rejected now, or None (no state changes)."""
        dk = d.deliver_k
        if self.lockstep:
            if dk < 0:
                return "mode"
            if dk < self._last_deliver:
                return "order"
            if dk < k_now:
                return "late"
            if dk > k_now + self.max_ahead:
                return "future"
            if not d.valid:
                return None
            lag = dk - d.sample.k
            if lag < self.delay or lag > self.delay + self.max_extra:
                return "lag"
        else:
            if dk != -1 or not d.valid:
                return "mode"
            arrival = d.sample.k + self.delay
            if arrival > k_now + self.max_ahead:
                return "future"
            if arrival + self.max_extra < k_now - self.max_ahead:
                return "late"
        k = d.sample.k
        if k == self._newest:
            return "duplicate"
        if k < self._newest:
            return "stale"
        return None

    def admit(self, d: Delivery, k_now: int) -> bool:
        """True if ``d`` may go to the Inbox; otherwise counts the reason (``last_reason``)."""
        reason = self.check(d, k_now)
        self.last_reason = reason
        if reason is not None:
            self.counts[reason] += 1
            return False
        self.accepted += 1
        if d.deliver_k > self._last_deliver:
            self._last_deliver = d.deliver_k
        if d.valid:
            self._newest = d.sample.k
        return True

    def admit_run(self, deliver: Sequence[float], valid: Sequence[float],
                  ks: Sequence[float], k_now: int) -> bool:
        """Lock-step: admit a message's n deliveries at once, given as columns (deliver_k,
        valid, sample k), when they have the shape of every correct run's: all valid,
        deliver_k = d, d + 1, ..., d + n - 1 and k = deliver_k - L with one lag L; and when
        the first and the last row pass :meth:`check` (every row between then passes too:
        along such a run each check is monotone). The state then is what admitting them
        one by one leaves. False, with nothing changed or counted, for anything else (the
        caller then admits them one by one)."""
        n = len(deliver)
        if not self.lockstep or n == 0 or len(valid) != n or len(ks) != n:
            return False
        d0, k0 = deliver[0], ks[0]
        lag = d0 - k0
        if (min(valid) != 1.0 or deliver[-1] - d0 != n - 1 or ks[-1] - k0 != n - 1
                or not all(map(operator.lt, deliver, deliver[1:]))
                or not all(map(operator.lt, ks, ks[1:]))):
            return False
        if (d0 < 0 or d0 < self._last_deliver or d0 < k_now
                or deliver[-1] > k_now + self.max_ahead
                or lag < self.delay or lag > self.delay + self.max_extra
                or k0 <= self._newest):
            return False
        self.accepted += n
        self._last_deliver = int(deliver[-1])
        self._newest = ks[-1]
        self.last_reason = None
        self.last_reasons = []
        return True

    def filter(self, deliveries: Iterable[Delivery], k_now: int) -> list[Delivery]:
        """The admitted deliveries, in order; ``last_reasons`` holds the rejections' reasons."""
        out, reasons = [], []
        for d in deliveries:
            if self.admit(d, k_now):
                out.append(d)
            else:
                reasons.append(self.last_reason)
        self.last_reasons = reasons
        return out


def lockstep_guard(d_in: int, d_out: int, max_extra_steps: int = 0) -> DeliveryGuard:
    """The guard of a lock-step receiver whose input delay is ``d_in`` samples and whose
    output (to the peer) ``d_out``: it never rejects a delivery of a correct run."""
    return DeliveryGuard(d_in, max_ahead=d_in + d_out, max_extra_steps=max_extra_steps)


class SampleGuard:
    """The relay's check of the samples it receives from a station (see module doc)."""

    def __init__(self, *, sequential: bool, max_ahead: int = 0):
        self.sequential = bool(sequential)
        self.max_ahead = int(max_ahead)
        self.counts = {"stale": 0, "duplicate": 0, "future": 0}
        self.accepted = 0
        self.last_reason: str | None = None
        self._last = -1

    @property
    def rejected(self) -> int:
        return sum(self.counts.values())

    def check(self, sample: Any) -> str | None:
        k = sample.k
        if k == self._last:
            return "duplicate"
        if k < self._last:
            return "stale"
        if self.sequential:
            return None if k == self._last + 1 else "future"
        if self.max_ahead and k > max(self._last, 0) + self.max_ahead:
            return "future"
        return None

    def admit_run(self, first_k: float, n: int) -> bool:
        """Admit n samples k = first_k, first_k + 1, ... at once if every one of them would
        pass :meth:`admit` (sequential: first_k follows the last admitted one); False, and
        nothing counted, if not (the caller then checks them one by one)."""
        if not (self.sequential and n > 0 and first_k == self._last + 1):
            return False
        self.accepted += n
        self._last = int(first_k) + n - 1
        self.last_reason = None
        return True

    def admit_consecutive(self, ks: Sequence[float]) -> bool:
        """Admit the samples of step indices ``ks`` at once if they are exactly the next
        ones of a sequential guard (last + 1, last + 2, ...): what admitting them one by one
        does when every one passes; False, and nothing counted, for anything else (the
        caller then checks them one by one)."""
        first = self._last + 1
        # float and int indices compare exactly (NaN equals nothing)
        if not (self.sequential and ks and ks == list(range(first, first + len(ks)))):
            return False
        return self.admit_run(first, len(ks))

    def admit(self, sample: Any) -> bool:
        reason = self.check(sample)
        self.last_reason = reason
        if reason is not None:
            self.counts[reason] += 1
            return False
        self.accepted += 1
        self._last = int(sample.k)
        return True
