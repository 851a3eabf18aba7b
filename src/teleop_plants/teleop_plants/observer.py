"""Acceleration-free disturbance observer of eqs. (5)-(7) (master) and (15)-(16) (slave).

The observer (corrected form of eq. 4, see docs/derivation.md) is the first-order filter

    f_hat' = -L f_hat + L * sigma * (m_hat x'' + c_hat x' - tau),

with sigma = +1 on the master (f_h = m x'' + c x' - tau, eq. 3) and sigma = -1 on the slave
(f_e = -m x'' - c x' + tau, eq. 15). With the auxiliary variable (eqs. 5-6)

    z = f_hat - P,   P = sigma * L * m_hat * x',

the acceleration disappears (eq. 7):

    z' = -L z + L * sigma * (c_hat x' - tau - L m_hat x').

Discrete update (exact zero-order-hold discretisation of the z filter, its input held over
the period at the sample's values): with a = exp(-L dt),

    f_hat[k]  = z[k] + sigma * L * m_hat * v[k]                      (estimate at step k)
    z[k+1]    = a z[k] + (1 - a) * sigma * (c_hat v[k] - tau[k] - L m_hat v[k])

where tau[k] is the torque computed at step k (from f_hat[k]) and held until k + 1.
Initial condition z[0] = -P(v[0]), i.e. f_hat[0] = 0 (nothing is known at t = 0).
In Laplace terms, with an exact model, F_hat = L / (s + L) F (eq. 35).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

MASTER_SIGN = 1.0   # f_h = m x'' + c x' - tau
SLAVE_SIGN = -1.0   # f_e = -(m x'' + c x' - tau)


@dataclass(frozen=True)
class ObserverParams:
    """Observer gain L (1/s), the observer's model (m_hat, c_hat) and the sign convention."""

    gain: float
    m_hat: float
    c_hat: float
    sign: float


class ObserverState(NamedTuple):
    """The filter state z (N·m) of eq. (7)."""

    z: float


def observer_init(p: ObserverParams, v0: float) -> ObserverState:
    """State at k = 0 whose estimate is zero: z = -P(v0)."""
    return ObserverState(z=-p.sign * p.gain * p.m_hat * v0)


def observer_estimate(p: ObserverParams, state: ObserverState, v: float) -> float:
    """f_hat[k] = z[k] + P(v[k])."""
    return state.z + p.sign * p.gain * p.m_hat * v


def observer_update(p: ObserverParams, state: ObserverState, dt: float, v: float,
                    tau: float) -> ObserverState:
    """z[k+1] from z[k], the sample's velocity v[k] and the torque tau[k] held over the period."""
    a = math.exp(-p.gain * dt)
    u = p.sign * (p.c_hat * v - tau - p.gain * p.m_hat * v)
    # ObserverState(z) without the named constructor's call (twice a step)
    return _new(ObserverState, (a * state.z + (1.0 - a) * u,))


_new = tuple.__new__
