"""The operator: a spring-damper pulling the master handle along the desired path.

``f_h = K_h (x_d - x_m) + B_h (x_d' - x_m')`` (N·m), a passive termination for the
stability analysis and the simplest model of a hand holding a haptic device.

With an :class:`Excitation` (the transparency experiment, off unless the scenario's
``excitation.enabled``) a periodic multisine e(t) is added either to the hand's position,
``x_d + e`` and ``x_d' + e'`` (``quantity = "position"``, rad), or to its force,
``f_h + e`` (``quantity = "force"``, N·m). Without one the force is computed exactly as
before, operation for operation.

An active operator (:class:`ActiveForce`, the scenario's ``operator.active``; off unless a
value is set) adds a force of the hand's own, independent of the device's motion, to the
passive impedance: ``f_h = K_h (x_d - x_m) + B_h (x_d' - x_m') + f_a(t)``, the two-port
operator model ``f_h = f_h* − Z_h v_m`` of the haptics literature (Hannaford 1989;
Hashtrudi-Zaad & Salcudean 2001) whose exogenous force f_h* is what makes the hand active.
f_a is a voluntary push plus a tremor:
``f_a(t) = F_0 + A sin(2π f (t − t_0))`` for t ≥ t_0, 0 before (N·m; physiological tremor is
8–12 Hz). It is evaluated at every RK4 stage, as the rest of the hand's force.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from .path import PathParams, desired

EXCITATION_QUANTITIES = ("position", "force")


@dataclass(frozen=True)
class Excitation:
    """A Schroeder-phased multisine, faded in over half a period, then periodic.

    e(t) = w(τ) Σ_i a cos(k_i ω_0 τ + θ_i),  τ = t − t_start,  on [t_start, t_end),
    ω_0 = 2π/P with P a whole number of samples, θ_i = −π i (i − 1)/N (i = 1..N),
    w(τ) = (1 − cos(2π τ / P))/2 for τ < P/2, 1 afterwards (the rest of the first period
    lets the loop settle). Zero outside [t_start, t_end).
    """

    quantity: str                  # "position" (rad) or "force" (N·m)
    amplitude: float               # a: per line
    base: float                    # ω_0 (rad/s)
    harmonics: tuple[int, ...]     # k_i: the excited lines are k_i ω_0
    t_start: float                 # s
    periods: int                   # the excitation lasts periods · P
    phases: tuple[float, ...] = ()

    def __post_init__(self):
        if self.quantity not in EXCITATION_QUANTITIES:
            raise ValueError(f"quantity must be one of {EXCITATION_QUANTITIES}")
        if not self.phases:
            n = len(self.harmonics)
            object.__setattr__(self, "phases", tuple(-math.pi * i * (i - 1) / n
                                                     for i in range(1, n + 1)))

    @property
    def period(self) -> float:
        """P = 2π/ω_0 (s)."""
        return 2.0 * math.pi / self.base

    @property
    def t_end(self) -> float:
        return self.t_start + self.periods * self.period

    @property
    def omegas(self) -> tuple[float, ...]:
        """The excited angular frequencies (rad/s)."""
        return tuple(k * self.base for k in self.harmonics)

    def value(self, t: float) -> tuple[float, float]:
        """e(t) and de/dt at time t (s)."""
        tau = t - self.t_start
        if tau < 0.0 or t >= self.t_end:
            return 0.0, 0.0
        s = ds = 0.0
        a = self.amplitude
        for w, th in zip(self.omegas, self.phases):
            arg = w * tau + th
            s += a * math.cos(arg)
            ds -= a * w * math.sin(arg)
        half = 0.5 * self.period
        if tau >= half:
            return s, ds
        u = math.pi * tau / half
        win, dwin = 0.5 * (1.0 - math.cos(u)), 0.5 * math.pi / half * math.sin(u)
        return win * s, dwin * s + win * ds


def multisine(quantity: str, rms: float, omega_min: float, omega_max: float, lines: int,
              t_start: float, periods: int, dt: float) -> Excitation:
    """The multisine of the scenario's ``excitation`` section: ``lines`` log-spaced multiples
    of ω_0 ≈ omega_min from ω_0 to ≈ omega_max (duplicates merged), period a whole number
    of samples dt, per-line amplitude such that the steady-state RMS is ``rms``."""
    n_period = max(1, round(2.0 * math.pi / (omega_min * dt)))
    base = 2.0 * math.pi / (n_period * dt)
    top = max(1, round(omega_max / base))
    if lines <= 1 or top == 1:
        ks = [1] if lines <= 1 else [1, top]
    else:
        ks = [round(math.exp(math.log(top) * i / (lines - 1))) for i in range(lines)]
    harmonics = tuple(sorted(set(ks)))
    amp = rms * math.sqrt(2.0 / len(harmonics))
    return Excitation(quantity, amp, base, harmonics, t_start, periods)


@dataclass(frozen=True)
class ActiveForce:
    """f_a(t) = push + amplitude sin(2π frequency (t − t_start)) for t ≥ t_start, else 0.

    Attributes
    ----------
    push : float
        F_0, a constant voluntary force (N·m).
    amplitude : float
        A, the tremor's amplitude (N·m).
    frequency : float
        f, the tremor's frequency (Hz).
    t_start : float
        t_0, when the hand starts acting (s).
    """

    push: float = 0.0
    amplitude: float = 0.0
    frequency: float = 8.0
    t_start: float = 0.0

    def force(self, t: float) -> float:
        """f_a(t) (N·m)."""
        tau = t - self.t_start
        if tau < 0.0:
            return 0.0
        return self.push + self.amplitude * math.sin(2.0 * math.pi * self.frequency * tau)


# operator.active: the hand's own force; all zero (the default): passive.
ACTIVE_DEFAULTS = dataclasses.asdict(ActiveForce())


def active_force(push: float, amplitude: float, frequency: float,
                 t_start: float) -> ActiveForce | None:
    """The scenario's ``operator.active`` as an :class:`ActiveForce`; None (a passive hand)
    when push and amplitude are both 0."""
    if push == 0.0 and amplitude == 0.0:
        return None
    return ActiveForce(push, amplitude, frequency, t_start)


@dataclass(frozen=True)
class OperatorParams:
    """Hand stiffness K_h (N·m/rad) and damping B_h (N·m·s/rad); an optional excitation
    and an optional force of the hand's own (an active operator)."""

    k_h: float = 50.0
    b_h: float = 5.0
    excitation: Excitation | None = None
    active: ActiveForce | None = None


def operator_force(op: OperatorParams, path: PathParams, t: float, x: float, v: float) -> float:
    """The operator's force f_h on the master at time t, position x and velocity v."""
    x_d, v_d = desired(path, t)
    return operator_force_at(op, x_d, v_d, t, x, v)


def operator_force_at(op: OperatorParams, x_d: float, v_d: float, t: float, x: float,
                      v: float) -> float:
    """:func:`operator_force` with the desired path's x_d(t), x_d'(t) given (rad, rad/s):
    the same arithmetic, for a caller that evaluated the path at t already."""
    ex = op.excitation
    if ex is None:
        f = op.k_h * (x_d - x) + op.b_h * (v_d - v)
    else:
        e, de = ex.value(t)
        if ex.quantity == "position":
            f = op.k_h * (x_d + e - x) + op.b_h * (v_d + de - v)
        else:
            f = op.k_h * (x_d - x) + op.b_h * (v_d - v) + e
    active = op.active
    return f if active is None else f + active.force(t)
