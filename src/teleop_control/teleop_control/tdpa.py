"""``tdpa``: the time-domain passivity approach on a time-delay power network.

Ryu, Artigas, Preusche (2010), A passive bilateral control scheme for a teleoperator with
time-varying communication delay; Artigas, Ryu, Preusche, Hirzinger (2011), Network
representation and passivity of delayed teleoperation systems. Derivation and the sampled
form under this project's step contract: docs/derivation.md §11.

Architecture (position-force, as in Ryu et al. 2010): the master sends its velocity ẋ_m
(and position); the slave integrates the velocity command ẋ_sd into x_sd and tracks it with
a PD whose force F_s goes back; the master displays it (plus its own damping b_m):

    slave:  tau_s = F_s = k_s (x_sd - x_s) + b_s (ẋ_sd[k-1] - ẋ_s),
            x_sd[k+1] = x_sd[k] + ẋ_sd[k] dt,
    master: tau_m = -F_md - b_m ẋ_m,   F_md = F_s^T (+ the passivity controller).

(The D term uses the previous step's command, so F_s[k] does not depend on the PC's
choice of ẋ_sd[k] and the admittance PC below is explicit.)

The network between the master port (ẋ_m, F_md) and the slave port (ẋ_sd, F_s) is the
channel. At each step each port's energy increment is q = F·ẋ·dt (into the network at the
master, out of it at the slave); its positive and negative parts accumulate as E_in and
E_out and travel with the samples. Passivity observers (TDPN):

    W_s[k] = E_in^M[received] - E_out^S[k],   W_m[k] = E_in^S[received] - E_out^M[k].

Passivity controllers dissipate exactly the deficit a step would leave: at the slave an
admittance-type PC, ẋ_sd := ẋ_sd - β F_s, β = (F_s ẋ_sd dt - W_pre)/(F_s² dt); at the master
an impedance-type PC, F_md := F_md + α ẋ_m, α = (-F_md ẋ_m dt - W_pre)/(ẋ_m² dt); each only
when the step's output energy exceeds what the observer holds (W_pre). The slave port's
increment is exact (x_sd advances by ẋ_sd dt); the master's uses the sampled velocity.

Position drift compensation (option ``drift``, after Artigas, Ryu, Preusche 2010): the
slave adds γ (x_m^T - x_sd) to the velocity command before its PC, so the correction is
paid from the energy the observer holds (the PC removes what it cannot pay for).
Derived for kp = kf = 1 (other scales refused at load time).

Safe states: the master drops the displayed force (F_md = 0); the slave holds x_sd where it
entered the safe state (ẋ_sd = 0). Energies keep their meaning throughout.
"""
from __future__ import annotations

from typing import Any
from collections.abc import Mapping

from teleop_plants.schema import boolean, nonnegative, positive

from .base import ControllerSpec
from .joint_lift import PerJoint, gravity
from .tdpa_core import PortEnergy, admittance_pc, impedance_pc
from .wave import require_unit_scale

SCHEMA = {"tdpa": {"k_s": positive, "b_s": nonnegative, "b_m": nonnegative, "pc": boolean,
                   "drift": boolean, "drift_gain": nonnegative}}
DEFAULTS = {"tdpa": {"k_s": 20.0, "b_s": 1.0, "b_m": 1.0, "pc": True, "drift": True,
                     "drift_gain": 2.0}}


class MasterTDPA:
    """Master port: displays F_s^T through the impedance PC; books its energies."""

    def __init__(self, values: Mapping[str, Any], dt: float):
        self.p = dict(values["tdpa"])
        self.dt = dt
        self.energy = PortEnergy()

    def step(self, k, x, v, f_h_hat, remote, safe):
        p, dt, en = self.p, self.dt, self.energy
        f0 = 0.0 if safe else remote.f_c
        w_pre = remote.e_in - en.e_out
        f, alpha = impedance_pc(f0, v, w_pre, dt) if p["pc"] else (f0, 0.0)
        en.e_pc += alpha * v * v * dt
        en.add(f * v * dt)
        w = remote.e_in - en.e_out
        f_e_hat_T = 0.0 if safe else remote.f_e_hat
        return (-f - p["b_m"] * v, f_e_hat_T, (en.e_in, en.e_out),
                (f, en.e_in, en.e_out, w, alpha, en.e_pc))


class SlaveTDPA:
    """Slave port: integrates the velocity command through the admittance PC."""

    def __init__(self, values: Mapping[str, Any], dt: float):
        self.p = dict(values["tdpa"])
        self.dt = dt
        self.energy = PortEnergy()
        self.x_sd: float | None = None
        self.v_sd = 0.0                  # the previous step's command velocity
        self.hold: float | None = None

    def step(self, k, x, v, f_e_hat, remote, safe):
        p, dt, en = self.p, self.dt, self.energy
        if self.x_sd is None:
            self.x_sd = x
        x_sd = self.x_sd
        f_s = p["k_s"] * (x_sd - x) + p["b_s"] * (self.v_sd - v)
        if safe:
            if self.hold is None:
                self.hold = x_sd
            v_cmd, drift = 0.0, 0.0
            held = (self.hold, 0.0, 0.0, 0.0)
        else:
            self.hold = None
            drift = p["drift_gain"] * (remote.x_m - x_sd) if p["drift"] else 0.0
            v_cmd = remote.v_m + drift
            held = (remote.x_m, remote.v_m, remote.f_h_hat, remote.f_e_hat_T)
        w_pre = remote.e_in - en.e_out
        v_sd, beta = admittance_pc(f_s, v_cmd, w_pre, dt) if p["pc"] else (v_cmd, 0.0)
        en.e_pc += beta * f_s * f_s * dt
        en.add(-f_s * v_sd * dt)
        w = remote.e_in - en.e_out
        self.x_sd, self.v_sd = x_sd + v_sd * dt, v_sd
        return (f_s, held, (f_s, en.e_in, en.e_out),
                (f_s, x_sd, v_sd, drift, en.e_in, en.e_out, w, beta, en.e_pc))


def check(values: Mapping[str, Any]) -> None:
    """Load-time check: the TDPN here is derived for kp = kf = 1."""
    require_unit_scale(values, "tdpa")


# n-joint arms: a time-delay power network per joint, gravity compensated
# (teleop_control.joint_lift): tau_s = F_s + ĝ_s(q_s), tau_m = -F_md - B_m q_m' + ĝ_m(q_m);
# per-joint observers and PCs imply the total port's passivity (docs/derivation.md §14)
master_arm = PerJoint(MasterTDPA, tuple(SCHEMA), "master", gravity)
slave_arm = PerJoint(SlaveTDPA, tuple(SCHEMA), "slave", gravity)

CONTROLLERS = (
    ControllerSpec(
        name="tdpa", summary="time-domain passivity approach, time-delay power network "
        "(Ryu, Artigas, Preusche 2010; Artigas et al. 2011)", schema=SCHEMA,
        defaults=DEFAULTS, make_master=MasterTDPA, make_slave=SlaveTDPA, check=check,
        master_sample_fields=("e_in", "e_out"), slave_sample_fields=("f_c", "e_in", "e_out"),
        master_telemetry_fields=("f_disp", "e_in", "e_out", "e_obs", "alpha", "e_pc"),
        slave_telemetry_fields=("f_c", "x_sd", "v_sd", "drift", "e_in", "e_out", "e_obs",
                                "beta", "e_pc"),
        make_master_arm=master_arm, make_slave_arm=slave_arm, check_arm=check),
)
