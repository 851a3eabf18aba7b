"""One side's arm, its models and its observer, as the n-joint stations step them.

:class:`ArmSide` bundles what both arm stations (teleop_master.arm_station,
teleop_slave.arm_station) do around their controller's law at every sample k:

* :meth:`ArmSide.sense`: MuJoCo's mj_step1 at the state of step k, then the observer's
  estimate f̂[k] (teleop_plants.momentum, with the observer's model: the scales
  ``obs_m_scale`` of M(q) and the bias, ``obs_c_scale`` of the damping) and the
  controller's model (teleop_plants.joint_laws.ArmModel, the nominal scales);
* :meth:`ArmSide.advance`: the observer's update with the torque tau[k] (and M'[k] v[k]
  from the backward difference of the observer's M), then the torque (plus any external
  joint torque, the operator's on the master) applied over the period and MuJoCo's
  mj_step2 to k + 1.

The observer sees only the commanded torque: what else acts on the arm (the hand, the
wall) is what it estimates. Vectors are lists of floats (teleop_plants.joint_laws).
"""
from __future__ import annotations

from .arm import ArmParams, WallSpec
from .joint_laws import ArmModel
from .momentum import MomentumObserver


def _scaled(scale: float, M: list[list[float]]) -> list[list[float]]:
    return M if scale == 1.0 else [[scale * x for x in row] for row in M]   # (x * 1.0 == x)


class ArmSide:
    """The arm of one side with its models and observer (module doc)."""

    def __init__(self, arm: ArmParams, gravity: float, dt: float, q0, sign: float,
                 nominal: tuple[float, float], observer_gain, observer_model: tuple[float, float],
                 wall: WallSpec | None = None):
        # MuJoCo (and its GL bindings, about 0.1 s) only when an arm is built: every node
        # process imports this module, 1-DOF runs never need it
        from .mujoco_arm import MujocoArm
        self.mj = MujocoArm(arm, gravity, dt, q0, wall)
        self.dt = float(dt)
        damping = [float(d) for d in arm.damping]
        self.m_scale, c_scale = float(nominal[0]), float(nominal[1])
        self.damping_hat = [c_scale * d for d in damping]
        self.obs_m_scale = float(observer_model[0])
        self.obs_damping = [float(observer_model[1]) * d for d in damping]
        self.observer = MomentumObserver(observer_gain, sign, dt)
        self._M_prev: list[list[float]] | None = None
        self._M_obs: list[list[float]] = []
        self._v: list[float] = []
        self._bias: list[float] = []

    def sense(self):
        """(q, v, f̂, the controller's model) at the current sample (module doc)."""
        mj = self.mj
        mj.sense()
        d = mj.data
        q, v = d.qpos.tolist(), d.qvel.tolist()
        M, bias = mj.M.tolist(), d.qfrc_bias.tolist()
        self._v, self._bias = v, bias
        M_obs = self._M_obs = _scaled(self.obs_m_scale, M)
        f_hat = self.observer.estimate(M_obs, v)
        m = self.m_scale
        model = ArmModel(_scaled(m, M), bias if m == 1.0 else [m * b for b in bias],
                         self.damping_hat)
        return q, v, f_hat, model

    def advance(self, tau, external=None) -> None:
        """Observer update with tau[k]; apply tau (+ external) and step to k + 1."""
        v, M_obs, prev, dt = self._v, self._M_obs, self._M_prev, self.dt
        if prev is None:
            mdot_v = [0.0] * len(v)
        else:                                  # (M[k] - M[k-1]) v[k] / dt
            mdot_v = [sum([(a - b) * x for a, b, x in zip(r1, r0, v)]) / dt
                      for r1, r0 in zip(M_obs, prev)]
        self._M_prev = M_obs
        s = self.obs_m_scale
        bias = self._bias if s == 1.0 else [s * b for b in self._bias]
        self.observer.update(v, tau, bias, self.obs_damping, mdot_v)
        self.mj.actuate(tau if external is None else [a + b for a, b in zip(tau, external)])
