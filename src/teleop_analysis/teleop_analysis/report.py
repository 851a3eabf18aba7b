"""teleop-report: run the paper's experiments on the distributed system and judge its claims.

The experiment matrix runs through :class:`teleop_bringup.launch.Launcher` in lock-step
mode (separate master, slave, channel and recorder processes, one MCAP bag per run):

* Table 2: the three cases (nominal, over, under) x both controllers at the scenario's
  delay;
* a delay sweep: T1 = T2 in ``--delays`` ms (default 1, 10, 50, 100, 200), both
  controllers, nominal case (a sweep point equal to the default delay reuses the Table 2
  run);
* a sensitivity sweep of the sliding-mode boundary layer: φ_m = φ_s in ``--phis`` rad/s
  (default 0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 1, 2), smc, nominal case, default delay (a point
  equal to the scenario's own φ on both sides reuses the Table 2 run).

Every metric comes from the recorded bag (:func:`teleop_bringup.metrics.compute_metrics`
on the bag's telemetry, plus the derived quantities of :func:`derived_metrics`). The
report directory receives REPORT.md, metrics.md/.csv, sweep.md/.csv, phi_sweep.md/.csv
and the figures fig3.png ... fig6.png, sweep.png, phi_sweep.png; the bags go to DIR/bags/ (git-ignored). Each of the
paper's claims gets a verdict computed from the numbers by the thresholds in
:data:`THRESHOLDS`, which REPORT.md states.
"""
from __future__ import annotations

import argparse
import contextlib
import csv
import io
import math
import os
import sys
import threading
import time
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Callable, Iterable

import numpy as np

PROG = "teleop-report"
CASES = ("nominal", "over", "under")
CONTROLLERS = ("impedance", "smc")
DEFAULT_DELAYS_MS = (1.0, 10.0, 50.0, 100.0, 200.0)
# the boundary-layer sweep (rad/s, both sides); 0.3 and 0.4 bracket the transition that the
# reference simulator shows for config/paper.yaml
DEFAULT_PHIS = (0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 1.0, 2.0)
DEFAULT_OUT = Path("docs") / "report"
DPI = 90
EXIT_OK, EXIT_FAILED, EXIT_CONFIG, EXIT_INTERRUPTED = 0, 1, 2, 130

# ---- the thresholds of the verdicts (stated in REPORT.md) ---------------------------------
# Lengths are relative to the free-motion range of the slave, |x_w| (rest at 0 to the wall).
THRESHOLDS = {
    "tracking": 0.02,        # free-motion tracking RMS <= 2 % of |x_w|
    "deviation": 0.02,       # RMS of x_s(case) - x_s(nominal case) <= 2 % of |x_w|
    "contact_kept": 0.99,    # f_e > 0 during >= 99 % of the hold phase (no bouncing off)
    "oscillation": 0.10,     # hold-phase contact-force std <= 10 % of its mean
    "estimation": 0.10,      # RMS(f - f_hat) <= 10 % of RMS(f), for f_h and for f_e
}


# ---- runs ---------------------------------------------------------------------------------
@dataclass
class RunSpec:
    case: str
    controller: str
    delay_ms: float | None          # T1 = T2 in ms; None: the scenario's own delays
    phi: float | None = None        # φ_m = φ_s in rad/s; None: the scenario's own

    def name(self, default_ms: tuple[float, float]) -> str:
        t1, t2 = (self.delay_ms, self.delay_ms) if self.delay_ms is not None else default_ms
        tag = f"T{_ms(t1)}ms" if t1 == t2 else f"T1_{_ms(t1)}ms_T2_{_ms(t2)}ms"
        phi = "" if self.phi is None else f"_phi{_ms(self.phi)}"
        return f"{self.case}_{self.controller}_{tag}{phi}"


@dataclass
class RunOutcome:
    spec: RunSpec
    name: str
    scenario: object
    bag: Path
    status: int = EXIT_FAILED
    metrics: object = None               # teleop_bringup.metrics.Metrics
    derived: dict = field(default_factory=dict)
    diverged_at: float | None = None
    wall_time: float = 0.0
    note: str = ""                       # why a run failed, if it did
    traj: object = None                  # kept for the Table 2 runs (figures)

    @property
    def t1_ms(self) -> float:
        return self.scenario.values["channel"]["T1"] * 1e3

    @property
    def t2_ms(self) -> float:
        return self.scenario.values["channel"]["T2"] * 1e3

    @property
    def phi_m(self) -> float:
        return float(self.scenario.values["master"]["sliding"]["phi"])

    @property
    def phi_s(self) -> float:
        return float(self.scenario.values["slave"]["sliding"]["phi"])

    @property
    def diverged(self) -> bool:
        return self.diverged_at is not None

    @property
    def ok(self) -> bool:
        """A result to report (finished or diverged), as opposed to a failed run."""
        return self.metrics is not None

    def value(self, key: str) -> float:
        if self.metrics is None:
            return float("nan")
        if key in self.derived:
            return float(self.derived[key])
        return float(getattr(self.metrics, key))


def _ms(x: float) -> str:
    return f"{x:g}"


def derived_metrics(cols: dict, scenario, nominal_x_s: np.ndarray | None = None) -> dict:
    """Quantities the claims need beyond :class:`Metrics`: RMS of the true forces (for the
    relative estimation errors), the fraction of the hold phase in contact, the hold-force
    coefficient of variation, and the RMS deviation of x_s from the nominal-case run."""
    t, f_e, f_h = (np.asarray(cols[c]) for c in ("t", "f_e", "f_h"))
    path = scenario.path
    window = (t >= path.t_rise + path.rise_time) & (t <= path.t_fall)
    rms = lambda x: float(np.sqrt(np.mean(np.square(x)))) if x.size else float("nan")
    out = {
        "f_h_rms": rms(f_h),
        "f_e_rms": rms(f_e),
        "hold_contact_fraction": float(np.mean(f_e[window] > 0.0)) if window.any()
        else float("nan"),
    }
    out["f_h_rel_error"] = _ratio(rms(f_h - np.asarray(cols["f_h_hat"])), out["f_h_rms"])
    out["f_e_rel_error"] = _ratio(rms(f_e - np.asarray(cols["f_e_hat"])), out["f_e_rms"])
    if nominal_x_s is not None:
        x_s = np.asarray(cols["x_s"])
        n = min(len(x_s), len(nominal_x_s))
        out["x_s_deviation"] = rms(x_s[:n] - nominal_x_s[:n])
    return out


def _ratio(a: float, b: float) -> float:
    return a / b if b > 0 and math.isfinite(a) and math.isfinite(b) else float("nan")


class Progress:
    """A progress bar over the runs on stderr (one line per run when stderr is no tty)."""

    def __init__(self, total: int, stream=None):
        self.total, self.done = total, 0
        self.stream = stream or sys.stderr
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.start = time.monotonic()
        self.label = ""
        self.fraction: Callable[[], float] = lambda: 0.0
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None

    def _line(self) -> str:
        frac = min(1.0, (self.done + self.fraction()) / self.total) if self.total else 1.0
        n = int(30 * frac)
        el = time.monotonic() - self.start
        return (f"[{'#' * n}{'-' * (30 - n)}] run {min(self.done + 1, self.total)}/"
                f"{self.total} {self.label} {self.fraction() * 100:3.0f}% | "
                f"{int(el // 60)}:{int(el % 60):02d} elapsed")

    def _draw(self) -> None:
        if self.tty:
            with self._lock:
                self.stream.write("\r\033[K" + self._line())
                self.stream.flush()

    def _loop(self) -> None:
        while not self._stop.wait(0.5):
            self._draw()

    def begin(self, label: str, fraction: Callable[[], float]) -> None:
        self.label, self.fraction = label, fraction
        if self.tty:
            if self._thread is None:
                self._thread = threading.Thread(target=self._loop, daemon=True)
                self._thread.start()
            self._draw()
        else:
            print(f"{PROG}: run {self.done + 1}/{self.total}: {label} ...", file=self.stream,
                  flush=True)

    def end(self, text: str) -> None:
        with self._lock:
            self.done += 1
            self.fraction = lambda: 0.0
            if self.tty:
                self.stream.write("\r\033[K")
            print(f"{PROG}: run {self.done}/{self.total}: {self.label}: {text}",
                  file=self.stream, flush=True)
            self.label = "(next run starting)"

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2)
        if self.tty:
            self.stream.write("\r\033[K")
            self.stream.flush()


