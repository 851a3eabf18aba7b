"""The master station: plant, operator, observer and the controller's law as one sampled system.

Sampled-data contract (docs/sampled_data.md), at step k, t = k dt:
 1. sample x_m[k], v_m[k] (through the side's sensing, teleop_plants.sensing: noise and
    quantisation, off by default; the law, the observer and the sample get the measured
    values, the telemetry and the operator's force the true state);
 2. take the newest delivered slave sample;
 3. estimate f̂_h[k] with the observer;
 4. the controller's master law gives tau_m[k] (teleop_control.base);
 5. emit the master sample and the telemetry;
 6. advance the observer, and integrate the plant with tau_m[k] held over [t, t + dt]
    (RK4, the operator's force evaluated in every stage).

Safe state (``step(k, remote, safe=True)``, set by the link-loss watchdog, docs/faults.md):
the law removes force feedback (the f̂_e^T it returns, and echoes, is what it used).

The plant is a seam: the internal robot (teleop_plants.plant.SimulatedPlant, the default)
integrates the model as in 6; an external robot (``params.robot``, docs/hardware.md) is a
teleop_plants.external.ExternalPlant: step 1 samples its newest measured state, step 6 sends
the gated torque, and there is no operator model, so the telemetry's f_h is NaN (the human's
force is what the observer estimates, f̂_h). Its gate holding the robot safe puts the law in
the safe state too.

A person may drive the hand instead of the path (:meth:`MasterStation.drive_by`, the
operator in the browser, docs/view.md): at the start of each step the newest rate command
goes to a :class:`~teleop_plants.operator_target.OperatorTarget`, and x_d(t), x_d'(t) over
the step are the target's (telemetry x_d, v_d record it).
"""
from __future__ import annotations

from teleop_plants.external import ExternalPlant
from teleop_plants.observer import observer_estimate, observer_init, observer_update
from teleop_plants.operator import operator_force_at
from teleop_plants.path import desired
from teleop_plants.plant import ExternalForce, PlantState, SimulatedPlant
from teleop_plants.sensing import make_sensor
from teleop_scenario.resolve import MasterParams, resolve


class MasterStation:
    """Steps the master side; ``step(k, remote)`` must be called for k = 0, 1, 2, ...

    Parameters
    ----------
    params : MasterParams
        The master's part of a resolved scenario (teleop_scenario.resolve).
    initial : PlantState
        The plant's state at k = 0.
    hand : callable, optional
        ``hand(t, x, v)`` replaces the operator model (tests apply force steps with it).
    """

    watched = ("x_m", "v_m", "tau_m")     # telemetry fields whose divergence stops the run
    joints: tuple[str, ...] = ()      # a 1-DOF station: no named joints

    def __init__(self, params: MasterParams, initial: PlantState = PlantState(),
                 hand: ExternalForce | None = None):
        self.p = params
        self._hand = hand
        self.plant = (SimulatedPlant(params.plant, params.dt, self._operator, initial)
                      if params.robot is None else ExternalPlant(params.robot))
        self.external = self.plant.external
        self.sensor = make_sensor(params.sensing, "master", params.dt)   # None: the truth
        self.obs = observer_init(params.observer, initial.v)
        self.k = 0
        self.layouts = params.layouts
        self.law = params.law.make()
        self._sample = self.layouts.master_sample.row
        self._telemetry = self.layouts.master_telemetry.row
        self._path_memo: dict[float, tuple[float, float]] = {}
        self.target = self._commands = None

    def drive_by(self, target, commands) -> None:
        """The hand follows ``target`` (an OperatorTarget of one joint, at x_m's start)
        instead of the path; ``commands()`` gives the newest rate command (rad/s per
        joint) or None, once per step."""
        self.target, self._commands = target, commands

    @property
    def state(self) -> PlantState:
        """The internal plant's state (an external robot's is its newest measured one)."""
        return PlantState(*self.plant.sense())

    def _desired(self, t: float) -> tuple[float, float]:
        """x_d(t), x_d'(t), memoised: a step evaluates the path at t three times, at
        t + dt/2 twice and at t + dt once (RK4's stages); a pure function, so the memo
        (keyed by the exact float t, kept for the current step, and the path's value at
        the next step's t when it equals this step's t + dt) changes no bit."""
        memo = self._path_memo
        found = memo.get(t)
        if found is None:
            if self.target is None:
                found = memo[t] = desired(self.p.path, t)
            else:
                (x_d,), (v_d,) = self.target.at(t)
                found = memo[t] = (x_d, v_d)
        return found

    def _operator(self, t: float, x: float, v: float) -> float:
        if self._hand is not None:
            return self._hand(t, x, v)
        found = self._path_memo.get(t)      # _desired's memo, without its call
        x_d, v_d = found if found is not None else self._desired(t)
        return operator_force_at(self.p.operator, x_d, v_d, t, x, v)

    def step(self, k: int, remote, safe: bool = False):
        """Step k with the held slave sample; ``safe``: the safe state (module doc).
        Returns (master sample, master telemetry) rows of the controller's layouts."""
        if k != self.k:
            raise ValueError(f"master stepped out of order: expected step {self.k}, got {k}")
        p = self.p
        t = k * p.dt
        memo = self._path_memo
        # the path's value at t stays if the last step found it (as its t + dt); a target's
        # changes with its commands
        carry = memo.get(t) if self.target is None else None
        memo.clear()
        if carry is not None:
            memo[t] = carry
        if self.target is not None:
            u = self._commands()
            if u is not None:
                self.target.command(u, t)
            self.target.step(t)
        plant = self.plant
        x, v = plant.sense()
        # xs, vs: what the sensing measures (the law, the observer, the sample); x, v: the
        # true state (the hand's force, the telemetry)
        xs, vs = (x, v) if self.sensor is None else self.sensor.measure(x, v)
        safe = safe or plant.safe
        f_h_hat = observer_estimate(p.observer, self.obs, vs)
        tau, f_e_hat_T, sample_extra, tel_extra = self.law.step(k, xs, vs, f_h_hat, remote,
                                                                safe)

        x_d, v_d = self._desired(t)
        f_h = self._operator(t, x, v) if not self.external else float("nan")
        sample = self._sample(float(k), t, xs, vs, f_h_hat, f_e_hat_T, *sample_extra)
        telemetry = self._telemetry(
            float(k), t, x_d, v_d, x, v, f_h, f_h_hat, f_e_hat_T, remote.x_s, remote.v_s,
            remote.k, tau, *tel_extra, 0.0,
            (k - remote.k) * p.dt if remote.k >= 0 else float("nan"), 1.0 if safe else 0.0)

        self.obs = observer_update(p.observer, self.obs, p.dt, vs, tau)
        plant.actuate(t, tau)
        self.k = k + 1
        return sample, telemetry


def master_params(scenario) -> MasterParams:
    """The master's part of a 1-DOF :class:`teleop_scenario.config.Scenario`."""
    return resolve(scenario).master
