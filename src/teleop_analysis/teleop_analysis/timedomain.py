"""Time-domain cross-checks of the absolute-stability analysis.

Two tools:

* :func:`sinusoid_response` — the linear two-port in the time domain: the master's velocity
  or the environment force imposed as a sinusoid, everything else stepped with the project's
  own control laws (``teleop_control.paper``), observers
  (``teleop_plants.observer``) and plant integrator (``teleop_plants.plant.rk4_step``) at a
  fine step h, the channel as sample buffers, the sliding term as its boundary-layer gain
  K_g/φ.  A least-squares fit of gain and phase over whole periods gives H(jω) measured,
  to compare with :func:`teleop_analysis.hybrid.hybrid_derived` (which never runs this code).
* :func:`crosscheck` — the closed loop with passive terminations (the operator's
  spring-damper, the unilateral wall) run by the existing reference simulator
  (``teleop_runs.sim.run_reference``, nonlinear: saturated sliding term, wall contact) for
  configurations on both sides of the Llewellyn boundary, recording whether it stays
  bounded.  Absolute stability is sufficient, not necessary: a configuration that is not
  certified may well run stably; a certified one that diverges would be a bug or a finding.

``python -m teleop_analysis.timedomain`` runs the cross-check table of docs/stability.md.
"""
from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field
from typing import Any
from collections.abc import Sequence

import numpy as np

from teleop_runs.criteria import CRITERIA

from teleop_control import registry
from teleop_control.paper import (master_impedance_torque, master_sliding_rate,
                                  master_sliding_variable, slave_impedance_torque,
                                  slave_sliding_rate, slave_sliding_variable, tracking_error)
from teleop_plants.laws import ImpedanceParams, NominalModel, target_acceleration
from teleop_plants.observer import (MASTER_SIGN, SLAVE_SIGN, ObserverParams, observer_estimate,
                                    observer_init, observer_update)
from teleop_plants.plant import PlantParams, PlantState, rk4_step
from teleop_scenario.cli import ArgumentParser, add_scenario_arguments, command

from .cases import heaviest_case, reference_case
from .hybrid import LoopModel


# ---- the linear two-port, sinusoid in, gain and phase out ------------------------------------
def _side_params(side, sign):
    return (PlantParams(m=side.m, c=side.c), NominalModel(m_hat=side.m_hat, c_hat=side.c_hat),
            ObserverParams(gain=side.L, m_hat=side.obs_m_hat, c_hat=side.obs_c_hat, sign=sign),
            ImpedanceParams(m_bar=side.m_bar, c_bar=side.c_bar, k_bar=side.k_bar))


def _steps(T: float, h: float) -> int:
    d = T / h
    n = int(round(d))
    if abs(d - n) > 1e-6 * max(1.0, d):
        raise ValueError(f"delay {T!r} s is not a whole number of steps h = {h!r} s")
    return n


