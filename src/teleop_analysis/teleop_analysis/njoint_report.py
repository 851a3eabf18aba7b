"""The 2-DOF experiment of the report: the paper's n-DOF statement, measured.

``python -m teleop_analysis.njoint_report [--out DIR] [--duration S] [--no-max-delay]`` runs
config/planar2.yaml through the distributed system (lock-step, the same Launcher as
teleop-report) for the controllers with an n-joint form, nominal case, and the paper's two
under Table 2's over/under cases; checks each bag bit-exact against the reference simulator;
writes DIR/NJOINT.md (default docs/report/) with task-space figures (the tips' paths, master
against slave; the contact force, MuJoCo's against the observer's), the metrics on the phase
windows (teleop_runs.phases), the stability analysis (teleop_analysis.njoint_stability),
the boundary-layer sweep (teleop_analysis.njoint.phi_sweep) and a verdict on the paper's
statement with its criterion (teleop_analysis.njoint.verdict).

A separate module and command so that teleop-report can include it without this module
importing it: ``njoint_report.run(out, duration, max_delay, echo) -> Section`` returns the
markdown, the figure names and the runs, and writes DIR/NJOINT.md, njoint_metrics.csv and
njoint_phi_sweep.csv from those same runs, with their provenance record; so REPORT.md's
2-DOF section and NJOINT.md are one computation.
"""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from pathlib import Path


from teleop_scenario.config import default_config_path

from .cases import heaviest_case, reference_case
from .njoint import phi_sweep, tables
from .njoint import verdict as criterion
from .njoint.figures import fig_forces, fig_paths
from .provenance import Provenance, stamp

PROG = "njoint_report"
CONFIG = "planar2.yaml"
CONTROLLERS = ("impedance", "smc", "pd", "wave", "tdpa")
CASE_CONTROLLERS = ("impedance", "smc")
DOCUMENTS = ("NJOINT.md", "njoint_metrics.csv", "njoint_phi_sweep.csv")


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
    phi_rows: list = field(default_factory=list)     # njoint.phi_sweep.PhiRow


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


