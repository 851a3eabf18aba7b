"""teleop-report: run the paper's experiments on the distributed system and judge its claims.

Plan (every configuration checked first), run (one bag per run), compute (metrics, verdicts),
then write (tables, figures, REPORT.md). See docs/report/REPORT.md for what it produces.
"""
from __future__ import annotations

import os
import sys
import time
from pathlib import Path

from teleop_scenario.cli import ArgumentParser, Exit, add_scenario_arguments, command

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
        "sliding-mode boundary layer φ into a report directory. Runs are "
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
    # --config and --set (every run; case and controller are set by the matrix)
    add_scenario_arguments(p, options=("config", "duration", "set"))
    p.add_argument("--no-transparency", action="store_true",
                   help="skip the transparency experiment (its runs last the scenario's "
                        "excitation, about 4.6 min of simulated time each)")
    return p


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
    bags = _prepare(out)
    start = time.monotonic()
    progress = Progress(plan.runs_to_make())
    try:
        runs = run_plan(plan, bags, progress)
    except KeyboardInterrupt:
        progress.close()
        print(f"{PROG}: interrupted; no report written", file=sys.stderr)
        return Exit.INTERRUPTED
    progress.close()
    print(f"{PROG}: runs done in {time.monotonic() - start:.0f} s; writing the report",
          file=sys.stderr)
    comps = comparisons(runs.excitation)
    figures = draw_figures(plan, runs, out, comps)
    doc = Document(plan, runs, [], figures, argv, 0.0, comps)
    doc.claims = judge(runs, plan.base.wall.x_w, doc.default_label, plan.findings, comps)
    write_tables(out, plan, runs, comps, doc.default_label)
    doc.total_wall = time.monotonic() - start
    write_report(out, doc)
    print(f"{PROG}: wrote {out / 'REPORT.md'} ({len(runs.order)} runs, "
          f"{doc.total_wall:.0f} s wall)")
    for i, c in enumerate(doc.claims, 1):
        print(f"  claim {i}: {c.title}: {c.verdict.replace('**', '')}")
    failed = runs.failed()
    if failed:
        print(f"{PROG}: {len(failed)} run(s) failed: {', '.join(failed)}", file=sys.stderr)
        return Exit.FAILED
    return Exit.OK


if __name__ == "__main__":
    sys.exit(main())
