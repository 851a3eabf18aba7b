"""A run's trajectories as named columns, from the two sides' telemetry rows.

The reference simulator and the bag exporter both build a :class:`Trajectory` from
the two sides' telemetry rows, so their CSVs have the same columns and can be
compared value by value. Values are written with 17 significant digits: a CSV round trip
is exact. A long run is written piece by piece (:class:`CsvWriter`, the same bytes as one
:meth:`Trajectory.write_csv` of the whole) so that no process needs the whole run in memory.
"""
from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path
from collections.abc import Iterable, Sequence

import numpy as np

from teleop_control import registry
from teleop_plants.joint_layouts import arm_layout_set, joint_field, joints_of

# the arms' scalar CSV columns (teleop_plants.joint_layouts): the target and both tips, m
ARM_TASK_CSV = (("k", "master", "k"), ("t", "master", "t"), ("p_d_x", "master", "p_d_x"),
                ("p_d_y", "master", "p_d_y"), ("p_m_x", "master", "p_m_x"),
                ("p_m_y", "master", "p_m_y"), ("p_s_x", "slave", "p_s_x"),
                ("p_s_y", "slave", "p_s_y"))


def csv_columns(controller: str, joints: tuple[str, ...] = ()) -> dict[str, tuple[str, str]]:
    """The combined CSV of a controller's runs: column name -> (side, telemetry field).
    With ``joints`` (n-joint arms): the task-space columns, then every per-joint column of
    the controller's CSV as ``<column>__<joint>``."""
    csv_ = registry.get(controller).csv()
    if not joints:
        return {name: (side, field) for name, side, field in csv_}
    out = {name: (side, field) for name, side, field in ARM_TASK_CSV}
    for name, side, field in csv_:
        if name not in ("k", "t", "x_d", "v_d"):
            for j in joints:
                out[joint_field(name, j)] = (side, joint_field(field, j))
    return out


def telemetry_layouts(controller: str, joints: tuple[str, ...] = ()):
    """The (master, slave) telemetry layouts of a controller's runs (per joint for arms)."""
    spec = registry.get(controller)
    if not joints:
        lay = spec.layouts
    else:
        zeros = (0.0,) * len(joints)
        lay = arm_layout_set(tuple(joints), zeros, zeros, spec.master_sample_fields,
                             spec.slave_sample_fields, spec.master_telemetry_fields,
                             spec.slave_telemetry_fields)
    return lay.master_telemetry, lay.slave_telemetry


def guess_controller(master_fields, slave_fields) -> tuple[str, tuple[str, ...]]:
    """The registered controller (and the joints, () for 1-DOF) whose telemetry has these
    fields (bags name no controller)."""
    joints = joints_of(tuple(master_fields))
    for name in registry.names():
        if joints and registry.get(name).make_master_arm is None:
            continue
        mt, st = telemetry_layouts(name, joints)
        if mt.fields == tuple(master_fields) and st.fields == tuple(slave_fields):
            return name, joints
    raise ValueError("telemetry fields of no registered controller")


@dataclass
class Trajectory:
    """Master and slave telemetry as arrays, one entry per step, indexed by field name."""

    master: dict[str, np.ndarray]
    slave: dict[str, np.ndarray]
    controller: str = "smc"     # whose telemetry layouts and CSV columns
    joints: tuple[str, ...] = ()   # n-joint arms: the joints of the per-joint columns

    @classmethod
    def from_rows(cls, master_rows: Sequence, slave_rows: Sequence,
                  controller: str | None = None, joints: tuple[str, ...] = ()) -> Trajectory:
        """From telemetry rows of one controller's layouts (``None``: found from the fields;
        ``joints``: of n-joint arms, found with the controller)."""
        n = min(len(master_rows), len(slave_rows))
        mf = type(master_rows[0])._fields if len(master_rows) else ()
        sf = type(slave_rows[0])._fields if len(slave_rows) else ()
        if controller is None:
            controller, joints = guess_controller(mf, sf)
        mt, st = telemetry_layouts(controller, tuple(joints))
        mf, sf = mt.fields, st.fields
        m = np.array(master_rows[:n], dtype=float).reshape(n, len(mf))
        s = np.array(slave_rows[:n], dtype=float).reshape(n, len(sf))
        return cls.from_arrays(m, s, controller, joints)

    @classmethod
    def from_arrays(cls, master: np.ndarray, slave: np.ndarray,
                    controller: str, joints: tuple[str, ...] = ()) -> Trajectory:
        """From (steps, fields) arrays of the controller's master / slave telemetry rows
        (views, no copy; the shorter side sets the length; ``joints`` for n-joint arms)."""
        mt, st = telemetry_layouts(controller, tuple(joints))
        mf, sf = mt.fields, st.fields
        if master.shape[1:] != (len(mf),) or slave.shape[1:] != (len(sf),):
            raise ValueError(f"telemetry arrays of {master.shape[1:]} / {slave.shape[1:]} "
                             f"fields for {controller}'s {len(mf)} / {len(sf)}")
        n = min(len(master), len(slave))
        return cls({f: master[:n, i] for i, f in enumerate(mf)},
                   {f: slave[:n, i] for i, f in enumerate(sf)}, controller, tuple(joints))

    def __len__(self) -> int:
        return len(self.master["k"])

    def column(self, name: str) -> np.ndarray:
        side, field = csv_columns(self.controller, self.joints)[name]
        return (self.master if side == "master" else self.slave)[field]

    def table(self) -> dict[str, np.ndarray]:
        return {name: self.column(name) for name in csv_columns(self.controller, self.joints)}

    def write_csv(self, path: str | Path) -> None:
        with CsvWriter(path, self.controller, self.joints) as w:
            w.write(self)


class CsvWriter:
    """The combined CSV of a run written piece by piece: the header, then each piece's rows
    (:meth:`write`, in step order); the bytes are those of one :meth:`Trajectory.write_csv`
    of the whole. It opens the file first, so a bad path fails before a run starts."""

    def __init__(self, path: str | Path, controller: str, joints: tuple[str, ...] = ()):
        self.path = Path(path)
        self._fh = open(self.path, "w", newline="")
        self._w = csv.writer(self._fh)
        self._w.writerow(csv_columns(controller, tuple(joints)))
        self.rows = 0

    def write(self, traj: Trajectory) -> None:
        cols = traj.table()
        for row in zip(*cols.values()):
            self._w.writerow([repr(float(v)) for v in row])
        self.rows += len(traj)

    def close(self) -> None:
        self._fh.close()

    def __enter__(self) -> CsvWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def read_csv(path: str | Path) -> dict[str, np.ndarray]:
    """Columns of a CSV written by :meth:`Trajectory.write_csv`."""
    with open(path, newline="") as fh:
        r = csv.reader(fh)
        header = next(r)
        rows = [[float(v) for v in row] for row in r]
    data = np.array(rows, dtype=float).reshape(len(rows), len(header))
    return {name: data[:, i] for i, name in enumerate(header)}


def max_column_difference(a: dict[str, np.ndarray], b: dict[str, np.ndarray],
                  names: Iterable[str] | None = None) -> float:
    """Largest absolute difference over the shared columns (NaN == NaN counts as equal)."""
    worst = 0.0
    for name in names if names is not None else a.keys() & b.keys():
        x, y = np.asarray(a[name]), np.asarray(b[name])
        if x.shape != y.shape:
            return float("inf")
        both_nan = np.isnan(x) & np.isnan(y)
        d = np.where(both_nan, 0.0, np.abs(x - y))
        if d.size:
            worst = max(worst, float(np.nanmax(np.where(np.isnan(d), np.inf, d))))
    return worst