def launch_run(spec: RunSpec, scenario, bag: Path, progress: Progress,
               keep_traj: bool, nominal_x_s=None) -> RunOutcome:
    """One run through the Launcher (lock-step), its output kept in BAG.log."""
    from teleop_bringup.bag_reader import read_trajectory
    from teleop_bringup.launch import Launcher
    from teleop_bringup.metrics import compute_metrics

    name = bag.stem
    out = RunOutcome(spec, name, scenario, bag)
    for stale in (bag, bag.with_suffix(".log")):     # this report's own previous output
        if stale.exists():
            stale.unlink()
    d = min(scenario.d1, scenario.d2)
    timeout = 120.0 + scenario.duration * (2.0 + 10.0 / d)
    launcher = Launcher(scenario, "lockstep", bag, timeout, quiet=True)

    def fraction() -> float:
        m = launcher.children.get("master")
        if m is None or m.progress is None:
            return 0.0
        k, n = m.progress
        return k / n if n else 0.0

    label = (f"{spec.case}/{spec.controller} T1={_ms(out.t1_ms)} ms T2={_ms(out.t2_ms)} ms"
             + ("" if spec.phi is None else f" φ={_ms(spec.phi)} rad/s")
             + f", {scenario.duration:g} s")
    progress.begin(label, fraction)
    log = io.StringIO()
    with contextlib.redirect_stdout(log), contextlib.redirect_stderr(log):
        status = launcher.run()
    bag.with_suffix(".log").write_text(log.getvalue())
    res = launcher.result
    out.status, out.diverged_at, out.wall_time = status, res.diverged_at, res.wall_time
    if status == EXIT_INTERRUPTED:
        progress.end("interrupted")
        raise KeyboardInterrupt
    try:
        traj = read_trajectory(bag)
    except Exception as err:     # no readable bag: a failed run, reported as such
        out.note = f"no readable bag ({' '.join(str(err).split())})"
        progress.end(f"FAILED (status {status}): {out.note}")
        return out
    cols = traj.table()
    out.metrics = compute_metrics(cols, scenario, diverged=out.diverged)
    out.derived = derived_metrics(cols, scenario, nominal_x_s)
    if status != EXIT_OK and not out.diverged:
        tail = [ln for ln in log.getvalue().splitlines() if ln.strip()][-1:]
        out.note = f"status {status}" + (f": {tail[0].strip()}" if tail else "")
    if keep_traj:
        out.traj = traj
    state = (f"DIVERGED at t = {out.diverged_at:.3f} s" if out.diverged
             else "ok" if not out.note else f"FAILED ({out.note})")
    progress.end(f"{state}, {out.wall_time:.1f} s wall")
    return out


# ---- verdicts -----------------------------------------------------------------------------
@dataclass
class Check:
    """One criterion on one run: passed (True/False) or not measurable (None)."""

    run: RunOutcome
    passed: bool | None
    text: str


def _fmt(v: float, digits: int = 4) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "n/a"
    return f"{v:.{digits}g}"


def _pct(v: float) -> str:
    return "n/a" if v is None or math.isnan(v) else f"{100 * v:.1f} %"


def _all_le(pairs: Iterable[tuple[float, float]]) -> bool | None:
    ok = True
    for value, limit in pairs:
        if value is None or math.isnan(value):
            return None
        ok &= value <= limit
    return ok


def check_tracking(r: RunOutcome, limit: float) -> Check:
    v = r.value("tracking_rms")
    if r.diverged:
        return Check(r, False, f"diverged at {r.diverged_at:.2f} s")
    return Check(r, _all_le([(v, limit)]), f"tracking RMS {_fmt(v)} rad")


def check_robust(r: RunOutcome, track_limit: float, dev_limit: float) -> Check:
    if r.diverged:
        return Check(r, False, f"diverged at {r.diverged_at:.2f} s")
    tr, dev = r.value("tracking_rms"), r.value("x_s_deviation")
    return Check(r, _all_le([(tr, track_limit), (dev, dev_limit)]),
                 f"tracking RMS {_fmt(tr)} rad, x_s deviation from nominal {_fmt(dev)} rad")


def check_contact(r: RunOutcome) -> Check:
    if r.diverged:
        return Check(r, False, f"diverged at {r.diverged_at:.2f} s")
    kept, mean, std = (r.value(k) for k in ("hold_contact_fraction", "hold_force_mean",
                                            "hold_force_std"))
    cv = _ratio(std, mean)
    text = (f"contact {_pct(kept)} of the hold phase, hold force {_fmt(mean)} ± "
            f"{_fmt(std)} N·m (std/mean {_pct(cv)}), peak penetration "
            f"{_fmt(r.value('peak_penetration'))} rad")
    if math.isnan(kept) or math.isnan(cv):
        return Check(r, None, text + " (no hold phase in contact)")
    passed = kept >= THRESHOLDS["contact_kept"] and cv <= THRESHOLDS["oscillation"]
    return Check(r, passed, text)


def check_estimation(r: RunOutcome) -> Check:
    if r.diverged:
        return Check(r, False, f"diverged at {r.diverged_at:.2f} s")
    eh, ee = r.value("f_h_rel_error"), r.value("f_e_rel_error")
    lim = THRESHOLDS["estimation"]
    text = (f"RMS error f_h {_fmt(r.value('f_h_rms_error'))} N·m ({_pct(eh)} of RMS f_h), "
            f"f_e {_fmt(r.value('f_e_rms_error'))} N·m ({_pct(ee)} of RMS f_e)")
    return Check(r, _all_le([(eh, lim), (ee, lim)]), text)


def describe_passing(passed: dict[float, bool | None], var: str, unit: str) -> str:
    """The swept values that passed, as a condition on VAR: 'VAR <= x UNIT' when they are the
    lowest ones, 'VAR >= x UNIT' when they are the highest ones, else the list; '' if none
    passed. Values without a verdict (None) are left out."""
    ds = sorted(d for d, p in passed.items() if p is not None)
    good = [d for d in ds if passed[d]]
    if not good:
        return ""
    if good == ds[:len(good)]:
        return f"{var} ≤ {_ms(good[-1])} {unit}"
    if good == ds[-len(good):]:
        return f"{var} ≥ {_ms(good[0])} {unit}"
    return f"{var} ∈ {{" + ", ".join(_ms(d) for d in good) + f"}} {unit}"


def describe_delays(passed: dict[float, bool | None]) -> str:
    """The delays (ms) that passed, as a condition: 'T1 = T2 <= 10 ms' or a list."""
    return describe_passing(passed, "T1 = T2", "ms")


def describe_phis(passed: dict[float, bool | None]) -> str:
    """The boundary layers (rad/s) that passed, as a condition: 'φ >= 0.4 rad/s' or a list."""
    return describe_passing(passed, "φ", "rad/s")


def phi_text(phi_m: float, phi_s: float) -> str:
    return f"φ = {_ms(phi_m)} rad/s" if phi_m == phi_s else \
        f"φ_m = {_ms(phi_m)} rad/s, φ_s = {_ms(phi_s)} rad/s"


@dataclass
class Claim:
    title: str
    paper: str                  # what the paper says, and where
    verdict: str
    numbers: list[str]


def _verdict(primary: list[Check], sweep: dict[float, Check], scope: str,
             phis: dict[float, Check] | None = None, assumed: str = "",
             phi_scope: str = "") -> str:
    """holds / does not hold / holds only when ..., from the primary checks (what the paper
    shows) and the delay sweep (the same criterion at other delays).

    With PHIS (the same criterion in the boundary-layer sweep, keyed by φ in rad/s) the
    verdict on the primary checks names the scenario's φ (ASSUMED, e.g. 'φ = 0.05 rad/s')
    and a clause on the φ sweep (PHI_SCOPE: which runs it is) follows: '**does not hold**
    with the assumed φ = 0.05 rad/s (...); **holds only when φ ≥ 0.4 rad/s** (...)'."""
    prim = [c.passed for c in primary]
    if not prim:
        return "cannot be judged: the runs it needs produced no readable bag"
    if all(p is None for p in prim):
        return "cannot be judged: the runs have no measurable value for this criterion"
    prim_ok = all(p for p in prim if p is not None) and None not in prim
    sweep_pass = {d: c.passed for d, c in sweep.items()}
    judged = {d: p for d, p in sweep_pass.items() if p is not None}
    bad = sorted(d for d, p in judged.items() if not p)
    cond = describe_delays(sweep_pass)
    w = f" with the assumed {assumed}" if phis and assumed else ""
    if prim_ok:
        if not bad:
            head = f"**holds**{w}" + (f" ({scope}, and at every swept delay)" if judged else
                                      f" ({scope})")
        else:
            head = (f"**holds only when {cond}**{w} ({scope}; fails at "
                    f"{', '.join(_ms(d) for d in bad)} ms)")
    else:
        failed = [c.run.name for c in primary if c.passed is False]
        if cond:
            head = (f"**does not hold**{w} at the default delay ({', '.join(failed)}); in the "
                    f"delay sweep it **holds only when {cond}**")
        else:
            also = "; it fails at every swept delay too" if judged else ""
            head = f"**does not hold**{w} ({', '.join(failed) or scope}{also})"
    return head + (f"; {_phi_clause(phis, phi_scope)}" if phis else "")


