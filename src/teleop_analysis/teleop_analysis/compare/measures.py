"""The comparison's metrics of one run, from its combined columns (pure numpy).

Phase windows are :func:`teleop_runs.phases.phase_windows` (free motion, contact onset,
held contact, release) and every threshold is :data:`teleop_runs.criteria.CRITERIA`; the
final rest [t_fall + fall_time, end] is the window of the drift. Units: rad, N·m, J, s.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from collections.abc import Mapping

import numpy as np

from teleop_runs.criteria import CRITERIA
from teleop_runs.kinds import compute_metrics
from teleop_runs.metrics.one_dof import Metrics
from teleop_runs.metrics.residuals import delayed, impedance_residuals
from teleop_runs.phases import PathTimes, Windows, phase_windows

PASSIVE_TOL = 1e-6         # J: min network energy >= -this counts as no deficit


def windows(cols: Mapping[str, np.ndarray], scenario) -> Windows:
    """The run's phase windows (teleop_runs.phases)."""
    return phase_windows(cols["t"], cols["f_e"], PathTimes.of(scenario))


def displayed_force(cols: Mapping[str, np.ndarray], scenario) -> np.ndarray:
    """The force the master's controller feeds back to the operator (N·m, the sign of f_e):
    f_disp where the controller records it (wave, tdpa), minus the master's coupling torque
    (pd), kf f̂_e^T for the paper's laws (what the master's target displays)."""
    if "f_disp" in cols:
        return np.asarray(cols["f_disp"])
    if "coupling_m" in cols:
        return -np.asarray(cols["coupling_m"])
    return scenario.kf * np.asarray(cols["f_e_hat_T"])


def network_energy(cols: Mapping[str, np.ndarray]) -> np.ndarray:
    """E(k): energy absorbed up to step k by everything between the two robots' actuators
    (both controllers and the channel), exact for the held torques:
    E(k) = -Σ_{j<k} (τ_m[j] (x_m[j+1] - x_m[j]) + τ_s[j] (x_s[j+1] - x_s[j])) (J).
    A passive teleoperator keeps E >= 0 at all times (zero initial storage)."""
    tm, ts = np.asarray(cols["tau_m"]), np.asarray(cols["tau_s"])
    dm, ds = np.diff(np.asarray(cols["x_m"])), np.diff(np.asarray(cols["x_s"]))
    inc = -(tm[:-1] * dm + ts[:-1] * ds)
    return np.concatenate([[0.0], np.cumsum(inc)])


def own_energy_margin(cols: Mapping[str, np.ndarray]) -> float:
    """The scheme's own accounting, min over the run (J): the wave channel's stored energy
    (waves in - waves out) for wave, the lower of the two passivity observers for tdpa;
    NaN for the others."""
    if "e_sent_m" in cols:
        stored = (np.asarray(cols["e_sent_m"]) + np.asarray(cols["e_sent_s"])
                  - np.asarray(cols["e_recv_m"]) - np.asarray(cols["e_recv_s"]))
        return float(stored.min())
    if "e_obs_m" in cols:
        return float(min(np.min(cols["e_obs_m"]), np.min(cols["e_obs_s"])))
    return float("nan")


@dataclass(frozen=True)
class PassivityActivity:
    """TDPA's passivity controllers (PCs) in one window, from their telemetry
    (teleop_control.tdpa); every field NaN for a controller without them."""

    energy_m: float        # J, dissipated by the master's PC (rise of its e_pc)
    energy_s: float        # J, dissipated by the slave's PC
    active_m: float        # share of the window's samples with α > 0
    active_s: float        # share with β > 0
    force_m: float         # N·m, mean of the master PC's term α v_m in the displayed force
    received_m: float      # N·m, mean of the displayed force before it, f_disp − α v_m


