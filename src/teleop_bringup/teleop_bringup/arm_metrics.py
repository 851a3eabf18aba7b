"""Metrics of an n-joint arm run (teleop_scenario.arm), in joint and task space (pure numpy).

From the combined columns of teleop_bringup.trajectory (``x_m__shoulder``, ``p_s_x``, ...):

- ``tracking_rms``: RMS over free motion (no contact torque, t >= T1) of |q_s - kp q_m(t - T1)|
  (the Euclidean norm over the joints), rad; ``task_tracking_rms``: the same of the tips,
  |p_s - p_m(t - T1)|, m;
- ``peak_penetration``: max(x_tip + radius - x_w, 0) of the slave, m;
- ``hold_force_mean`` / ``hold_force_std``: the normal contact force (the x component of
  the tip force f_e = J_s^-T tau_e, N) over the ``hold`` phase while in contact;
- ``f_e_rms_error``: RMS of |tau_e - taû_e| (joint torques, N·m) over the run;
  ``f_e_rms_error_contact``: over the contact samples; ``force_rms_error``: RMS of
  |f_e - f̂_e| of the tip forces (N) over the contact samples;
- ``f_h_rms_error``: RMS of |tau_h - taû_h| (N·m) over the run;
- ``peak_s_m`` / ``peak_s_s``: max |s| over joints after t > 1 s (NaN without sliding);
- ``phases``: per phase of the path (its segments' names), the task tracking RMS (free
  motion samples in it, m), the contact share, the mean normal force (N) and the force
  estimation RMS error (N) of its contact samples.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from collections.abc import Mapping

import numpy as np

from teleop_plants.arm import task_forces
from teleop_plants.joint_layouts import joint_field
from teleop_scenario import arm as arm_scenario

REACHING_TIME = 1.0   # s


def joint_matrix(cols: Mapping[str, np.ndarray], name: str, joints) -> np.ndarray:
    """The per-joint columns of ``name`` as one (steps × n) array."""
    return np.stack([np.asarray(cols[joint_field(name, j)]) for j in joints], axis=1)


def _rms_norm(x: np.ndarray) -> float:
    """RMS of the row norms of x (steps × n), NaN when empty."""
    return float(np.sqrt(np.mean(np.sum(np.square(x), axis=1)))) if len(x) else float("nan")


def _shift(x: np.ndarray, d: int) -> np.ndarray:
    out = np.full_like(x, np.nan)
    if d < len(x):
        out[d:] = x[:len(x) - d]
    return out


@dataclass(frozen=True)
class ArmMetrics:
    tracking_rms: float
    task_tracking_rms: float
    peak_penetration: float
    hold_force_mean: float
    hold_force_std: float
    f_e_rms_error: float
    f_e_rms_error_contact: float
    force_rms_error: float
    f_h_rms_error: float
    peak_s_m: float
    peak_s_s: float
    diverged: bool
    phases: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        return nan_to_none(asdict(self))

    def summary(self) -> str:
        return (f"tracking RMS (free motion) {self.tracking_rms:.5f} rad, tips "
                f"{self.task_tracking_rms * 1e3:.2f} mm | peak penetration "
                f"{self.peak_penetration * 1e3:.3f} mm | hold-phase contact force "
                f"{self.hold_force_mean:.3f} ± {self.hold_force_std:.3f} N | RMS error "
                f"tau_e {self.f_e_rms_error:.4f} N·m (contact {self.f_e_rms_error_contact:.4f}"
                f" N·m, tip force {self.force_rms_error:.3f} N), tau_h "
                f"{self.f_h_rms_error:.4f} N·m"
                + (f" | peak |s| m {self.peak_s_m:.4f}, s {self.peak_s_s:.4f}"
                   if self.peak_s_m == self.peak_s_m else "")
                + (" | DIVERGED" if self.diverged else ""))


def contact_mask(cols: Mapping[str, np.ndarray], joints) -> np.ndarray:
    """Samples at which the slave touches the wall (a nonzero contact torque)."""
    return np.any(joint_matrix(cols, "f_e", joints) != 0.0, axis=1)


def tip_forces(cols: Mapping[str, np.ndarray], scenario) -> tuple[np.ndarray, np.ndarray]:
    """(true, estimated) tip forces of the slave (steps × 2, N): J_s^-T tau_e, J_s^-T taû_e."""
    joints = arm_scenario.joints(scenario)
    arm = arm_scenario.arm_params(scenario, "slave")
    q = joint_matrix(cols, "x_s", joints)
    return (task_forces(arm, q, joint_matrix(cols, "f_e", joints)),
            task_forces(arm, q, joint_matrix(cols, "f_e_hat", joints)))


def compute_arm_metrics(cols: Mapping[str, np.ndarray], scenario,
                        diverged: bool = False) -> ArmMetrics:
    joints = arm_scenario.joints(scenario)
    t = np.asarray(cols["t"])
    d1, kp = scenario.d1, scenario.kp
    q_s, q_m = joint_matrix(cols, "x_s", joints), joint_matrix(cols, "x_m", joints)
    p_s = np.stack([cols["p_s_x"], cols["p_s_y"]], axis=1)
    p_m = np.stack([cols["p_m_x"], cols["p_m_y"]], axis=1)
    contact = contact_mask(cols, joints)
    free = ~contact & (np.arange(len(t)) >= d1)
    e_q = (q_s - kp * _shift(q_m, d1))[free]
    e_p = (p_s - _shift(p_m, d1))[free]
    f_true, f_est = tip_forces(cols, scenario)
    tau_e, tau_e_hat = joint_matrix(cols, "f_e", joints), joint_matrix(cols, "f_e_hat", joints)
    wall = arm_scenario.wall_spec(scenario)
    windows = arm_scenario.task_path(scenario).windows()
    hold = np.zeros(len(t), bool)
    if "hold" in windows:
        a, b = windows["hold"]
        hold = (t >= a) & (t <= b) & contact
    after = t > REACHING_TIME

    def peak(name: str) -> float:
        if joint_field(name, joints[0]) not in cols:
            return float("nan")
        return float(np.max(np.abs(joint_matrix(cols, name, joints)[after]), initial=0.0))

    phases = {}
    for name, (a, b) in windows.items():
        w = (t >= a) & (t < b)
        wc, wf = w & contact, w & free
        phases[name] = {
            "start": a, "end": b, "contact_share": float(np.mean(contact[w])) if w.any() else 0.0,
            "task_tracking_rms": _rms_norm((p_s - _shift(p_m, d1))[wf]),
            "force_mean": float(np.mean(f_true[wc, 0])) if wc.any() else float("nan"),
            "force_rms_error": _rms_norm((f_true - f_est)[wc]),
        }
    hold_f = f_true[hold, 0]
    return ArmMetrics(
        tracking_rms=_rms_norm(e_q), task_tracking_rms=_rms_norm(e_p),
        peak_penetration=float(max(0.0, np.max(p_s[:, 0] + wall.radius - wall.x_w)))
        if len(t) else 0.0,
        hold_force_mean=float(np.mean(hold_f)) if hold_f.size else float("nan"),
        hold_force_std=float(np.std(hold_f)) if hold_f.size else float("nan"),
        f_e_rms_error=_rms_norm(tau_e - tau_e_hat),
        f_e_rms_error_contact=_rms_norm((tau_e - tau_e_hat)[contact]),
        force_rms_error=_rms_norm((f_true - f_est)[contact]),
        f_h_rms_error=_rms_norm(joint_matrix(cols, "f_h", joints)
                                - joint_matrix(cols, "f_h_hat", joints)),
        peak_s_m=peak("s_m"), peak_s_s=peak("s_s"), diverged=diverged, phases=phases)


class ArmMetricsAccumulator:
    """The :class:`ArmMetrics` of a run fed in step order, a piece at a time: the API of
    teleop_bringup.metrics.MetricsAccumulator (which hands arm scenarios to this class).
    It keeps the pieces (about 0.5 kB a step for two joints) and computes at the end."""

    def __init__(self, scenario):
        self.scenario = scenario
        self.steps = 0
        self._pieces: list[dict[str, np.ndarray]] = []

    def add(self, cols: Mapping[str, np.ndarray]) -> None:
        piece = {c: np.array(v, dtype=float) for c, v in cols.items()}
        if piece and len(next(iter(piece.values()))):
            self._pieces.append(piece)
            self.steps += len(next(iter(piece.values())))

    def result(self, diverged: bool = False) -> ArmMetrics:
        if not self._pieces:
            raise ValueError("no steps to compute metrics of")
        cols = {c: np.concatenate([p[c] for p in self._pieces]) for c in self._pieces[0]}
        return compute_arm_metrics(cols, self.scenario, diverged)


def nan_to_none(d):
    """JSON-friendly: NaN -> None, recursively."""
    if isinstance(d, dict):
        return {k: nan_to_none(v) for k, v in d.items()}
    return None if isinstance(d, float) and math.isnan(d) else d
