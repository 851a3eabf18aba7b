"""The 2-DOF experiment of the report (issue 15): the paper's n-DOF statement, measured.

``python -m teleop_analysis.njoint_report [--out DIR] [--duration S] [--no-max-delay]`` runs
config/planar2.yaml through the distributed system (lock-step, the same Launcher as
teleop-report) for the controllers with an n-joint form, nominal case, and the paper's two
under Table 2's over/under cases; checks each bag bit-exact against the reference simulator;
writes DIR/NJOINT.md (default docs/report/) with task-space figures (the tips' paths, master
against slave; the contact force, MuJoCo's against the observer's), the metrics on the phase
windows of the path, the stability analysis (teleop_analysis.njoint_stability) and a verdict
on the paper's statement with its criterion.

A separate module and command so that teleop-report can include it without this module
importing it: ``njoint_report.run(out, duration, max_delay, echo) -> Section`` returns the
markdown and the figure names (the lead's hook).
"""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from teleop_runs.criteria import CRITERIA
from teleop_scenario.config import default_config_path

from .cases import heaviest_case, reference_case
from .provenance import stamp_written

PROG = "njoint_report"
CONFIG = "planar2.yaml"
CONTROLLERS = ("impedance", "smc", "pd", "wave", "tdpa")
CASE_CONTROLLERS = ("impedance", "smc")
# the criterion, fixed before the runs (see _verdict)
FORCE_LIMIT = CRITERIA.estimation          # hold-phase RMS tip-force error / mean force
TRACK_LIMIT = CRITERIA.arm_tracking        # m, free-motion tip tracking RMS
PENETRATION_LIMIT = CRITERIA.arm_penetration   # m


@dataclass
class Run:
    controller: str
    case: str
    scenario: object
    status: int = -1
    wall: float = 0.0
    metrics: object = None
    cols: dict | None = None
    bit_exact: bool | None = None
    note: str = ""
    diverged_at: float | None = None
    divergence: object = None      # teleop_runs.divergence.Divergence: no run to read back

    @property
    def name(self) -> str:
        return f"planar2_{self.case}_{self.controller}"

    @property
    def ok(self) -> bool:
        return self.status == 0 and self.metrics is not None and not self.metrics.diverged


@dataclass
class Section:
    markdown: str
    figures: list[str] = field(default_factory=list)
    runs: list[Run] = field(default_factory=list)


def _scenario(controller: str, case: str, duration: float | None, overrides=()):
    from teleop_scenario.config import default_config_path, load_scenario
    return load_scenario(default_config_path(CONFIG), controller=controller, case=case,
                         duration=duration, overrides=list(overrides))


def file_cases(config: str = CONFIG) -> dict[str, dict[str, float]]:
    """Table 2's cases as the scenario file names them (teleop_analysis.cases)."""
    from teleop_scenario.config import default_config_path, load_scenario
    return dict(load_scenario(default_config_path(config), controller=CONTROLLERS[0])
                .values["cases"])


def plan_runs(duration: float | None = None, overrides=()) -> list[Run]:
    """The runs of the experiment, every scenario validated (ConfigError if one is bad):
    every controller in the exact-model case, the paper's two in the file's other cases."""
    cases = file_cases()
    ref = reference_case(cases)
    plan = [Run(c, ref, _scenario(c, ref, duration, overrides)) for c in CONTROLLERS]
    return plan + [Run(c, case, _scenario(c, case, duration, overrides))
                   for c in CASE_CONTROLLERS for case in cases if case != ref]