# ---- the verdict ---------------------------------------------------------------------------
def verdict(runs: list[Run]) -> tuple[str, list[str]]:
    """The criterion (:mod:`.njoint.verdict`, fixed before the runs) on each of the paper's
    two controllers in the exact-model case: the verdict's words and one line per run."""
    ref = reference_case(file_cases())
    rows, passed = [], []
    for r in runs:
        if r.case != ref or r.controller not in CASE_CONTROLLERS:
            continue
        if r.metrics is None:
            rows.append(f"{r.controller}: no run ({r.note})")
            passed.append((r.controller, False))
            continue
        passed.append((r.controller, criterion.passes(r.metrics, r.bit_exact)))
        rows.append(f"{r.controller}: " + criterion.check_row(r.metrics, r.bit_exact))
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
        bags: Path | None = None, phis=phi_sweep.DEFAULT_PHIS,
        command: str | None = None, reuse: bool = False) -> Section:
    """Run the 2-DOF experiment; write its figures and its documents into ``out``
    (NJOINT.md, njoint_metrics.csv, njoint_phi_sweep.csv, recorded in provenance.json);
    the markdown section.

    Parameters
    ----------
    out : Path
        Folder of the figures and documents (and of ``bags/`` unless ``bags`` is given).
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
    phis : sequence of float
        rad/s, the boundary layers of the φ sweep (reference runs, smc, exact model).
    command : str, optional
        The command recorded in the provenance (default: this process's command line).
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
    rows = phi_sweep.run_sweep(
        lambda extra: _scenario(phi_sweep.CONTROLLER, ref, duration, [*overrides, *extra]),
        phis, echo) if phis else []
    word, checks = verdict(runs)
    wall = time.monotonic() - start
    md = _markdown(runs, base, figures, stab_lines, stab, word, checks, wall, max_delay, rows)
    section = Section(md, figures, runs, rows)
    write_documents(out, section, command)
    return section


def write_documents(out: Path, section: Section, command: str | None = None) -> list[str]:
    """NJOINT.md, njoint_metrics.csv and njoint_phi_sweep.csv of ``section`` into ``out``,
    recorded in its provenance.json (the scenario file and the analysis code); their names."""
    (out / "NJOINT.md").write_text("# " + section.markdown.lstrip("# ") + "\n")
    tables.write_runs_csv(out / "njoint_metrics.csv", section.runs)
    tables.write_phi_csv(out / "njoint_phi_sweep.csv", section.phi_rows)
    stamp(out, DOCUMENTS, Provenance.now([default_config_path(CONFIG)], command))
    return list(DOCUMENTS)


def _markdown(runs, base, figures, stab_lines, stab, word, rows, wall, max_delay,
              phi_rows=()) -> str:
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
    parts += ["### Metrics", "", tables.metrics_table(runs), "",
              "The phase windows are the 1-DOF runs' (see the definitions), fed with the "
              "normal tip force (contact: above zero) and the path's first move, and the "
              "start and end of its `hold` segment. Tracking: over the free-motion window, "
              "|q_s − kp q_m(t − T1)| and the tips' |p_s − p_m(t − T1)|. Held force: the "
              "normal force over the held-contact window. Hand/wall: the hand's normal force "
              "on the master's tip over kf times the wall's normal force T2 earlier, in held "
              "contact. Tip-force error: MuJoCo's contact force (J_s^-T of −qfrc_constraint) "
              "against the observer's, RMS in the contact-onset and the held window. One row "
              "per run in `njoint_metrics.csv`.", ""]
    for ctrl in CASE_CONTROLLERS:
        if ctrl in nom:
            parts += [f"Phase windows, {ctrl}, nominal:", "", tables.phase_table(
                nom[ctrl].metrics), ""]
    parts += ["### Stability for n joints", "",
              "Linearised about the held push (teleop_analysis.njoint_stability, "
              "docs/stability.md): where M(q*) and the gravity stiffness are diagonal the loop "
              "is n 1-DOF two-ports and Llewellyn's criterion applies per joint; otherwise "
              "the two-port criterion does not apply, and the time-domain bisection of the "
              "largest delay T1 = T2 for which the full nonlinear run stays bounded, keeps "
              "sustained contact without contact oscillation in the held window and comes "
              "to rest is given instead "
              + ("(run here)." if max_delay else "(not run: --no-max-delay)."), ""]
    parts += [*stab_lines, ""]
    parts += cases_text(runs, stab)
    parts += ["### Verdict", "",
              f"Criterion (fixed before the runs): for both of the paper's controllers in the "
              f"{ref} case, the distributed run equals the reference bit for bit, stays "
              f"bounded, keeps sustained contact in the held window, its tip-force RMS error "
              f"is at most {criterion.FORCE_LIMIT:.0%} of the held normal force both in the "
              f"held and in the contact-onset window, the tips track within "
              f"{criterion.TRACK_LIMIT * 1e3:g} mm RMS in free motion, and the slave "
              f"penetrates the wall by at most {criterion.PENETRATION_LIMIT * 1e3:g} mm.", ""]
    parts += [f"* {row}" for row in rows]
    parts += [""] + phi_text(phi_rows, base)
    sweep = ""
    if phi_rows:
        holds = criterion.holds_for([r.phi for r in phi_rows], [r.ok for r in phi_rows])
        sweep = f" Over the boundary layer of smc (the sweep above) it {holds}."
    parts += [f"The paper's n-DOF statement, as an implementation statement on this 2-DOF "
              f"nonlinear arm (exact model, φ = {_phi_text(base)}): {word}.{sweep} "
              f"{_cases_sentence(runs)} {_stability_sentence(stab)}", "",
              f"({len(runs)} runs and {len(phi_rows)} reference runs of the φ sweep, "
              f"{wall:.0f} s wall; regenerate with `teleop-report` or "
              "`python -m teleop_analysis.njoint_report`.)", ""]
    return "\n".join(parts)


def _phi_text(scenario) -> str:
    phi = phi_sweep.scenario_phi(scenario)
    return f"{phi:g} rad/s" if phi is not None else "per joint as in the scenario file"


def phi_text(rows, base) -> list[str]:
    """The φ sweep's table and its computed sentences ([] without a sweep)."""
    if not rows:
        return []
    from teleop_scenario.config import load_scenario
    paper = phi_sweep.scenario_phi(load_scenario(default_config_path()))
    return ["The boundary layer φ (both arms, every joint; `njoint_phi_sweep.csv`), smc, "
            f"{reference_case(file_cases())} case, by the same criterion (no bit-exact item: "
            "reference runs):", "", tables.phi_table(rows), "",
            phi_sweep.sentence(rows, phi_sweep.scenario_phi(base), paper), ""]


def _probe(controller: str, case: str, overrides: list[str], seconds: float = 3.0) -> str:
    """Whether the reference run of a case diverges within ``seconds`` with ``overrides``."""
    from teleop_runs.sim import run_reference
    from teleop_scenario.config import default_config_path, load_scenario
    sc = load_scenario(default_config_path(CONFIG), controller=controller, case=case,
                       duration=seconds, overrides=overrides)
    r = run_reference(sc)
    return f"diverges at {r.diverged_at:.3f} s" if r.diverged else f"bounded for {seconds:g} s"


def _cases_sentence(runs: list[Run]) -> str:
    """What the model-error cases did, by the same criterion, from the runs."""
    ref = reference_case(file_cases())
    out = []
    for case in dict.fromkeys(r.case for r in runs if r.case != ref):
        out.append(f"in the {case} case " + ", ".join(
            criterion.outcome(r.controller, r.metrics, r.diverged_at, r.bit_exact, r.note)
            for r in runs if r.case == case))
    return ("By the same criterion, with Table 2's model errors on the arm: "
            + "; ".join(out) + "." if out else "")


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
        section = run(out, args.duration, not args.no_max_delay, command=" ".join(
            [f"python -m teleop_analysis.{PROG}", *(sys.argv[1:] if argv is None else argv)]))
        print(f"{PROG}: wrote " + ", ".join(str(out / d) for d in DOCUMENTS))
        failed = failed_runs(section.runs)
        if failed:
            print(f"{PROG}: {len(failed)} run(s) failed or not bit-exact: {', '.join(failed)}",
                  file=sys.stderr)
            return Exit.FAILED
        return Exit.OK
    return run_command(PROG, go)


if __name__ == "__main__":
    sys.exit(main())
