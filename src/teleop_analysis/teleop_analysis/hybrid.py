r"""The two-port hybrid matrix H(jω) of the teleoperator: as printed (eq. 36) and as implemented.

The two-port (eq. 34) has the master's velocity V_m and the environment force F_e as inputs
and the operator force F_h and the slave's negated velocity −V_s as outputs::

    [ F_h ]   [ h11  h12 ] [ V_m ]
    [-V_s ] = [ h21  h22 ] [ F_e ]

Everything here is pure numpy, evaluated on a grid of angular frequencies ω (rad/s) at
s = jω (any complex s is accepted by :func:`loop_matrices`).  Units: N·m, rad, s.

Forms
-----
``printed``
    Eq. (36) term by term, with the bare observer gains L_e, L_h::

        h11 = m̄m s + c̄m + k̄m/s          h12 =  L_e kf e^{-T2 s}
        h21 = -L_h kp e^{-T1 s}           h22 = s / (m̄s s² + c̄s s + k̄s)

``ideal``
    What the architecture gives when both target impedances (17), (22) hold exactly and
    the estimates equal the true forces (F̂ = F), with the real delays.  Master (17):
    Z_m V_m = F_h − kf e^{-T2 s} F_e, Z_m = m̄m s + c̄m + k̄m/s.  Slave (22):
    X_s = kp e^{-T1 s} X_m − F_e / (m̄s s² + c̄s s + k̄s).  Hence::

        h11 = m̄m s + c̄m + k̄m/s          h12 =  kf e^{-T2 s}
        h21 = -kp e^{-T1 s}               h22 = s / (m̄s s² + c̄s s + k̄s)

    i.e. eq. (36) with L_e, L_h replaced by 1 (the bare gains of (36) have no place there:
    (35) substituted into the loop leaves L/(s + L), which is 1 only as L → ∞).  The
    ``derived`` form tends to it, delays included, when the model is exact, the sliding
    term is off and L → ∞ (tested).

``derived``
    The linear closed loop as implemented (teleop_control.paper,
    teleop_plants.observer), solved numerically at every ω.  Nothing is assumed about
    F̂ versus F: each observer is its own ODE with its own model.

The equations of ``derived``
----------------------------
Laplace transforms, zero initial conditions, X_m = V_m/s, z1 = e^{-T1 s}, z2 = e^{-T2 s}.
True plants (m, c); controller models (m̂, ĉ); observer models (m̂ᵒ, ĉᵒ, which default to
the controller's); targets (m̄, c̄, k̄); r_m = m̂m/m̄m; sliding gain g = K_g/φ inside the
boundary layer (|s| < φ, where K_g sat(s/φ) = g s), g = 0 for ``impedance``.

1. master plant (1)        (mm s² + cm s) X_m = τ_m + F_h
2. master observer (4)     (s + L_h) F̂_h = L_h (m̂ᵒm s² X_m + ĉᵒm s X_m − τ_m)
3. master law (18), (21)   τ_m = (ĉm − r_m c̄m) s X_m + (r_m − 1) F̂_h
                                 − r_m (kf z2 F̂_e + k̄m X_m) − g_m S_m
4. master sliding (19)     s S_m = s² X_m + (c̄m s X_m + k̄m X_m − F̂_h + kf z2 F̂_e)/m̄m
5. slave plant (2)         (ms s² + cs s) X_s = τ_s − F_e
6. slave observer (16)     (s + L_e) F̂_e = −L_e (m̂ᵒs s² X_s + ĉᵒs s X_s − τ_s)
7. slave law (26), (27)    τ_s = m̂s (kp A_m^T − (F̂_e + c̄s s X̃ + k̄s X̃)/m̄s) + ĉs s X_s + F̂_e
                                 − g_s S_s,
                           X̃ = X_s − kp z1 X_m,
                           A_m^T = z1 (F̂_h − kf z2 F̂_e − c̄m s X_m − k̄m X_m)/m̄m
                           (the slave's model of the master's delayed acceleration; the
                           master echoes F̂_e^T, so the slave gets F̂_e^TT = z1 z2 F̂_e)
8. slave sliding (24)      s S_s = s² X̃ + (c̄s s X̃ + k̄s X̃ + F̂_e)/m̄s

The unknowns are u = (X_s, F̂_h, F̂_e, τ_m, τ_s, F_h, S_m, S_s) (the last two and equations
4, 8 only with ``smc``).  With V_m and F_e imposed the eight equations read A(s) u = B(s) w,
w = (V_m, F_e), where every entry of A is a polynomial in s, z1, z2.  One batched
``np.linalg.solve`` with the two right-hand sides gives the columns of H: h11 = F_h, h21 =
−s X_s for w = (1, 0), and h12, h22 likewise for w = (0, 1).

det A(s) is the characteristic quasi-polynomial of the two-port with V_m = 0 (master held
still) and F_e = 0 (slave free): h11 and h22 share it as denominator (up to cancellations),
so their poles are among its zeros (see :mod:`teleop_analysis.llewellyn`).

Closed forms for an exact model
-------------------------------
With m̂ = m̂ᵒ = m, ĉ = ĉᵒ = c on both sides the equations can be solved by hand (the tests
check the numerical solve against these).  With λ = L/(s + L), ρ = m̄/m, Z_m as above and
D_s = m̄s s² + c̄s s + k̄s, the impedance law (g = 0) gives::

    κ   = (s + L_h)/(L_h + ρm s)
    h11 = κ Z_m,                      h12 = κ kf z2 λe
    h21 = −kp z1 [1 − (m̄s/mm) s² Z_m / ((L_h + ρm s) D_s)]
    h22 = (s/D_s) [λe + ρs (1 − λe) + (m̄s kp kf/mm) z1 z2 s λe/(L_h + ρm s)]

so Re h11 → (mm/m̄m)(c̄m − L_h (mm − m̄m)) as ω → ∞, and with the sliding term on the master
h11 = Z_m (s + L_h)(mm s + g_m)/(m̄m s² + L_h mm s + L_h g_m).

Limits
------
The model is continuous-time: the sampled implementation (zero-order hold on τ, the
observer's ZOH discretisation, forward-Euler sliding integrals, delays of whole samples)
adds roughly dt/2 of lag per side, which matters only as ω approaches π/dt.  The sliding
term is linear only inside its boundary layer |s| < φ; outside it is a bounded torque
±K_g and the linear analysis does not apply.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any
from collections.abc import Mapping

import numpy as np

from teleop_control import registry

FORMS = ("printed", "derived", "ideal")


@dataclass(frozen=True)
class SideModel:
    """One side of the loop: true plant, controller model, observer, target, sliding gains."""

    m: float            # true mass (kg·m²)
    c: float            # true viscosity (N·m·s/rad)
    m_hat: float        # controller's model
    c_hat: float
    obs_m_hat: float    # observer's model
    obs_c_hat: float
    L: float            # observer gain (1/s)
    m_bar: float        # target impedance
    c_bar: float
    k_bar: float
    k_g: float          # sliding gain K_g (N·m)
    phi: float          # boundary layer φ (rad/s: s has the units of a velocity)


@dataclass(frozen=True)
class LoopModel:
    """The linear loop: both sides, the scale factors, the delays and the controller."""

    master: SideModel
    slave: SideModel
    kp: float
    kf: float
    T1: float           # master-to-slave delay (s)
    T2: float           # slave-to-master delay (s)
    controller: str = "smc"
    dt: float | None = None   # sample time: sets the default band's upper end π/dt

    @property
    def smc(self) -> bool:
        return self.controller == "smc"

    @property
    def round_trip(self) -> float:
        return self.T1 + self.T2

    def with_delays(self, T1: float, T2: float) -> LoopModel:
        return replace(self, T1=float(T1), T2=float(T2))

    def with_round_trip(self, T: float, split: float = 0.5) -> LoopModel:
        """T1 = split·T, T2 = (1 − split)·T."""
        return replace(self, T1=float(split) * T, T2=(1.0 - float(split)) * T)

    @classmethod
    def from_values(cls, values: Mapping[str, Any]) -> LoopModel:
        """From a resolved scenario's nested values (``Scenario.values``); ValueError for a
        controller this two-port model does not describe (its spec is not ``linear``)."""
        linear = [n for n in registry.names() if registry.get(n).linear]
        if values["controller"] not in linear:
            raise ValueError(f"controller {values['controller']!r}: the hybrid-matrix model "
                             f"covers {', '.join(linear)} only; use the time-domain analysis")

        def side(name: str) -> SideModel:
            v = values[name]
            obs = v["observer"]
            m_hat, c_hat = v["nominal"]["m_hat"], v["nominal"]["c_hat"]
            return SideModel(
                m=float(v["plant"]["m"]), c=float(v["plant"]["c"]),
                m_hat=float(m_hat), c_hat=float(c_hat),
                obs_m_hat=float(m_hat if obs["m_hat"] is None else obs["m_hat"]),
                obs_c_hat=float(c_hat if obs["c_hat"] is None else obs["c_hat"]),
                L=float(obs["gain"]), m_bar=float(v["impedance"]["m_bar"]),
                c_bar=float(v["impedance"]["c_bar"]), k_bar=float(v["impedance"]["k_bar"]),
                k_g=float(v["sliding"]["k_g"]), phi=float(v["sliding"]["phi"]))
        return cls(master=side("master"), slave=side("slave"),
                   kp=float(values["scale"]["kp"]), kf=float(values["scale"]["kf"]),
                   T1=float(values["channel"]["T1"]), T2=float(values["channel"]["T2"]),
                   controller=str(values["controller"]), dt=float(values["dt"]))

    @classmethod
    def from_scenario(cls, scenario) -> LoopModel:
        """From a :class:`Scenario` (teleop_scenario / teleop_bringup ``config``)."""
        return cls.from_values(scenario.values)


# ---- helpers -------------------------------------------------------------------------------
def frequency_grid(omega_min: float, omega_max: float, n: int) -> np.ndarray:
    """n log-spaced angular frequencies (rad/s) from omega_min to omega_max inclusive."""
    if not (0.0 < omega_min < omega_max) or not math.isfinite(omega_max):
        raise ValueError(f"band must satisfy 0 < omega_min < omega_max < inf, got "
                         f"[{omega_min!r}, {omega_max!r}]")
    if n < 2:
        raise ValueError(f"need at least 2 frequencies, got {n}")
    return np.geomspace(omega_min, omega_max, int(n))


def _s_of(omega) -> np.ndarray:
    return 1j * np.atleast_1d(np.asarray(omega, dtype=float))


def _gain(side: SideModel, smc: bool) -> float:
    return side.k_g / side.phi if smc else 0.0


# ---- printed and ideal ---------------------------------------------------------------------
def hybrid_printed(model: LoopModel, omega) -> np.ndarray:
    """Eq. (36) as printed, term by term: shape (n, 2, 2), complex."""
    s = _s_of(omega)
    m, sl = model.master, model.slave
    H = np.empty(s.shape + (2, 2), dtype=complex)
    H[:, 0, 0] = m.m_bar * s + m.c_bar + m.k_bar / s
    H[:, 0, 1] = sl.L * model.kf * np.exp(-model.T2 * s)
    H[:, 1, 0] = -m.L * model.kp * np.exp(-model.T1 * s)
    H[:, 1, 1] = s / (sl.m_bar * s**2 + sl.c_bar * s + sl.k_bar)
    return H


def hybrid_ideal(model: LoopModel, omega) -> np.ndarray:
    """The ideal hybrid matrix of this architecture (targets exact, F̂ = F): (n, 2, 2)."""
    s = _s_of(omega)
    m, sl = model.master, model.slave
    H = np.empty(s.shape + (2, 2), dtype=complex)
    H[:, 0, 0] = m.m_bar * s + m.c_bar + m.k_bar / s
    H[:, 0, 1] = model.kf * np.exp(-model.T2 * s)
    H[:, 1, 0] = -model.kp * np.exp(-model.T1 * s)
    H[:, 1, 1] = s / (sl.m_bar * s**2 + sl.c_bar * s + sl.k_bar)
    return H


def printed_rational(model: LoopModel) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """h11 and h22 of eq. (36) as (numerator, denominator) coefficients, highest power first."""
    m, sl = model.master, model.slave
    return {"h11": (np.array([m.m_bar, m.c_bar, m.k_bar]), np.array([1.0, 0.0])),
            "h22": (np.array([1.0, 0.0]), np.array([sl.m_bar, sl.c_bar, sl.k_bar]))}


# ---- derived: the loop's linear equations --------------------------------------------------
X_S, FH_HAT, FE_HAT, TAU_M, TAU_S, F_H, S_M, S_S = range(8)
R_SM, R_SS = 6, 7        # rows of the two sliding equations (kept last: dropped without smc)
CHUNK = 4096             # frequencies per batched solve (keeps the work arrays in cache)


def loop_matrices(model: LoopModel, s, *, z1=None, z2=None) -> tuple[np.ndarray, np.ndarray]:
    """A(s) (n, k, k) and B(s) (n, k, 2) of A u = B (V_m, F_e); k = 8 (smc) or 6.

    ``z1``, ``z2`` default to e^{-T1 s}, e^{-T2 s}; passing 0 gives the delay-free principal
    part used by the pole count.  Rows 0-5 are equations 1, 2, 3, 5, 6, 7 of the module
    docstring, rows 6 and 7 the sliding equations 4 and 8 (only with smc).
    """
    s = np.atleast_1d(np.asarray(s, dtype=complex))
    z1 = np.exp(-model.T1 * s) if z1 is None else np.broadcast_to(np.asarray(z1, complex), s.shape)
    z2 = np.exp(-model.T2 * s) if z2 is None else np.broadcast_to(np.asarray(z2, complex), s.shape)
    M, S = model.master, model.slave
    kp, kf = model.kp, model.kf
    g_m, g_s = _gain(M, model.smc), _gain(S, model.smc)
    r_m, r_s = M.m_hat / M.m_bar, S.m_hat / S.m_bar
    n = s.shape[0]
    A = np.zeros((8, 8, n), dtype=complex)      # (row, col, ω): contiguous writes
    B = np.zeros((8, 2, n), dtype=complex)
    VM, FE = 0, 1
    with np.errstate(divide="ignore", invalid="ignore"):
        inv_s = 1.0 / s
    # 1. master plant: -tau_m - F_h = -(mm s + cm) V_m
    A[0, TAU_M] = -1.0
    A[0, F_H] = -1.0
    B[0, VM] = -(M.m * s + M.c)
    # 2. master observer
    A[1, FH_HAT] = s + M.L
    A[1, TAU_M] = M.L
    B[1, VM] = M.L * (M.obs_m_hat * s + M.obs_c_hat)
    # 3. master law
    A[2, TAU_M] = 1.0
    A[2, FH_HAT] = -(r_m - 1.0)
    A[2, FE_HAT] = r_m * kf * z2
    A[2, S_M] = g_m
    B[2, VM] = (M.c_hat - r_m * M.c_bar) - r_m * M.k_bar * inv_s
    # 4. master sliding variable
    A[R_SM, S_M] = s
    A[R_SM, FH_HAT] = 1.0 / M.m_bar
    A[R_SM, FE_HAT] = -kf * z2 / M.m_bar
    B[R_SM, VM] = s + M.c_bar / M.m_bar + M.k_bar / M.m_bar * inv_s
    # 5. slave plant
    A[3, X_S] = S.m * s**2 + S.c * s
    A[3, TAU_S] = -1.0
    B[3, FE] = -1.0
    # 6. slave observer (sign sigma = -1)
    A[4, FE_HAT] = s + S.L
    A[4, X_S] = S.L * (S.obs_m_hat * s**2 + S.obs_c_hat * s)
    A[4, TAU_S] = -S.L
    # 7. slave law
    A[5, TAU_S] = 1.0
    A[5, FH_HAT] = -S.m_hat * kp * z1 / M.m_bar
    A[5, FE_HAT] = S.m_hat * kp * kf * z1 * z2 / M.m_bar + r_s - 1.0
    A[5, X_S] = r_s * (S.c_bar * s + S.k_bar) - S.c_hat * s
    A[5, S_S] = g_s
    B[5, VM] = S.m_hat * kp * z1 * ((S.c_bar * s + S.k_bar) / S.m_bar
                                       - (M.c_bar * s + M.k_bar) / M.m_bar) * inv_s
    # 8. slave sliding variable
    A[R_SS, S_S] = s
    A[R_SS, X_S] = -(s**2 + (S.c_bar * s + S.k_bar) / S.m_bar)
    A[R_SS, FE_HAT] = -1.0 / S.m_bar
    B[R_SS, VM] = -(s**2 + (S.c_bar * s + S.k_bar) / S.m_bar) * kp * z1 * inv_s
    k = 8 if model.smc else 6               # impedance: no sliding rows / unknowns
    return (np.ascontiguousarray(A[:k, :k].transpose(2, 0, 1)),
            np.ascontiguousarray(B[:k].transpose(2, 0, 1)))


def hybrid_derived(model: LoopModel, omega, *, return_solution: bool = False):
    """H(jω) of the loop as implemented, by solving A(jω) u = B(jω) w: (n, 2, 2) complex.

    With ``return_solution`` also returns u (n, k, 2): every unknown for each of the two
    unit inputs (columns: V_m = 1, F_e = 1).
    """
    s = _s_of(omega)
    U = np.empty(s.shape + ((8 if model.smc else 6), 2), dtype=complex)
    for i in range(0, s.size, CHUNK):
        A, B = loop_matrices(model, s[i:i + CHUNK])
        U[i:i + CHUNK] = np.linalg.solve(A, B)    # batched over ω, two right-hand sides
    H = np.empty(s.shape + (2, 2), dtype=complex)
    H[:, 0, :] = U[:, F_H, :]
    H[:, 1, :] = -s[:, None] * U[:, X_S, :]
    return (H, U) if return_solution else H


def characteristic(model: LoopModel, s, *, delays: bool = True, z1=None,
                   z2=None) -> np.ndarray:
    """det A(s): the characteristic quasi-polynomial (master held still, slave free).

    ``delays=False`` sets every e^{-sT} with T > 0 to 0: the principal (delay-free) part,
    which fixes the behaviour for large |s| in the right half-plane when the loop is of
    retarded type.  Explicit ``z1``, ``z2`` (arrays like s) replace e^{-T1 s}, e^{-T2 s}.
    """
    s = np.atleast_1d(np.asarray(s, dtype=complex))
    if not delays:
        z1, z2 = principal_delay_factors(model, s.shape)
    if z1 is not None:
        z1 = np.broadcast_to(np.asarray(z1, complex), s.shape)
    if z2 is not None:
        z2 = np.broadcast_to(np.asarray(z2, complex), s.shape)
    out = np.empty(s.shape, dtype=complex)
    for i in range(0, s.size, CHUNK):
        sl = slice(i, i + CHUNK)
        A, _ = loop_matrices(model, s[sl], z1=None if z1 is None else z1[sl],
                             z2=None if z2 is None else z2[sl])
        out[sl] = np.linalg.det(A)
    return out


def principal_delay_factors(model: LoopModel, shape) -> tuple[np.ndarray, np.ndarray]:
    """z1, z2 of the principal part: 0 for a positive delay, 1 for a zero one."""
    return (np.full(shape, 0.0 if model.T1 > 0 else 1.0, dtype=complex),
            np.full(shape, 0.0 if model.T2 > 0 else 1.0, dtype=complex))


def hybrid_matrix(model: LoopModel, omega, form: str = "derived") -> np.ndarray:
    """H(jω), (n, 2, 2) complex, in the named form (printed | derived | ideal)."""
    if form == "printed":
        return hybrid_printed(model, omega)
    if form == "derived":
        return hybrid_derived(model, omega)
    if form == "ideal":
        return hybrid_ideal(model, omega)
    raise ValueError(f"form must be one of {', '.join(FORMS)}, got {form!r}")
