"""A run's trajectories as named columns, from the two sides' telemetry rows.

The reference simulator and the bag exporter both build a :class:`Trajectory` from
MasterTelemetry / SlaveTelemetry rows, so their CSVs have the same columns and can be
compared value by value. Values are written with 17 significant digits: a CSV round trip
is exact.
"""
from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from teleop_channel.layouts import MasterTelemetry, SlaveTelemetry

# the combined CSV: column name -> (side, telemetry field)
CSV_COLUMNS: dict[str, tuple[str, str]] = {
    "k": ("master", "k"), "t": ("master", "t"),
    "x_d": ("master", "x_d"), "v_d": ("master", "v_d"),
    "x_m": ("master", "x_m"), "v_m": ("master", "v_m"),
    "x_s": ("slave", "x_s"), "v_s": ("slave", "v_s"),
    "f_h": ("master", "f_h"), "f_h_hat": ("master", "f_h_hat"),
    "f_e": ("slave", "f_e"), "f_e_hat": ("slave", "f_e_hat"),
    "f_e_hat_T": ("master", "f_e_hat_T"), "f_h_hat_T": ("slave", "f_h_hat_T"),
    "x_m_T": ("slave", "x_m_T"), "x_s_T": ("master", "x_s_T"),
    "a_m_T": ("slave", "a_m_T"), "x_tilde": ("slave", "x_tilde"),
    "tau_m": ("master", "tau_m"), "tau_s": ("slave", "tau_s"),
    "s_m": ("master", "s_m"), "s_s": ("slave", "s_s"),
}


@dataclass
class Trajectory:
    """Master and slave telemetry as arrays, one entry per step, indexed by field name."""

    master: dict[str, np.ndarray]
    slave: dict[str, np.ndarray]

    @classmethod
    def from_rows(cls, master_rows: Sequence[MasterTelemetry],
                  slave_rows: Sequence[SlaveTelemetry]) -> "Trajectory":
        n = min(len(master_rows), len(slave_rows))
        m = np.array(master_rows[:n], dtype=float).reshape(n, len(MasterTelemetry._fields))
        s = np.array(slave_rows[:n], dtype=float).reshape(n, len(SlaveTelemetry._fields))
        return cls({f: m[:, i] for i, f in enumerate(MasterTelemetry._fields)},
                   {f: s[:, i] for i, f in enumerate(SlaveTelemetry._fields)})

    def __len__(self) -> int:
        return len(self.master["k"])

    def column(self, name: str) -> np.ndarray:
        side, field = CSV_COLUMNS[name]
        return (self.master if side == "master" else self.slave)[field]

    def table(self) -> dict[str, np.ndarray]:
        return {name: self.column(name) for name in CSV_COLUMNS}

    def write_csv(self, path: str | Path) -> None:
        cols = self.table()
        with open(path, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(cols)
            for row in zip(*cols.values()):
                w.writerow([repr(float(v)) for v in row])


def read_csv(path: str | Path) -> dict[str, np.ndarray]:
    """Columns of a CSV written by :meth:`Trajectory.write_csv`."""
    with open(path, newline="") as fh:
        r = csv.reader(fh)
        header = next(r)
        rows = [[float(v) for v in row] for row in r]
    data = np.array(rows, dtype=float).reshape(len(rows), len(header))
    return {name: data[:, i] for i, name in enumerate(header)}


def columns_equal(a: dict[str, np.ndarray], b: dict[str, np.ndarray],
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
