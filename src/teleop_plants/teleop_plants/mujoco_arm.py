"""An n-link planar arm stepped by MuJoCo at the sample time, one sample per call pair.

Per sample k the station calls :meth:`MujocoArm.sense` (``mj_step1``: kinematics, the
inertia matrix M(q_k), the bias forces C(q_k, q'_k) q'_k + g(q_k), collision detection, all
at the state of step k), computes its torque, then :meth:`MujocoArm.actuate` (``mj_step2``:
the torque held over the period, the contact forces solved, one semi-implicit Euler step to
k + 1). After ``actuate``, :meth:`contact_torque` is the joint torque the environment took
from the arm during the step, tau_e = -qfrc_constraint (the only constraint is the wall's
contact, so this is J_c^T of the contact force, mapped to the joints by MuJoCo).

MuJoCo is deterministic for a given build and the same call sequence: a reference run and
a distributed lock-step run of the same scenario give the same bits.

``q``, ``v`` and ``bias`` are views of MuJoCo's state, valid from :meth:`sense` until
:meth:`actuate`; ``M`` and ``tip`` are preallocated and overwritten by the next ``sense``:
copy what must outlive the step.
"""
from __future__ import annotations

import mujoco
import numpy as np

from .arm import ArmParams, WallSpec, mjcf


class MujocoArm:
    """The MuJoCo model and data of one arm (module doc)."""

    def __init__(self, arm: ArmParams, gravity: float, dt: float, q0,
                 wall: WallSpec | None = None):
        self.xml = mjcf(arm, gravity, dt, wall)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        n = arm.n
        self.n = n
        self.data.qpos[:] = np.asarray(q0, dtype=float)
        self.data.qvel[:] = 0.0
        d = self.data
        self.q, self.v, self.bias = d.qpos, d.qvel, d.qfrc_bias   # views (module doc)
        self.M = np.zeros((n, n))
        self.tip = np.zeros(2)
        self._jacp = np.zeros((3, n))
        self._site = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, "tip")
        self._xpos = d.site_xpos[self._site]
        self._step1, self._step2, self._fullM = mujoco.mj_step1, mujoco.mj_step2, mujoco.mj_fullM

    def sense(self) -> None:
        """mj_step1 at the current state: q, v, bias (C q' + g) at it; fills M and tip (x, y)."""
        m, d = self.model, self.data
        self._step1(m, d)
        self._fullM(m, d, self.M)
        xpos = self._xpos
        self.tip[0], self.tip[1] = xpos[0], xpos[2]

    def jacobian(self) -> tuple[list[float], list[float]]:
        """The tip's Jacobian at the sensed state: its rows (x, y) as lists over the joints."""
        mujoco.mj_jacSite(self.model, self.data, self._jacp, None, self._site)
        jacp = self._jacp
        return jacp[0].tolist(), jacp[2].tolist()

    def actuate(self, tau) -> None:
        """Apply the joint torques tau (N·m) over the period and step to the next sample."""
        self.data.qfrc_applied[:] = tau
        self._step2(self.model, self.data)

    def contact_torque(self) -> list[float]:
        """tau_e (N·m per joint) of the last step: the joint torque the arm exerted on the
        environment, -qfrc_constraint."""
        return [-x for x in self.data.qfrc_constraint.tolist()]

    @property
    def contacts(self) -> int:
        """Active contacts at the sensed state."""
        return int(self.data.ncon)
