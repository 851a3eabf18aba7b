"""Channel impairments: jitter (with or without reordering), loss and duplicates (pure, seeded).

The relay applies them to each direction on top of the delay (``channel.impairments`` in the
scenario file, docs/faults.md). Everything here is pure and seeded, so a lock-step run with
impairments is reproducible bit for bit, and the reference simulator uses the same code.

What happens to sample k of a direction with delay D (whole samples):

* **loss**: the sample is dropped; ``none``, ``bernoulli`` (independent, probability ``p``)
  or ``gilbert_elliott`` (a two-state Markov chain: in state good the sample is lost with
  probability ``loss_good``, in state bad with ``loss_bad``; after each sample the state
  moves good -> bad with ``p_good_to_bad`` and bad -> good with ``p_bad_to_good``; it starts
  good). The receiver holds the last sample it had.
* **jitter**: j extra samples of delay, uniform in 0..J (``jitter_steps``); the sample is
  delivered at k + D + j. Without ``reorder`` delivery steps are forced monotone in sample
  order (a late sample also holds back the ones after it: deliver_k = max(k + D + j,
  deliver of the previous delivered sample)); with ``reorder`` a sample can overtake an
  older one, which then reaches the receiver stale and is ignored by its step index.
* **duplicate**: with probability ``duplicate_p`` a delivered sample is delivered a second
  time, 1..``duplicate_max_lag`` samples (uniform) after the original; the receiver
  recognises the copy by its step index. Lost samples are not duplicated.

Random numbers: each (seed, direction, impairment) has its own ``random.Random`` stream,
seeded from a SHA-256 of the three, and only ``random()`` is used (its sequence for a given
seed is guaranteed by Python across versions). Every enabled impairment draws for every
sample, so switching one impairment on or off does not change the pattern of another.
Direction 0 is master -> slave, 1 is slave -> master.

Two users:

* :class:`ImpairedLine`, the lock-step channel: it stamps deliveries like
  :class:`~teleop_channel.delay.DelayLine` (and with everything off produces exactly what
  DelayLine produces), holds jittered samples back until no later sample can precede them
  and emits a tick (valid = False) at k + D whenever nothing else covers step k + D, so the
  receiver's horizon advances exactly as on a perfect channel (a lost sample becomes a tick);
* :class:`RealtimeImpairer`, the real-time counterpart for the relay's ReleaseQueue path:
  the same decisions (the same RNG streams) as extra delays in seconds.
"""
from __future__ import annotations

import hashlib
import heapq
import random
from dataclasses import asdict, dataclass, field
from typing import Any, NamedTuple
from collections.abc import Mapping

from teleop_plants.layouts import Delivery, Sample

LOSS_MODELS = ("none", "bernoulli", "gilbert_elliott")


def _probability(name: str, v: float) -> None:
    if not 0.0 <= v <= 1.0:
        raise ValueError(f"{name} = {v!r}: must be a probability in [0, 1]")


@dataclass(frozen=True)
class LossParams:
    model: str = "none"
    p: float = 0.0
    p_good_to_bad: float = 0.0
    p_bad_to_good: float = 1.0
    loss_good: float = 0.0
    loss_bad: float = 1.0

    def __post_init__(self):
        if self.model not in LOSS_MODELS:
            raise ValueError(f"loss.model = {self.model!r}: must be one of "
                             f"{', '.join(LOSS_MODELS)}")
        for name in ("p", "p_good_to_bad", "p_bad_to_good", "loss_good", "loss_bad"):
            _probability(f"loss.{name}", getattr(self, name))

    @property
    def enabled(self) -> bool:
        if self.model == "bernoulli":
            return self.p > 0.0
        if self.model == "gilbert_elliott":
            return self.loss_good > 0.0 or (self.p_good_to_bad > 0.0 and self.loss_bad > 0.0)
        return False

    def stationary_loss(self) -> float:
        """The long-run fraction of samples lost (for tests and docs)."""
        if self.model == "bernoulli":
            return self.p
        if self.model == "gilbert_elliott":
            total = self.p_good_to_bad + self.p_bad_to_good
            if total == 0.0:
                return self.loss_good
            bad = self.p_good_to_bad / total
            return (1.0 - bad) * self.loss_good + bad * self.loss_bad
        return 0.0


