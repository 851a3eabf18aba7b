"""Metrics of an n-joint arm run (teleop_scenario.arm), in joint and task space (pure numpy).

The phase windows are those of the 1-DOF runs (:mod:`teleop_runs.phases`, the words and
thresholds of :mod:`teleop_runs.criteria`), fed with the arm's contact force: the normal
(x) component of the slave's tip force f_e = J_s^-T tau_e (N; contact: above zero), and
the path's times :meth:`teleop_runs.phases.PathTimes.of_task_path` (the first move, the
start and the end of the ``hold`` segment). From the combined columns of
teleop_runs.trajectory (``x_m__shoulder``, ``p_s_x``, ...):

- ``tracking_rms``: RMS over the free-motion window of |q_s - kp q_m(t - T1)| (the
  Euclidean norm over the joints), rad; ``task_tracking_rms``: the same of the tips,
  |p_s - p_m(t - T1)|, m;
- ``peak_penetration``: max(x_tip + radius - x_w, 0) of the slave, m;
- ``first_contact``, ``settling_time``, ``bounces``, ``contact_onsets``: the contact onset
  (s, NaN: none), seconds until the normal force settled (NaN: never), impact bounces in
  the onset phase, contact onsets before the path withdraws;
- ``hold_force_mean`` / ``hold_force_std`` / ``hold_contact_fraction``: the normal force
  over the held-contact window (N; all its samples: a loss of contact counts as zero);
- ``force_ratio`` / ``force_rms``: force transmission in held contact: mean of the hand's
  normal force on the master's tip (J_m^-T tau_h, x) over the mean of kf times the
  normal wall force T2 earlier, and the RMS of their difference (N);
- ``f_e_error_onset`` / ``f_e_error_held``: RMS of |f_e - f̂_e| of the tip forces (N) over
  the contact-onset and the held-contact windows;
- ``f_e_rms_error``: RMS of |tau_e - taû_e| (joint torques, N·m) over the run,
  ``f_e_rms_error_contact`` over the samples in contact; ``f_h_rms_error``: RMS of
  |tau_h - taû_h| (N·m) over the run;
- ``peak_s_m`` / ``peak_s_s``: max |s| over joints after the reaching time (NaN without
  sliding variables);
- ``phases``: per phase window (:data:`WINDOWS`), its intervals and length (s), the task
  tracking RMS (free motion, m), the contact share, the mean normal force (N) and the
  tip-force estimation RMS error (N) (contact onset and held contact).

:meth:`ArmMetrics.columns` names them as the documents' CSVs do, the names of the 1-DOF
report's columns where the meaning is the same, with the arm's units.

:class:`ArmMetricsAccumulator` takes them a block of :data:`BLOCK` steps at a time (the
phase windows streamed by :class:`teleop_runs.window_stream.WindowStream`: sums, maxima, the
last max(d1, d2) rows of the delayed signals and the samples of [first contact, t_fall)),
so the launcher's read-back and ``teleop-bag metrics`` of an arm bag need bounded memory;
:func:`whole_run_arm_metrics` is the same from the whole arrays and
:func:`teleop_runs.phases.phase_windows`, the reference it is tested against
(test/test_arm_metrics.py).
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
from teleop_runs.criteria import CRITERIA, HeldContactWords
from teleop_runs.metrics.held import held_numbers
from teleop_runs.phases import Hold, PathTimes, Windows, phase_windows
from teleop_runs.metrics.residuals import delayed
from teleop_runs.window_stream import Delay, SumSq, WindowStream, rms

NAN = float("nan")
WINDOWS = ("free_motion", "contact_onset", "held_contact", "release")
# field -> the documents' column name (the 1-DOF report's where the meaning is the same)
COLUMNS = {
    "tracking_rms": "tracking_rms_free_motion_rad",
    "task_tracking_rms": "task_tracking_rms_free_motion_m",
    "peak_penetration": "peak_penetration_m", "first_contact": "first_contact_s",
    "settling_time": "settling_time_s", "bounces": "impact_bounces",
    "contact_onsets": "contact_onsets", "hold_force_mean": "held_force_mean_N",
    "hold_force_std": "held_force_std_N", "hold_contact_fraction": "held_contact_fraction",
    "force_ratio": "force_ratio", "force_rms": "force_rms_error_N",
    "f_e_error_onset": "f_e_error_onset_N", "f_e_error_held": "f_e_error_held_N",
    "f_e_rms_error": "f_e_rms_error_Nm", "f_e_rms_error_contact": "f_e_rms_error_contact_Nm",
    "f_h_rms_error": "f_h_rms_error_Nm", "peak_s_m": "peak_s_m_radps",
    "peak_s_s": "peak_s_s_radps", "diverged": "diverged"}


def joint_matrix(cols: Mapping[str, np.ndarray], name: str, joints) -> np.ndarray:
    """The per-joint columns of ``name`` as one (steps × n) array."""
    return np.stack([np.asarray(cols[joint_field(name, j)]) for j in joints], axis=1)


@dataclass(frozen=True)
class ArmMetrics(HeldContactWords):
    tracking_rms: float
    task_tracking_rms: float
    peak_penetration: float
    first_contact: float
    settling_time: float
    bounces: int
    contact_onsets: int
    hold_force_mean: float
    hold_force_std: float
    hold_contact_fraction: float
    force_ratio: float
    force_rms: float
    f_e_error_onset: float
    f_e_error_held: float
    f_e_rms_error: float
    f_e_rms_error_contact: float
    f_h_rms_error: float
    peak_s_m: float
    peak_s_s: float
    diverged: bool
    phases: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        return nan_to_none(asdict(self))

    def columns(self) -> dict:
        """The metrics by the documents' column names (:data:`COLUMNS`)."""
        return {name: getattr(self, f) for f, name in COLUMNS.items()}


    def summary(self) -> str:
        if not self.contact:
            contact = "no contact"
        elif self.hold_force_mean == self.hold_force_mean:
            settled = (f"settled {self.settling_time:.2f} s after contact at "
                       f"{self.first_contact:.2f} s" if self.settling_time == self.settling_time
                       else f"never settled after contact at {self.first_contact:.2f} s")
            contact = (f"held contact force {self.hold_force_mean:.3f} ± "
                       f"{self.hold_force_std:.3f} N ({settled}, {self.bounces} bounce(s)), "
                       f"hand/wall {self.force_ratio:.4f}")
        else:
            contact = f"contact at {self.first_contact:.2f} s, no held-contact window"
        tip = (f" (contact {self.f_e_rms_error_contact:.4f} N·m; tip force, onset "
               f"{self.f_e_error_onset:.3f} N, held {self.f_e_error_held:.3f} N)"
               if self.contact else "")
        return (f"tracking RMS (free motion) {self.tracking_rms:.3g} rad, tips "
                f"{self.task_tracking_rms * 1e3:.3g} mm | peak penetration "
                f"{self.peak_penetration * 1e3:.3f} mm | {contact} | RMS error "
                f"tau_e {self.f_e_rms_error:.4f} N·m{tip}, tau_h {self.f_h_rms_error:.4f} N·m"
                + (f" | peak |s| m {self.peak_s_m:.4f}, s {self.peak_s_s:.4f}"
                   if self.peak_s_m == self.peak_s_m else "")
                + (" | DIVERGED" if self.diverged else ""))