def launch(run: Run, bags: Path, echo, reuse: bool = False) -> Run:
    """One recorded lock-step run (:func:`teleop_analysis.recorded.record`, with ``reuse``
    an up-to-date bag read again); metrics, columns and the bit-exact check."""
    from teleop_runs.bag.reader import read_trajectory
    from teleop_runs.kinds import compute_metrics
    from teleop_runs.sim import run_reference
    from teleop_runs.trajectory import max_column_difference

    from .recorded import record
    sc = run.scenario
    bag = bags / f"{run.name}.mcap"
    res = record(sc, bag, reuse=reuse)
    run.status, run.wall, run.diverged_at = res.status, res.wall_time, res.diverged_at
    try:
        traj = read_trajectory(bag)
    except Exception as err:          # no readable trajectory: reported as such
        if run.diverged_at is not None:   # diverged before both sides' telemetry was out
            from teleop_runs.divergence import find
            run.divergence = div = find(bag, run.diverged_at, res.run_id)
            run.note = (f"DIVERGED at {run.diverged_at:.3f} s ({div.what}), before the "
                        f"telemetry of both sides was recorded (rows: "
                        + ", ".join(f"{k} {v}" for k, v in div.rows.items()) + ")")
        else:
            run.note = res.no_bag(err)
        echo(f"{run.name}: status {run.status}, {run.note}")
        return run
    run.cols = traj.table()
    run.metrics = compute_metrics(run.cols, sc, diverged=run.diverged_at is not None)
    ref = run_reference(sc).trajectory      # stops where the run diverges, as the nodes do
    n = min(len(ref), len(traj))
    run.bit_exact = ((len(ref) == len(traj) or run.diverged_at is not None) and n > 0
                     and max_column_difference({k: v[:n] for k, v in ref.master.items()},
                                       {k: v[:n] for k, v in traj.master.items()}) == 0.0
                     and max_column_difference({k: v[:n] for k, v in ref.slave.items()},
                                       {k: v[:n] for k, v in traj.slave.items()}) == 0.0)
    echo(f"{run.name}: status {run.status}, {run.wall:.1f} s wall, bit-exact "
         f"{'yes' if run.bit_exact else 'NO'}")
    return run


# ---- figures -------------------------------------------------------------------------------
def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def fig_paths(runs: list[Run], path: Path, wall) -> None:
    plt = _plt()
    fig, axes = plt.subplots(1, len(runs), figsize=(5 * len(runs), 4.6), squeeze=False,
                             constrained_layout=True)
    for ax, r in zip(axes[0], runs):
        c = r.cols
        ax.plot(c["p_d_x"], c["p_d_y"], "k:", lw=1, label="operator's target $p_d$")
        ax.plot(c["p_m_x"], c["p_m_y"], lw=1.2, label="master tip")
        ax.plot(c["p_s_x"], c["p_s_y"], "--", lw=1.2, label="slave tip")
        ax.axvline(wall.x_w - wall.radius, color="r", lw=0.8, ls="--",
                   label="wall (tip centre at contact)")
        ax.set_title(f"{r.controller}, {r.case}")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower left")
    fig.suptitle("End-effector paths in the arm's plane, master against slave")
    fig.savefig(path, dpi=90)
    plt.close(fig)


def fig_forces(runs: list[Run], path: Path) -> None:
    from teleop_runs.metrics.arm import contact_mask, tip_forces
    plt = _plt()
    fig, axes = plt.subplots(len(runs), 2, figsize=(12, 3.2 * len(runs)), squeeze=False,
                             constrained_layout=True)
    for row, r in zip(axes, runs):
        c, sc = r.cols, r.scenario
        t = c["t"]
        f, f_hat = tip_forces(c, sc)
        joints = sc.values["robots"]["joints"]
        contact = contact_mask(c, joints)
        for ax in row:
            if contact.any():
                a, b = t[np.argmax(contact)], t[len(contact) - 1 - np.argmax(contact[::-1])]
                ax.axvspan(a, b, color="0.92", zorder=0)
            ax.grid(alpha=0.3)
        row[0].plot(t, f[:, 0], lw=1, label="normal force $f_{e,x}$, MuJoCo")
        row[0].plot(t, f_hat[:, 0], "--", lw=1, label=r"$\hat f_{e,x}$, observer")
        row[0].plot(t, f[:, 1], lw=1, label="$f_{e,y}$, MuJoCo")
        row[0].plot(t, f_hat[:, 1], "--", lw=1, label=r"$\hat f_{e,y}$, observer")
        row[0].set_ylabel("tip force (N)")
        row[0].set_title(f"{r.controller}, {r.case}: contact force, task space")
        for j in joints:
            row[1].plot(t, c[f"f_e__{j}"], lw=1, label=fr"$\tau_e$ {j}, MuJoCo")
            row[1].plot(t, c[f"f_e_hat__{j}"], "--", lw=1, label=fr"$\hat\tau_e$ {j}")
        row[1].set_ylabel("joint torque (N·m)")
        row[1].set_title("the same in joint space")
        for ax in row:
            ax.legend(fontsize=7, ncol=2, loc="lower right")
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    fig.savefig(path, dpi=90)
    plt.close(fig)


