"""The slave station of an n-joint arm scenario: the arm and its wall in MuJoCo, momentum
observer and the controller's joint-space law (teleop_scenario.arm, docs/njoint.md).

Sampled-data contract at step k, t = k dt (as the 1-DOF station's, docs/sampled_data.md):
 1. sense q[k], q'[k], M(q[k]) (mj_fullM), the bias torques qfrc_bias and the contacts
    (mj_step1);
 2. take the newest delivered master sample;
 3. estimate f̂_e[k] with the momentum observer (its model: the observer's scales of
    MuJoCo's M, bias and the arm's damping);
 4. the law gives tau_s[k] with the controller's model (the nominal scales);
 5. advance the observer, apply tau_s over the period and step MuJoCo to k + 1 (mj_step2:
    the wall's contact force solved with the torque applied, one Euler step);
 6. the ground truth f_e[k] = -qfrc_constraint of that step: the joint torque the arm
    exerted on the wall (for the metrics only: the controller never sees it);
 7. emit the sample and the telemetry.

Rows are filled in one pass in the layout's order, checked by field name at construction.
:func:`make_slave_station` resolves a scenario (teleop_scenario.resolve) and builds this
station or the 1-DOF one.
"""
from __future__ import annotations

from teleop_plants.joint_laws import JointReader
from teleop_plants.joint_layouts import check_recipe, per_joint
from teleop_scenario.kinds import ARM, ONE_DOF
from teleop_scenario.resolve import ArmSlaveParams, resolve

from .station import SlaveStation

SAMPLE = ("k", "t", "x_s__", "v_s__", "f_e_hat__")
TELEMETRY = ("k", "t", "p_s_x", "p_s_y", "x_s__", "v_s__", "f_e__", "f_e_hat__", "x_m_T__",
             "v_m_T__", "f_h_hat_T__", "f_e_hat_TT__", "remote_k", "tau_s__")
TAIL = ("lateness", "remote_delay", "safe", "rx_rejected", "rx_stale")


class ArmSlaveStation:
    """Steps the slave arm; ``step(k, remote, safe)`` for k = 0, 1, 2, ... (module doc).

    Parameters
    ----------
    params : ArmSlaveParams
        The slave's part of a resolved arm scenario (teleop_scenario.resolve).
    """

    def __init__(self, params: ArmSlaveParams):
        # the arm's models (numpy, MuJoCo) only when an arm is built: every node imports this
        from teleop_plants.arm_side import ArmSide
        self.p = params
        self.dt = params.dt
        self.joints = params.joints
        plant, obs = params.plant, params.observer
        self.side = ArmSide(plant.arm, plant.gravity, params.dt, plant.q0, obs.sign,
                            plant.nominal, obs.gain, obs.model, params.wall)
        self.law = params.law.make()
        self.layouts = lay = params.layouts
        self._remote = JointReader(lay.master_sample.fields, self.joints)
        self.watched = per_joint(SlaveStation.watched, self.joints)
        extra = lambda names: tuple(f"{n}__" for n in names)   # noqa: E731
        check_recipe(lay.slave_sample, SAMPLE + extra(params.law.sample_fields)
                     + ("stamp",), self.joints)
        check_recipe(lay.slave_telemetry, TELEMETRY + extra(params.law.telemetry_fields)
                     + TAIL, self.joints)
        self._sample_row = lay.slave_sample.row._make
        self._telemetry_row = lay.slave_telemetry.row._make
        self.k = 0

    def step(self, k: int, remote, safe: bool = False):
        """Step k with the held master sample; returns (slave sample, telemetry) rows."""
        if k != self.k:
            raise ValueError(f"slave stepped out of order: expected step {self.k}, got {k}")
        dt = self.dt
        t = k * dt
        side = self.side
        q, v, f_e_hat, model = side.sense()
        view = self._remote.view(remote)
        tau, held, s_extra, t_extra = self.law.step(k, q, v, f_e_hat, model, view, safe)
        tip = side.mj.tip.tolist()
        s = [float(k), t, *q, *v, *f_e_hat]
        for x in s_extra:
            s += x
        s.append(0.0)                                           # stamp
        side.advance(tau)
        f_e = side.mj.contact_torque()
        rk = view.k
        tel = [float(k), t, tip[0], tip[1], *q, *v, *f_e, *f_e_hat]
        for x in held:
            tel += x
        tel.append(rk)
        tel += tau
        for x in t_extra:
            tel += x
        tel += (0.0, (k - rk) * dt if rk >= 0 else float("nan"), 1.0 if safe else 0.0,
                0.0, 0.0)
        self.k = k + 1
        return self._sample_row(s), self._telemetry_row(tel)


# the slave station of each robot kind (teleop_scenario.kinds)
STATIONS = {ONE_DOF: SlaveStation, ARM: ArmSlaveStation}


def make_slave_station(scenario):
    """The slave station a scenario declares: the arm's (MuJoCo), or the 1-DOF one (:data:`STATIONS`)."""
    resolved = resolve(scenario)
    return STATIONS[resolved.kind](resolved.slave)
