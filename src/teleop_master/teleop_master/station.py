"""The master station: plant, operator, observer and controller stepped as one sampled system.

Sampled-data contract (docs/sampled_data.md), at step k, t = k dt:
 1. sample x_m[k], v_m[k];
 2. take the newest delivered slave sample (f̂_e^T, x_s^T, v_s^T);
 3. estimate f̂_h[k] with the observer;
 4. compute s_m[k] and tau_m[k] (impedance law, minus K_g sat(s/φ) under smc);
 5. emit the MasterSample (x_m, v_m, f̂_h and the echo of f̂_e^T) and the telemetry;
 6. advance the observer and the sliding integral, and integrate the plant with tau_m[k]
    held over [t, t + dt] (RK4, the operator's force evaluated in every stage).

Safe state (``step(k, remote, safe=True)``, set by the link-loss watchdog, docs/faults.md):
the master removes force feedback. The slave's force estimate is taken as zero,
f̂_e^T := 0, in the impedance law, in the sliding integral and in the echo sent back
(f̂_e^T of the MasterSample is 0), so the operator feels only the master's own target
impedance (free motion of eq. 17). Everything else runs unchanged; the slave's state is
still reported in telemetry (x_s_T, v_s_T), f_e_hat_T there is the 0 the law used. Force
feedback returns, as a step, at the first step that is not safe.
"""
from __future__ import annotations

from dataclasses import dataclass

from teleop_channel.layouts import MasterSample, MasterTelemetry, SlaveSample
from teleop_plants.observer import (MASTER_SIGN, ObserverParams, observer_estimate,
                                    observer_init, observer_update)
from teleop_plants.operator import OperatorParams, operator_force
from teleop_plants.path import PathParams, desired
from teleop_plants.plant import ExternalForce, PlantParams, PlantState, rk4_step

from .laws import (CONTROLLERS, ImpedanceParams, NominalModel, SlidingParams,
                   master_impedance_torque, master_sliding_rate, master_sliding_variable,
                   sliding_term)


@dataclass(frozen=True)
class MasterParams:
    """Everything the master station needs (one section of the scenario)."""

    plant: PlantParams
    nominal: NominalModel
    observer: ObserverParams
    impedance: ImpedanceParams
    sliding: SlidingParams
    controller: str
    kf: float
    operator: OperatorParams
    path: PathParams
    dt: float

    def __post_init__(self):
        if self.controller not in CONTROLLERS:
            raise ValueError(f"controller must be one of {CONTROLLERS}, got {self.controller!r}")


class MasterStation:
    """Steps the master side; ``step(k, remote)`` must be called for k = 0, 1, 2, ..."""

    def __init__(self, params: MasterParams, initial: PlantState = PlantState(),
                 hand: ExternalForce | None = None):
        """``hand(t, x, v)`` replaces the operator model (tests apply force steps with it)."""
        self.p = params
        self._hand = hand
        self.state = initial
        self.obs = observer_init(params.observer, initial.v)
        self.v0 = initial.v
        self.integral = 0.0          # J of the sliding variable
        self.k = 0
        self._smc = params.controller == "smc"

    def _operator(self, t: float, x: float, v: float) -> float:
        if self._hand is not None:
            return self._hand(t, x, v)
        return operator_force(self.p.operator, self.p.path, t, x, v)

    def step(self, k: int, remote: SlaveSample,
             safe: bool = False) -> tuple[MasterSample, MasterTelemetry]:
        """Step k with the held slave sample; ``safe``: the safe state (module doc)."""
        if k != self.k:
            raise ValueError(f"master stepped out of order: expected step {self.k}, got {k}")
        p = self.p
        t = k * p.dt
        x, v = self.state.x, self.state.v
        f_e_hat_T = 0.0 if safe else remote.f_e_hat
        f_h_hat = observer_estimate(p.observer, self.obs, v)
        s = master_sliding_variable(p.impedance, v, self.v0, self.integral)
        tau = master_impedance_torque(p.nominal, p.impedance, p.kf, x, v, f_h_hat, f_e_hat_T)
        switching = sliding_term(p.sliding, s) if self._smc else 0.0
        tau -= switching

        x_d, v_d = desired(p.path, t)
        f_h = self._operator(t, x, v)
        sample = MasterSample(k=float(k), t=t, x_m=x, v_m=v, f_h_hat=f_h_hat,
                              f_e_hat_T=f_e_hat_T)
        telemetry = MasterTelemetry(
            k=float(k), t=t, x_d=x_d, v_d=v_d, x_m=x, v_m=v, f_h=f_h, f_h_hat=f_h_hat,
            f_e_hat_T=f_e_hat_T, x_s_T=remote.x_s, v_s_T=remote.v_s, remote_k=remote.k,
            tau_m=tau, s_m=s, switching=switching, lateness=0.0,
            remote_delay=(k - remote.k) * p.dt if remote.k >= 0 else float("nan"),
            safe=1.0 if safe else 0.0)

        self.obs = observer_update(p.observer, self.obs, p.dt, v, tau)
        self.integral += p.dt * master_sliding_rate(p.impedance, p.kf, x, v, f_h_hat, f_e_hat_T)
        self.state = rk4_step(p.plant, self.state, t, p.dt, tau, self._operator)
        self.k = k + 1
        return sample, telemetry


def master_params(scenario) -> MasterParams:
    """The master's section of a :class:`teleop_scenario.config.Scenario`."""
    return MasterParams(plant=scenario.plant("master"),
                        nominal=NominalModel(**scenario.section("master", "nominal")),
                        observer=scenario.observer("master"),
                        impedance=ImpedanceParams(**scenario.section("master", "impedance")),
                        sliding=SlidingParams(**scenario.section("master", "sliding")),
                        controller=scenario.controller, kf=scenario.kf,
                        operator=scenario.operator, path=scenario.path, dt=scenario.dt)