# ---- tables and the verdict ------------------------------------------------------------------
def _f(x, scale=1.0, nd=3) -> str:
    return "n/a" if x is None or x != x else f"{x * scale:.{nd}f}"


def metrics_table(runs: list[Run]) -> str:
    head = ("| run | bit-exact | tracking RMS free (rad) | tips (mm) | peak penetration (mm) "
            "| hold force (N) | tip-force RMS error, contact (N) | τ_e RMS error, contact (N·m) "
            "| τ_h RMS error (N·m) |")
    lines = [head, "|" + "---|" * 9]
    for r in runs:
        m = r.metrics
        if m is None:
            lines.append(f"| {r.controller}, {r.case} | – | {r.note} |" + " |" * 6)
            continue
        lines.append(
            f"| {r.controller}, {r.case}"
            + (f" (DIVERGED at {r.diverged_at:.3f} s)" if m.diverged else "") + " | "
            f"{'yes' if r.bit_exact else 'NO'} | {_f(m.tracking_rms, 1, 5)} | "
            f"{_f(m.task_tracking_rms, 1e3, 2)} | {_f(m.peak_penetration, 1e3, 3)} | "
            f"{_f(m.hold_force_mean)} ± {_f(m.hold_force_std)} | {_f(m.force_rms_error)} | "
            f"{_f(m.f_e_rms_error_contact, 1, 4)} | {_f(m.f_h_rms_error, 1, 4)} |")
    return "\n".join(lines)


def phase_table(r: Run) -> str:
    lines = ["| phase | window (s) | contact | tip tracking RMS, free (mm) | normal force (N) "
             "| tip-force RMS error (N) |", "|---|---|---|---|---|---|"]
    for name, p in r.metrics.phases.items():
        lines.append(f"| {name} | {p['start']:g}–{p['end']:g} | {p['contact_share'] * 100:.0f} % | "
                     f"{_f(p['task_tracking_rms'], 1e3, 2)} | {_f(p['force_mean'])} | "
                     f"{_f(p['force_rms_error'])} |")
    return "\n".join(lines)


def verdict(runs: list[Run]) -> tuple[str, list[str]]:  # noqa: C901 (one table of checks)
    """The criterion (fixed before the runs): for each of the paper's two controllers in the
    nominal case, the run (a) stays bounded, (b) has a hold-phase tip-force RMS error at most
    FORCE_LIMIT of the mean normal force, (c) tracks in free motion within TRACK_LIMIT, (d)
    penetrates the wall at most PENETRATION_LIMIT, and (e) the distributed run equals the
    reference bit for bit."""
    rows, passed = [], []
    for r in runs:
        if r.case != reference_case(file_cases()) or r.controller not in CASE_CONTROLLERS:
            continue
        m = r.metrics
        if m is None:
            rows.append(f"{r.controller}: no run ({r.note})")
            passed.append((r.controller, False))
            continue
        hold = m.phases.get("hold", {})
        ratio = (hold.get("force_rms_error", float("nan")) / m.hold_force_mean
                 if m.hold_force_mean == m.hold_force_mean else float("nan"))
        checks = {"bounded": not m.diverged,
                  f"hold force error ≤ {FORCE_LIMIT:.0%}": ratio <= FORCE_LIMIT,
                  f"free tracking ≤ {TRACK_LIMIT * 1e3:g} mm": m.task_tracking_rms <= TRACK_LIMIT,
                  f"penetration ≤ {PENETRATION_LIMIT * 1e3:g} mm":
                      m.peak_penetration <= PENETRATION_LIMIT,
                  "bit-exact": bool(r.bit_exact)}
        passed.append((r.controller, all(checks.values())))
        rows.append(f"{r.controller}: " + ", ".join(
            f"{k} {'✓' if v else '✗'}" for k, v in checks.items())
            + f" (hold force error {ratio:.1%}, tips {m.task_tracking_rms * 1e3:.2f} mm, "
              f"penetration {m.peak_penetration * 1e3:.3f} mm)")
    good = [c for c, ok in passed if ok]
    bad = [c for c, ok in passed if not ok]
    if passed and not bad:
        word = "**holds** for both of the paper's controllers"
    elif good:
        word = (f"**holds for {', '.join(good)}, does not hold for {', '.join(bad)}** "
                "(the criterion item it misses is marked ✗ above)")
    else:
        word = "**does not hold** for either of the paper's controllers"
    return word, rows


