"""teleop-compare: the paper's controllers against wave variables, TDPA and PD with damping
injection, in the same system; writes COMPARISON.md, its figures and csv files.

Every scheme is evaluated with its fairly tuned gains (``--tuned``, studies/tuned_gains.yaml)
where it has some, its textbook defaults' delay matrix beside them for reference. Every
run and analysis point is computed on the reference simulator through the study engine
(a local Dask cluster by default; ``--workers``, ``--scheduler``, ``--cluster slurm``,
``--serial``), cached under its resolved scenario and the code version (``--cache``: a
rerun computes only what is missing); then ``--spot-check N`` runs drawn from the matrix
are launched through the real nodes (lock-step) and must equal their reference results bit
for bit. ``--launch-all`` launches every run of the matrix through the nodes instead.

Examples::

    teleop-compare                                  # the full study into docs/report/
    teleop-compare --controllers wave pd --delays 20 100 --no-cases --no-impaired
    teleop-compare --no-bisect --out /tmp/cmp --spot-check 0
    teleop-compare --launch-all --reuse-bags --bags docs/report/bags

Exit status: 0 when the study ran (diverging or failing controllers are results), 1 if a
spot-checked launch differs from its reference result (nothing written), a run could not
be computed or a launch produced no readable bag, 2 on a bad argument or scenario (one line
on stderr), 130 on Ctrl-C.
"""
from __future__ import annotations

import os
import random
import shlex
import shutil
import sys
import time
from pathlib import Path

from teleop_control import registry
from teleop_scenario.cli import (ArgumentParser, BadInput, Exit, RunFailed,
                                 add_scenario_arguments, command)
from teleop_scenario.config import ConfigError

from ..provenance import stamp_written
from ..study import cli as study_cli
from ..study.cluster import job_script, usable_cores
from . import plan as planning
from . import spotcheck, tuned
from .compute import compute
from .markdown import Study
from .maxdelay import theory
from .points import bode_from, maxdelay_from
from .runs import from_reference, launch_run
from .write import draw_figures

PROG = "teleop-compare"
CONTROLLERS = registry.names()     # every registered controller
DELAYS_MS = (0.0, 20.0, 100.0, 200.0, 500.0, 1000.0)
CACHE = Path("build") / "compare" / "cache"
SPOT_CHECK = 2                     # runs launched through the nodes by default


