"""teleop-compare: the paper's controllers against wave variables, TDPA and PD with damping
injection, in the same system; writes COMPARISON.md, its figures and csv files.

Examples::

    teleop-compare                                  # the full study into docs/report/
    teleop-compare --controllers wave pd --delays 20 100 --no-cases --no-impaired
    teleop-compare --no-bisect --out /tmp/cmp

Exit status: 0 when the study ran (diverging or failing controllers are results), 1 if a
launch produced no readable bag, 2 on a bad argument or scenario (one line on stderr), 130
on Ctrl-C.
"""
from __future__ import annotations

import contextlib
import io
import shlex
import sys
import time
from pathlib import Path

from teleop_control import registry
from teleop_scenario.cli import ArgumentParser, Exit, add_scenario_arguments, command
from teleop_scenario.config import ConfigError, default_config_path, load_scenario

from ..cases import reference_case
from ..provenance import stamp_written
from . import document, figures, tuned
from .bode import measure_bode
from .markdown import Study, write_markdown
from .maxdelay import HARSH, grid_verdicts, max_delay, theory
from .runs import RunSpec, build_scenario, launch_run

PROG = "teleop-compare"
CONTROLLERS = registry.names()     # every registered controller
DELAYS_MS = (0.0, 20.0, 100.0, 200.0, 500.0, 1000.0)


def build_parser() -> ArgumentParser:
    p = ArgumentParser(
        prog=PROG, description="Compare the paper's controllers with wave variables, the "
        "time-domain passivity approach and PD with damping injection: a delay matrix "
        "through the distributed system (lock-step launches), Table 2's cases, a jittery "
        "lossy channel, the largest delay each survives (reference simulator), energy "
        "balances and the transparency Bode; writes OUT/COMPARISON.md, OUT/comparison/.")
    p.add_argument("--out", default="docs/report", metavar="DIR",
                   help="output folder (default docs/report)")
    p.add_argument("--bags", default="bags", metavar="DIR",
                   help="where the runs' bags go (default bags/, git-ignored)")
    p.add_argument("--keep-bags", action="store_true",
                   help="keep every bag (default: delete each after it has been measured)")
    p.add_argument("--reuse-bags", action="store_true",
                   help="read a run's bag again instead of launching it when its BAG.run.json "
                        "names the same resolved scenario and recording code (bags are kept)")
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
                        "`make studies`): the delay matrix runs again with them beside the "
                        "defaults; a missing default file skips it")
    p.add_argument("--no-tuned", action="store_true", help="skip the tuned-gains runs")
    p.add_argument("--bode-delays", nargs="*", type=float, default=[100.0, 1000.0],
                   metavar="MS", help="round trips of the transparency Bode (default 100 1000)")
    return p


def _say(msg: str) -> None:
    print(f"{PROG}: {msg}", file=sys.stderr, flush=True)


def file_cases(args) -> tuple[str, tuple[str, ...]]:
    """The scenario file's Table 2 cases: (the exact-model one, the others in file order)."""
    cases = load_scenario(args.config, controller=args.controllers[0],
                          overrides=args.overrides).values["cases"]
    ref = reference_case(cases)
    return ref, tuple(c for c in cases if c != ref)


def tuned_gains(args) -> dict[str, tuned.Tuned]:
    """The tuned gains to run (ConfigError on a bad --tuned file); {} if skipped."""
    if args.no_tuned or (args.tuned == str(tuned.DEFAULT) and not tuned.DEFAULT.exists()):
        return {}
    return tuned.load(args.tuned, args.controllers)


def _plan(args, ref: str, others: tuple[str, ...]) -> list[RunSpec]:
    specs = [RunSpec(c, ref, d) for d in args.delays for c in args.controllers]
    gains = tuned_gains(args)
    specs += [RunSpec(c, ref, d, tuned=gains[c].items) for d in args.delays
              for c in args.controllers if c in gains]
    if not args.no_cases:
        specs += [RunSpec(c, case, args.case_delay) for c in args.controllers
                  for case in others]
    if not args.no_impaired:
        specs += [RunSpec(c, ref, args.impaired_delay, impaired=True)
                  for c in args.controllers]
    return specs