def _phi_clause(phis: dict[float, Check], scope: str) -> str:
    """What the boundary-layer sweep says about one criterion (the second half of a verdict):
    where it passes as a condition on φ, and where it fails."""
    passed = {p: c.passed for p, c in phis.items()}
    judged = sorted(p for p, ok in passed.items() if ok is not None)
    where = f"φ sweep: {scope}" if scope else "φ sweep"
    if not judged:
        return f"the φ sweep has no measurable value for this criterion ({where})"
    span = (f"φ = {_ms(judged[0])} rad/s" if len(judged) == 1 else
            f"φ = {_ms(judged[0])}-{_ms(judged[-1])} rad/s")
    bad = [p for p in judged if not passed[p]]
    if not bad:
        return f"it holds at every swept φ too ({span}; {where})"
    if len(bad) == len(judged):
        return f"it fails at every swept φ too ({span}; {where})"
    return (f"**holds only when {describe_phis(passed)}** ({where}; fails at φ = "
            f"{', '.join(_ms(p) for p in bad)} rad/s)")


def judge(matrix: dict[tuple[str, str], RunOutcome], sweep: dict[tuple[str, float], RunOutcome],
          x_w: float, default_label: str,
          phis: dict[float, RunOutcome] | None = None) -> list[Claim]:
    """The verdict on each claim. PHIS: the boundary-layer sweep (smc, nominal case, default
    delay), keyed by φ_m = φ_s in rad/s; claims 3 and 4 then also say where in φ they hold."""
    track_lim = THRESHOLDS["tracking"] * abs(x_w)
    dev_lim = THRESHOLDS["deviation"] * abs(x_w)
    phis = phis or {}

    def sweep_checks(controller: str, fn) -> dict[float, Check]:
        return {d: fn(r) for (c, d), r in sorted(sweep.items()) if c == controller and r.ok}

    def phi_checks(fn) -> dict[float, Check]:
        return {p: fn(r) for p, r in sorted(phis.items()) if r.ok}

    nominal_smc = matrix.get(("nominal", "smc"))
    assumed = phi_text(nominal_smc.phi_m, nominal_smc.phi_s) if nominal_smc else ""
    assumed_values = {nominal_smc.phi_m, nominal_smc.phi_s} if nominal_smc else set()
    phi_scope = f"nominal case, smc, {default_label}"

    def phi_lines(checks: dict[float, Check]) -> list[str]:
        if not checks:
            return []
        mark = {True: "pass", False: "FAIL", None: "n/a"}
        return [f"φ sweep ({phi_scope}):"] + [
            f"φ = {_ms(p)} rad/s{' (assumed)' if {p} == assumed_values else ''}: "
            f"{c.run.name}: {c.text} → {mark[c.passed]}" for p, c in checks.items()]

    def unique(checks: Iterable[Check]) -> list[Check]:
        """Each run once (the sweep's point at the default delay is a Table 2 run)."""
        seen, out = set(), []
        for c in checks:
            if id(c.run) not in seen:
                seen.add(id(c.run))
                out.append(c)
        return out

    def lines(checks: Iterable[Check]) -> list[str]:
        mark = {True: "pass", False: "FAIL", None: "n/a"}
        return [f"{c.run.name}: {c.text} → {mark[c.passed]}" for c in unique(checks)]

    claims = []
    smc = {case: matrix.get((case, "smc")) for case in CASES}
    imp = {case: matrix.get((case, "impedance")) for case in CASES}

    # 1. free-motion tracking (Fig. 3)
    prim = [check_tracking(r, track_lim) for r in [smc["nominal"]] if r and r.ok]
    sw = sweep_checks("smc", lambda r: check_tracking(r, track_lim))
    ctx = [check_tracking(r, track_lim) for r in [imp["nominal"]] if r and r.ok]
    ctx_sw = sweep_checks("impedance", lambda r: check_tracking(r, track_lim))
    claims.append(Claim(
        "Free-motion tracking",
        "Fig. 3 / Sec. 4: \"during free motion, the slave robot follows the master one "
        "properly\" (nominal case, proposed controller)",
        _verdict(prim, sw, f"nominal case, smc, {default_label}"),
        [f"criterion: tracking RMS of x_s − kp·x_m(t − T1) in free motion ≤ "
         f"{THRESHOLDS['tracking']:.0%} of |x_w| = {track_lim:.4g} rad"]
        + lines(prim + list(sw.values()))
        + ["context (impedance controller): " + "; ".join(
            f"{c.run.name} {c.text}" for c in unique(ctx + list(ctx_sw.values())))]))

    # 2. robustness of the sliding-mode controller under Table 2 (Figs. 4 and 5)
    prim = [check_robust(r, track_lim, dev_lim) for r in smc.values() if r and r.ok]
    contrast = [check_robust(r, track_lim, dev_lim) for case, r in imp.items()
                if case != "nominal" and r and r.ok]
    smc_ok = bool(prim) and all(c.passed for c in prim) and len(prim) == len(CASES)
    imp_degraded = any(c.passed is False for c in contrast)
    if not prim:
        verdict = "cannot be judged: the runs it needs produced no readable bag"
    elif smc_ok and imp_degraded:
        verdict = ("**holds** (smc meets the criterion in all three Table 2 cases; the "
                   "impedance controller does not in at least one off-nominal case)")
    elif smc_ok:
        verdict = ("**holds only in part**: the smc output is robust to Table 2, but so is "
                   "the impedance controller's, so the degradation of Fig. 4 that the "
                   "sliding mode is said to remove is not reproduced")
    else:
        good = [c.run.spec.case for c in prim if c.passed]
        bad = [c.run.spec.case for c in prim if not c.passed]
        verdict = (f"**holds only for the {', '.join(good)} case(s)** (fails: "
                   f"{', '.join(bad)})" if good else "**does not hold** (fails in every case)")
        if imp_degraded:
            verdict += "; the impedance controller degrades too, as in Fig. 4"
    claims.append(Claim(
        "Robustness of the sliding-mode controller under Table 2",
        "Figs. 4-5: without sliding mode \"tracking performance is not achieved properly in "
        "free motion when there are uncertainties\"; with it \"the slave robot has reliable "
        "outputs for all cases\", \"completely robust against the parameter uncertainties\"",
        verdict,
        [f"criterion per case: not diverged, tracking RMS ≤ {track_lim:.4g} rad and RMS "
         f"deviation of x_s from the nominal-case run of the same controller ≤ "
         f"{THRESHOLDS['deviation']:.0%} of |x_w| = {dev_lim:.4g} rad"]
        + lines(prim) + ["contrast (impedance controller, off-nominal): " + "; ".join(
            f"{c.run.name} {c.text} → {'pass' if c.passed else 'FAIL'}" for c in contrast)]))

    # 3. stable contact with the hard wall
    prim = [check_contact(r) for r in smc.values() if r and r.ok]
    sw = sweep_checks("smc", check_contact)
    ph = phi_checks(check_contact)
    ctx = [check_contact(r) for r in imp.values() if r and r.ok]
    imp_unstable = [c.run.spec.case for c in ctx if c.passed is False]
    claims.append(Claim(
        "Stable contact with the hard wall",
        "Sec. 4 / Fig. 4: \"there is an unstable contact ... in the presence of parameter "
        "uncertainties\" without sliding mode; with it \"the operation on the remote "
        "environment ... is performed properly\" (wall at 1.5 rad, 18-38 s)",
        _verdict(prim, sw, f"smc, all three cases, {default_label}", ph, assumed, phi_scope),
        [f"criterion: not diverged, contact kept (f_e > 0) during ≥ "
         f"{THRESHOLDS['contact_kept']:.0%} of the hold phase, and hold-phase contact-force "
         f"std ≤ {THRESHOLDS['oscillation']:.0%} of its mean"]
        + lines(prim + list(sw.values())) + phi_lines(ph)
        + ["context (impedance controller): " + "; ".join(
            f"{c.run.name} {c.text} → {'pass' if c.passed else 'FAIL' if c.passed is False else 'n/a'}"
            for c in ctx)
           + (f" — unstable contact (criterion failed) in: {', '.join(imp_unstable)}"
              if imp_unstable else " — the criterion holds in every impedance case")]))

    # 4. force-estimation accuracy (Fig. 6)
    prim = [check_estimation(r) for r in [smc["nominal"]] if r and r.ok]
    sw = sweep_checks("smc", check_estimation)
    ph = phi_checks(check_estimation)
    ctx = [check_estimation(r) for r in imp.values() if r and r.ok] + \
        [check_estimation(r) for case, r in smc.items() if case != "nominal" and r and r.ok]
    claims.append(Claim(
        "Force-estimation accuracy",
        "Fig. 6: \"force estimation strategy performance is proper and it could estimate "
        "external force reliably\"",
        _verdict(prim, sw, f"nominal case, smc, {default_label}", ph, assumed, phi_scope),
        [f"criterion: RMS(f − f̂) ≤ {THRESHOLDS['estimation']:.0%} of RMS(f) over the run, "
         f"for both f_h and f_e"]
        + lines(prim + list(sw.values())) + phi_lines(ph)
        + ["context (other runs of Table 2): " + "; ".join(
            f"{c.run.name} {c.text}" for c in ctx)]))
    return claims