def tip_forces(cols: Mapping[str, np.ndarray], scenario) -> tuple[np.ndarray, np.ndarray]:
    """(true, estimated) tip forces of the slave (steps × 2, N): J_s^-T tau_e, J_s^-T taû_e."""
    joints = arm_scenario.joints(scenario)
    arm = arm_scenario.arm_params(scenario, "slave")
    q = joint_matrix(cols, "x_s", joints)
    return (task_forces(arm, q, joint_matrix(cols, "f_e", joints)),
            task_forces(arm, q, joint_matrix(cols, "f_e_hat", joints)))


def hand_forces(cols: Mapping[str, np.ndarray], scenario) -> np.ndarray:
    """The hand's force on the master's tip (steps × 2, N): J_m^-T tau_h."""
    joints = arm_scenario.joints(scenario)
    return task_forces(arm_scenario.arm_params(scenario, "master"),
                       joint_matrix(cols, "x_m", joints), joint_matrix(cols, "f_h", joints))


def _held(t: np.ndarray, f_n: np.ndarray, err2: np.ndarray, hand: np.ndarray,
          wall_t: np.ndarray, hold: Hold, first: float) -> dict:
    """The onset and hold numbers from the samples of [first contact, hold end) (times,
    normal force, squared tip-force error, hand force and kf × wall force T2 earlier:
    :func:`teleop_runs.metrics.held.held_numbers`) and each window's contact share and
    mean force."""
    h = held_numbers(t, f_n, err2, hand, wall_t, hold, first)
    onset = f_n[t < hold.held_start]
    return {**h, "phase": {
        "contact_onset": {"contact_share": float(np.mean(onset > 0.0)) if len(onset) else NAN,
                          "force_mean": float(np.mean(onset)) if len(onset) else NAN},
        "held_contact": {"contact_share": h["hold_contact_fraction"],
                         "force_mean": h["hold_force_mean"]}}}