def _validate(args, ref: str, others: tuple[str, ...]) -> tuple[list[RunSpec], dict]:
    """Every run's scenario, loaded before anything runs (ConfigError: exit 2)."""
    for name, values in (("--delays", args.delays), ("--bode-delays", args.bode_delays),
                         ("--case-delay", [args.case_delay]),
                         ("--impaired-delay", [args.impaired_delay]),
                         ("--max-delay", [args.max_delay])):
        for v in values:
            if not v >= 0.0 or v == float("inf"):
                raise ConfigError(f"{name} {v!r}: must be a finite round trip >= 0 ms")
    specs = _plan(args, ref, others)
    scenarios = {}
    for spec in specs + [RunSpec(c, ref, d) for c in args.controllers
                         for d in args.bode_delays]:
        if spec not in scenarios:
            scenarios[spec] = build_scenario(spec, args.config, args.overrides, args.duration)
    return specs, scenarios


def _run_matrix(args, specs, scenarios, st: Study) -> bool:
    bags = Path(args.bags)
    bags.mkdir(parents=True, exist_ok=True)
    start, ok = time.monotonic(), True
    for i, spec in enumerate(specs, 1):
        sc, warning = scenarios[spec]
        if warning and warning not in st.warnings:
            st.warnings.append(warning)
        _say(f"run {i}/{len(specs)}: {spec.name} ({sc.duration:g} s) ...")
        r = launch_run(spec, sc, bags / f"compare_{spec.name}.mcap", args.keep_bags,
                       reuse=args.reuse_bags)
        r.warning = warning
        if r.measures is None:
            ok = False
        verdict = r.note or (r.measures.failure if r.measures else "") or "ok"
        _say(f"run {i}/{len(specs)}: {spec.name}: {verdict}, {r.wall_time:.1f} s wall "
             f"({time.monotonic() - start:.0f} s elapsed)")
        if spec.tuned:
            st.tuned[(spec.controller, spec.round_trip_ms)] = r
        elif spec.impaired:
            st.impaired[spec.controller] = r
        elif spec.case != st.reference:
            st.cases[(spec.controller, spec.case)] = r
        else:
            st.sweep[(spec.controller, spec.round_trip_ms)] = r
    st.timings["runs"] = time.monotonic() - start
    return ok


def _analyses(args, scenarios, st: Study) -> None:
    def maker(c: str, extra: tuple[str, ...] = ()):
        def make(t1, t2):
            # pd's damping condition fails above its bound: the bisection measures what
            # happens there, so its load-time warning is not repeated per point
            with contextlib.redirect_stderr(io.StringIO()):
                return load_scenario(args.config, controller=c, duration=args.duration,
                                     overrides=[*args.overrides, *extra,
                                                f"channel.T1={t1!r}", f"channel.T2={t2!r}",
                                                "pd.damping_check=warn"])
        return make
    if not args.no_bisect:
        start = time.monotonic()
        for c in args.controllers:
            st.maxd[c] = max_delay(maker(c), c, max_rt=args.max_delay, progress=_say)
        st.timings["bisect"] = time.monotonic() - start
    if not args.no_harsh:
        start = time.monotonic()
        grid = [d / 1e3 for d in st.delays] + [args.max_delay]
        for c in args.controllers:
            st.harsh[c] = grid_verdicts(maker(c, HARSH), list(dict.fromkeys(grid)), _say,
                                        f"{c}, stiff hand and wall")
        st.timings["harsh"] = time.monotonic() - start
    if not args.no_bisect:
        start = time.monotonic()
        for c in args.controllers:
            st.theory[c] = theory(st.base, c)
        st.timings["theory"] = time.monotonic() - start
    start = time.monotonic()
    for d in args.bode_delays:
        for c in args.controllers:
            _say(f"transparency Bode: {c} at {d:g} ms")
            st.bodes.append(measure_bode(scenarios[RunSpec(c, st.reference, d)][0]))
    st.timings["bode"] = time.monotonic() - start