@dataclass(frozen=True)
class ImpairmentParams:
    """``channel.impairments`` of the scenario (the defaults: a perfect channel)."""

    seed: int = 0
    jitter_steps: int = 0
    reorder: bool = False
    loss: LossParams = field(default_factory=LossParams)
    duplicate_p: float = 0.0
    duplicate_max_lag: int = 1

    def __post_init__(self):
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"seed = {self.seed!r}: must be an integer >= 0")
        if (isinstance(self.jitter_steps, bool) or not isinstance(self.jitter_steps, int)
                or self.jitter_steps < 0):
            raise ValueError(f"jitter_steps = {self.jitter_steps!r}: must be an integer >= 0")
        if (isinstance(self.duplicate_max_lag, bool)
                or not isinstance(self.duplicate_max_lag, int) or self.duplicate_max_lag < 1):
            raise ValueError(f"duplicate_max_lag = {self.duplicate_max_lag!r}: must be an "
                             f"integer >= 1")
        _probability("duplicate_p", self.duplicate_p)

    @classmethod
    def from_mapping(cls, m: Mapping[str, Any]) -> ImpairmentParams:
        """From the validated ``channel.impairments`` section (nested ``loss``)."""
        return cls(seed=int(m["seed"]), jitter_steps=int(m["jitter_steps"]),
                   reorder=bool(m["reorder"]), loss=LossParams(**dict(m["loss"])),
                   duplicate_p=float(m["duplicate_p"]),
                   duplicate_max_lag=int(m["duplicate_max_lag"]))

    @property
    def enabled(self) -> bool:
        """False for a perfect channel (then every line is exactly a DelayLine)."""
        return self.jitter_steps > 0 or self.loss.enabled or self.duplicate_p > 0.0

    @property
    def max_extra_steps(self) -> int:
        """Most samples a valid delivery can come after k + D (jitter, then a copy's lag):
        a receiver's :class:`~teleop_channel.guard.DeliveryGuard` accepts deliver_k - k in
        D .. D + max_extra_steps."""
        return self.jitter_steps + (self.duplicate_max_lag if self.duplicate_p > 0.0 else 0)


def stream_seed(seed: int, direction: int, stream: str) -> int:
    """The 64-bit seed of one RNG stream (documented, so other tools can reproduce it)."""
    text = f"teleop-impairments:{int(seed)}:{int(direction)}:{stream}".encode()
    return int.from_bytes(hashlib.sha256(text).digest()[:8], "big")


class Fate(NamedTuple):
    """What the channel does to one sample, in whole samples."""

    lost: bool
    jitter: int                   # extra samples of delay of the original (before forcing)
    duplicate_lags: tuple         # per copy: samples after the original's delivery


_SAFE = Fate(False, 0, ())


class ImpairmentProcess:
    """The seeded per-sample decisions of one direction (shared by both channel kinds)."""

    def __init__(self, params: ImpairmentParams, direction: int = 0):
        self.params = params
        self.direction = int(direction)
        seed = params.seed
        self._loss_rng = random.Random(stream_seed(seed, direction, "loss"))
        self._jitter_rng = random.Random(stream_seed(seed, direction, "jitter"))
        self._dup_rng = random.Random(stream_seed(seed, direction, "duplicate"))
        self._bad = False           # Gilbert-Elliott state (starts good)
        self.enabled = params.enabled

    def draw(self) -> Fate:
        """The fate of the next sample (call once per sample, in sample order)."""
        if not self.enabled:
            return _SAFE
        p = self.params
        loss = p.loss
        lost = False
        if loss.model == "bernoulli":
            if loss.p > 0.0:
                lost = self._loss_rng.random() < loss.p
        elif loss.model == "gilbert_elliott":
            rng = self._loss_rng
            lost = rng.random() < (loss.loss_bad if self._bad else loss.loss_good)
            if self._bad:
                if rng.random() < loss.p_bad_to_good:
                    self._bad = False
            elif rng.random() < loss.p_good_to_bad:
                self._bad = True
        jitter = 0
        if p.jitter_steps > 0:
            jitter = int(self._jitter_rng.random() * (p.jitter_steps + 1))
        lags: tuple = ()
        if p.duplicate_p > 0.0:
            rng = self._dup_rng
            dup = rng.random() < p.duplicate_p
            lag = 1
            if p.duplicate_max_lag > 1:
                lag = 1 + int(rng.random() * p.duplicate_max_lag)
            if dup:
                lags = (lag,)
        if lost:
            return Fate(True, 0, ())
        return Fate(False, jitter, lags)