def _phases(w: Windows, h: dict, task_free: float) -> dict:
    """The per-window table: intervals, length, and the numbers each window has."""
    out = {}
    for name in WINDOWS:
        d = w.duration(name)
        row = {"intervals": [list(iv) for iv in w.intervals(name)], "duration": d,
               "task_tracking_rms": NAN, "contact_share": NAN, "force_mean": NAN,
               "force_rms_error": NAN}
        if name == "free_motion":
            row.update(task_tracking_rms=task_free, contact_share=0.0 if d > 0 else NAN)
        elif name in ("contact_onset", "held_contact"):
            row.update(h.get("phase", {}).get(name, {}))
            row["force_rms_error"] = h.get("f_e_error_onset" if name == "contact_onset"
                                           else "f_e_error_held", NAN)
        out[name] = row
    return out


HELD = ("settling_time", "bounces", "contact_onsets", "hold_force_mean", "hold_force_std",
        "hold_contact_fraction", "force_ratio", "force_rms", "f_e_error_onset",
        "f_e_error_held")
EMPTY = {k: (0 if k in ("bounces", "contact_onsets") else NAN) for k in HELD}


def _metrics(w: Windows, h: dict, **rest) -> ArmMetrics:
    h = h or EMPTY
    return ArmMetrics(first_contact=w.first_contact, **{k: h[k] for k in HELD},
                      phases=_phases(w, h, rest["task_tracking_rms"]), **rest)


def whole_run_arm_metrics(cols: Mapping[str, np.ndarray], scenario,
                          diverged: bool = False) -> ArmMetrics:
    """The metrics from the whole run's arrays and :func:`teleop_runs.phases.phase_windows`
    (the reference the block-streamed :class:`ArmMetricsAccumulator` is tested against:
    equal to rounding)."""
    joints = arm_scenario.joints(scenario)
    t = np.asarray(cols["t"], float)
    d1, kp = scenario.d1, scenario.kp
    q_s, q_m = joint_matrix(cols, "x_s", joints), joint_matrix(cols, "x_m", joints)
    p_s = np.stack([cols["p_s_x"], cols["p_s_y"]], axis=1)
    p_m = np.stack([cols["p_m_x"], cols["p_m_y"]], axis=1)
    f_true, f_est = tip_forces(cols, scenario)
    f_n = f_true[:, 0]
    contact = f_n > 0.0
    w = phase_windows(t, f_n, PathTimes.of(scenario))
    free = w.mask("free_motion", t) & (np.arange(len(t)) >= d1)
    tau_e, tau_e_hat = joint_matrix(cols, "f_e", joints), joint_matrix(cols, "f_e_hat", joints)
    wall = arm_scenario.wall_spec(scenario)
    after = t > CRITERIA.reaching_time

    def peak(name: str) -> float:
        if joint_field(name, joints[0]) not in cols:
            return NAN
        return float(np.max(np.abs(joint_matrix(cols, name, joints)[after]), initial=0.0))

    h: dict = {}
    if w.contact:
        seg = (t >= w.first_contact) & (t < w.hold_end)
        err2 = np.sum(np.square(f_true - f_est), axis=1)
        h = _held(t[seg], f_n[seg], err2[seg], hand_forces(cols, scenario)[seg, 0],
                  scenario.kf * delayed(f_n, scenario.d2)[seg], w.hold, w.first_contact)
    return _metrics(
        w, h, tracking_rms=rms((q_s - kp * delayed(q_m, d1))[free]),
        task_tracking_rms=rms((p_s - delayed(p_m, d1))[free]),
        peak_penetration=float(max(0.0, np.max(p_s[:, 0] + wall.radius - wall.x_w)))
        if len(t) else 0.0,
        f_e_rms_error=rms(tau_e - tau_e_hat),
        f_e_rms_error_contact=rms((tau_e - tau_e_hat)[contact]),
        f_h_rms_error=rms(joint_matrix(cols, "f_h", joints)
                          - joint_matrix(cols, "f_h_hat", joints)),
        peak_s_m=peak("s_m"), peak_s_s=peak("s_s"), diverged=diverged)


BLOCK = 65536        # steps per block (teleop_runs.metrics.one_dof.BLOCK)
KEPT = ("err2", "hand", "wall_t")    # kept over [first contact, t_fall), with t and f_n