# ---- tables -------------------------------------------------------------------------------
CSV_FIELDS = ["name", "case", "controller", "T1_ms", "T2_ms", "status", "diverged",
              "diverged_at_s", "tracking_rms_rad", "peak_penetration_rad",
              "hold_force_mean_Nm", "hold_force_std_Nm", "hold_contact_fraction",
              "f_h_rms_error_Nm", "f_h_rel_error", "f_e_rms_error_Nm", "f_e_rel_error",
              "peak_s_m_radps", "peak_s_s_radps", "x_s_deviation_from_nominal_rad",
              "wall_time_s", "bag", "note"]
# the boundary-layer sweep's table: the same, with the φ of each side
PHI_CSV_FIELDS = CSV_FIELDS[:5] + ["phi_m_radps", "phi_s_radps"] + CSV_FIELDS[5:]


def csv_row(r: RunOutcome) -> dict:
    v = r.value
    return {
        "name": r.name, "case": r.spec.case, "controller": r.spec.controller,
        "T1_ms": _ms(r.t1_ms), "T2_ms": _ms(r.t2_ms),
        "phi_m_radps": r.phi_m, "phi_s_radps": r.phi_s,
        "status": "diverged" if r.diverged else "ok" if r.ok and not r.note else "failed",
        "diverged": r.diverged,
        "diverged_at_s": "" if r.diverged_at is None else repr(r.diverged_at),
        "tracking_rms_rad": v("tracking_rms"), "peak_penetration_rad": v("peak_penetration"),
        "hold_force_mean_Nm": v("hold_force_mean"), "hold_force_std_Nm": v("hold_force_std"),
        "hold_contact_fraction": v("hold_contact_fraction"),
        "f_h_rms_error_Nm": v("f_h_rms_error"), "f_h_rel_error": v("f_h_rel_error"),
        "f_e_rms_error_Nm": v("f_e_rms_error"), "f_e_rel_error": v("f_e_rel_error"),
        "peak_s_m_radps": v("peak_s_m"), "peak_s_s_radps": v("peak_s_s"),
        "x_s_deviation_from_nominal_rad": v("x_s_deviation") if "x_s_deviation" in r.derived
        else "",
        "wall_time_s": round(r.wall_time, 2), "bag": f"bags/{r.bag.name}", "note": r.note,
    }


def write_csv(path: Path, runs: list[RunOutcome], fields: list[str] = CSV_FIELDS) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=fields, extrasaction="ignore")
        w.writeheader()
        for r in runs:
            w.writerow({k: (repr(x) if isinstance(x, float) else x)
                        for k, x in csv_row(r).items()})


def _diverged_cell(r: RunOutcome) -> str:
    if r.diverged:
        return f"**yes** (t = {r.diverged_at:.2f} s)"
    if not r.ok:
        return f"**failed**: {r.note}"
    return "no" + (f" ({r.note})" if r.note else "")


def markdown_table(runs: list[RunOutcome], deviation: bool, phi: bool = False) -> str:
    head = ["case", "controller", "T1 = T2 (ms)"] + (["φ_m = φ_s (rad/s)"] if phi else []) + [
            "tracking RMS (rad)",
            "peak penetration (rad)", "hold force mean ± std (N·m)",
            "f_h RMS error (N·m)", "f_e RMS error (N·m)", "peak \\|s_m\\| (rad/s)",
            "peak \\|s_s\\| (rad/s)"]
    if deviation:
        head.append("x_s dev. from nominal (rad)")
    head.append("diverged")
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in runs:
        v = r.value
        delay = _ms(r.t1_ms) if r.t1_ms == r.t2_ms else f"{_ms(r.t1_ms)} / {_ms(r.t2_ms)}"
        cells = [r.spec.case, r.spec.controller, delay]
        if phi:
            cells.append(_ms(r.phi_m) if r.phi_m == r.phi_s else
                         f"{_ms(r.phi_m)} / {_ms(r.phi_s)}")
        cells += [_fmt(v("tracking_rms")),
                 _fmt(v("peak_penetration")),
                 f"{_fmt(v('hold_force_mean'))} ± {_fmt(v('hold_force_std'))}",
                 f"{_fmt(v('f_h_rms_error'))} ({_pct(v('f_h_rel_error'))})",
                 f"{_fmt(v('f_e_rms_error'))} ({_pct(v('f_e_rel_error'))})",
                 _fmt(v("peak_s_m")), _fmt(v("peak_s_s"))]
        if deviation:
            cells.append(_fmt(v("x_s_deviation")) if "x_s_deviation" in r.derived else "n/a")
        cells.append(_diverged_cell(r))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


# ---- figures ------------------------------------------------------------------------------
def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _shade_contact(ax, t, f_e, label: bool = True) -> None:
    from teleop_bringup.plotting import contact_intervals
    for i, (a, b) in enumerate(contact_intervals(np.asarray(t), np.asarray(f_e))):
        ax.axvspan(a, b, color="0.88", zorder=0,
                   label="wall contact ($f_e > 0$)" if (label and i == 0) else None)


def _delay_text(r: RunOutcome) -> str:
    if r.t1_ms == r.t2_ms:
        return f"T1 = T2 = {_ms(r.t1_ms)} ms"
    return f"T1 = {_ms(r.t1_ms)} ms, T2 = {_ms(r.t2_ms)} ms"


def fig3(r: RunOutcome, path: Path, x_w: float) -> None:
    plt = _plt()
    c = r.traj.table()
    fig, ax = plt.subplots(figsize=(8, 3.8), constrained_layout=True)
    _shade_contact(ax, c["t"], c["f_e"])
    ax.plot(c["t"], c["x_d"], "k:", lw=1, label="desired $x_d$")
    ax.plot(c["t"], c["x_m"], lw=1.3, label="master $x_m$")
    ax.plot(c["t"], c["x_s"], lw=1.3, label="slave $x_s$")
    ax.axhline(x_w, color="r", ls="--", lw=0.8, label=f"wall $x_w$ = {x_w:g} rad")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("position (rad)")
    ax.set_title(f"Fig. 3 — master and slave position (nominal case, sliding-mode "
                 f"controller, {_delay_text(r)})", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", fontsize=8)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def fig_cases(runs: dict[str, RunOutcome], path: Path, x_w: float, title: str,
              dev_ylim: float) -> None:
    plt = _plt()
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(8, 5.6), sharex=True,
                                  gridspec_kw={"height_ratios": [2, 1.2]},
                                  constrained_layout=True)
    nominal = runs.get("nominal")
    if nominal is not None and nominal.traj is not None:
        c = nominal.traj.table()
        _shade_contact(ax, c["t"], c["f_e"])
        _shade_contact(ax2, c["t"], c["f_e"], label=False)
        ax.plot(c["t"], c["x_d"], "k:", lw=1, label="desired $x_d$")
    labels = {"nominal": r"nominal ($\hat m_s = m_s$, $\hat c_s = c_s$)",
              "over": r"over ($\hat m_s = 3 m_s$, $\hat c_s = 3 c_s$)",
              "under": r"under ($\hat m_s = 0.5 m_s$, $\hat c_s = 0.5 c_s$)"}
    styles = {"nominal": dict(lw=2.2, color="C0"), "over": dict(lw=1.2, color="C1", ls="--"),
              "under": dict(lw=1.2, color="C2", ls="-.")}
    x_nom = nominal.traj.column("x_s") if nominal is not None and nominal.traj else None
    for case in CASES:
        r = runs.get(case)
        if r is None or r.traj is None:
            continue
        t, x_s = r.traj.column("t"), r.traj.column("x_s")
        lab = labels[case] + (f" — diverged at {r.diverged_at:.2f} s" if r.diverged else "")
        ax.plot(t, x_s, label=lab, **styles[case])
        if x_nom is not None and case != "nominal":
            n = min(len(x_s), len(x_nom))
            ax2.plot(t[:n], x_s[:n] - x_nom[:n], label=f"{case} − nominal", **styles[case])
        if r.diverged:
            ax.plot([t[-1]], [np.clip(x_s[-1], *ax.get_ylim())], "rx", ms=9)
    ax.axhline(x_w, color="r", ls="--", lw=0.8, label=f"wall $x_w$ = {x_w:g} rad")
    ax.set_ylabel("slave position $x_s$ (rad)")
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", fontsize=7.5)
    ax2.axhline(0, color="k", lw=0.6)
    ax2.set_ylim(-dev_ylim, dev_ylim)
    ax2.set_ylabel("$x_s$ − nominal $x_s$ (rad)")
    ax2.set_xlabel("time (s)")
    ax2.grid(alpha=0.3)
    ax2.legend(loc="upper left", fontsize=7.5)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def zoom_window(t: np.ndarray, scenario) -> tuple[float, float]:
    """One second in the middle of the hold phase if the run has one, else of the run."""
    path = scenario.path
    lo, hi = path.t_rise + path.rise_time, path.t_fall
    end = float(t[-1]) if len(t) else 0.0
    mid = (lo + hi) / 2 if hi <= end and hi > lo else end / 2
    half = min(0.5, end / 4) if end > 0 else 0.5
    return mid - half, mid + half