def stability_text(scenario, max_delay: bool, echo) -> tuple[str, dict]:
    from . import njoint_stability
    r = njoint_stability.report(scenario, max_delay=max_delay,
                                progress=lambda line: echo(f"stability: {line}"))
    return "\n".join(njoint_stability.text(r)), r


def run(out: Path, duration: float | None = None, max_delay: bool = True,
        echo=lambda s: print(f"{PROG}: {s}", file=sys.stderr), overrides=(),
        bags: Path | None = None, reuse: bool = False) -> Section:
    """Run the 2-DOF experiment, write its figures into ``out``; the markdown section.

    Parameters
    ----------
    out : Path
        Folder of the figures (and of ``bags/`` unless ``bags`` is given).
    duration : float, optional
        s, every run's simulated time (None: the scenario file's).
    max_delay : bool
        Run the time-domain max-delay bisection (about 20 reference runs).
    echo : callable
        Takes one progress line per run and per stability step.
    overrides : sequence of str
        ``section.key=value`` items applied to every run's scenario (teleop-sim's --set).
    bags : Path, optional
        Where the runs' bags go (default ``out/bags``).
    reuse : bool
        Read an up-to-date bag again instead of launching (:mod:`teleop_analysis.recorded`).
    """
    from teleop_scenario.arm import wall_spec
    bags = bags if bags is not None else out / "bags"
    bags.mkdir(parents=True, exist_ok=True)
    plan = plan_runs(duration, overrides)
    start = time.monotonic()
    runs = []
    for i, r in enumerate(plan, 1):
        echo(f"run {i}/{len(plan)}: {r.name}, {r.scenario.duration:g} s simulated")
        runs.append(launch(r, bags, echo, reuse))
    ref = reference_case(file_cases())
    nominal = [r for r in runs if r.case == ref and r.cols is not None]
    base = plan[1].scenario if len(plan) > 1 else plan[0].scenario
    figures = []
    if nominal:
        fig_paths(nominal, out / "njoint_paths.png", wall_spec(base))
        fig_forces([r for r in nominal if r.controller in CASE_CONTROLLERS] or nominal,
                   out / "njoint_forces.png")
        figures = ["njoint_paths.png", "njoint_forces.png"]
    stab = {}
    stab_lines = []
    for ctrl in CASE_CONTROLLERS:
        text, stab[ctrl] = stability_text(_scenario(ctrl, ref, None), max_delay, echo)
        stab_lines.append(f"`{ctrl}`:\n\n```\n{text}\n```\n")
    word, rows = verdict(runs)
    wall = time.monotonic() - start
    md = _markdown(runs, base, figures, stab_lines, stab, word, rows, wall, max_delay)
    return Section(md, figures, runs)


