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
from collections.abc import Mapping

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


def add_executor_arguments(p: ArgumentParser) -> None:
    """Where the points run: ``--scheduler`` | ``--cluster`` | ``--serial``, ``--workers``,
    ``--jobs``, ``--slurm-option``, ``--print-job-script``, ``--connect-timeout``
    (:func:`executor_of` reads them); teleop-study and teleop-compare share them."""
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


def add_spot_check_arguments(p: ArgumentParser, default: int | None = 0,
                             what: str = "points", default_text: str | None = None) -> None:
    """``--spot-check N`` and ``--seed`` (the draw)."""
    p.add_argument("--spot-check", type=int, default=default, metavar="N",
                   help=f"launch N randomly drawn {what} on the ROS nodes (teleop-launch "
                        f"--mode lockstep) and fail (exit 1) unless each equals its "
                        f"reference result bit for bit (default "
                        f"{default if default_text is None else default_text})")
    p.add_argument("--seed", type=int, help="the spot check's draw (default: random)")


def build_parser() -> ArgumentParser:
    p = ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[1].replace("\n", " "))
    p.add_argument("spec", metavar="SPEC", help="the study spec (YAML; before any --set)")
    add_scenario_arguments(p, options=("set",))     # after the spec's own set items
    p.add_argument("--out", metavar="DIR", help="where the table goes "
                   "(default: <spec name>.study/ in the current folder)")
    p.add_argument("--cache", metavar="DIR", help="the result cache (default: OUT/cache)")
    add_executor_arguments(p)
    add_spot_check_arguments(p)
    p.add_argument("--max-steps", type=int, default=MAX_STEPS, metavar="N",
                   help=f"refuse a point of more than N steps (default {MAX_STEPS:,})")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def slurm_options_of(args, spec_slurm: Mapping[str, Any]) -> tuple[dict[str, Any], int]:
    """(SLURMCluster options, jobs): the defaults, ``spec_slurm``, then the command line."""
    cli = dict(args.slurm)
    if args.jobs is not None:
        cli["jobs"] = args.jobs
    return cluster.slurm_options(spec_slurm, cli)


def executor_of(args, spec_slurm: Mapping[str, Any] | None = None):
    """The executor the options of :func:`add_executor_arguments` select (BadInput on a
    bad one); a cluster starts only if a point is to run."""
    if args.serial:
        return cluster.Serial()
    if args.scheduler:
        if "://" not in args.scheduler:
            raise BadInput(f"--scheduler {args.scheduler!r}: expected tcp://HOST:PORT")
        return cluster.DaskExecutor(args.scheduler, args.connect_timeout)
    if args.cluster == "slurm":
        options, jobs = slurm_options_of(args, spec_slurm or {})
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
        print(cluster.job_script(slurm_options_of(args, spec.slurm)[0]))
        return Exit.OK
    out = Path(args.out) if args.out else Path.cwd() / f"{Path(args.spec).stem}.study"
    cache = Path(args.cache) if args.cache else out / "cache"
    if args.spot_check < 0:
        raise BadInput(f"--spot-check {args.spot_check}: expected a number >= 0")
    result = run_study(spec, cache=cache, executor=executor_of(args, spec.slurm),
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
