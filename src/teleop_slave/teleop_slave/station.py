"""The slave station: plant, wall, observer and the controller's law as one sampled system.

Sampled-data contract (docs/sampled_data.md), at step k, t = k dt:
 1. sample x_s[k], v_s[k] (through the side's sensing, teleop_plants.sensing: noise and
    quantisation, off by default; the law, the observer and the sample get the measured
    values, the telemetry and the wall's force the true state);
 2. take the newest delivered master sample;
 3. estimate f̂_e[k] with the observer;
 4. the controller's slave law gives tau_s[k] (teleop_control.base);
 5. emit the slave sample and the telemetry;
 6. advance the observer, and integrate the plant with tau_s[k] held over [t, t + dt]
    (RK4, the wall's force evaluated in every stage).

Safe state (``step(k, remote, safe=True)``, set by the link-loss watchdog, docs/faults.md):
the law holds the slave's position; the telemetry shows what it used (x_m_T, v_m_T,
f_h_hat_T, f_e_hat_TT as returned by the law; remote_k still names the held sample).

The plant is a seam: the internal robot (teleop_plants.plant.SimulatedPlant, the default)
integrates the model against the wall as in 6; an external robot (``params.robot``,
docs/hardware.md) is a teleop_plants.external.ExternalPlant: step 1 samples its newest
measured state, step 6 sends the gated torque, and its environment is unknown here, so the
telemetry's f_e is NaN (f̂_e is the observer's estimate). Its gate holding the robot safe
puts the law in the safe state too.
"""
from __future__ import annotations

from teleop_plants.external import ExternalPlant
from teleop_plants.observer import observer_estimate, observer_init, observer_update
from teleop_plants.plant import PlantState, SimulatedPlant
from teleop_plants.sensing import make_sensor
from teleop_plants.wall import wall_force
from teleop_scenario.resolve import SlaveParams, resolve


class SlaveStation:
    """Steps the slave side; ``step(k, remote)`` must be called for k = 0, 1, 2, ...

    Parameters
    ----------
    params : SlaveParams
        The slave's part of a resolved scenario (teleop_scenario.resolve).
    initial : PlantState
        The plant's state at k = 0.
    """

    watched = ("x_s", "v_s", "tau_s")     # telemetry fields whose divergence stops the run
    joints: tuple[str, ...] = ()      # a 1-DOF station: no named joints

    def __init__(self, params: SlaveParams, initial: PlantState = PlantState()):
        self.p = params
        self.plant = (SimulatedPlant(params.plant, params.dt, self._environment, initial)
                      if params.robot is None else ExternalPlant(params.robot))
        self.external = self.plant.external
        self.sensor = make_sensor(params.sensing, "slave", params.dt)   # None: the truth
        self.obs = observer_init(params.observer, initial.v)
        self.k = 0
        self.layouts = params.layouts
        self.law = params.law.make()
        self._sample = self.layouts.slave_sample.row
        self._telemetry = self.layouts.slave_telemetry.row

    @property
    def state(self) -> PlantState:
        """The internal plant's state (an external robot's is its newest measured one)."""
        return PlantState(*self.plant.sense())

    def _environment(self, t: float, x: float, v: float) -> float:
        return -wall_force(self.p.wall, x, v)

    def step(self, k: int, remote, safe: bool = False):
        """Step k with the held master sample; ``safe``: the safe state (module doc).
        Returns (slave sample, slave telemetry) rows of the controller's layouts."""
        if k != self.k:
            raise ValueError(f"slave stepped out of order: expected step {self.k}, got {k}")
        p = self.p
        t = k * p.dt
        plant = self.plant
        x, v = plant.sense()
        # xs, vs: what the sensing measures (the law, the observer, the sample); x, v: the
        # true state (the wall's force, the telemetry)
        xs, vs = (x, v) if self.sensor is None else self.sensor.measure(x, v)
        safe = safe or plant.safe
        f_e_hat = observer_estimate(p.observer, self.obs, vs)
        tau, held, sample_extra, tel_extra = self.law.step(k, xs, vs, f_e_hat, remote, safe)

        sample = self._sample(float(k), t, xs, vs, f_e_hat, *sample_extra)
        telemetry = self._telemetry(
            float(k), t, x, v,
            wall_force(p.wall, x, v) if not self.external else float("nan"), f_e_hat, *held, remote.k, tau,
            *tel_extra, 0.0, (k - remote.k) * p.dt if remote.k >= 0 else float("nan"),
            1.0 if safe else 0.0)

        self.obs = observer_update(p.observer, self.obs, p.dt, vs, tau)
        plant.actuate(t, tau)
        self.k = k + 1
        return sample, telemetry


def slave_params(scenario) -> SlaveParams:
    """The slave's part of a 1-DOF :class:`teleop_scenario.config.Scenario`."""
    return resolve(scenario).slave