def fig6(r: RunOutcome, path: Path) -> None:
    plt = _plt()
    c = r.traj.table()
    t = c["t"]
    a, b = zoom_window(t, r.scenario)
    z = (t >= a) & (t <= b)
    fig, axes = plt.subplots(2, 2, figsize=(9, 5.6), constrained_layout=True,
                             gridspec_kw={"width_ratios": [2.2, 1]})
    for row, (f, fh, name) in enumerate([("f_h", "f_h_hat", "operator force"),
                                          ("f_e", "f_e_hat", "environment force")]):
        for col, mask in enumerate([slice(None), z]):
            ax = axes[row, col]
            if col == 0:
                _shade_contact(ax, t, c["f_e"], label=(row == 0))
                ax.axvspan(a, b, fill=False, ec="0.3", ls=":", lw=0.8)
            ax.plot(t[mask], c[f][mask], lw=1.0, color="C0", label=f"true ${f}$")
            ax.plot(t[mask], c[fh][mask], lw=1.4, ls="--", color="C3",
                    label=rf"estimate $\hat f_{f[-1]}$")
            ax.set_ylabel(f"{name} (N·m)")
            ax.grid(alpha=0.3)
            if row == 1:
                ax.set_xlabel("time (s)")
            if col == 0:
                ax.legend(loc="upper left", fontsize=7.5)
                ax.set_title(f"${f}$ and its estimate, whole run", fontsize=9)
            else:
                ax.set_title(f"zoom {a:.2f}–{b:.2f} s", fontsize=9)
    fig.suptitle(f"Fig. 6 — force estimation ({r.spec.case} case, {r.spec.controller} "
                 f"controller, {_delay_text(r)})", fontsize=10)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def fig_sweep(sweep: dict[tuple[str, float], RunOutcome], path: Path, x_w: float) -> None:
    plt = _plt()
    from matplotlib.ticker import FixedLocator, NullLocator
    fig, axes = plt.subplots(2, 2, figsize=(9, 6), constrained_layout=True)
    cv = lambda r: _ratio(r.value("hold_force_std"), r.value("hold_force_mean"))
    panels = [   # axis, [(value of a run, series label, line style)], y label, threshold
        (axes[0, 0], [(lambda r: r.value("tracking_rms"), "", "-")],
         "free-motion tracking RMS (rad)", THRESHOLDS["tracking"] * abs(x_w)),
        (axes[0, 1], [(cv, "", "-")], "hold-force std / mean (–)", THRESHOLDS["oscillation"]),
        (axes[1, 0], [(lambda r: r.value("f_h_rel_error"), ": $f_h$", "-"),
                      (lambda r: r.value("f_e_rel_error"), ": $f_e$", ":")],
         r"RMS($f - \hat{f}$) / RMS($f$) (–)", THRESHOLDS["estimation"]),
        (axes[1, 1], [(lambda r: r.value("peak_penetration"), "", "-")],
         "peak penetration (rad)", None),
    ]
    style = {"impedance": dict(color="C0", marker="o"), "smc": dict(color="C1", marker="s")}
    delays = sorted({d for _, d in sweep})
    for ax, series, ylabel, limit in panels:
        for ctrl in CONTROLLERS:
            pts = sorted((d, r) for (c, d), r in sweep.items() if c == ctrl and r.ok)
            if not pts:
                continue
            ds = np.array([d for d, _ in pts])
            div = np.array([r.diverged for _, r in pts])
            for fn, suffix, ls in series:
                ys = np.array([fn(r) for _, r in pts], dtype=float)
                ax.plot(ds, ys, ls=ls, ms=5, label=f"{ctrl}{suffix}", **style[ctrl])
                if div.any():
                    ax.plot(ds[div], ys[div], "x", color="red", ms=11, mew=2,
                            label="diverged run")
        if limit is not None:
            ax.axhline(limit, color="k", ls="--", lw=0.8, label="verdict threshold")
        ax.set_xscale("log")
        ax.xaxis.set_major_locator(FixedLocator(delays))
        ax.xaxis.set_minor_locator(NullLocator())
        ax.set_xticklabels([_ms(d) for d in delays])
        ax.set_ylim(bottom=0)
        ax.set_xlabel("delay T1 = T2 (ms)")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        handles, labels = ax.get_legend_handles_labels()
        uniq = dict(zip(labels, handles))
        ax.legend(uniq.values(), uniq.keys(), fontsize=7.5, loc="best")
    fig.suptitle("Delay sweep (nominal case): the verdicts' metrics against T1 = T2",
                 fontsize=10)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def fig_phi(phis: dict[float, RunOutcome], path: Path, x_w: float,
            reference: RunOutcome | None = None, assumed: float | None = None) -> None:
    """The boundary-layer sweep: the verdicts' metrics against φ_m = φ_s (log axis), with the
    thresholds; REFERENCE (the impedance controller's nominal run) as a grey line, the
    scenario's own φ (ASSUMED) as a vertical line."""
    plt = _plt()
    from matplotlib.ticker import FixedLocator, NullLocator
    fig, axes = plt.subplots(1, 3, figsize=(10, 3.5), constrained_layout=True)
    cv = lambda r: _ratio(r.value("hold_force_std"), r.value("hold_force_mean"))
    panels = [   # axis, [(value of a run, label, line style)], y label, threshold, title
        (axes[0], [(cv, "smc", "-")], "hold-force std / mean (–)", THRESHOLDS["oscillation"],
         "contact oscillation (claim 3)"),
        (axes[1], [(lambda r: r.value("tracking_rms"), "smc", "-")],
         "free-motion tracking RMS (rad)", THRESHOLDS["tracking"] * abs(x_w),
         "tracking (claim 1)"),
        (axes[2], [(lambda r: r.value("f_h_rel_error"), "smc: $f_h$", "-"),
                   (lambda r: r.value("f_e_rel_error"), "smc: $f_e$", ":")],
         r"RMS($f - \hat{f}$) / RMS($f$) (–)", THRESHOLDS["estimation"],
         "force estimation (claim 4)"),
    ]
    pts = sorted((p, r) for p, r in phis.items() if r.ok)
    xs = np.array([p for p, _ in pts], dtype=float)
    div = np.array([r.diverged for _, r in pts], dtype=bool)
    ticks = [p for p, _ in pts] or [1.0]
    for ax, series, ylabel, limit, title in panels:
        top = limit or 0.0
        for fn, label, ls in series:
            ys = np.array([fn(r) for _, r in pts], dtype=float)
            if np.isfinite(ys).any():
                top = max(top, float(np.nanmax(ys)))
            ax.plot(xs, ys, ls=ls, marker="s", ms=5, color="C1", label=label)
            if div.any():
                ax.plot(xs[div], ys[div], "x", color="red", ms=11, mew=2, label="diverged run")
            if reference is not None and reference.ok:
                ax.axhline(fn(reference), color="0.55", ls=ls, lw=1.0,
                           label="impedance" + label[3:] + " (nominal, no φ)")
        if limit is not None:
            ax.axhline(limit, color="k", ls="--", lw=0.8, label="verdict threshold")
        if assumed is not None:
            ax.axvline(assumed, color="C3", ls=":", lw=1.0,
                       label=f"assumed φ = {_ms(assumed)} rad/s")
        ax.set_xscale("log")
        ax.xaxis.set_major_locator(FixedLocator(ticks))
        ax.xaxis.set_minor_locator(NullLocator())
        ax.set_xticklabels([_ms(p) for p in ticks], fontsize=7.5, rotation=60)
        ax.set_ylim(0, 1.7 * top if top > 0 else None)    # room for the legend
        ax.set_xlabel(r"boundary layer $\varphi_m = \varphi_s$ (rad/s)")
        ax.set_ylabel(ylabel)
        ax.set_title(title, fontsize=9)
        ax.grid(alpha=0.3)
        handles, labels = ax.get_legend_handles_labels()
        uniq = dict(zip(labels, handles))
        ax.legend(uniq.values(), uniq.keys(), fontsize=6.5, loc="upper right")
    ref = pts[0][1] if pts else None
    fig.suptitle("Sensitivity to the sliding-mode boundary layer (nominal case, smc"
                 + (f", {_delay_text(ref)}" if ref is not None else "") + ")", fontsize=10)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


