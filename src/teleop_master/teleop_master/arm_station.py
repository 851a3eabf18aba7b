"""The master station of an n-joint arm scenario: MuJoCo arm, task-space operator, momentum
observer and the controller's joint-space law (teleop_scenario.arm, docs/njoint.md).

The master arm is a MuJoCo model too (teleop_plants.mujoco_arm; no environment), stepped
with semi-implicit Euler at dt. Sampled-data contract at step k, t = k dt (as the 1-DOF
station's, docs/sampled_data.md):
 1. sense q[k], q'[k], M(q[k]), the bias torques (mj_step1);
 2. take the newest delivered slave sample;
 3. estimate f̂_h[k] with the momentum observer (its model: the observer's scales of M, n, D);
 4. the law gives tau_m[k] with the controller's model (the nominal scales);
 5. the operator's task-space spring-damper toward the target p_d(t) (the path's, or a
    person's from the browser: :meth:`ArmMasterStation.drive_by`) gives its force f at
    the sampled tip position and velocity, tau_h = J(q)^T f (the true f_h of the metrics);
 6. emit the sample and the telemetry; advance the observer, apply tau_m + tau_h over the
    period and step MuJoCo to k + 1 (mj_step2): the hand's torque is sampled and held.

Rows are filled in one pass in the layout's order, checked by field name at construction
(teleop_plants.joint_layouts.check_recipe). :func:`make_master_station` resolves a scenario
(teleop_scenario.resolve) and builds this station or the 1-DOF one.
"""
from __future__ import annotations

from teleop_plants.joint_laws import JointReader
from teleop_plants.joint_layouts import check_recipe, per_joint
from teleop_scenario.kinds import ARM, ONE_DOF
from teleop_scenario.resolve import ArmMasterParams, resolve

from .station import MasterStation

SAMPLE = ("k", "t", "x_m__", "v_m__", "f_h_hat__", "f_e_hat_T__")
TELEMETRY = ("k", "t", "p_d_x", "p_d_y", "p_m_x", "p_m_y", "x_m__", "v_m__", "f_h__",
             "f_h_hat__", "f_e_hat_T__", "x_s_T__", "v_s_T__", "remote_k", "tau_m__")
TAIL = ("lateness", "remote_delay", "safe", "rx_rejected", "rx_stale")


class ArmMasterStation:
    """Steps the master arm; ``step(k, remote, safe)`` for k = 0, 1, 2, ... (module doc).

    Parameters
    ----------
    params : ArmMasterParams
        The master's part of a resolved arm scenario (teleop_scenario.resolve).
    """

    def __init__(self, params: ArmMasterParams):
        # the arm's models (numpy, MuJoCo) only when an arm is built: every node imports this
        from teleop_plants.arm_side import ArmSide
        self.p = params
        self.dt = params.dt
        self.joints = params.joints
        plant, obs = params.plant, params.observer
        self.side = ArmSide(plant.arm, plant.gravity, params.dt, plant.q0, obs.sign,
                            plant.nominal, obs.gain, obs.model)
        self.path = params.path
        self.operator = params.operator
        self.law = params.law.make()
        self.layouts = lay = params.layouts
        self._remote = JointReader(lay.slave_sample.fields, self.joints)
        self.watched = per_joint(MasterStation.watched, self.joints)
        extra = lambda names: tuple(f"{n}__" for n in names)   # noqa: E731
        check_recipe(lay.master_sample, SAMPLE + extra(params.law.sample_fields)
                     + ("stamp",), self.joints)
        check_recipe(lay.master_telemetry, TELEMETRY + extra(params.law.telemetry_fields)
                     + TAIL, self.joints)
        self._sample_row = lay.master_sample.row._make
        self._telemetry_row = lay.master_telemetry.row._make
        self.k = 0
        self.target = self._commands = None

    def drive_by(self, target, commands) -> None:
        """The hand follows ``target`` (an OperatorTarget of the two task-space axes, m)
        instead of the path (p_d and p_d' are the target's, sampled per step);
        ``commands()`` gives the newest rate command (m/s per axis) or None, once a step."""
        self.target, self._commands = target, commands

    def step(self, k: int, remote, safe: bool = False):
        """Step k with the held slave sample; returns (master sample, telemetry) rows."""
        if k != self.k:
            raise ValueError(f"master stepped out of order: expected step {self.k}, got {k}")
        dt = self.dt
        t = k * dt
        side = self.side
        q, v, f_h_hat, model = side.sense()
        view = self._remote.view(remote)
        tau, f_e_hat_T, s_extra, t_extra = self.law.step(k, q, v, f_h_hat, model, view, safe)
        if self.target is None:
            p_d = self.path.target(t)
        else:
            u = self._commands()
            if u is not None:
                self.target.command(u, t)
            (x_d, y_d), (vx_d, vy_d) = self.target.step(t)
            p_d = (x_d, y_d, vx_d, vy_d)
        mj = side.mj
        jx, jy = mj.jacobian()
        tip = mj.tip.tolist()
        tip_v = (sum([a * x for a, x in zip(jx, v)]), sum([a * x for a, x in zip(jy, v)]))
        fx, fy = self.operator.force(p_d, tip, tip_v)
        tau_h = [fx * a + fy * b for a, b in zip(jx, jy)]      # J^T f

        s = [float(k), t, *q, *v, *f_h_hat, *f_e_hat_T]
        for x in s_extra:
            s += x
        s.append(0.0)                                           # stamp
        rk = view.k
        tel = [float(k), t, p_d[0], p_d[1], tip[0], tip[1], *q, *v, *tau_h, *f_h_hat,
               *f_e_hat_T, *view.x_s, *view.v_s, rk, *tau]
        for x in t_extra:
            tel += x
        tel += (0.0, (k - rk) * dt if rk >= 0 else float("nan"), 1.0 if safe else 0.0,
                0.0, 0.0)
        side.advance(tau, tau_h)
        self.k = k + 1
        return self._sample_row(s), self._telemetry_row(tel)


# the master station of each robot kind (teleop_scenario.kinds)
STATIONS = {ONE_DOF: MasterStation, ARM: ArmMasterStation}


def make_master_station(scenario):
    """The master station a scenario declares: the arm's, or the 1-DOF one (:data:`STATIONS`)."""
    resolved = resolve(scenario)
    return STATIONS[resolved.kind](resolved.master)