def simulate_two_port(model: LoopModel, omega: np.ndarray, v_amp: np.ndarray,
                      f_amp: np.ndarray, h: float, duration: float) -> dict[str, np.ndarray]:
    """Step the linear loop for a batch of runs; run i imposes v_m = v_amp[i] cos(ω_i t) and
    f_e = f_amp[i] cos(ω_i t).  Returns time series (steps, batch) of F_h and −v_s.

    Sampled-data order as in the stations: per step the master samples, estimates, computes
    τ_m, sends (x_m, v_m, f̂_h, f̂_e^T); the slave uses the master sample D1 steps old and
    its own f̂_e delayed D2 (and, through the echo, D1 + D2) steps.
    """
    omega = np.asarray(omega, float)
    v_amp, f_amp = np.asarray(v_amp, float), np.asarray(f_amp, float)
    n = int(round(duration / h))
    d1, d2 = _steps(model.T1, h), _steps(model.T2, h)
    if d1 < 1 or d2 < 1:
        raise ValueError("a sampled channel delays at least one step: need T1, T2 >= h")
    pm, nm, om, im = _side_params(model.master, MASTER_SIGN)
    ps, ns, os_, is_ = _side_params(model.slave, SLAVE_SIGN)
    kp, kf = model.kp, model.kf
    g_m = model.master.k_g / model.master.phi if model.smc else 0.0
    g_s = model.slave.k_g / model.slave.phi if model.smc else 0.0
    batch = omega.shape
    zero = np.zeros(batch)
    # histories (also the channel buffers)
    hist_fe = np.zeros((n,) + batch)           # slave's f̂_e[k]
    hist_m = np.zeros((n, 4) + batch)          # master sample: x_m, v_m, f̂_h, f̂_e^T
    out_fh = np.zeros((n,) + batch)
    out_vs = np.zeros((n,) + batch)
    v_m0 = v_amp.copy()
    zm = observer_init(om, v_m0)
    zs = observer_init(os_, zero)
    j_m, j_s = zero.copy(), zero.copy()
    slave = PlantState(x=zero.copy(), v=zero.copy())
    v_tilde0 = zero.copy()

    def env(t, x, v):            # -f_e on the slave plant
        return -f_amp * np.cos(omega * t)

    for k in range(n):
        t = k * h
        # master, motion imposed
        wt = omega * t
        x_m = v_amp * np.sin(wt) / omega
        v_m = v_amp * np.cos(wt)
        a_m = -v_amp * omega * np.sin(wt)
        fe_T = hist_fe[k - d2] if k >= d2 else zero
        fh_hat = observer_estimate(om, zm, v_m)
        s_m = master_sliding_variable(im, v_m, v_m0, j_m)
        tau_m = master_impedance_torque(nm, im, kf, x_m, v_m, fh_hat, fe_T) - g_m * s_m
        out_fh[k] = pm.m * a_m + pm.c * v_m - tau_m      # the force that imposes the motion
        hist_m[k, 0], hist_m[k, 1], hist_m[k, 2], hist_m[k, 3] = x_m, v_m, fh_hat, fe_T
        zm = observer_update(om, zm, h, v_m, tau_m)
        j_m = j_m + h * master_sliding_rate(im, kf, x_m, v_m, fh_hat, fe_T)
        # slave
        rx = hist_m[k - d1] if k >= d1 else np.zeros((4,) + batch)
        x_s, v_s = slave.x, slave.v
        fe_hat = observer_estimate(os_, zs, v_s)
        x_t, v_t = tracking_error(kp, x_s, v_s, rx[0], rx[1])
        a_mT = target_acceleration(im, kf, rx[0], rx[1], rx[2], rx[3])
        s_s = slave_sliding_variable(is_, v_t, v_tilde0, j_s)
        tau_s = slave_impedance_torque(ns, is_, kp, v_s, x_t, v_t, a_mT, fe_hat) - g_s * s_s
        out_vs[k] = -v_s
        hist_fe[k] = fe_hat
        zs = observer_update(os_, zs, h, v_s, tau_s)
        j_s = j_s + h * slave_sliding_rate(is_, x_t, v_t, fe_hat)
        slave = rk4_step(ps, slave, t, h, tau_s, env)
    return {"t": np.arange(n) * h, "F_h": out_fh, "minus_v_s": out_vs}


def fit_phasor(t: np.ndarray, y: np.ndarray, omega: float, t_from: float) -> complex:
    """Y with y ≈ Re(Y e^{jωt}) + const over whole periods after t_from (least squares)."""
    period = 2 * math.pi / omega
    t_end = t[-1]
    periods = max(1, int((t_end - t_from) / period))
    sel = t >= t_end - periods * period
    tt = t[sel]
    X = np.column_stack([np.cos(omega * tt), np.sin(omega * tt), np.ones_like(tt)])
    (a, b, _), *_ = np.linalg.lstsq(X, y[sel], rcond=None)
    return complex(a, -b)


def sinusoid_response(model: LoopModel, omegas: Sequence[float], *, h: float = 5e-5,
                      settle: float = 1.5, periods: int = 2) -> np.ndarray:
    """H(jω) measured in the time domain, (n, 2, 2): V_m imposed (column 0), F_e (column 1).

    ``h`` must divide T1 and T2.  Each run lasts ``settle`` s plus ``periods`` periods of the
    slowest frequency; the fit uses whole periods after ``settle``.
    """
    w = np.asarray(omegas, float)
    nw = w.size
    omega = np.concatenate([w, w])
    v_amp = np.concatenate([np.ones(nw), np.zeros(nw)])
    f_amp = np.concatenate([np.zeros(nw), np.ones(nw)])
    duration = settle + periods * 2 * math.pi / w.min()
    sim = simulate_two_port(model, omega, v_amp, f_amp, h, duration)
    H = np.empty((nw, 2, 2), complex)
    for i in range(nw):
        for col, j in ((0, i), (1, nw + i)):
            H[i, 0, col] = fit_phasor(sim["t"], sim["F_h"][:, j], w[i], settle)
            H[i, 1, col] = fit_phasor(sim["t"], sim["minus_v_s"][:, j], w[i], settle)
    return H


