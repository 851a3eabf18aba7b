"""teleop-report: run the paper's experiments on the distributed system and judge its claims.

Plan (every configuration checked first), run (one bag per run), compute (metrics, verdicts),
then write (tables, figures, REPORT.md). See docs/report/REPORT.md for what it produces.
The 2-DOF experiment (teleop_analysis.njoint_report: config/planar2.yaml's arms, its figures
beside the others, its section in REPORT.md) runs after the 1-DOF runs unless --no-njoint.
"""
from __future__ import annotations

import os
import sys
import time
from pathlib import Path

from teleop_scenario.cli import ArgumentParser, BadInput, Exit, add_scenario_arguments, command
from teleop_scenario.config import default_config_path

from ..provenance import stamp_written

from .document import Document, write_report
from .figures import draw_figures
from .plan import DEFAULT_DELAYS_MS, DEFAULT_PHIS, make_plan
from .runner import PROG, Progress, run_plan
from .claims import judge
from .outputs import write_tables
from .text import ms
from .transparency import comparisons

DEFAULT_OUT = Path("docs") / "report"


def build_parser() -> ArgumentParser:
    p = ArgumentParser(
        prog=PROG, description="Run the paper's experiment matrix on the distributed system "
        "(lock-step, one bag per run) and write figures 3-6, the phase windows, contact "
        "events, target-impedance residuals, the verdict on each of the paper's claims "
        "(stability and transparency included), a delay sweep and a sweep of the "
        "sliding-mode boundary layer φ, and the 2-DOF experiment on the arms of "
        "config/planar2.yaml (unless --no-njoint), into a report directory. Runs are "
        "sequential; the full default report takes several minutes (the 1 ms runs are the "
        "slowest: the channel's lookahead is one step).")
    p.add_argument("--out", metavar="DIR", default=str(DEFAULT_OUT),
                   help=f"report directory (default: {DEFAULT_OUT}); bags go to DIR/bags/")
    p.add_argument("--delays", type=float, nargs="+", metavar="MS",
                   default=list(DEFAULT_DELAYS_MS),
                   help="the sweep's delays T1 = T2 in ms (default: 1 10 50 100 200); "
                        "each must be a whole number of samples")
    p.add_argument("--phis", type=float, nargs="+", metavar="RAD_S",
                   default=list(DEFAULT_PHIS),
                   help="the boundary-layer sweep's φ_m = φ_s in rad/s (smc, nominal case, "
                        "default delay; default: "
                        f"{' '.join(ms(x) for x in DEFAULT_PHIS)}); each must be > 0")
    p.add_argument("--reuse-bags", action="store_true",
                   help="read a run's bag again instead of launching it when its BAG.run.json "
                        "names the same resolved scenario and recording code "
                        "(teleop_analysis.recorded)")
    # --config and --set (every run; case and controller are set by the matrix)
    add_scenario_arguments(p, options=("config", "duration", "set"))
    p.add_argument("--no-transparency", action="store_true",
                   help="skip the transparency experiment (its runs last the scenario's "
                        "excitation, about 4.6 min of simulated time each)")
    nj = p.add_argument_group("the 2-DOF experiment (config/planar2.yaml, "
                              "teleop_analysis.njoint_report)")
    nj.add_argument("--no-njoint", action="store_true",
                    help="skip the 2-DOF experiment (7 arm runs through the distributed "
                         "system and the n-joint stability analysis)")
    nj.add_argument("--njoint-duration", type=float, metavar="S",
                    help="the arm runs' simulated time (default: planar2.yaml's, 50 s)")
    nj.add_argument("--njoint-set", dest="njoint_overrides", nargs="+", action="extend",
                    default=[], metavar="SECTION.KEY=VALUE",
                    help="override planar2.yaml values for the arm runs (as --set)")
    nj.add_argument("--no-njoint-max-delay", action="store_true",
                    help="skip the arms' time-domain max-delay bisection (about 20 runs)")
    return p


