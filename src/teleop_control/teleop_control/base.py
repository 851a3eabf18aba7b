"""The controller interface: what a controller module provides (docs/controllers.md).

A controller family is one module of this package with a module-level ``CONTROLLERS``
tuple of :class:`ControllerSpec`; :mod:`teleop_control.registry` finds it. A spec gives

* ``name`` (the scenario's ``controller`` value and every CLI's ``--controller`` choice);
* ``schema``: its parameter sections, dotted path -> {key: check} with the checks of
  :mod:`teleop_plants.schema` (validated with the rest of the scenario); sections may be
  shared by the specs of one family;
* ``defaults``: the same sections' values, dotted path -> {key: value}, which a scenario
  file that leaves a section out gets (an arm scenario one value per joint for each
  number): adding a controller edits no scenario file;
* the fields each side adds to what it sends (``master_sample_fields``,
  ``slave_sample_fields``) and to its telemetry (``*_telemetry_fields``), which
  :func:`teleop_plants.layouts.layout_set` turns into the wire layouts;
* ``make_master(values, dt)`` / ``make_slave(values, dt)``: the laws, built from the
  resolved scenario values (a nested mapping) and the sample time, each with the internal
  state it needs;
* optionally ``check(values)``: cross-key checks at load time (raise ConfigError), and
  ``csv_columns``: the combined CSV's column order.

The stations (teleop_master, teleop_slave) own the plant, the operator or the environment
and the disturbance observer; at each step k they call the law once, after the observer's
estimate and before integrating the plant (docs/sampled_data.md)::

    tau, f_e_hat_T, sample_extra, telemetry_extra = master_law.step(k, x, v, f_h_hat, remote, safe)
    tau, held, sample_extra, telemetry_extra = slave_law.step(k, x, v, f_e_hat, remote, safe)

``remote`` is the newest delivered sample of the other side (a row of its sample layout,
the rest sample before anything arrived), ``safe`` True while the link-loss watchdog holds
the safe state (docs/faults.md). The master returns the torque (N·m), the slave's force
estimate as it uses and echoes it (f̂_e^T, N·m), the values of its extra sample fields and
of its extra telemetry fields, in the declared order. The slave returns the torque, what it
holds of the master ``(x_m^T, v_m^T, f̂_h^T, f̂_e^TT)`` as it used them, and its extras.
``step`` is called for k = 0, 1, 2, ... exactly once each and advances the law's state.

n-joint arms (teleop_scenario.arm): a spec may also give ``make_master_arm(values, dt)`` /
``make_slave_arm(values, dt)``, the same laws in joint-space vector form, whose step takes
arrays over the joints and the controller's model of the arm at the sample
(teleop_plants.joint_laws.ArmModel; ``remote`` a JointView of per-joint arrays)::

    tau, f_e_hat_T, sample_extra, telemetry_extra = law.step(k, q, v, f_h_hat, model, remote, safe)
    tau, held, sample_extra, telemetry_extra = law.step(k, q, v, f_e_hat, model, remote, safe)

returning arrays (n,) (every extra field is per joint). A law that acts joint by joint is
its 1-DOF law lifted by :class:`teleop_control.joint_lift.PerJoint` (one copy per joint
plus a compensation torque). None: the controller has no n-joint form, and an arm scenario
refuses it. ``check_arm(values)``: the load-time cross-key checks
of an arm scenario (its numeric parameters are lists, one per joint); ``check`` is not
called for arms.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol
from collections.abc import Callable, Mapping

from teleop_plants.layouts import LayoutSet, layout_set


class MasterLaw(Protocol):
    def step(self, k: int, x: float, v: float, f_h_hat: float, remote: Any,
             safe: bool) -> tuple[float, float, tuple, tuple]: ...


class SlaveLaw(Protocol):
    def step(self, k: int, x: float, v: float, f_e_hat: float, remote: Any,
             safe: bool) -> tuple[float, tuple[float, float, float, float], tuple, tuple]: ...


# the combined CSV's columns every controller has: name -> (side, telemetry field)
BASE_CSV = (
    ("k", "master", "k"), ("t", "master", "t"), ("x_d", "master", "x_d"),
    ("v_d", "master", "v_d"), ("x_m", "master", "x_m"), ("v_m", "master", "v_m"),
    ("x_s", "slave", "x_s"), ("v_s", "slave", "v_s"), ("f_h", "master", "f_h"),
    ("f_h_hat", "master", "f_h_hat"), ("f_e", "slave", "f_e"), ("f_e_hat", "slave", "f_e_hat"),
    ("f_e_hat_T", "master", "f_e_hat_T"), ("f_h_hat_T", "slave", "f_h_hat_T"),
    ("x_m_T", "slave", "x_m_T"), ("x_s_T", "master", "x_s_T"),
    ("tau_m", "master", "tau_m"), ("tau_s", "slave", "tau_s"),
)


@dataclass(frozen=True)
class ControllerSpec:
    """One selectable controller (module doc)."""

    name: str
    summary: str
    make_master: Callable[[Mapping[str, Any], float], MasterLaw]
    make_slave: Callable[[Mapping[str, Any], float], SlaveLaw]
    schema: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    defaults: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    master_sample_fields: tuple[str, ...] = ()
    slave_sample_fields: tuple[str, ...] = ()
    master_telemetry_fields: tuple[str, ...] = ()
    slave_telemetry_fields: tuple[str, ...] = ()
    csv_columns: tuple[tuple[str, str, str], ...] | None = None
    check: Callable[[Mapping[str, Any]], None] | None = None
    linear: bool = False          # teleop_analysis.hybrid models it (Llewellyn analysis)
    make_master_arm: Callable[[Mapping[str, Any], float], Any] | None = None   # n joints
    make_slave_arm: Callable[[Mapping[str, Any], float], Any] | None = None
    check_arm: Callable[[Mapping[str, Any]], None] | None = None   # ``check`` for arms

    @property
    def layouts(self) -> LayoutSet:
        return layout_set(self.master_sample_fields, self.slave_sample_fields,
                          self.master_telemetry_fields, self.slave_telemetry_fields)

    def csv(self) -> tuple[tuple[str, str, str], ...]:
        """(column, side, telemetry field) of the combined CSV, in order."""
        if self.csv_columns is not None:
            return self.csv_columns
        both = set(self.master_telemetry_fields) & set(self.slave_telemetry_fields)
        extra = [(f"{f}_m" if f in both else f, "master", f)
                 for f in self.master_telemetry_fields]
        extra += [(f"{f}_s" if f in both else f, "slave", f)
                  for f in self.slave_telemetry_fields]
        return BASE_CSV + tuple(extra)