def _write(args, st: Study) -> None:
    out = Path(args.out)
    sub = out / "comparison"
    sub.mkdir(parents=True, exist_ok=True)
    x_w = st.base.wall.x_w
    for d in st.delays:
        res = [st.sweep[(c, d)] for c in st.controllers if (c, d) in st.sweep]
        name = f"overlay_rt{d:g}ms.png"
        figures.overlay(res, sub / name, f"paper scenario, {st.reference} case, round trip "
                        f"{figures.rt_label(d)}", x_w)
        st.figures[f"overlay_{d:g}"] = f"comparison/{name}"
    if st.impaired:
        figures.overlay(list(st.impaired.values()), sub / "overlay_impaired.png",
                        f"round trip {st.impaired_rt:g} ms with jitter and loss", x_w)
        st.figures["overlay_impaired"] = "comparison/overlay_impaired.png"
    if len(st.delays) > 1:
        figures.metrics_vs_delay(st.sweep, st.controllers, st.delays, sub / "metrics.png")
        st.figures["metrics"] = "comparison/metrics.png"
    panels = [(f"{st.reference}, round trip {figures.rt_label(d)}",
               [st.sweep[(c, d)] for c in st.controllers if (c, d) in st.sweep])
              for d in dict.fromkeys((st.case_rt, max(st.delays)))
              if any((c, d) in st.sweep for c in st.controllers)]
    if st.impaired:
        panels.append((f"{st.impaired_rt:g} ms with jitter and loss",
                       list(st.impaired.values())))
    figures.energy(panels, sub / "energy.png")
    st.figures["energy"] = "comparison/energy.png"
    if st.bodes:
        groups = [(f"round trip {d:g} ms", [b for b in st.bodes
                                            if abs(b.round_trip * 1e3 - max(d, 2 * st.base.dt
                                                                            * 1e3)) < 1e-6])
                  for d in args.bode_delays]
        figures.bode(groups, sub / "bode.png")
        st.figures["bode"] = "comparison/bode.png"
    results = (list(st.sweep.values()) + list(st.cases.values())
               + list(st.impaired.values()) + list(st.tuned.values()))
    document.write_runs_csv(sub / "runs.csv", results)
    document.write_maxdelay_csv(sub / "max_delay.csv", st.maxd, st.theory)
    document.write_bode_csv(sub / "bode.csv", st.bodes)
    write_markdown(out / "COMPARISON.md", st)


@command(PROG)
def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    known = registry.names()
    for c in args.controllers:
        if c not in known:
            raise ConfigError(f"--controllers {c!r}: unknown controller (known: "
                              f"{', '.join(known)})")
    ref, others = file_cases(args)
    specs, scenarios = _validate(args, ref, others)  # ConfigError: one line, exit 2
    base = build_scenario(RunSpec(args.controllers[0], ref, args.case_delay),
                          args.config, args.overrides, args.duration)[0]
    command = " ".join([PROG] + [shlex.quote(a) for a in (sys.argv[1:] if argv is None
                                                            else argv)])
    st = Study(command, list(args.controllers), list(args.delays), args.case_delay,
               args.impaired_delay, base, reference=ref, other_cases=others,
               gains=tuned_gains(args))
    _say(f"{len(specs)} launches, then {'' if args.no_bisect else 'the bisection and '}"
         f"the Bode runs; output {args.out}/COMPARISON.md")
    started = time.time()
    try:
        ok = _run_matrix(args, specs, scenarios, st)
        _analyses(args, scenarios, st)
    except KeyboardInterrupt:
        _say("interrupted; nothing written")
        return Exit.INTERRUPTED
    _write(args, st)
    stamp_written(args.out, started, [args.config or default_config_path()], command)
    _say(f"wrote {Path(args.out) / 'COMPARISON.md'} ({sum(st.timings.values()):.0f} s)")
    return Exit.OK if ok else Exit.FAILED


if __name__ == "__main__":
    sys.exit(main())