def _njoint_plan(args):
    """The arm runs, validated now (ConfigError: exit 2 before any run); None: skipped."""
    if args.no_njoint:
        return None
    from .. import njoint_report
    if args.njoint_duration is not None and not args.njoint_duration > 0:
        raise BadInput(f"--njoint-duration {args.njoint_duration!r}: must be > 0 s")
    return njoint_report.plan_runs(args.njoint_duration, args.njoint_overrides)


def _run_njoint(args, out: Path, bags: Path, n_runs: int):
    """The 2-DOF experiment's section (progress lines on stderr)."""
    from .. import njoint_report
    print(f"{PROG}: the 2-DOF experiment (config/planar2.yaml): {n_runs} runs"
          + ("" if args.no_njoint_max_delay else " and the max-delay bisection"),
          file=sys.stderr, flush=True)
    return njoint_report.run(out, args.njoint_duration, not args.no_njoint_max_delay,
                             echo=lambda line: print(f"{PROG}: 2-DOF: {line}",
                                                     file=sys.stderr, flush=True),
                             overrides=args.njoint_overrides, bags=bags,
                             reuse=args.reuse_bags)


def _prepare(out: Path) -> Path:
    bags = out / "bags"
    bags.mkdir(parents=True, exist_ok=True)
    gi = out / ".gitignore"
    if not gi.exists():
        gi.write_text("# the report's MCAP bags and run logs: regenerate with `make report`\n"
                      "bags/\n")
    return bags


@command(PROG)
def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    out = Path(args.out)
    # every configuration is checked before the first run starts (ConfigError: exit 2)
    plan = make_plan(args.config, args.overrides, args.duration, args.delays, args.phis,
                     transparency=not args.no_transparency)
    njoint_plan = _njoint_plan(args)
    bags = _prepare(out)
    started = time.time()
    start = time.monotonic()
    progress = Progress(plan.runs_to_make())
    try:
        runs = run_plan(plan, bags, progress, reuse=args.reuse_bags)
        progress.close()
        njoint = (_run_njoint(args, out, bags, len(njoint_plan)) if njoint_plan is not None
                  else None)
    except KeyboardInterrupt:
        progress.close()
        print(f"{PROG}: interrupted; no report written", file=sys.stderr)
        return Exit.INTERRUPTED
    print(f"{PROG}: runs done in {time.monotonic() - start:.0f} s; writing the report",
          file=sys.stderr)
    comps = comparisons(runs.excitation)
    figures = draw_figures(plan, runs, out, comps)
    doc = Document(plan, runs, [], figures, argv, 0.0, comps,
                   njoint.markdown if njoint is not None else "")
    doc.claims = judge(runs, plan.base.wall.x_w, doc.default_label, plan.findings, comps,
                       plan.flip)
    write_tables(out, plan, runs, comps, doc.default_label)
    doc.total_wall = time.monotonic() - start
    write_report(out, doc)
    scenario_files = [args.config or default_config_path()] + (
        [default_config_path("planar2.yaml")] if njoint is not None else [])
    stamp_written(out, started, scenario_files, " ".join([PROG, *argv]))
    arm_runs = f" + {len(njoint.runs)} 2-DOF" if njoint is not None else ""
    print(f"{PROG}: wrote {out / 'REPORT.md'} ({len(runs.order)}{arm_runs} runs, "
          f"{doc.total_wall:.0f} s wall)")
    for i, c in enumerate(doc.claims, 1):
        print(f"  claim {i}: {c.title}: {c.verdict.replace('**', '')}")
    failed = runs.failed()
    if njoint is not None:
        from ..njoint_report import failed_runs
        failed += failed_runs(njoint.runs)
    if failed:
        print(f"{PROG}: {len(failed)} run(s) failed: {', '.join(failed)}", file=sys.stderr)
        return Exit.FAILED
    return Exit.OK


if __name__ == "__main__":
    sys.exit(main())