def passivity_activity(cols: Mapping[str, np.ndarray], window: np.ndarray
                       ) -> PassivityActivity:
    """:class:`PassivityActivity` over ``window`` (a bool mask over the samples): the
    displayed force is F_md = F_s^T + α v_m (teleop_control.tdpa_core.impedance_pc), so
    ``received_m + force_m`` is the mean displayed force exactly."""
    nan = float("nan")
    if "e_pc_m" not in cols or not np.any(window):
        return PassivityActivity(nan, nan, nan, nan, nan, nan)
    idx = np.flatnonzero(window)
    i, j = idx[0], idx[-1]

    def rise(c: str) -> float:
        e = np.asarray(cols[c])
        return float(e[j] - (e[i - 1] if i > 0 else 0.0))
    alpha, beta = np.asarray(cols["alpha"])[idx], np.asarray(cols["beta"])[idx]
    term = alpha * np.asarray(cols["v_m"])[idx]
    return PassivityActivity(rise("e_pc_m"), rise("e_pc_s"), float(np.mean(alpha > 0)),
                             float(np.mean(beta > 0)), float(np.mean(term)),
                             float(np.mean(np.asarray(cols["f_disp"])[idx] - term)))


def _rms(x: np.ndarray) -> float:
    x = x[np.isfinite(x)]
    return float(np.sqrt(np.mean(np.square(x)))) if x.size else float("nan")


def _mean(x: np.ndarray) -> float:
    return float(np.mean(x)) if x.size else float("nan")


def target_residuals(cols: Mapping[str, np.ndarray], scenario, controller: str
                     ) -> tuple[float, float]:
    """RMS over the run (N·m) of the paper's target residuals I_m, I_s
    (:func:`teleop_runs.metrics.residuals.impedance_residuals`), for the controllers that
    have them (impedance, smc); (NaN, NaN) for the others (no target impedance)."""
    if controller not in ("impedance", "smc"):
        return float("nan"), float("nan")
    i_m, i_s = impedance_residuals(cols, scenario)
    return _rms(i_m), _rms(i_s)


@dataclass
class RunMeasures:
    """Everything the comparison reports for one run: ``metrics`` (the shared metrics of
    every document, :class:`teleop_runs.metrics.one_dof.Metrics`), the comparison's own
    figures, and the shared ones again under the short names its tables use
    (:data:`SHARED_ALIASES`; the CSV writes only ``metrics.columns()`` for them)."""

    metrics: Metrics               # the one accumulator's metrics of this run
    tracking_rms: float            # rad, free motion: x_s - kp x_m(t - T1)
    onsets: int                    # contact onsets before the path withdraws
    bounces: int                   # impact bounces: onsets after the first in the onset phase
    onset_time: float              # s, first contact
    settling_time: float           # s after the onset (NaN: never settles)
    peak_penetration: float        # rad
    hold_force_mean: float         # N·m, held-contact window
    hold_force_std: float          # N·m
    held_contact_fraction: float   # of the held-contact window
    held_force_cv: float           # std/mean of f_e in the held-contact window
    force_error_rms: float         # N·m, held: f_h - kf f_e(t - T2) (what the hand feels)
    force_ratio: float             # mean f_h / mean kf f_e(t - T2) over the held window
    f_e_error_onset: float         # N·m, RMS(f_e - f̂_e) in the contact-onset window
    f_e_error_held: float          # N·m, RMS(f_e - f̂_e) in the held-contact window
    display_error_rms: float       # N·m, held: displayed force - kf f_e(t - T2)
    hold_offset: float             # rad, held: mean(x_m - x_s / kp)
    drift: float                   # rad, final rest: mean(x_m - x_s / kp)
    residual_m: float              # N·m, master target (paper's laws only)
    residual_s: float              # N·m, slave target
    energy_min: float              # J, min of the network energy (<0: a deficit)
    energy_final: float            # J
    own_margin: float              # J, the scheme's own accounting (wave, tdpa)
    pc_energy_held_m: float        # J, tdpa: dissipated by the master's PC in held contact
    pc_energy_held_s: float        # J, tdpa: dissipated by the slave's PC in held contact
    pc_active_held_m: float        # tdpa: share of the held window with α > 0
    pc_active_held_s: float        # tdpa: share of the held window with β > 0
    pc_force_held_m: float         # N·m, tdpa: mean master PC term α v_m, held contact
    pc_received_held_m: float      # N·m, tdpa: mean displayed force before it (F_s^T)
    diverged: bool
    failure: str                   # "" or diverged / no contact / contact oscillation

    def as_dict(self) -> dict:
        return asdict(self)

    def columns(self) -> dict:
        """The CSV row: the shared metrics under their document names, then the
        comparison's own figures."""
        own = {f.name: getattr(self, f.name) for f in fields(self)
               if f.name != "metrics" and f.name not in SHARED_ALIASES}
        return {**self.metrics.columns(), **own}


