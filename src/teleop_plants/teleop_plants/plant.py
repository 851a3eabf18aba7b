"""The 1-DOF mass-damper robot of eqs. (1)-(2), integrated with RK4 over one sample.

Master (eq. 1): ``m_m x_m'' + c_m x_m' = tau_m + f_h``.
Slave  (eq. 2): ``m_s x_s'' + c_s x_s' = tau_s - f_e``.

Both are ``m x'' + c x' = tau + f_ext(t, x, x')`` with ``f_ext = +f_h`` on the master and
``f_ext = -f_e`` on the slave. The external force is a function of time and state (the
operator's spring-damper, the wall), so it is evaluated inside every RK4 stage: the torque
is the only input held constant over the period (zero-order hold).
Units: x in rad, v in rad/s, forces and torques in N·m, m in kg·m², c in N·m·s/rad.
"""
from __future__ import annotations

from dataclasses import dataclass
from collections.abc import Callable
from typing import NamedTuple

# f_ext(t, x, v) -> N·m, acting on the plant with the sign of eq. (1)/(2) already applied
ExternalForce = Callable[[float, float, float], float]


@dataclass(frozen=True)
class PlantParams:
    """True physical parameters of one robot: mass m (kg·m²) and viscosity c (N·m·s/rad)."""

    m: float
    c: float


class PlantState(NamedTuple):
    """Position x (rad) and velocity v (rad/s)."""

    x: float = 0.0
    v: float = 0.0


_new = tuple.__new__


def plant_derivative(params: PlantParams, t: float, x: float, v: float, tau: float,
                     f_ext: ExternalForce) -> tuple[float, float]:
    """Right-hand side (x', v') of ``m v' = tau + f_ext(t, x, v) - c v``."""
    return v, (tau + f_ext(t, x, v) - params.c * v) / params.m


def rk4_step(params: PlantParams, state: PlantState, t: float, dt: float, tau: float,
             f_ext: ExternalForce) -> PlantState:
    """Advance the plant from t to t + dt with tau held (classic fourth-order Runge-Kutta)."""
    x, v = state.x, state.v
    h = 0.5 * dt
    m, c = params.m, params.c
    # plant_derivative inlined (the same operations in the same order: bit for bit; the
    # stepping is the hot path of every run): k_x = v, k_v = (tau + f_ext - c v) / m
    k1x = v
    k1v = (tau + f_ext(t, x, v) - c * v) / m
    k2x = v + h * k1v
    k2v = (tau + f_ext(t + h, x + h * k1x, k2x) - c * k2x) / m
    k3x = v + h * k2v
    k3v = (tau + f_ext(t + h, x + h * k2x, k3x) - c * k3x) / m
    k4x = v + dt * k3v
    k4v = (tau + f_ext(t + dt, x + dt * k3x, k4x) - c * k4x) / m
    s = dt / 6.0
    # PlantState(x', v') without the named constructor's call (twice a step)
    return _new(PlantState, (x + s * (k1x + 2.0 * k2x + 2.0 * k3x + k4x),
                             v + s * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)))


# a state or torque this large (rad, rad/s, N·m) is taken as divergence: the wall is at 1.5 rad
DIVERGENCE_LIMIT = 1e3


def diverging(*values: float) -> bool:
    """True if any value is not finite or exceeds DIVERGENCE_LIMIT in magnitude."""
    # -limit <= v <= limit is False exactly for NaN, ±inf and |v| > limit (twice a step)
    lim = DIVERGENCE_LIMIT
    for v in values:
        if not -lim <= v <= lim:
            return True
    return False


class SimulatedPlant:
    """A station's plant that is this model (the internal robot): RK4 over each period.

    The station senses it, then actuates it with the step's torque, held over the period
    (:class:`teleop_plants.external.ExternalPlant` is the same seam for a real robot).

    Parameters
    ----------
    params : PlantParams
        The true m and c.
    dt : float
        The period (s).
    f_ext : ExternalForce
        The operator's or the wall's force, evaluated in every RK4 stage.
    state : PlantState
        The state at k = 0.
    """

    external = False
    safe = False            # a model is never held safe by its own plant

    def __init__(self, params: PlantParams, dt: float, f_ext: ExternalForce,
                 state: PlantState = PlantState()):
        self.params, self.dt, self.f_ext, self.state = params, dt, f_ext, state

    def sense(self) -> tuple[float, float]:
        """(x, v) now."""
        return self.state.x, self.state.v

    def actuate(self, t: float, tau: float) -> None:
        """Integrate from ``t`` to t + dt with ``tau`` held."""
        self.state = rk4_step(self.params, self.state, t, self.dt, tau, self.f_ext)
