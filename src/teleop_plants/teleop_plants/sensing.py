"""What a station measures of its robot: white Gaussian noise, then quantisation.

A 1-DOF station samples its plant's true (x, v) at step k and hands the controller, the
observer and the wire sample the *measured* pair (x̃, ṽ); the telemetry (the recorded
trajectory) keeps the true states, and the operator's and the wall's forces act on them.

Per step k, with the section ``<side>.sensing`` of the scenario (:data:`SENSING_SCHEMA`):

* position: x̃ = Q(x + σ_x n_x, q_x), Q(y, q) = q·round(y/q) (the nearest multiple of the
  quantum, ties to even; q = 0: no quantisation) — an encoder of resolution q_x;
* velocity, ``velocity: measured`` (the default): ṽ = Q(v + σ_v n_v, q_v), a velocity sensor
  (a tachometer) of its own noise and resolution;
* velocity, ``velocity: differenced``: ṽ[k] = (x̃[k] − x̃[k−1]) / dt, ṽ[0] = 0 (no earlier
  sample; every run starts at rest): what a real encoder-only joint gives, whose velocity
  has a resolution q_x/dt and a noise √2 σ_x/dt. ``v_std`` and ``v_quantum`` must then be 0.

n_x, n_v ~ N(0, 1), independent and white: each step that needs noise draws two uniforms
u1, u2 from the side's own ``random.Random`` stream (seeded from a SHA-256 of ``seed`` and
the side's name, :func:`stream_seed`) and takes the Box-Muller pair
n_x = r cos 2πu2, n_v = r sin 2πu2, r = √(−2 ln(1 − u1)). Only ``random()`` is used, whose
sequence for a seed Python guarantees across versions, so the reference simulator and a
lock-step launch of the nodes, which step the same station code, measure the same values
bit for bit. Every step draws both numbers whenever either σ is set, so switching one
noise on does not change the other's sequence.

With every value zero (and ``velocity: measured``) :func:`make_sensor` returns None: the
station hands on the true (x, v) unchanged and no generator is drawn from.
Units: x in rad, v in rad/s, σ_x, q_x in rad, σ_v, q_v in rad/s.
"""
from __future__ import annotations

import dataclasses
import hashlib
import math
import random
from dataclasses import dataclass
from typing import Any
from collections.abc import Mapping

from .schema import ConfigError, integer_at_least, nonnegative, one_of

VELOCITY_SOURCES = ("measured", "differenced")

# <side>.sensing: each side's measurement model; all zero (the default): the true state.
SENSING_SCHEMA = {
    "x_std": nonnegative,          # rad: σ_x, the position noise's standard deviation
    "v_std": nonnegative,          # rad/s: σ_v (velocity: measured only)
    "x_quantum": nonnegative,      # rad: the encoder's resolution q_x (0: none)
    "v_quantum": nonnegative,      # rad/s: the velocity's resolution q_v (0: none)
    "velocity": one_of(*VELOCITY_SOURCES),
    "seed": integer_at_least(0),   # with the side's name: the noise stream
}


@dataclass(frozen=True)
class SensingParams:
    """One side's measurement model (module doc); the defaults measure the true state."""

    x_std: float = 0.0
    v_std: float = 0.0
    x_quantum: float = 0.0
    v_quantum: float = 0.0
    velocity: str = "measured"
    seed: int = 0

    @property
    def ideal(self) -> bool:
        """True when the measured state is the true one (no sensor is built)."""
        return (self.x_std == 0.0 and self.v_std == 0.0 and self.x_quantum == 0.0
                and self.v_quantum == 0.0 and self.velocity == "measured")


SENSING_DEFAULTS: dict[str, Any] = dataclasses.asdict(SensingParams())


def check_sensing(values: Mapping[str, Any], key: str) -> None:
    """ConfigError (one line naming the key) if a validated ``sensing`` section is
    inconsistent: a differenced velocity has no noise or quantum of its own."""
    if values["velocity"] == "differenced":
        for name in ("v_std", "v_quantum"):
            if values[name] != 0.0:
                raise ConfigError(f"{key}.{name} = {values[name]!r}: must be 0 with "
                                  f"{key}.velocity = differenced (the velocity is the "
                                  f"difference of the measured position)")


def stream_seed(seed: int, side: str) -> int:
    """The 64-bit seed of one side's noise stream (documented, so other tools can
    reproduce it)."""
    text = f"teleop-sensing:{int(seed)}:{side}".encode()
    return int.from_bytes(hashlib.sha256(text).digest()[:8], "big")


def quantise(y: float, q: float) -> float:
    """y to the nearest multiple of q (ties to even); y itself when q = 0."""
    return q * round(y / q) if q != 0.0 else y


class Sensor:
    """One side's measurement of its robot (module doc); :meth:`measure` once per step, in
    step order.

    Parameters
    ----------
    params : SensingParams
        σ_x (rad), σ_v (rad/s), q_x (rad), q_v (rad/s), the velocity's source, the seed.
    side : str
        ``master`` or ``slave``: with the seed, names the noise stream.
    dt : float
        The sample time (s), for a differenced velocity.
    """

    def __init__(self, params: SensingParams, side: str, dt: float):
        self.p, self.dt = params, dt
        self._rng = random.Random(stream_seed(params.seed, side))
        self._noisy = params.x_std != 0.0 or params.v_std != 0.0
        self._differenced = params.velocity == "differenced"
        self._x_prev: float | None = None

    def measure(self, x: float, v: float) -> tuple[float, float]:
        """The measured (x̃, ṽ) of the true (x, v) (rad, rad/s)."""
        p = self.p
        if self._noisy:
            rnd = self._rng.random
            u1, u2 = rnd(), rnd()
            r = math.sqrt(-2.0 * math.log(1.0 - u1))
            a = 2.0 * math.pi * u2
            x = x + p.x_std * (r * math.cos(a))
            v = v + p.v_std * (r * math.sin(a))
        xm = quantise(x, p.x_quantum)
        if self._differenced:
            prev = self._x_prev
            self._x_prev = xm
            return xm, 0.0 if prev is None else (xm - prev) / self.dt
        return xm, quantise(v, p.v_quantum)


def make_sensor(params: SensingParams, side: str, dt: float) -> Sensor | None:
    """A :class:`Sensor`, or None when ``params`` measure the true state."""
    return None if params.ideal else Sensor(params, side, dt)