# RunMeasures' short names of the shared metrics (values straight from ``metrics``)
SHARED_ALIASES = ("tracking_rms", "onsets", "bounces", "onset_time", "settling_time",
                  "peak_penetration", "hold_force_mean", "hold_force_std",
                  "held_contact_fraction", "force_error_rms", "force_ratio",
                  "f_e_error_onset", "f_e_error_held", "diverged")


def failure_mode(cols: Mapping[str, np.ndarray], scenario, diverged: bool,
                 metrics: Metrics | None = None) -> str:
    """The verdict of one run (teleop_runs.criteria): "diverged" (the watchdog, or a
    position beyond ``x_bound``), else the metrics' ``held_contact_failure`` ("no
    contact", "contact lost", "contact oscillation"), "" if it passes. ``metrics``: the
    run's :func:`teleop_runs.kinds.compute_metrics`, computed here when not given."""
    x = np.concatenate([np.abs(cols["x_m"]), np.abs(cols["x_s"])])
    if diverged or not np.all(np.isfinite(x)) or x.max() > CRITERIA.x_bound:
        return "diverged"
    if metrics is None:
        metrics = compute_metrics(cols, scenario, diverged=diverged)
    return metrics.held_contact_failure


def measure(cols: Mapping[str, np.ndarray], scenario, controller: str,
            diverged: bool = False) -> RunMeasures:
    base = compute_metrics(cols, scenario, diverged=diverged)
    t, f_e = np.asarray(cols["t"]), np.asarray(cols["f_e"])
    x_m, x_s = np.asarray(cols["x_m"]), np.asarray(cols["x_s"])
    w = windows(cols, scenario)
    held = w.mask("held_contact", t)
    rest = t >= scenario.path.t_fall + scenario.path.fall_time
    fe_T = scenario.kf * delayed(f_e, scenario.d2)
    disp = displayed_force(cols, scenario)
    e = network_energy(cols)
    r_m, r_s = target_residuals(cols, scenario, controller)
    pc = passivity_activity(cols, held)
    kp = scenario.kp
    return RunMeasures(
        metrics=base, tracking_rms=base.tracking_rms, onsets=base.contact_onsets,
        bounces=base.bounces,
        onset_time=base.first_contact, settling_time=base.settling_time,
        peak_penetration=base.peak_penetration, hold_force_mean=base.hold_force_mean,
        hold_force_std=base.hold_force_std, held_contact_fraction=base.hold_contact_fraction,
        held_force_cv=(base.hold_force_std / base.hold_force_mean
                       if base.hold_force_mean > 0 else float("nan")),
        force_error_rms=base.force_rms, force_ratio=base.force_ratio,
        f_e_error_onset=base.f_e_error_onset, f_e_error_held=base.f_e_error_held,
        display_error_rms=_rms((disp - fe_T)[held]),
        hold_offset=_mean((x_m - x_s / kp)[held]),
        drift=_mean((x_m - x_s / kp)[rest]),
        residual_m=r_m, residual_s=r_s,
        energy_min=float(e.min()), energy_final=float(e[-1]),
        own_margin=own_energy_margin(cols), pc_energy_held_m=pc.energy_m,
        pc_energy_held_s=pc.energy_s, pc_active_held_m=pc.active_m,
        pc_active_held_s=pc.active_s, pc_force_held_m=pc.force_m,
        pc_received_held_m=pc.received_m, diverged=diverged,
        failure=failure_mode(cols, scenario, diverged, base))