def _markdown(runs, base, figures, stab_lines, stab, word, rows, wall, max_delay) -> str:
    ref = reference_case(file_cases())
    nom = {r.controller: r for r in runs if r.case == ref and r.metrics is not None}
    v = base.values
    ch = v["channel"]
    parts = [
        "## The 2-DOF experiment: the paper's n-DOF statement",
        "",
        'The paper states (Sec. 2) that "the presented algorithm will be also related for '
        'system with n-degrees of freedom". Tested here on two 2-link planar arms in a '
        "vertical plane (gravity 9.81 m/s²), the slave and its wall stepped by MuJoCo, the "
        "master a MuJoCo arm too (`config/planar2.yaml`, docs/njoint.md): the momentum "
        "observer and the joint-space laws of docs/derivation.md §13 with M(q) as the nominal "
        "model; the operator a task-space spring-damper "
        f"(K_h = {v['operator']['k_h']:g} N/m, B_h = {v['operator']['b_h']:g} N·s/m) toward a "
        "target that reaches in free space, goes 4 cm behind the wall (contact), holds the "
        f"push and releases; T1 = {ch['T1'] * 1e3:g} ms, T2 = {ch['T2'] * 1e3:g} ms. Every run "
        "goes through the distributed system (lock-step, `teleop-launch`) and is checked bit "
        "for bit against `teleop-sim`.",
        "",
    ]
    parts += [f"![{f}]({f})" for f in figures] + [""]
    parts += ["### Metrics", "", metrics_table(runs), "",
              "Tracking: free motion (no contact), |q_s − kp q_m(t − T1)| and the tips' "
              "|p_s − p_m(t − T1)|. Forces: MuJoCo's contact torque (−qfrc_constraint) against "
              "the observer's, in joint space and as tip forces J_s^-T τ (N). Hold force: the "
              "normal force over the `hold` phase, mean ± standard deviation.", ""]
    for ctrl in CASE_CONTROLLERS:
        if ctrl in nom:
            parts += [f"Phase windows, {ctrl}, nominal:", "", phase_table(nom[ctrl]), ""]
    parts += ["### Stability for n joints", "",
              "Linearised about the held push (teleop_analysis.njoint_stability, "
              "docs/stability.md): where M(q*) and the gravity stiffness are diagonal the loop "
              "is n 1-DOF two-ports and Llewellyn's criterion applies per joint; otherwise "
              "the two-port criterion does not apply, and the time-domain bisection of the "
              "largest delay T1 = T2 for which the full nonlinear run stays bounded, keeps "
              "contact through the held push and comes to rest is given instead "
              + ("(run here)." if max_delay else "(not run: --no-max-delay)."), ""]
    parts += [*stab_lines, ""]
    parts += cases_text(runs, stab)
    parts += ["### Verdict", "",
              f"Criterion (fixed before the runs): for both of the paper's controllers in the "
              f"{ref} case, the distributed run equals the reference bit for bit, stays "
              f"bounded, its hold-phase tip-force RMS error is at most {FORCE_LIMIT:.0%} of "
              f"the mean normal force, the tips track within {TRACK_LIMIT * 1e3:g} mm RMS in "
              f"free motion, and the slave penetrates the wall by at most "
              f"{PENETRATION_LIMIT * 1e3:g} mm.", ""]
    parts += [f"* {row}" for row in rows]
    parts += ["", f"The paper's n-DOF statement, as an implementation statement on this 2-DOF "
              f"nonlinear arm (exact model): {word}. {_cases_sentence(runs)} "
              f"{_stability_sentence(stab)}", "",
              f"({len(runs)} runs, {wall:.0f} s wall; regenerate with "
              "`python -m teleop_analysis.njoint_report`.)", ""]
    return "\n".join(parts)


def _probe(controller: str, case: str, overrides: list[str], seconds: float = 3.0) -> str:
    """Whether the reference run of a case diverges within ``seconds`` with ``overrides``."""
    from teleop_runs.sim import run_reference
    from teleop_scenario.config import default_config_path, load_scenario
    sc = load_scenario(default_config_path(CONFIG), controller=controller, case=case,
                       duration=seconds, overrides=overrides)
    r = run_reference(sc)
    return f"diverges at {r.diverged_at:.3f} s" if r.diverged else f"bounded for {seconds:g} s"