def build_parser() -> ArgumentParser:
    p = ArgumentParser(
        prog=PROG, description="Compare the paper's controllers with wave variables, the "
        "time-domain passivity approach and PD with damping injection, each with its "
        "fairly tuned gains: a delay matrix, Table 2's cases, a jittery lossy channel, the "
        "largest delay each survives, energy balances and the transparency Bode, on the "
        "reference simulator through the study engine, spot-checked through the nodes; "
        "writes OUT/COMPARISON.md, OUT/comparison/.")
    p.add_argument("--out", default="docs/report", metavar="DIR",
                   help="output folder (default docs/report)")
    p.add_argument("--cache", default=str(CACHE), metavar="DIR",
                   help=f"the engine's result cache (default {CACHE})")
    study_cli.add_executor_arguments(p)
    study_cli.add_spot_check_arguments(p, default=None, what="runs of the matrix",
                                       default_text=f"{SPOT_CHECK}; not with --launch-all")
    p.add_argument("--launch-all", action="store_true",
                   help="launch every run of the matrix through the nodes (lock-step), "
                        "one after the other, instead of the engine (the analyses stay on "
                        "the engine); the numbers are the same")
    p.add_argument("--bags", default="bags", metavar="DIR",
                   help="where the launches' bags go (default bags/, git-ignored)")
    p.add_argument("--keep-bags", action="store_true",
                   help="keep every bag (default: delete each after it has been measured)")
    p.add_argument("--reuse-bags", action="store_true",
                   help="--launch-all: read a run's bag again instead of launching it when "
                        "its BAG.run.json names the same resolved scenario and recording "
                        "code (bags are kept)")
    add_scenario_arguments(p, options=("config", "duration", "set"))   # of every run
    p.add_argument("--controllers", nargs="+", default=list(CONTROLLERS), metavar="NAME",
                   help=f"controllers to compare (default: {' '.join(CONTROLLERS)})")
    p.add_argument("--delays", nargs="+", type=float, default=list(DELAYS_MS), metavar="MS",
                   help="round trips T1 + T2 in ms, T1 = T2; 0 = one sample each way "
                        "(default 0 20 100 200 500 1000)")
    p.add_argument("--case-delay", type=float, default=100.0, metavar="MS",
                   help="round trip of the Table 2 over/under runs (default 100)")
    p.add_argument("--impaired-delay", type=float, default=200.0, metavar="MS",
                   help="round trip of the jitter + loss runs (default 200)")
    p.add_argument("--no-cases", action="store_true", help="skip Table 2's over/under runs")
    p.add_argument("--no-impaired", action="store_true", help="skip the jitter + loss runs")
    p.add_argument("--no-bisect", action="store_true", help="skip the max-delay bisection")
    p.add_argument("--no-harsh", action="store_true",
                   help="skip the time-domain grid with a stiff hand and wall")
    p.add_argument("--max-delay", type=float, default=2.0, metavar="S",
                   help="upper end of the bisection, round trip (default 2 s)")
    p.add_argument("--tuned", default=str(tuned.DEFAULT), metavar="FILE",
                   help="the fair tuning's gains (default studies/tuned_gains.yaml, written by "
                        "`make studies`): each scheme they name is evaluated with them, its "
                        "defaults' delay matrix kept for reference; a missing default file "
                        "evaluates the defaults")
    p.add_argument("--no-tuned", action="store_true",
                   help="evaluate every scheme with the file's gains")
    p.add_argument("--bode-delays", nargs="*", type=float, default=[100.0, 1000.0],
                   metavar="MS", help="round trips of the transparency Bode (default 100 1000)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def _say(msg: str) -> None:
    print(f"{PROG}: {msg}", file=sys.stderr, flush=True)


def _check_args(args) -> None:
    """BadInput / ConfigError (exit 2) on an argument no run could take."""
    known = registry.names()
    for c in args.controllers:
        if c not in known:
            raise ConfigError(f"--controllers {c!r}: unknown controller (known: "
                              f"{', '.join(known)})")
    for name, values in (("--delays", args.delays), ("--bode-delays", args.bode_delays),
                         ("--case-delay", [args.case_delay]),
                         ("--impaired-delay", [args.impaired_delay]),
                         ("--max-delay", [args.max_delay])):
        for v in values:
            if not v >= 0.0 or v == float("inf"):
                raise ConfigError(f"{name} {v!r}: must be a finite round trip >= 0 ms")
    if args.spot_check is None:
        args.spot_check = 0 if args.launch_all else SPOT_CHECK
    elif args.spot_check < 0:
        raise BadInput(f"--spot-check {args.spot_check}: expected a number >= 0")
    elif args.launch_all and args.spot_check:
        raise BadInput("--spot-check: not with --launch-all (every run is launched)")


def _where(args) -> str:
    if args.serial:
        return "in this process (--serial)"
    if args.scheduler:
        return f"on the Dask scheduler {args.scheduler}"
    if args.cluster == "slurm":
        return "on Dask workers in Slurm jobs"
    return f"on a local Dask cluster of {args.workers or usable_cores()} worker processes"


def _store_runs(plan, results, st: Study) -> bool:
    """The runs into the study by role; False if one has no measures."""
    ok = True
    for p, r in zip(plan.runs, results):
        if r.warning and r.warning not in st.warnings:
            st.warnings.append(r.warning)
        ok = ok and r.measures is not None
        c, spec = p.controller, p.spec
        if p.role == "sweep":
            st.sweep[(c, spec.round_trip_ms)] = r
        elif p.role == "defaults":
            st.defaults[(c, spec.round_trip_ms)] = r
        elif p.role == "case":
            st.cases[(c, spec.case)] = r
        else:
            st.impaired[c] = r
    return ok


def _store_analyses(plan, computed, offset: int, st: Study) -> bool:
    """The analyses' points (``computed.results[offset:]``) into the study."""
    ok = True
    analyses = plan.bisection + plan.harsh + plan.bode
    for p, r in zip(analyses, computed.results[offset:]):
        if r.get("status") != "ok":
            _say(f"{p.name}: not computed ({r.get('reason')})")
            ok = False
            if p.kind == "harsh":          # a cell of its table all the same
                st.harsh.setdefault(p.controller, {})[p.round_trip] = "not computed"
            continue
        if p.kind == "bisection":
            st.maxd[p.controller] = maxdelay_from(r["search"]["compare_bisection"])
            st.theory[p.controller] = theory(p.scenario, p.controller)
        elif p.kind == "harsh":
            st.harsh.setdefault(p.controller, {})[p.round_trip] = r["failure"]
        else:
            st.bodes.append(bode_from(r["search"]["compare_bode"]))
    return ok


def _launch_all(args, plan, st: Study) -> list:
    bags = Path(args.bags)
    bags.mkdir(parents=True, exist_ok=True)
    start, out = time.monotonic(), []
    for i, p in enumerate(plan.runs, 1):
        _say(f"run {i}/{len(plan.runs)}: {p.name} ({p.scenario.duration:g} s) ...")
        r = launch_run(p.spec, p.scenario, bags / f"compare_{p.name}.mcap", args.keep_bags,
                       reuse=args.reuse_bags, warning=p.warning)
        verdict = r.note or (r.measures.failure if r.measures else "") or "ok"
        _say(f"run {i}/{len(plan.runs)}: {p.name}: {verdict}, {r.wall_time:.1f} s wall "
             f"({time.monotonic() - start:.0f} s elapsed)")
        out.append(r)
    st.timings["launches"] = time.monotonic() - start
    return out


def _spot_check_draw(args, plan, st: Study) -> list:
    """The spot check's runs: (point, its reference result, bag) each."""
    if args.launch_all or not args.spot_check:
        return []
    computed = st.engine
    seed = args.seed if args.seed is not None else random.SystemRandom().randrange(10**6)
    drawn = spotcheck.draw(plan.runs, computed.results, args.spot_check, seed)
    st.spot = {"seed": seed, "asked": args.spot_check, "runs": [plan.runs[i].name
                                                                for i in drawn]}
    if len(drawn) < args.spot_check:
        _say(f"spot check: {len(drawn)} of the runs can be launched (computed, did not "
             f"diverge), not {args.spot_check}")
    bags = Path(args.bags)
    bags.mkdir(parents=True, exist_ok=True)
    _say(f"spot check (seed {seed}): {', '.join(st.spot['runs']) or 'nothing'}")
    return [(plan.runs[i], computed.results[i]["search"]["compare_run"],
             bags / f"compare_spot_{plan.runs[i].name}.mcap") for i in drawn]


def _spot_check(args, plan, st: Study, draw) -> None:
    """The drawn runs launched one after the other (a lock-step launch slows down
    severalfold beside other work), the figures drawn during the first; RunFailed (exit 1)
    on any difference, nothing written."""
    started = time.monotonic()
    todo = _spot_check_draw(args, plan, st)
    launch, problems = None, []
    try:
        for k, job in enumerate(todo):
            launch = spotcheck.start(plan.config, *job)
            if k == 0:
                draw()
            found = spotcheck.finish(launch, keep_bag=args.keep_bags)
            launch = None
            _say(f"spot check: {job[0].name}: " + ("equal bit for bit" if not found
                                                  else f"{len(found)} difference(s)"))
            problems += found
        if not todo:
            draw()
    finally:
        if launch is not None and launch.proc is not None and launch.proc.poll() is None:
            launch.proc.kill()
            launch.proc.wait()
    if todo:
        st.timings["spot check"] = time.monotonic() - started
    if problems:
        for line in problems:
            _say(line)
        raise RunFailed(f"the spot check found {len(problems)} difference(s) between the "
                        "nodes and the reference results; nothing written")


@command(PROG)
def main(argv: list[str] | None = None) -> int:
    t0 = time.monotonic()
    args = build_parser().parse_args(argv)
    _check_args(args)
    if args.print_job_script:
        print(job_script(study_cli.slurm_options_of(args, {})[0]))
        return Exit.OK
    plan = planning.make_plan(args)     # ConfigError: one line, exit 2, before any run
    executor = study_cli.executor_of(args)
    command_text = " ".join([PROG] + [shlex.quote(a) for a in (sys.argv[1:] if argv is None
                                                                 else argv)])
    st = Study(command_text, list(args.controllers), list(args.delays), args.case_delay,
               args.impaired_delay, plan.base, reference=plan.reference,
               other_cases=plan.others, gains=plan.gains, launched_all=args.launch_all,
               load=os.getloadavg()[0], cores=usable_cores(), where=_where(args),
               bode_delays=list(args.bode_delays))
    started = time.time()
    _say(f"{len(plan.runs)} runs ({'launched' if args.launch_all else 'on the engine'}), "
         f"{len(plan.bisection)} bisections, {len(plan.harsh)} grid points, "
         f"{len(plan.bode)} Bodes; output {args.out}/COMPARISON.md")
    try:
        ok = _run(args, plan, executor, st)
        _checked_write(args, plan, st, t0)
    except KeyboardInterrupt:
        _say("interrupted; nothing written")
        return Exit.INTERRUPTED
    inputs = [plan.config] + ([Path(args.tuned)] if plan.gains else [])
    stamp_written(args.out, started, inputs, command_text)   # the tuned gains are an input
    _say(f"wrote {Path(args.out) / 'COMPARISON.md'} ({st.timings['total']:.0f} s)")
    return Exit.OK if ok else Exit.FAILED


def _run(args, plan, executor, st: Study) -> bool:
    """Every run and analysis point into ``st``; False if one could not be computed."""
    launched = _launch_all(args, plan, st) if args.launch_all else None
    points = plan.bisection + plan.harsh + plan.bode
    if launched is None:
        points = plan.runs + points
    computed = compute(points, args.cache, executor, progress=not args.quiet)
    st.engine = computed
    st.timings["engine"] = computed.wall_s
    offset = 0 if launched is not None else len(plan.runs)
    runs = launched if launched is not None else [
        from_reference(p.spec, p.scenario, r, p.warning)
        for p, r in zip(plan.runs, computed.results)]
    return _store_runs(plan, runs, st) & _store_analyses(plan, computed, offset, st)


def _checked_write(args, plan, st: Study, t0: float) -> None:
    """The figures drawn during the spot check, then (the spot check passed) everything
    written; else nothing (RunFailed, exit 1)."""
    staged = []

    def draw() -> None:
        staged.append(draw_figures(args.out, st))
    try:
        _spot_check(args, plan, st, draw)
    except BaseException:
        for s in staged:
            shutil.rmtree(s.folder, ignore_errors=True)
        raise
    staged[0].commit(st, t0)


if __name__ == "__main__":
    sys.exit(main())
