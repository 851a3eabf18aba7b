"""Metrics of an n-joint arm run (teleop_scenario.arm), in joint and task space (pure numpy).

From the combined columns of teleop_runs.trajectory (``x_m__shoulder``, ``p_s_x``, ...):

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

:class:`ArmMetricsAccumulator` takes them a block of :data:`BLOCK` steps at a time (sums,
counts, maxima, a merged mean/variance; the last d1 master rows for the delayed master), so
the launcher's read-back and ``teleop-bag metrics`` of an arm bag need bounded memory, as
the 1-DOF path (teleop_runs.metrics.one_dof); :func:`whole_run_arm_metrics` is the same from the
whole arrays at once, the reference it is tested against (test/test_arm_metrics.py).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from collections.abc import Mapping

import numpy as np

from teleop_plants.arm import task_forces
from teleop_plants.joint_layouts import joint_field
from teleop_scenario import arm as arm_scenario

from teleop_runs.blocks import BlockQueue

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
                f"{self.peak_penetration * 1e3:.3f} mm | "
                + (f"hold-phase contact force {self.hold_force_mean:.3f} ± "
                   f"{self.hold_force_std:.3f} N" if self.hold_force_mean == self.hold_force_mean
                   else "no contact in the hold phase")
                + " | RMS error "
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


def whole_run_arm_metrics(cols: Mapping[str, np.ndarray], scenario,
                          diverged: bool = False) -> ArmMetrics:
    """The metrics from the whole run's arrays at once (the reference the block-streamed
    :class:`ArmMetricsAccumulator` is tested against: equal to rounding)."""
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


BLOCK = 65536        # steps per block (teleop_runs.metrics.one_dof.BLOCK)


class _Sq:
    """A running sum of squared row norms and its count (an RMS)."""

    def __init__(self):
        self.total, self.count = 0.0, 0

    def add(self, x: np.ndarray) -> None:
        if len(x):
            self.total += float(np.sum(np.square(x)))
            self.count += len(x)

    @property
    def rms(self) -> float:
        return float(np.sqrt(self.total / self.count)) if self.count else float("nan")


class ArmMetricsAccumulator:
    """The :class:`ArmMetrics` of a run fed in step order, a piece at a time: the API of
    teleop_runs.metrics.one_dof.MetricsAccumulator (which hands arm scenarios to this class).

    Sums, counts, maxima and a merged mean/variance are taken over blocks of ``block``
    steps, whatever the pieces fed, so memory is bounded (one block and the last d1 steps
    of the master's angles and tip) whatever the run's length; :func:`compute_arm_metrics`
    is this accumulator fed the whole run.

    Parameters
    ----------
    scenario : Scenario
        An arm scenario (teleop_scenario.arm).
    block : int
        Steps per block (default :data:`BLOCK`).
    """

    def __init__(self, scenario, block: int = BLOCK):
        self.scenario, self.block = scenario, int(block)
        self.joints = arm_scenario.joints(scenario)
        self.d1, self.kp = scenario.d1, scenario.kp
        self.arm = arm_scenario.arm_params(scenario, "slave")
        self.wall = arm_scenario.wall_spec(scenario)
        self.windows = arm_scenario.task_path(scenario).windows()
        self.steps = 0
        self._queue = BlockQueue()
        self._tail: np.ndarray | None = None   # the last d1 rows of [q_m, p_m]
        self._sq = {k: _Sq() for k in ("q", "p", "tau_e", "tau_e_c", "f_c", "f_h")}
        self._hold = [0, 0.0, 0.0]             # count, mean, M2 (merged block by block)
        self._pen: float | None = None
        self._peak: dict[str, float] | None = None
        self._phase = {name: {"n": 0, "contact": 0, "track": _Sq(), "f_sum": 0.0,
                              "f_n": 0, "f_err": _Sq()} for name in self.windows}

    def add(self, cols: Mapping[str, np.ndarray]) -> None:
        """The next steps of the run (the combined columns of teleop_runs.trajectory)."""
        if self._peak is None:
            self._peak = {s: 0.0 for s in ("s_m", "s_s")
                          if joint_field(s, self.joints[0]) in cols}
        names = ["t", "p_s_x", "p_s_y", "p_m_x", "p_m_y"] + [
            joint_field(q, j) for q in ("x_s", "x_m", "f_e", "f_e_hat", "f_h", "f_h_hat",
                                        *self._peak) for j in self.joints]
        piece = {c: np.array(cols[c], dtype=float) for c in names}
        n = len(piece["t"])
        if not n:
            return
        self._queue.put(piece, n)
        while self._queue.n >= self.block:
            self._block(self._queue.take(self.block))

    def _delayed(self, master: np.ndarray) -> np.ndarray:
        """The master's rows d1 steps earlier (NaN before the run's start); keeps the tail."""
        n, d1 = len(master), self.d1
        if self._tail is None:
            self._tail = np.full((0, master.shape[1]), np.nan)
        both = np.concatenate([self._tail, master])
        out = np.full_like(master, np.nan)
        lo = max(0, d1 - self.steps)          # steps of the block before the delayed start
        if lo < n:
            base = len(self._tail)
            out[lo:] = both[base - d1 + lo:base - d1 + n]
        self._tail = both[len(both) - d1:] if d1 else both[:0]
        return out

    def _block(self, b: dict[str, np.ndarray]) -> None:
        jm = lambda name: joint_matrix(b, name, self.joints)   # noqa: E731
        t, nj = b["t"], len(self.joints)
        q_s, q_m = jm("x_s"), jm("x_m")
        p_s = np.stack([b["p_s_x"], b["p_s_y"]], axis=1)
        p_m = np.stack([b["p_m_x"], b["p_m_y"]], axis=1)
        late = self._delayed(np.concatenate([q_m, p_m], axis=1))
        tau_e, tau_e_hat = jm("f_e"), jm("f_e_hat")
        contact = np.any(tau_e != 0.0, axis=1)
        free = ~contact & (np.arange(self.steps, self.steps + len(t)) >= self.d1)
        e_p = p_s - late[:, nj:]
        self._sq["q"].add((q_s - self.kp * late[:, :nj])[free])
        self._sq["p"].add(e_p[free])
        f_true = task_forces(self.arm, q_s, tau_e)
        f_err = f_true - task_forces(self.arm, q_s, tau_e_hat)
        self._sq["tau_e"].add(tau_e - tau_e_hat)
        self._sq["tau_e_c"].add((tau_e - tau_e_hat)[contact])
        self._sq["f_c"].add(f_err[contact])
        self._sq["f_h"].add(jm("f_h") - jm("f_h_hat"))
        pen = float(np.max(p_s[:, 0] + self.wall.radius - self.wall.x_w))
        self._pen = pen if self._pen is None else max(self._pen, pen)
        if "hold" in self.windows:
            a, z = self.windows["hold"]
            self._merge_hold(f_true[(t >= a) & (t <= z) & contact, 0])
        after = t > REACHING_TIME
        for s in self._peak:
            self._peak[s] = max(self._peak[s], float(np.max(np.abs(jm(s)[after]), initial=0.0)))
        for name, (a, z) in self.windows.items():
            w = (t >= a) & (t < z)
            wc, ph = w & contact, self._phase[name]
            ph["n"] += int(np.count_nonzero(w))
            ph["contact"] += int(np.count_nonzero(wc))
            ph["track"].add(e_p[w & free])
            ph["f_sum"] += float(np.sum(f_true[wc, 0]))
            ph["f_n"] += int(np.count_nonzero(wc))
            ph["f_err"].add(f_err[wc])
        self.steps += len(t)

    def _merge_hold(self, x: np.ndarray) -> None:
        if not x.size:
            return
        cnt, mean, m2 = self._hold
        bm = float(np.mean(x))
        tot = cnt + x.size
        delta = bm - mean
        self._hold = [tot, mean + delta * x.size / tot,
                      m2 + float(np.sum(np.square(x - bm))) + delta * delta * cnt * x.size / tot]

    def result(self, diverged: bool = False) -> ArmMetrics:
        """The metrics of everything added so far (ValueError if nothing was)."""
        if self._queue.n:
            self._block(self._queue.take(self._queue.n))
        if not self.steps:
            raise ValueError("no steps to compute metrics of")
        cnt, mean, m2 = self._hold
        sq = self._sq
        phases = {name: {
            "start": a, "end": z,
            "contact_share": ph["contact"] / ph["n"] if ph["n"] else 0.0,
            "task_tracking_rms": ph["track"].rms,
            "force_mean": ph["f_sum"] / ph["f_n"] if ph["f_n"] else float("nan"),
            "force_rms_error": ph["f_err"].rms,
        } for name, (a, z) in self.windows.items() for ph in (self._phase[name],)}
        nan = float("nan")
        return ArmMetrics(
            tracking_rms=sq["q"].rms, task_tracking_rms=sq["p"].rms,
            peak_penetration=max(0.0, self._pen),
            hold_force_mean=mean if cnt else nan,
            hold_force_std=float(np.sqrt(m2 / cnt)) if cnt else nan,
            f_e_rms_error=sq["tau_e"].rms, f_e_rms_error_contact=sq["tau_e_c"].rms,
            force_rms_error=sq["f_c"].rms, f_h_rms_error=sq["f_h"].rms,
            peak_s_m=self._peak.get("s_m", nan), peak_s_s=self._peak.get("s_s", nan),
            diverged=diverged, phases=phases)


def nan_to_none(d):
    """JSON-friendly: NaN -> None, recursively."""
    if isinstance(d, dict):
        return {k: nan_to_none(v) for k, v in d.items()}
    return None if isinstance(d, float) and math.isnan(d) else d
