"""The slave station: plant, wall, observer and controller stepped as one sampled system.

Sampled-data contract (docs/sampled_data.md), at step k, t = k dt:
 1. sample x_s[k], v_s[k];
 2. take the newest delivered master sample (x_m^T, x_m^T', f̂_h^T, f̂_e^TT);
 3. estimate f̂_e[k] with the observer;
 4. a_m^T from the master's target dynamics, then s_s[k] and tau_s[k];
 5. emit the SlaveSample (x_s, v_s, f̂_e) and the telemetry;
 6. advance the observer and the sliding integral, and integrate the plant with tau_s[k]
    held over [t, t + dt] (RK4, the wall's force evaluated in every stage).

Safe state (``step(k, remote, safe=True)``, set by the link-loss watchdog, docs/faults.md):
the slave holds its position. At the first safe step it keeps x_hold = x_s[k]; while safe
it drops every master-driven term, a_m^T := 0, f̂_h^T := 0, f̂_e^TT := 0, tracks the
reference x_hold at rest (x̃ = x_s - x_hold, x̃' = x_s'), applies no switching term and
freezes the sliding integral, and keeps its target impedance to the environment
(m̄s x̃'' + c̄s x̃' + k̄s x̃ = -f_e, with the observer's f̂_e): it stops where it was, and a
wall it pushes against sees a spring k̄s about x_hold. Telemetry shows what the law used:
x_m_T = x_hold / kp, v_m_T = 0, f_h_hat_T = f_e_hat_TT = a_m_T = 0, switching = 0
(remote_k still names the held sample). At the first step that is not safe the master's
data drive it again (from wherever the master is then) and the integral resumes.
"""
from __future__ import annotations

from dataclasses import dataclass

from teleop_channel.layouts import MasterSample, SlaveSample, SlaveTelemetry
from teleop_master.laws import (CONTROLLERS, ImpedanceParams, NominalModel, SlidingParams,
                                sliding_term, target_acceleration)
from teleop_plants.observer import ObserverParams, observer_estimate, observer_init, observer_update
from teleop_plants.plant import PlantParams, PlantState, rk4_step
from teleop_plants.wall import WallParams, wall_force

from .laws import (slave_impedance_torque, slave_sliding_rate, slave_sliding_variable,
                   tracking_error)


@dataclass(frozen=True)
class SlaveParams:
    """Everything the slave station needs (one section of the scenario)."""

    plant: PlantParams
    nominal: NominalModel
    observer: ObserverParams
    impedance: ImpedanceParams
    master_impedance: ImpedanceParams
    sliding: SlidingParams
    controller: str
    kp: float
    kf: float
    wall: WallParams
    dt: float

    def __post_init__(self):
        if self.controller not in CONTROLLERS:
            raise ValueError(f"controller must be one of {CONTROLLERS}, got {self.controller!r}")


class SlaveStation:
    """Steps the slave side; ``step(k, remote)`` must be called for k = 0, 1, 2, ..."""

    def __init__(self, params: SlaveParams, initial: PlantState = PlantState()):
        self.p = params
        self.state = initial
        self.obs = observer_init(params.observer, initial.v)
        self.v_tilde0 = initial.v    # the master is at rest before its first sample arrives
        self.integral = 0.0
        self.k = 0
        self._smc = params.controller == "smc"
        self.hold: float | None = None    # x_hold while in the safe state

    def _environment(self, t: float, x: float, v: float) -> float:
        return -wall_force(self.p.wall, x, v)

    def step(self, k: int, remote: MasterSample,
             safe: bool = False) -> tuple[SlaveSample, SlaveTelemetry]:
        """Step k with the held master sample; ``safe``: the safe state (module doc)."""
        if k != self.k:
            raise ValueError(f"slave stepped out of order: expected step {self.k}, got {k}")
        p = self.p
        t = k * p.dt
        x, v = self.state.x, self.state.v
        f_e_hat = observer_estimate(p.observer, self.obs, v)
        if safe:
            if self.hold is None:
                self.hold = x
            x_m_T, v_m_T, f_h_hat_T, f_e_hat_TT = self.hold / p.kp, 0.0, 0.0, 0.0
            x_tilde, v_tilde = x - self.hold, v
            a_m_T = 0.0
        else:
            self.hold = None
            x_m_T, v_m_T = remote.x_m, remote.v_m
            f_h_hat_T, f_e_hat_TT = remote.f_h_hat, remote.f_e_hat_T
            x_tilde, v_tilde = tracking_error(p.kp, x, v, x_m_T, v_m_T)
            a_m_T = target_acceleration(p.master_impedance, p.kf, x_m_T, v_m_T, f_h_hat_T,
                                        f_e_hat_TT)
        s = slave_sliding_variable(p.impedance, v_tilde, self.v_tilde0, self.integral)
        tau = slave_impedance_torque(p.nominal, p.impedance, p.kp, v, x_tilde, v_tilde, a_m_T,
                                     f_e_hat)
        switching = sliding_term(p.sliding, s) if self._smc and not safe else 0.0
        tau -= switching

        sample = SlaveSample(k=float(k), t=t, x_s=x, v_s=v, f_e_hat=f_e_hat)
        telemetry = SlaveTelemetry(
            k=float(k), t=t, x_s=x, v_s=v, f_e=wall_force(p.wall, x, v), f_e_hat=f_e_hat,
            x_m_T=x_m_T, v_m_T=v_m_T, f_h_hat_T=f_h_hat_T,
            f_e_hat_TT=f_e_hat_TT, remote_k=remote.k, a_m_T=a_m_T, x_tilde=x_tilde,
            tau_s=tau, s_s=s, switching=switching, lateness=0.0,
            remote_delay=(k - remote.k) * p.dt if remote.k >= 0 else float("nan"),
            safe=1.0 if safe else 0.0)

        self.obs = observer_update(p.observer, self.obs, p.dt, v, tau)
        if not safe:
            self.integral += p.dt * slave_sliding_rate(p.impedance, x_tilde, v_tilde, f_e_hat)
        self.state = rk4_step(p.plant, self.state, t, p.dt, tau, self._environment)
        self.k = k + 1
        return sample, telemetry


def slave_params(scenario) -> SlaveParams:
    """The slave's section of a :class:`teleop_scenario.config.Scenario`."""
    return SlaveParams(plant=scenario.plant("slave"),
                       nominal=NominalModel(**scenario.section("slave", "nominal")),
                       observer=scenario.observer("slave"),
                       impedance=ImpedanceParams(**scenario.section("slave", "impedance")),
                       master_impedance=ImpedanceParams(**scenario.section("master", "impedance")),
                       sliding=SlidingParams(**scenario.section("slave", "sliding")),
                       controller=scenario.controller, kp=scenario.kp, kf=scenario.kf,
                       wall=scenario.wall, dt=scenario.dt)