def _cases_sentence(runs: list[Run]) -> str:
    """What the model-error cases did, from the runs."""
    ref = reference_case(file_cases())
    out = []
    for case in dict.fromkeys(r.case for r in runs if r.case != ref):
        rs = [r for r in runs if r.case == case]
        bad = [r.controller for r in rs if r.diverged_at is not None or not r.ok]
        what = ("neither of the paper's controllers stays bounded" if len(bad) == len(rs)
                else f"{', '.join(bad)} does not stay bounded" if bad
                else "both of the paper's controllers stay bounded")
        out.append(f"in the {case} case {what}")
    return ("With Table 2's model errors on the arm: " + "; ".join(out) + " (above)."
            if out else "")


def _stability_sentence(stab: dict) -> str:
    """Whether the two-port certificate applies, from the stability analysis."""
    coupled = [c for c, r in stab.items() if not r["operating_point"]["decoupled"]]
    if not coupled:
        return ("The linearised loop decouples per joint at the held push, so the per-joint "
                "Llewellyn results above apply joint by joint.")
    return ("Its stability claim does not carry over as such: the two-port (Llewellyn) "
            "argument of Sec. 4 is for a 1-DOF loop, and the 2-DOF loop does not decouple "
            f"per joint at the held push ({', '.join(coupled)}; above), so the "
            "absolute-stability certificate is not available for n joints; the time-domain "
            "bound above is evidence for this scenario only.")


def _signed(x: float) -> str:
    """+0.5, −2 (a typographic minus, as in the rest of the text)."""
    return f"{x:+g}".replace("-", "−")


def _echo_gain(mu: float, kp: float, kf: float, m_slave: float, m_bar_master: float) -> float:
    """Loop gain of the phantom force's echo: (μ − 1) · μ M_s · kp kf / m̄_m (the phantom
    −(μ − 1) τ_s fed back as force, the slave's torque μ M_s times the commanded
    acceleration, the master's target inertia turning force into acceleration)."""
    return (mu - 1.0) * mu * m_slave * kp * kf / m_bar_master


def _paper_echo_gain(mu: float) -> float:
    """The same gain in the 1-DOF paper scenario (its plant mass and master target)."""
    from teleop_scenario.config import default_config_path, load_scenario
    v = load_scenario(default_config_path("paper.yaml")).values
    return _echo_gain(mu, v["scale"]["kp"], v["scale"]["kf"], v["slave"]["plant"]["m"],
                      v["master"]["impedance"]["m_bar"])