# ---- the report ---------------------------------------------------------------------------
def scenario_table(sc) -> str:
    v = sc.values
    rows = [
        ("sample time dt", f"{v['dt'] * 1e3:g} ms"),
        ("duration", f"{v['duration']:g} s"),
        ("delays T1, T2 (Table 2 runs)", f"{v['channel']['T1'] * 1e3:g} ms, "
                                         f"{v['channel']['T2'] * 1e3:g} ms"),
        ("master plant m, c (true)", f"{v['master']['plant']['m']:g}, "
                                     f"{v['master']['plant']['c']:g}"),
        ("slave plant m, c (true)", f"{v['slave']['plant']['m']:g}, "
                                    f"{v['slave']['plant']['c']:g}"),
        ("impedance m̄, c̄, k̄ master / slave (Table 1)",
         f"{v['master']['impedance']['m_bar']:g}, {v['master']['impedance']['c_bar']:g}, "
         f"{v['master']['impedance']['k_bar']:g} / {v['slave']['impedance']['m_bar']:g}, "
         f"{v['slave']['impedance']['c_bar']:g}, {v['slave']['impedance']['k_bar']:g}"),
        ("observer gains L_h, L_e (Table 1)", f"{v['master']['observer']['gain']:g}, "
                                              f"{v['slave']['observer']['gain']:g}"),
        ("sliding K_g, φ master / slave", f"{v['master']['sliding']['k_g']:g}, "
                                          f"{v['master']['sliding']['phi']:g} / "
                                          f"{v['slave']['sliding']['k_g']:g}, "
                                          f"{v['slave']['sliding']['phi']:g}"),
        ("scale kp, kf", f"{v['scale']['kp']:g}, {v['scale']['kf']:g}"),
        ("operator k_h, b_h", f"{v['operator']['k_h']:g}, {v['operator']['b_h']:g}"),
        ("wall x_w, k_w, b_w", f"{v['wall']['x_w']:g} rad, {v['wall']['k_w']:g}, "
                               f"{v['wall']['b_w']:g}"),
        ("path (rise at, rise time, level, fall at, fall time)",
         f"{v['path']['t_rise']:g} s, {v['path']['rise_time']:g} s, "
         f"{v['path']['level']:g} rad, {v['path']['t_fall']:g} s, "
         f"{v['path']['fall_time']:g} s"),
        ("Table 2 cases (m̂_s, ĉ_s scale)", ", ".join(
            f"{n}: {c['m_hat_scale']:g}, {c['c_hat_scale']:g}"
            for n, c in v["cases"].items()) if "cases" in v else "-"),
    ]
    return "\n".join(["| parameter | value |", "|---|---|"] +
                     [f"| {a} | {b} |" for a, b in rows])


def phi_criteria_table(phis: dict[float, RunOutcome], x_w: float) -> str:
    """Where in the boundary-layer sweep each criterion of the verdicts passes."""
    track_lim = THRESHOLDS["tracking"] * abs(x_w)
    rows = [("stable contact (claim 3): contact kept, hold-force std/mean ≤ "
             f"{THRESHOLDS['oscillation']:.0%}", check_contact),
            (f"force estimation (claim 4): f_h and f_e errors ≤ "
             f"{THRESHOLDS['estimation']:.0%}", check_estimation),
            (f"free-motion tracking (claim 1): RMS ≤ {track_lim:.4g} rad",
             lambda r: check_tracking(r, track_lim))]
    lines = ["| criterion | passes at | fails at φ (rad/s) |", "|---|---|---|"]
    for text, fn in rows:
        passed = {p: fn(r).passed for p, r in sorted(phis.items()) if r.ok}
        judged = [p for p, ok in passed.items() if ok is not None]
        bad = [p for p in judged if not passed[p]]
        where = ("every swept φ" if judged and not bad else
                 describe_phis(passed) or "no swept φ")
        lines.append(f"| {text} | {where} | {', '.join(_ms(p) for p in bad) or '–'} |")
    return "\n".join(lines)


def phi_section(base, phis: dict[float, RunOutcome], phi_list: list[float], figures,
                default_label: str, x_w: float) -> list[str]:
    """REPORT.md's section on the boundary-layer sweep."""
    v = base.values
    fm, fs = v["master"]["sliding"], v["slave"]["sliding"]
    m_m, m_s, dt = v["master"]["plant"]["m"], v["slave"]["plant"]["m"], v["dt"]
    reused = [p for p, r in phis.items() if r.spec.phi is None]
    too_small = [x for x in phi_list           # the sampled sliding loop's limit, either side
                 if max(fs["k_g"] * dt / (x * m_s), fm["k_g"] * dt / (x * m_m)) >= 2]
    md = [
        "## Sensitivity: the sliding-mode boundary layer",
        "",
        f"The sliding gains are assumptions of `config/paper.yaml` ("
        + (f"K_g = {fm['k_g']:g} N·m" if fm["k_g"] == fs["k_g"] else
           f"K_g = {fm['k_g']:g} / {fs['k_g']:g} N·m master / slave")
        + f", {phi_text(fm['phi'], fs['phi'])}"
        + (" on both sides" if fm["phi"] == fs["phi"] else "") + "; the paper gives "
        f"none). This sweep repeats the nominal case under the sliding-mode controller "
        f"at {default_label} with the boundary layer φ_m = φ_s ∈ "
        f"{{{', '.join(_ms(p) for p in phi_list)}}} rad/s, everything else as in Table 2, "
        "each run through the same launcher into its own bag"
        + (f"; the φ = {_ms(reused[0])} rad/s point is the Table 2 run" if reused else "")
        + ". Only the nominal case is swept: the off-nominal Table 2 cases are judged at the "
        "assumed φ only. Also in [phi_sweep.md](phi_sweep.md) and "
        "[phi_sweep.csv](phi_sweep.csv).",
        "",
        f"Inside its boundary layer the sliding term K_g·sat(s/φ) is the linear gain K_g/φ "
        f"(slave: {fs['k_g'] / fs['phi']:g} N·m·s/rad at the assumed φ, "
        f"{fs['k_g'] / max(phi_list):g} N·m·s/rad at φ = {_ms(max(phi_list))} rad/s). "
        "docs/derivation.md §5 and docs/stability.md (\"Sliding mode, inside the boundary "
        "layer\") analyse how this gain, the stiff wall and the force observer make the "
        "contact loop oscillate. The sampled loop of the sliding term needs "
        f"K_g·dt/(φ·m) < 2 (m the true plant mass); at the assumed φ it is "
        f"{fs['k_g'] * dt / (fs['phi'] * m_s):.2g} on the slave and "
        f"{fm['k_g'] * dt / (fm['phi'] * m_m):.2g} on the master; "
        + ("every swept φ meets it." if not too_small else
           f"φ = {', '.join(_ms(x) for x in too_small)} rad/s violate(s) it."),
        "",
        "Where each criterion of the verdicts passes in this sweep (the thresholds of the "
        "claims; the verdicts of claims 3 and 4 quote the first two rows):",
        "",
        phi_criteria_table(phis, x_w),
        "",
    ]
    cap = ("Boundary-layer sweep: hold-force std/mean, free-motion tracking RMS and the "
           "relative force-estimation errors against φ_m = φ_s, with the verdict thresholds "
           "(dashed) and the impedance controller's nominal run (grey).")
    if "phi_sweep" in figures:
        md += [f"![{cap}]({figures['phi_sweep']})", "", f"*{cap}*", ""]
    md += [markdown_table([phis[p] for p in sorted(phis)], False, phi=True), ""]
    return md