@dataclass
class ImpairmentCounts:
    """What one direction did so far (samples; ticks are deliveries without data)."""

    sent: int = 0          # samples offered to the channel
    lost: int = 0
    jittered: int = 0      # delivered later than k + D (by jitter or by monotone forcing)
    reordered: int = 0     # delivered after a newer sample (reorder mode only)
    duplicated: int = 0    # extra copies made (each delivered 1..duplicate_max_lag later)
    ticks: int = 0         # ticks emitted besides the opening

    def as_dict(self) -> dict[str, int]:
        return asdict(self)


class ImpairedLine:
    """The lock-step channel of one direction: delay D plus seeded impairments.

    ``opening(rest)`` gives the deliveries that open the channel (a tick at D - 1);
    ``send(sample)`` takes the sender's samples in increasing step order and returns the
    deliveries that may be released now, in nondecreasing deliver_k order (equal deliver_k:
    by sample index, the original before its copy). After sample k every delivery stamped
    <= k + D has been returned (no later sample can precede it), and something is stamped
    exactly k + D: the sample itself, or a tick (valid = False, carrying the rest sample).
    A receiver's :class:`~teleop_channel.delay.Inbox` therefore becomes ready for step
    k + D right after sample k, as with :class:`~teleop_channel.delay.DelayLine`, which this
    class reproduces exactly when every impairment is off.
    """

    def __init__(self, delay_steps: int, params: ImpairmentParams | None = None,
                 direction: int = 0, rest: Sample | None = None):
        if delay_steps < 1:
            raise ValueError(f"a sampled channel delays at least one sample, got {delay_steps}")
        self.steps = int(delay_steps)
        self.params = params if params is not None else ImpairmentParams()
        self.direction = int(direction)
        self.process = ImpairmentProcess(self.params, direction)
        self.enabled = self.process.enabled
        self.counts = ImpairmentCounts()
        self._rest = rest
        self._heap: list[tuple[int, int, int, Sample]] = []
        self._last_k: int | None = None
        self._last_deliver = -1       # monotone forcing (no reorder)
        self._newest_released = -1    # reorder count

    def opening(self, rest: Sample) -> list[Delivery]:
        """The tick that covers steps 0 .. D - 1 (nothing can arrive before D)."""
        self._rest = rest
        return [Delivery(deliver_k=self.steps - 1, valid=False, sample=rest)]

    def send_run(self, first_k: int, n: int) -> int | None:
        """With every impairment off: take samples first_k .. first_k + n - 1 at once (what
        n calls of :meth:`send` would do) and return D, each one's delivery step being
        k + D; None, and nothing done, if impairments are on or the run is out of order
        (the caller then sends them one by one)."""
        if self.enabled or n <= 0 or (self._last_k is not None and first_k <= self._last_k):
            return None
        self._last_k = first_k + n - 1
        self.counts.sent += n
        return self.steps

    def send(self, sample: Sample) -> list[Delivery]:
        k = int(sample.k)
        if self._last_k is not None and k <= self._last_k:
            raise ValueError(f"samples must come in increasing step order: {k} after "
                             f"{self._last_k}")
        self._last_k = k
        horizon = k + self.steps
        counts = self.counts
        counts.sent += 1
        if not self.enabled:
            return [Delivery(horizon, True, sample)]
        fate = self.process.draw()
        heap = self._heap
        if fate.lost:
            counts.lost += 1
        else:
            d = horizon + fate.jitter
            if not self.params.reorder:
                if d < self._last_deliver:
                    d = self._last_deliver
                self._last_deliver = d
            if d > horizon:
                counts.jittered += 1
            heapq.heappush(heap, (d, k, 0, sample))
            for i, lag in enumerate(fate.duplicate_lags, 1):
                heapq.heappush(heap, (d + lag, k, i, sample))
                counts.duplicated += 1
        out: list[Delivery] = []
        while heap and heap[0][0] <= horizon:
            d, sk, copy, s = heapq.heappop(heap)
            if not copy:          # copies are counted as duplicates, never as reordered
                if sk < self._newest_released:
                    counts.reordered += 1
                else:
                    self._newest_released = sk
            out.append(Delivery(d, True, s))
        if not out or out[-1].deliver_k < horizon:
            out.append(Delivery(horizon, False, self._tick_sample(sample)))
            counts.ticks += 1
        return out

    def _tick_sample(self, sample: Sample) -> Sample:
        if self._rest is not None:
            return self._rest
        # no opening() yet: a rest-like sample of the same type (k = -1, zeros)
        return type(sample)(*([-1.0] + [0.0] * (len(sample) - 1)))

    @property
    def pending(self) -> int:
        """Deliveries held back (stamped beyond the last sample's k + D)."""
        return len(self._heap)

    def flush(self) -> list[Delivery]:
        """Everything still held back, in delivery order (the end of a run)."""
        out = []
        while self._heap:
            d, _sk, _copy, s = heapq.heappop(self._heap)
            out.append(Delivery(d, True, s))
        return out