def cases_text(runs: list[Run], stab: dict | None = None) -> list[str]:
    """Table 2's cases on the arms, and what makes the over-estimated model diverge."""
    cases = file_cases()
    ref, heavy = reference_case(cases), heaviest_case(cases)
    mu = {name: c["m_hat_scale"] for name, c in cases.items()}
    lighter = [c for c in cases if c not in (ref, heavy)]
    over = [r for r in runs if r.case == heavy and r.diverged_at is not None]
    lines = ["### Table 2's cases on the arms", "",
             "The cases scale the slave's model, M̂ = μ M(q) and n̂ = μ n (gravity included), "
             "the observer's following it. With the observer's scale μ_o the estimate tends "
             "to f̂_e → μ_o f_e − (μ_o − 1) τ_s (derivation.md §13.2: the phantom force of "
             "§2.4, now proportional to the slave's whole torque, which holds the arm against "
             "gravity)." + "".join(
                 f" The {c} case (μ = {mu[c]:g}) runs with its phantom force, "
                 f"{_signed(1.0 - mu[c])} τ_s, in the metrics above." for c in lighter)]
    if over:
        ctrl = over[0].controller
        m_h = mu[heavy]
        sc = over[0].scenario
        gain = ""
        if stab and ctrl in stab:
            m_s = stab[ctrl]["operating_point"]["sides"]["slave"]["M"][0][0]
            m_bar = float(sc.values["master"]["impedance"]["m_bar"][0])
            gain = (f" (≈ {_echo_gain(m_h, sc.kp, sc.kf, m_s, m_bar):.2g} at the shoulder "
                    f"here, M_s,11(q*) = {m_s:.3g} kg·m², m̄_m = {m_bar:g}; "
                    f"{_paper_echo_gain(m_h):.2g} in the 1-DOF scenario)")
        probes = {"kf = 0 (no force feedback)": _probe(ctrl, heavy, ["scale.kf=0.0"]),
                  "no gravity": _probe(ctrl, heavy, ["robots.gravity=0.0"]),
                  "T1 = T2 = 1 ms": _probe(ctrl, heavy, ["channel.T1=0.001",
                                                         "channel.T2=0.001"])}
        feedback = "bounded" in probes["kf = 0 (no force feedback)"]
        gravity = "diverges" in probes["no gravity"]
        lines += ["", f"The {heavy} case (μ = {m_h:g}) diverges: " + ", ".join(
            f"{r.controller} at {r.diverged_at:.3f} s" for r in over) + ". Its phantom force "
            f"{_signed(1.0 - m_h)} τ_s returns to the slave through the master's echoed force in "
            f"a_m^T (eq. 26'), a loop of gain (μ − 1) μ M_s kp kf/m̄_m{gain}. Reference runs "
            f"of the {heavy} case, {ctrl}: " + "; ".join(
                f"{k}: {v}" for k, v in probes.items()) + "."
            + (" The divergence needs the force feedback" if feedback else "")
            + (", not gravity (which makes the phantom force larger and the divergence "
               "sooner)" if gravity and feedback else "")
            + (" and not the delay." if feedback and "diverges" in probes["T1 = T2 = 1 ms"]
               else ".")
            + " The architecture does not tolerate this over-estimated model on the arm."]
    return lines + [""]


def failed_runs(runs: list[Run]) -> list[str]:
    """The runs that failed (not bounded-and-bit-exact, and not a measured divergence)."""
    return [r.name for r in runs if r.diverged_at is None and (not r.ok or not r.bit_exact)]


def build_parser():
    from teleop_scenario.cli import ArgumentParser, add_scenario_arguments
    p = ArgumentParser(
        prog=f"python -m teleop_analysis.{PROG}",
        description="The 2-DOF experiment of the report: config/planar2.yaml through the "
        "distributed system, task-space figures, metrics on the phase windows, the n-joint "
        "stability analysis and a verdict on the paper's n-DOF statement (DIR/NJOINT.md).")
    p.add_argument("--out", default="docs/report", metavar="DIR",
                   help="output folder (default docs/report)")
    add_scenario_arguments(p, options=("duration",))
    p.add_argument("--no-max-delay", action="store_true",
                   help="skip the time-domain max-delay bisection (about 20 runs)")
    return p


def main(argv: list[str] | None = None) -> int:
    import os
    from teleop_scenario.cli import Exit, check_output_path, run_command

    def go() -> int:
        args = build_parser().parse_args(argv)
        os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        check_output_path("--out", Path(args.out) / "NJOINT.md", make_folder=True)
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        started = time.time()
        section = run(out, args.duration, not args.no_max_delay)
        (out / "NJOINT.md").write_text("# " + section.markdown.lstrip("# ") + "\n")
        stamp_written(out, started, [default_config_path(CONFIG)],
                      " ".join([f"python -m teleop_analysis.{PROG}", *(argv or sys.argv[1:])]))
        print(f"{PROG}: wrote {out / 'NJOINT.md'}")
        failed = failed_runs(section.runs)
        if failed:
            print(f"{PROG}: {len(failed)} run(s) failed or not bit-exact: {', '.join(failed)}",
                  file=sys.stderr)
            return Exit.FAILED
        return Exit.OK
    return run_command(PROG, go)


if __name__ == "__main__":
    sys.exit(main())