def write_report(out: Path, argv: list[str], base, matrix, sweep, claims, figures,
                 total_wall: float, delays: list[float], runs_in_order,
                 phis: dict[float, RunOutcome] | None = None,
                 phi_list: list[float] | None = None) -> None:
    x_w = base.wall.x_w
    path = base.path
    default_label = _delay_text(matrix[("nominal", "smc")]) if ("nominal", "smc") in matrix \
        else "default delay"
    cmd = " ".join(["teleop-report"] + argv)
    md = [
        "# Reproducing the paper's experiments (Tabatabaei, Zaeri, Vahedi 2020, Sec. 4)",
        "",
        f"Generated by `{cmd}` on {datetime.now().strftime('%Y-%m-%d %H:%M')} in "
        f"{total_wall:.0f} s wall ({len(runs_in_order)} runs, sequential, "
        f"{os.cpu_count()} CPUs). Every run went through the distributed system "
        "(`teleop_bringup.launch.Launcher`, lock-step mode: master, slave, channel and "
        "recorder as separate ROS 2 processes) and every number below was computed from "
        "its MCAP bag (`bags/`, not committed; regenerate with `make report`).",
        "",
        "The paper gives figures and no numbers, and leaves out the plants, delays, "
        "scale factors, sliding gains, operator, wall stiffness and path: those are the "
        "assumptions of `config/paper.yaml` (README.md, \"Assumptions\"), so the verdicts "
        "below are about this scenario, not about the authors' unpublished one.",
        "",
        "## Summary: the claims of the paper, measured",
        "",
    ] + [f"{i}. {c.title}: {c.verdict}." for i, c in enumerate(claims, 1)] + [
        "",
        "Thresholds, numbers and details: [Claims of the paper](#claims-of-the-paper).",
        "",
        "## Scenario",
        "",
        scenario_table(base),
        "",
        "## Figures",
        "",
    ]
    captions = {
        "fig3": "Fig. 3: master and slave position, nominal case, sliding-mode controller.",
        "fig4": "Fig. 4: slave position under the impedance controller, the three Table 2 "
                "cases superposed (bottom: difference from the nominal case).",
        "fig5": "Fig. 5: the same under the sliding-mode controller (same scale).",
        "fig6": "Fig. 6: true against estimated operator force f_h and environment force "
                "f_e (nominal case, sliding-mode controller).",
        "sweep": "Delay sweep: the metrics of the verdicts against T1 = T2 (nominal case).",
    }
    for key in ("fig3", "fig4", "fig5", "fig6"):
        if key in figures:
            md += [f"![{captions[key]}]({figures[key]})", "", f"*{captions[key]}* "
                   f"([{figures[key]}]({figures[key]}))", ""]
        else:
            md += [f"*{captions[key]}* — not drawn: the runs it needs did not produce a "
                   "readable bag.", ""]
    md += [
        "## Metrics (Table 2 cases × controllers)",
        "",
        f"All at {default_label}. Also in [metrics.md](metrics.md) and "
        "[metrics.csv](metrics.csv) (full precision, plus the hold-phase contact fraction "
        "and the relative errors).",
        "",
        markdown_table([matrix[k] for k in sorted(matrix, key=_matrix_order)], True),
        "",
        "## Claims of the paper",
        "",
        "Each verdict is computed from the measured numbers by these thresholds "
        "(engineering tolerances set in `teleop_analysis/report.py`, `THRESHOLDS`; the "
        "numbers behind every verdict are listed, so a reader with other tolerances can "
        "re-judge them):",
        "",
        f"- free-motion tracking: RMS of x_s − kp·x_m(t − T1) over free motion ≤ "
        f"{THRESHOLDS['tracking']:.0%} of the free-motion range |x_w| = "
        f"{THRESHOLDS['tracking'] * abs(x_w):.4g} rad;",
        f"- robustness: in every Table 2 case the run does not diverge, meets the tracking "
        f"threshold, and its slave trajectory stays within an RMS "
        f"{THRESHOLDS['deviation']:.0%} of |x_w| = {THRESHOLDS['deviation'] * abs(x_w):.4g}"
        f" rad of the nominal-case trajectory (what Figs. 4-5 compare);",
        f"- stable contact: no divergence, contact (f_e > 0) during ≥ "
        f"{THRESHOLDS['contact_kept']:.0%} of the hold phase "
        f"({path.t_rise + path.rise_time:g}-{path.t_fall:g} s, the path at its level), and "
        f"contact-force oscillation (std in the hold phase) ≤ "
        f"{THRESHOLDS['oscillation']:.0%} of the mean contact force;",
        f"- force estimation: RMS(f − f̂) ≤ {THRESHOLDS['estimation']:.0%} of RMS(f) over "
        f"the run, for the operator force f_h and the environment force f_e.",
        "",
        "A claim is judged on the runs the paper shows (the proposed sliding-mode "
        "controller; nominal case, or all three cases for robustness and contact) at the "
        "default delay, then at every delay of the sweep: *holds* if it passes everywhere, "
        "*holds only when ...* names the delays where it passes, *does not hold* if it "
        "fails at the default delay. A diverged run fails every criterion."
        + (" Claims 3 and 4 also name the assumed boundary layer φ and say where in the "
           "boundary-layer sweep (nominal case, smc, default delay; "
           "[Sensitivity](#sensitivity-the-sliding-mode-boundary-layer)) they hold."
           if phis else ""),
        "",
    ]
    for i, c in enumerate(claims, 1):
        md += [f"{i}. **{c.title}** — {c.verdict}.", f"   - paper: {c.paper}."]
        md += [f"   - {line}" for line in c.numbers]
        md.append("")
    md += [
        "## Delay sweep (nominal case, T1 = T2)",
        "",
        f"Delays {', '.join(_ms(d) for d in delays)} ms, both controllers; also in "
        "[sweep.md](sweep.md) and [sweep.csv](sweep.csv). A diverged run is kept: its "
        "metrics cover the steps before the divergence.",
        "",
    ]
    if "sweep" in figures:
        md += [f"![{captions['sweep']}]({figures['sweep']})", ""]
    md += [markdown_table([sweep[k] for k in sorted(sweep)], False), ""]
    if phis:
        md += phi_section(base, phis, phi_list or sorted(phis), figures, default_label, x_w)
    md += [
        "## Definitions",
        "",
        "- *tracking RMS*: RMS of x_s(t) − kp·x_m(t − T1) over free motion (f_e = 0, "
        "t ≥ T1), rad;",
        "- *peak penetration*: max(x_s − x_w, 0), rad;",
        "- *hold force mean ± std*: f_e while the path holds its level and the slave "
        "touches the wall; the std is the contact-force oscillation, N·m;",
        "- *f_h / f_e RMS error*: RMS of f − f̂ over the run, N·m (in brackets: relative "
        "to the RMS of f);",
        "- *peak |s|*: max |s| of each side after the reaching phase (t > 1 s), rad/s (the "
        "stations compute s under both controllers; only the sliding-mode controller acts "
        "on it, so for the impedance rows it is for comparison only);",
        "- *x_s dev. from nominal*: RMS of x_s(case) − x_s(nominal case) for the same "
        "controller, rad;",
        "- *diverged*: the nodes' divergence criterion (|state| > 1e3 or not finite) "
        "stopped the run.",
        "",
        "## Runs",
        "",
        "| run | bag | status | wall time (s) |",
        "|---|---|---|---|",
    ]
    for r in runs_in_order:
        st = ("diverged" if r.diverged else "ok" if r.ok and not r.note
              else f"failed: {r.note}")
        md.append(f"| {r.name} | bags/{r.bag.name} | {st} | {r.wall_time:.1f} |")
    md += ["", f"Total wall time of the report: {total_wall:.0f} s.", ""]
    (out / "REPORT.md").write_text("\n".join(md))


def _matrix_order(key: tuple[str, str]) -> tuple[int, int]:
    case, ctrl = key
    return (CONTROLLERS.index(ctrl) if ctrl in CONTROLLERS else 9,
            CASES.index(case) if case in CASES else 9)


# ---- main ---------------------------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=PROG, description="Run the paper's experiment matrix on the distributed system "
        "(lock-step, one bag per run) and write figures 3-6, the metrics table, the verdict "
        "on each of the paper's claims, a delay sweep and a sweep of the sliding-mode "
        "boundary layer φ into a report directory. Runs are "
        "sequential; the full default report takes several minutes (the 1 ms runs are the "
        "slowest: the channel's lookahead is one step).")
    p.add_argument("--out", metavar="DIR", default=str(DEFAULT_OUT),
                   help=f"report directory (default: {DEFAULT_OUT}); bags go to DIR/bags/")
    p.add_argument("--duration", type=float, metavar="S",
                   help="simulated seconds per run (default: the scenario file's)")
    p.add_argument("--delays", type=float, nargs="+", metavar="MS",
                   default=list(DEFAULT_DELAYS_MS),
                   help="the sweep's delays T1 = T2 in ms (default: 1 10 50 100 200); "
                        "each must be a whole number of samples")
    p.add_argument("--phis", type=float, nargs="+", metavar="RAD_S",
                   default=list(DEFAULT_PHIS),
                   help="the boundary-layer sweep's φ_m = φ_s in rad/s (smc, nominal case, "
                        "default delay; default: "
                        f"{' '.join(_ms(x) for x in DEFAULT_PHIS)}); each must be > 0")
    p.add_argument("--config", metavar="FILE",
                   help="scenario file (default: config/paper.yaml)")
    p.add_argument("--set", dest="overrides", action="append", default=[],
                   metavar="SECTION.KEY=VALUE",
                   help="override one scenario value for every run, e.g. wall.k_w=500 "
                        "(repeatable; case and controller are set by the matrix)")
    return p