class RealtimeFate(NamedTuple):
    """The real-time relay's decision for one sample.

    ``extra_delays`` is empty when the sample is dropped; otherwise entry 0 is the extra
    delay (s, beyond T) of the original and each further entry that of a duplicate copy:
    release each at ``max(arrival, stamp + T + extra)``.
    """

    drop: bool
    extra_delays: tuple


class RealtimeImpairer:
    """The real-time counterpart of :class:`ImpairedLine` for one direction.

    The same parameters and RNG streams (so the same samples are lost, jittered and
    duplicated as in a lock-step run with that seed), with whole samples turned into
    seconds (j dt). Without ``reorder`` the planned release times ``stamp + T + extra`` are
    forced monotone in sample order. ``decide`` is called once per received sample, in
    sample order; ``released(k)`` once per released sample (original or copy, in release
    order) counts reordering as it actually happened.
    """

    def __init__(self, params: ImpairmentParams | None, direction: int, dt: float,
                 delay: float):
        self.params = params if params is not None else ImpairmentParams()
        self.process = ImpairmentProcess(self.params, direction)
        self.enabled = self.process.enabled
        self.dt, self.delay = float(dt), float(delay)
        self.counts = ImpairmentCounts()
        self._last_release = float("-inf")
        self._newest_released = -1.0
        self._released_once: set[float] = set()

    def decide(self, sample: Sample) -> RealtimeFate:
        self.counts.sent += 1
        if not self.enabled:
            return RealtimeFate(False, (0.0,))
        fate = self.process.draw()
        if fate.lost:
            self.counts.lost += 1
            return RealtimeFate(True, ())
        base = sample.stamp + self.delay
        release = base + fate.jitter * self.dt
        if not self.params.reorder:
            release = max(release, self._last_release)
            self._last_release = release
        extra = release - base
        if extra > 0.0:
            self.counts.jittered += 1
        delays = (extra,) + tuple(extra + lag * self.dt for lag in fate.duplicate_lags)
        self.counts.duplicated += len(fate.duplicate_lags)
        return RealtimeFate(False, delays)

    def released(self, k: float) -> None:
        """Count reordering: call for each released delivery of sample ``k``, in release
        order (a copy of an already released sample is recognised and not counted)."""
        if k in self._released_once:
            return
        self._released_once.add(k)
        if len(self._released_once) > 4096:   # bounded: old indices never come again
            cutoff = k - 2048
            self._released_once = {x for x in self._released_once if x >= cutoff}
        if k < self._newest_released:
            self.counts.reordered += 1
        else:
            self._newest_released = k


def impairment_params(scenario) -> ImpairmentParams:
    """The scenario's ``channel.impairments`` as :class:`ImpairmentParams`."""
    return ImpairmentParams.from_mapping(scenario.values["channel"]["impairments"])

