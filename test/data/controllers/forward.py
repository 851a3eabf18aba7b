"""``forward``: position forward, no force feedback (the example of docs/controllers.md).

The slave tracks the master's delayed position with a PD; the master feels only its own
damping (the operator gets no force from the remote side):

    tau_m = -b_m x_m',     tau_s = k_s (kp x_m^T - x_s) - b_s x_s'.

Safe states: the master as always (nothing to drop), the slave holds its position.
Not a product controller: test/test_controller_defaults.py registers it.
"""
from __future__ import annotations

from typing import Any
from collections.abc import Mapping

from teleop_control.base import ControllerSpec
from teleop_plants.schema import nonnegative

SCHEMA = {"forward": {"k_s": nonnegative, "b_s": nonnegative, "b_m": nonnegative}}
DEFAULTS = {"forward": {"k_s": 20.0, "b_s": 1.0, "b_m": 0.5}}   # a file may leave it out


class MasterForward:
    def __init__(self, values: Mapping[str, Any], dt: float):
        self.b = values["forward"]["b_m"]

    def step(self, k, x, v, f_h_hat, remote, safe):
        f_e_hat_T = 0.0 if safe else remote.f_e_hat      # echoed, not displayed
        return -self.b * v, f_e_hat_T, (), ()


class SlaveForward:
    def __init__(self, values: Mapping[str, Any], dt: float):
        g = values["forward"]
        self.k, self.b, self.kp = g["k_s"], g["b_s"], values["scale"]["kp"]
        self.hold: float | None = None

    def step(self, k, x, v, f_e_hat, remote, safe):
        if safe:
            if self.hold is None:
                self.hold = x
            held = (self.hold / self.kp, 0.0, 0.0, 0.0)
        else:
            self.hold = None
            held = (remote.x_m, remote.v_m, remote.f_h_hat, remote.f_e_hat_T)
        return self.k * (self.kp * held[0] - x) - self.b * v, held, (), ()


CONTROLLERS = (
    ControllerSpec(name="forward", summary="position forward, no force feedback (example)",
                   schema=SCHEMA, defaults=DEFAULTS, make_master=MasterForward,
                   make_slave=SlaveForward),
)