def main(argv: list[str] | None = None) -> int:
    from teleop_scenario.config import ConfigError, load_scenario

    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    out = Path(args.out)
    delays = sorted(set(args.delays))
    phi_list = sorted(set(args.phis))

    def scenario(case: str, controller: str, delay_ms: float | None,
                 phi: float | None = None):
        extra = [] if delay_ms is None else [f"channel.T1={delay_ms / 1e3!r}",
                                             f"channel.T2={delay_ms / 1e3!r}"]
        if phi is not None:
            extra += [f"master.sliding.phi={phi!r}", f"slave.sliding.phi={phi!r}"]
        return load_scenario(args.config, case=case, controller=controller,
                             duration=args.duration, overrides=list(args.overrides) + extra)

    try:   # every configuration is checked before the first run starts
        base = scenario("nominal", "smc", None)
        plan_matrix = [(RunSpec(case, ctrl, None), scenario(case, ctrl, None))
                       for ctrl in CONTROLLERS for case in CASES]
        plan_sweep = [(RunSpec("nominal", ctrl, d), scenario("nominal", ctrl, d))
                      for ctrl in CONTROLLERS for d in delays]
        plan_phi = [(RunSpec("nominal", "smc", None, phi), scenario("nominal", "smc", None, phi))
                    for phi in phi_list]
    except ConfigError as err:
        print(f"{PROG}: error: {err}", file=sys.stderr)
        return EXIT_CONFIG
    default_ms = (base.values["channel"]["T1"] * 1e3, base.values["channel"]["T2"] * 1e3)
    # a sweep point at the default delay (same steps both ways) is the Table 2 run
    reuse = {d for d in delays if base.d1 == base.d2 and
             plan_sweep[0][1].dt == base.dt and round(d / 1e3 / base.dt) == base.d1}
    to_run = [(s, sc) for s, sc in plan_sweep if s.delay_ms not in reuse]
    # a φ equal to the scenario's own on both sides is the Table 2 nominal smc run
    base_phi = (base.values["master"]["sliding"]["phi"], base.values["slave"]["sliding"]["phi"])
    reuse_phi = {phi for phi in phi_list if base_phi == (phi, phi)}
    to_run_phi = [(s, sc) for s, sc in plan_phi if s.phi not in reuse_phi]
    bags = out / "bags"
    bags.mkdir(parents=True, exist_ok=True)
    gi = out / ".gitignore"
    if not gi.exists():
        gi.write_text("# the report's MCAP bags and run logs: regenerate with `make report`\n"
                      "bags/\n")

    start = time.monotonic()
    progress = Progress(len(plan_matrix) + len(to_run) + len(to_run_phi))
    matrix: dict[tuple[str, str], RunOutcome] = {}
    sweep: dict[tuple[str, float], RunOutcome] = {}
    phis: dict[float, RunOutcome] = {}
    order: list[RunOutcome] = []
    try:
        nominal_x_s: dict[str, np.ndarray] = {}
        for spec, sc in plan_matrix:      # nominal first per controller: deviations need it
            bag = bags / f"{spec.name(default_ms)}.mcap"
            r = launch_run(spec, sc, bag, progress, keep_traj=True,
                           nominal_x_s=nominal_x_s.get(spec.controller))
            if spec.case == "nominal" and r.traj is not None:
                nominal_x_s[spec.controller] = r.traj.column("x_s")
                r.derived["x_s_deviation"] = 0.0
            matrix[(spec.case, spec.controller)] = r
            order.append(r)
        for spec, sc in plan_sweep:
            if spec.delay_ms in reuse:
                sweep[(spec.controller, spec.delay_ms)] = matrix[("nominal", spec.controller)]
                continue
            bag = bags / f"{spec.name(default_ms)}.mcap"
            r = launch_run(spec, sc, bag, progress, keep_traj=False)
            sweep[(spec.controller, spec.delay_ms)] = r
            order.append(r)
        for spec, sc in plan_phi:
            if spec.phi in reuse_phi:
                if ("nominal", "smc") in matrix:
                    phis[spec.phi] = matrix[("nominal", "smc")]
                continue
            bag = bags / f"{spec.name(default_ms)}.mcap"
            r = launch_run(spec, sc, bag, progress, keep_traj=False)
            phis[spec.phi] = r
            order.append(r)
    except KeyboardInterrupt:
        progress.close()
        print(f"{PROG}: interrupted; no report written", file=sys.stderr)
        return EXIT_INTERRUPTED
    progress.close()

    print(f"{PROG}: runs done in {time.monotonic() - start:.0f} s; writing the report",
          file=sys.stderr)
    x_w = base.wall.x_w
    figures: dict[str, str] = {}
    nom_smc = matrix.get(("nominal", "smc"))
    if nom_smc is not None and nom_smc.traj is not None:
        fig3(nom_smc, out / "fig3.png", x_w)
        fig6(nom_smc, out / "fig6.png")
        figures["fig3"], figures["fig6"] = "fig3.png", "fig6.png"
    peak_dev = 0.0
    for r in matrix.values():
        x_nom = nominal_x_s.get(r.spec.controller)
        if r.traj is not None and x_nom is not None:
            x = r.traj.column("x_s")
            n = min(len(x), len(x_nom))
            d = np.abs(x[:n] - x_nom[:n])
            if d.size and np.isfinite(d).all():
                peak_dev = max(peak_dev, float(d.max()))
    dev_ylim = max(peak_dev * 1.15, THRESHOLDS["deviation"] * abs(x_w) * 1.5, 1e-3)
    for key, ctrl, ttl in (("fig4", "impedance", "impedance controller"),
                           ("fig5", "smc", "sliding-mode controller")):
        runs = {case: matrix[(case, ctrl)] for case in CASES if (case, ctrl) in matrix}
        if any(r.traj is not None for r in runs.values()):
            ref = runs.get("nominal") or next(iter(runs.values()))
            fig_cases(runs, out / f"{key}.png", x_w,
                      f"{'Fig. 4' if key == 'fig4' else 'Fig. 5'} — slave position, "
                      f"{ttl}, Table 2 cases ({_delay_text(ref)})", dev_ylim)
            figures[key] = f"{key}.png"
    if sweep:
        fig_sweep(sweep, out / "sweep.png", x_w)
        figures["sweep"] = "sweep.png"
    if phis:
        fig_phi(phis, out / "phi_sweep.png", x_w, matrix.get(("nominal", "impedance")),
                base_phi[0] if base_phi[0] == base_phi[1] else None)
        figures["phi_sweep"] = "phi_sweep.png"

    matrix_runs = [matrix[k] for k in sorted(matrix, key=_matrix_order)]
    sweep_runs = [sweep[k] for k in sorted(sweep)]
    write_csv(out / "metrics.csv", matrix_runs)
    write_csv(out / "sweep.csv", sweep_runs)
    (out / "metrics.md").write_text(
        "# Metrics: Table 2 cases × controllers\n\n" + markdown_table(matrix_runs, True)
        + "\n\nSee REPORT.md for the definitions and the verdicts.\n")
    (out / "sweep.md").write_text(
        "# Delay sweep (nominal case, T1 = T2)\n\n" + markdown_table(sweep_runs, False)
        + "\n\nSee REPORT.md for the definitions.\n")
    phi_runs = [phis[p] for p in sorted(phis)]
    write_csv(out / "phi_sweep.csv", phi_runs, PHI_CSV_FIELDS)
    default_label = _delay_text(nom_smc) if nom_smc is not None else "the default delay"
    (out / "phi_sweep.md").write_text(
        f"# Boundary-layer sweep (nominal case, smc, {default_label}, φ_m = φ_s)\n\n"
        + markdown_table(phi_runs, False, phi=True)
        + "\n\nSee REPORT.md for the definitions and the verdicts.\n")
    claims = judge(matrix, sweep, x_w, default_label, phis)
    total = time.monotonic() - start
    write_report(out, argv, base, matrix, sweep, claims, figures, total, delays, order,
                 phis, phi_list)
    print(f"{PROG}: wrote {out / 'REPORT.md'} ({len(order)} runs, {total:.0f} s wall)")
    for i, c in enumerate(claims, 1):
        print(f"  claim {i}: {c.title}: {c.verdict.replace('**', '')}")
    failed = [r.name for r in order if not r.ok or (r.note and not r.diverged)]
    if failed:
        print(f"{PROG}: {len(failed)} run(s) failed: {', '.join(failed)}", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
