"""The pure lock-step delay line and the receiver's inbox.

A channel of delay T = D * dt (D >= 1 whole samples) delivers the sample a side produced at
step k to the other side at step k + D. The sender stamps nothing: the channel stamps each
sample with ``deliver_k = k + D`` (``DelayLine.send``) and opens with a tick at D - 1 so the
receiver knows that steps 0 .. D - 1 see no remote data. The receiver (``Inbox``) may compute
step k once it holds a delivery with ``deliver_k >= k``; it then uses the newest sample
delivered at or before k, and until then the rest sample. Stale and duplicate samples
(a step index not newer than the one held) are ignored, so the same inbox serves a lossy,
jittery or duplicating channel.

The reference simulator and the distributed nodes use these same two classes: the relay
node calls ``DelayLine``, each plant node owns an ``Inbox``.
"""
from __future__ import annotations

from collections import deque
from collections.abc import Iterable

from teleop_plants.layouts import Delivery, Sample


class DelayLine:
    """Stamps samples with their delivery step: sample k is delivered at step k + D."""

    def __init__(self, steps: int):
        if steps < 1:
            raise ValueError(f"a sampled channel delays at least one sample, got {steps}")
        self.steps = int(steps)

    def opening(self, rest: Sample) -> Delivery:
        """The tick that covers steps 0 .. D - 1 (nothing can arrive before D)."""
        return Delivery(deliver_k=self.steps - 1, valid=False, sample=rest)

    def send(self, sample: Sample) -> Delivery:
        return Delivery(deliver_k=int(sample.k) + self.steps, valid=True, sample=sample)


class Inbox:
    """Receiver side of a channel: holds the newest delivered sample.

    Deliveries must be added in nondecreasing deliver_k order (the relay forwards in order).
    """

    def __init__(self, rest: Sample):
        self._held: Sample = rest
        self._pending: deque[Delivery] = deque()
        self.horizon = -1          # every step <= horizon is covered by what arrived
        self.accepted = 0          # samples that became the held sample
        self.stale = 0             # valid samples ignored: index not newer than the held one

    def add(self, delivery: Delivery) -> None:
        self._pending.append(delivery)
        if delivery.deliver_k > self.horizon:
            self.horizon = int(delivery.deliver_k)

    def extend(self, deliveries: Iterable[Delivery]) -> None:
        # add() for each, its state in locals
        pending, horizon = self._pending, self.horizon
        try:
            for d in deliveries:
                pending.append(d)
                if d.deliver_k > horizon:
                    horizon = int(d.deliver_k)
        finally:
            self.horizon = horizon

    def ready(self, k: int) -> bool:
        """True when step k may be computed: everything delivered by k has arrived."""
        return k <= self.horizon

    def take(self, k: int) -> Sample:
        """The newest sample delivered at or before step k (the rest sample before any)."""
        pending = self._pending
        while pending and pending[0].deliver_k <= k:
            d = pending.popleft()
            if d.valid:         # offer(d.sample), without its call (every step)
                if d.sample.k > self._held.k:
                    self._held = d.sample
                    self.accepted += 1
                else:
                    self.stale += 1
        return self._held

    def offer(self, sample: Sample) -> None:
        """Hold ``sample`` if it is newer than the one held (real-time path and take())."""
        if sample.k > self._held.k:
            self._held = sample
            self.accepted += 1
        else:
            self.stale += 1

    @property
    def held(self) -> Sample:
        return self._held