# ---- the terminated loop: reference simulator, both sides of the boundary -----------------
@dataclass
class CrossCheckRow:
    label: str
    controller: str
    case: str
    extra: dict[str, Any]
    round_trip: float              # s
    certified: bool                # derived form, default band
    eta_min: float
    printed_certified: bool
    bounded: bool
    diverged_at: float | None      # s
    max_abs_x: float               # rad, max over master and slave
    max_abs_v: float               # rad/s
    wall_clock: float = field(default=0.0, repr=False)


V_BOUND = 100.0    # rad/s


def _file_cases(config: str | None) -> dict[str, dict[str, float]]:
    """The scenario file's ``cases`` (the single source of their names)."""
    from .stability_cli import ScenarioSource
    return dict(ScenarioSource(config).raw()["cases"])


def default_configs(config: str | None = None) -> list[tuple[str, str, str, dict[str, Any]]]:
    """(label, controller, case, extra keys) on both sides of the boundary; the cases are
    the scenario file's (``reference``: the exact model, ``heavy``: the largest over-estimate
    of the slave's model)."""
    cases = _file_cases(config)
    ref, heavy = reference_case(cases), heaviest_case(cases)
    rows: list[tuple[str, str, str, dict[str, Any]]] = []
    for ctl in [n for n in registry.names() if registry.get(n).linear]:
        for case in cases:
            for T in (0.002, 0.1, 0.4):
                rows.append((f"Table 1, {ctl}", ctl, case, {"channel.T1": T / 2,
                                                            "channel.T2": T / 2}))
    tuned = {"master.observer.gain": 2.0, "slave.observer.gain": 2.0,
             "slave.impedance.k_bar": 2.0}
    for case in cases:
        for T in ((0.002, 0.1, 0.15, 0.2, 0.4, 1.0) if case == ref
                  else (0.002, 0.1, 0.3, 0.4, 1.0)):
            rows.append(("L = 2, k̄s = 2, impedance", "impedance", case,
                         dict(tuned, **{"channel.T1": T / 2, "channel.T2": T / 2})))
    for kf in (0.1, 0.3):
        for T in (0.002, 0.1, 0.4):
            rows.append((f"L = 4, kf = {kf:g}, impedance", "impedance", ref,
                         {"master.observer.gain": 4.0, "slave.observer.gain": 4.0,
                          "scale.kf": kf, "channel.T1": T / 2, "channel.T2": T / 2}))
    for T in (0.05, 0.1):           # det A gains RHP zeros between these two delays
        rows.append(("Table 1, impedance, kf = 4.5", "impedance", heavy,
                     {"scale.kf": 4.5, "channel.T1": T / 2, "channel.T2": T / 2}))
    for T in (0.1, 0.4):
        rows.append(("Table 1, smc, kf = 3", "smc", ref,
                     {"scale.kf": 3.0, "channel.T1": T / 2, "channel.T2": T / 2}))
    # other passive terminations: a stiff, lightly damped hand; a stiffer, undamped wall
    terminations = {"stiff hand": {"operator.k_h": 500.0, "operator.b_h": 0.5},
                    "stiff wall": {"wall.k_w": 1e4, "wall.b_w": 0.0},
                    "both": {"operator.k_h": 500.0, "operator.b_h": 0.5, "wall.k_w": 1e4,
                             "wall.b_w": 0.0}}
    families = [("L = 2, k̄s = 2, impedance", "impedance", dict(tuned)),
                ("L = 4, kf = 0.1, impedance", "impedance",
                 {"master.observer.gain": 4.0, "slave.observer.gain": 4.0, "scale.kf": 0.1}),
                ("Table 1, smc", "smc", {}), ("Table 1, impedance", "impedance", {})]
    for name, term in terminations.items():
        for label, ctl, keys in families:
            rows.append((f"{label}; {name}", ctl, ref,
                         dict(keys, **term, **{"channel.T1": 0.05, "channel.T2": 0.05})))
    return rows


