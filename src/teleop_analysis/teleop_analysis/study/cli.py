"""teleop-study: run a study spec (docs/studies.md) and write its table.

``teleop-study SPEC`` runs every point on a local Dask cluster sized to the machine;
``--scheduler tcp://HOST:PORT`` on an existing one, ``--cluster slurm`` on Slurm jobs
(``--print-job-script`` shows the job script and submits nothing), ``--serial`` in this
process. The table goes to ``OUT/table.parquet`` and ``OUT/table.csv`` (``--out``, default
``<spec name>.study/``), the result cache to ``OUT/cache/`` (``--cache``). Exit status: 0
done (failed or refused points are rows with their reason), 1 a spot check found a
difference or the disk filled up (the points done are kept: rerun to resume), 2 bad input
(the spec, the scenario, an unreachable scheduler), 130/143 interrupted.
"""
from __future__ import annotations

import dataclasses
import sys
from pathlib import Path
from typing import Any

from teleop_scenario.cli import (ArgumentParser, BadInput, Exit, RunFailed,
                                 add_scenario_arguments, command, one_line)
from teleop_scenario.config import MAX_STEPS, ConfigError, parse_set

from . import cluster
from .engine import run_study
from .spec import load_spec
from .spotcheck import spot_check
from .table import write_table

PROG = "teleop-study"


def _slurm_item(text: str) -> tuple[str, Any]:
    import argparse
    try:
        return parse_set(text)
    except ConfigError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected KEY=VALUE") from None


def build_parser() -> ArgumentParser:
    p = ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[1].replace("\n", " "))
    p.add_argument("spec", metavar="SPEC", help="the study spec (YAML; before any --set)")
    add_scenario_arguments(p, options=("set",))     # after the spec's own set items
    p.add_argument("--out", metavar="DIR", help="where the table goes "
                   "(default: <spec name>.study/ in the current folder)")
    p.add_argument("--cache", metavar="DIR", help="the result cache (default: OUT/cache)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                       help="run on this existing Dask scheduler")
    where.add_argument("--cluster", choices=("local", "slurm"), default="local",
                       help="a local cluster (default) or Slurm jobs (dask-jobqueue)")
    where.add_argument("--serial", action="store_true", help="run in this process, no Dask")
    p.add_argument("--workers", type=int, metavar="N",
                   help="local cluster: worker processes (default: the usable cores)")
    p.add_argument("--jobs", type=int, metavar="N", help="Slurm: jobs to submit "
                   "(default: the spec's slurm.jobs, else 1)")
    p.add_argument("--slurm-option", dest="slurm", action="append", default=[],
                   type=_slurm_item, metavar="KEY=VALUE",
                   help="a SLURMCluster option (e.g. queue=short, memory=4GB; YAML "
                        "values), over the spec's slurm section (repeatable)")
    p.add_argument("--print-job-script", action="store_true",
                   help="print the Slurm job script and exit (nothing is submitted)")
    p.add_argument("--connect-timeout", type=float, default=10.0, metavar="S",
                   help="seconds to reach the scheduler (default 10)")
    p.add_argument("--spot-check", type=int, default=0, metavar="N",
                   help="launch N randomly drawn points on the ROS nodes (teleop-launch "
                        "--mode lockstep) and fail (exit 1) unless each equals the study's "
                        "result bit for bit")
    p.add_argument("--seed", type=int, help="the spot check's draw (default: random)")
    p.add_argument("--max-steps", type=int, default=MAX_STEPS, metavar="N",
                   help=f"refuse a point of more than N steps (default {MAX_STEPS:,})")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def _slurm_options(args, spec) -> tuple[dict[str, Any], int]:
    cli = dict(args.slurm)
    if args.jobs is not None:
        cli["jobs"] = args.jobs
    return cluster.slurm_options(spec.slurm, cli)


def _executor(args, spec):
    """The executor the options select; a cluster starts only if a point is to run."""
    if args.serial:
        return cluster.Serial()
    if args.scheduler:
        if "://" not in args.scheduler:
            raise BadInput(f"--scheduler {args.scheduler!r}: expected tcp://HOST:PORT")
        return cluster.DaskExecutor(args.scheduler, args.connect_timeout)
    if args.cluster == "slurm":
        options, jobs = _slurm_options(args, spec)
        return cluster.DaskExecutor(lambda: cluster.slurm_cluster(options, jobs),
                                    args.connect_timeout)
    if args.workers is not None and args.workers < 1:
        raise BadInput(f"--workers {args.workers}: expected a number >= 1")
    return cluster.DaskExecutor(lambda: cluster.local_cluster(args.workers),
                                args.connect_timeout)


@command(PROG)
def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    spec = load_spec(args.spec)
    spec = dataclasses.replace(spec, overrides=spec.overrides + tuple(args.overrides))
    if args.print_job_script:
        print(cluster.job_script(_slurm_options(args, spec)[0]))
        return Exit.OK
    out = Path(args.out) if args.out else Path.cwd() / f"{Path(args.spec).stem}.study"
    cache = Path(args.cache) if args.cache else out / "cache"
    if args.spot_check < 0:
        raise BadInput(f"--spot-check {args.spot_check}: expected a number >= 0")
    result = run_study(spec, cache=cache, executor=_executor(args, spec),
                       progress=not args.quiet,
                       max_steps=args.max_steps,
                       on_start=lambda n: print(f"{PROG}: {n} points to compute",
                                                file=sys.stderr))
    paths = write_table(result.table, out)
    print(f"{PROG}: {result.summary()}")
    print(f"{PROG}: wrote {', '.join(str(p) for p in paths)}")
    if args.spot_check:
        problems = spot_check(spec.scenario, result.points, result.rows, spec.metrics,
                              args.spot_check, args.seed,
                              report=lambda line: print(f"{PROG}: {line}"))
        if problems:
            for line in problems:
                print(f"{PROG}: {one_line(line)}", file=sys.stderr)
            raise RunFailed(f"the spot check found {len(problems)} difference(s) between "
                            f"the nodes and the study")
    return Exit.OK


if __name__ == "__main__":
    sys.exit(main())