class ArmMetricsAccumulator:
    """The :class:`ArmMetrics` of a run fed in step order, a piece at a time: the API of
    teleop_runs.metrics.one_dof.MetricsAccumulator.

    Sums, counts and maxima are taken over blocks of ``block`` steps, whatever the pieces
    fed; the phase windows are streamed (:class:`teleop_runs.window_stream.WindowStream`),
    so memory is one block, the last max(d1, d2) steps of the delayed signals and the five
    columns of [first contact, t_fall), whatever the run's length;
    :func:`teleop_runs.kinds.compute_metrics` is this accumulator fed the whole run.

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
        self.d1, self.kp, self.kf = scenario.d1, scenario.kp, scenario.kf
        self.arm = arm_scenario.arm_params(scenario, "slave")
        self.master = arm_scenario.arm_params(scenario, "master")
        self.wall = arm_scenario.wall_spec(scenario)
        self.steps = 0
        self._queue = BlockQueue()
        self._late = Delay(scenario.d1)        # [q_m, p_m] T1 earlier
        self._wall = Delay(scenario.d2)        # the normal force T2 earlier
        self._sq = {k: SumSq() for k in ("tau_e", "tau_e_c", "f_h")}
        self._pen: float | None = None
        self._peak: dict[str, float] | None = None
        self._windows = WindowStream(PathTimes.of(scenario), ("q", "p"), KEPT,
                                     lambda seg, hold, first: _held(
                                         seg["t"], seg["f"], *(seg[k] for k in KEPT), hold,
                                         first))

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

    def _block(self, b: dict[str, np.ndarray]) -> None:
        jm = lambda name: joint_matrix(b, name, self.joints)   # noqa: E731
        t, nj = b["t"], len(self.joints)
        q_s, q_m = jm("x_s"), jm("x_m")
        p_s = np.stack([b["p_s_x"], b["p_s_y"]], axis=1)
        late = self._late(np.concatenate([q_m, np.stack([b["p_m_x"], b["p_m_y"]], axis=1)],
                                         axis=1))
        tau_e, tau_e_hat = jm("f_e"), jm("f_e_hat")
        f_true = task_forces(self.arm, q_s, tau_e)
        f_n = f_true[:, 0]
        err2 = np.sum(np.square(f_true - task_forces(self.arm, q_s, tau_e_hat)), axis=1)
        self._sq["tau_e"].add(tau_e - tau_e_hat)
        self._sq["tau_e_c"].add((tau_e - tau_e_hat)[f_n > 0.0])
        self._sq["f_h"].add(jm("f_h") - jm("f_h_hat"))
        pen = float(np.max(p_s[:, 0] + self.wall.radius - self.wall.x_w))
        self._pen = pen if self._pen is None else max(self._pen, pen)
        after = t > CRITERIA.reaching_time
        for s in self._peak:
            self._peak[s] = max(self._peak[s], float(np.max(np.abs(jm(s)[after]), initial=0.0)))
        valid = np.arange(self.steps, self.steps + len(t)) >= self.d1
        self._windows.block(
            t, f_n, {"q": q_s - self.kp * late[:, :nj], "p": p_s - late[:, nj:]}, valid,
            {"err2": err2, "hand": task_forces(self.master, q_m, jm("f_h"))[:, 0],
             "wall_t": self.kf * self._wall(f_n)})
        self.steps += len(t)

    def result(self, diverged: bool = False) -> ArmMetrics:
        """The metrics of everything added so far (ValueError if nothing was)."""
        if self._queue.n:
            self._block(self._queue.take(self._queue.n))
        if not self.steps:
            raise ValueError("no steps to compute metrics of")
        w = self._windows
        w.finish()
        sq = self._sq
        return _metrics(
            w.windows(), w.held or {}, tracking_rms=w.free_rms("q"),
            task_tracking_rms=w.free_rms("p"), peak_penetration=max(0.0, self._pen),
            f_e_rms_error=sq["tau_e"].rms, f_e_rms_error_contact=sq["tau_e_c"].rms,
            f_h_rms_error=sq["f_h"].rms, peak_s_m=self._peak.get("s_m", NAN),
            peak_s_s=self._peak.get("s_s", NAN), diverged=diverged)


def nan_to_none(d):
    """JSON-friendly: NaN -> None, recursively."""
    if isinstance(d, dict):
        return {k: nan_to_none(v) for k, v in d.items()}
    return None if isinstance(d, float) and math.isnan(d) else d