def run_one(label: str, controller: str, case: str, extra: dict[str, Any], *,
            config: str | None = None, duration: float | None = None,
            points: int = 2000) -> CrossCheckRow:
    from teleop_runs.sim import run_reference
    from .llewellyn import check
    from .stability_cli import ScenarioSource
    src = ScenarioSource(config, case, controller,
                         (f"duration={duration!r}",) if duration is not None else ())
    scenario = src.scenario(extra)
    model = LoopModel.from_scenario(scenario)
    r = check(model, "derived", points=points, refine=False)
    rp = check(model, "printed", points=points, refine=False)
    t0 = time.perf_counter()
    run = run_reference(scenario)
    wall = time.perf_counter() - t0
    tr = run.trajectory
    xs = np.concatenate([np.abs(tr.master["x_m"]), np.abs(tr.slave["x_s"])])
    vs = np.concatenate([np.abs(tr.master["v_m"]), np.abs(tr.slave["v_s"])])
    max_x = float(np.nanmax(xs)) if xs.size else math.nan
    max_v = float(np.nanmax(vs)) if vs.size else math.nan
    bounded = (not run.diverged) and max_x < CRITERIA.x_bound and max_v < V_BOUND
    return CrossCheckRow(label, controller, case, dict(extra), model.round_trip,
                         r.absolutely_stable, r.eta_min, rp.absolutely_stable, bool(bounded),
                         run.diverged_at, max_x, max_v, wall)


def crosscheck(configs: Sequence[tuple[str, str, str, dict[str, Any]]] | None = None, *,
               config: str | None = None, duration: float | None = None,
               progress: bool = False) -> list[CrossCheckRow]:
    rows = []
    for item in (configs if configs is not None else default_configs(config)):
        row = run_one(*item, config=config, duration=duration)
        rows.append(row)
        if progress:
            print(f"  {row.label:28s} {row.case:8s} T={row.round_trip:<6g} "
                  f"certified={row.certified!s:5s} bounded={row.bounded!s:5s} "
                  f"({row.wall_clock:.1f} s)", file=sys.stderr)
    return rows


def summarize(rows: Sequence[CrossCheckRow]) -> dict[str, Any]:
    cert = [r for r in rows if r.certified]
    not_cert = [r for r in rows if not r.certified]
    return {"runs": len(rows), "certified": len(cert),
            "certified_diverged": sum(not r.bounded for r in cert),
            "not_certified": len(not_cert),
            "not_certified_bounded": sum(r.bounded for r in not_cert),
            "fraction_not_certified_bounded": (sum(r.bounded for r in not_cert) / len(not_cert)
                                               if not_cert else math.nan)}


def markdown_table(rows: Sequence[CrossCheckRow]) -> str:
    lines = ["| configuration | case | T1+T2 (s) | derived: abs. stable | η_min | "
             "printed: abs. stable | reference sim | max abs x (rad) |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        sim = "bounded" if r.bounded else (f"diverged at {r.diverged_at:.2f} s"
                                           if r.diverged_at is not None else "unbounded")
        eta_txt = f"{r.eta_min:.3g}" if math.isfinite(r.eta_min) else "∞"
        lines.append(f"| {r.label} | {r.case} | {r.round_trip:g} | "
                     f"{'yes' if r.certified else 'no'} | {eta_txt} | "
                     f"{'yes' if r.printed_certified else 'no'} | {sim} | {r.max_abs_x:.3g} |")
    return "\n".join(lines)


@command("python -m teleop_analysis.timedomain")
def main(argv: list[str] | None = None) -> int:
    p = ArgumentParser(prog="python -m teleop_analysis.timedomain",
                       description="Cross-check Llewellyn's verdict against the "
                       "reference simulator (passive terminations).")
    add_scenario_arguments(p, options=("config", "duration"))
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    rows = crosscheck(config=args.config, duration=args.duration, progress=True)
    if args.json:
        import json
        print(json.dumps({"rows": [{k: v for k, v in r.__dict__.items()} for r in rows],
                          "summary": summarize(rows)}, default=str))
    else:
        print(markdown_table(rows))
        print()
        print(summarize(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
