r"""The generalised-momentum observer: eqs. (5)-(7)/(15)-(16) for n joints and M(q).

Robot (teleop_plants.arm): M(q) q'' + n(q, q') + D q' = tau + sigma f, with n = C q' + g
the bias torques, f the external torque to estimate and sigma = +1 on the master
(f = f_h), -1 on the slave (f = f_e, which the robot exerts on the environment). With the
momentum p = M(q) q' (De Luca & Mattone 2005), p' = M q'' + M' q', so

    sigma f = p' - beta,    beta = tau - n - D q' + M' q'

(the usual form beta = tau + C^T q' - g - D q' is the same: M' = C + C^T). The observer
is the first-order filter r' = K (sigma f - r), K = diag(L_i), written without p' through
the auxiliary state z = r - sigma K p (docs/derivation.md, "n joints"):

    z' = -K z - sigma K (beta + K p),     f_hat = r = z + sigma K p.

For n = 1, a constant mass (M' = 0) and no bias (n = 0) this is eq. (7):
z' = -L z + L sigma (c x' - tau - L m x'), P = sigma L m x' (eqs. 5-6).

Discrete update (as teleop_plants.observer: exact zero-order hold of the z filter, its
input held over the period at the sample's values), a_i = exp(-L_i dt):

    f_hat[k] = z[k] + sigma (K M[k]) v[k]
    z[k+1]   = a z[k] + (1 - a) sigma ((D v[k] + n[k] - Mdot_v[k]) - tau[k] - (K M[k]) v[k])

with z[0] = -sigma (K M[0]) v[0] (f_hat[0] = 0). The operations are ordered so that for
n = 1, n[k] = 0 and Mdot_v[k] = 0 every number equals teleop_plants.observer's bit for
bit (test/test_momentum.py). ``Mdot_v`` (M' q') is the station's: MuJoCo gives M(q) but not
its derivative, so the stations use the backward difference (M[k] - M[k-1]) / dt applied
to v[k] (zero at k = 0), an O(dt) approximation of a term quadratic in the velocities.
Units: N·m, rad/s, kg·m², 1/s.
"""
from __future__ import annotations

import math


class MomentumObserver:
    """r = f_hat of one side (module doc); gains ``gain`` (n,) in 1/s, ``sign`` sigma.

    Vectors are sequences of floats (lists), matrices sequences of rows: for the few joints
    of an arm, plain float arithmetic is cheaper per step than numpy's small-array calls
    (the stations run it at every sample)."""

    def __init__(self, gain, sign: float, dt: float):
        self.gain = [float(g) for g in gain]
        self.sign = float(sign)
        self.a = [math.exp(-g * dt) for g in self.gain]
        self.one_minus_a = [1.0 - a for a in self.a]
        self.z: list[float] | None = None
        self._Kp: list[float] = []

    def estimate(self, M, v) -> list[float]:
        """f_hat[k] from the observer's model M[k] (n rows of n) and v[k]."""
        # (K M) v, row by row: sum_j (L_i M_ij) v_j (for n = 1 exactly (L m) v)
        Kp = self._Kp = [sum([L * m * x for m, x in zip(row, v)])
                         for L, row in zip(self.gain, M)]
        sign = self.sign
        if self.z is None:                     # k = 0: z[0] = -sigma K p[0], f_hat = 0
            self.z = [-(sign * p) for p in Kp]
        return [z + sign * p for z, p in zip(self.z, Kp)]

    def update(self, v, tau, bias, damping, mdot_v) -> None:
        """z[k+1] from the sample's v, the torque tau[k] held over the period, the model's
        bias n[k] (n,), damping diag D (n,) and M'[k] v[k] (n,); after :meth:`estimate`."""
        sign = self.sign
        self.z = [a * z + b * (sign * (((d * x + n) - md) - t - p))
                  for a, b, z, d, x, n, md, t, p in zip(
                      self.a, self.one_minus_a, self.z, damping, v, bias, mdot_v, tau,
                      self._Kp)]
