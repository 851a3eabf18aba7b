"""The shipped studies' documents: ``python -m teleop_analysis.study.documents`` (``make
studies``) runs each document's study specs (``studies/*.yaml``) through the engine and
writes, under ``docs/studies/``, its Markdown, its figure, one CSV table per spec and a
provenance record (:mod:`teleop_analysis.provenance`: the scenario and spec files' hashes,
the analysis code's hash, the command).

The points are computed on one local Dask cluster shared by every spec (``--workers N``;
``--serial``: in this process) and cached under ``build/studies/<spec>/`` (``--cache``), so
a rerun after an interruption, or after a change to one document's writer, computes only
what is missing. Each document's writer is in its own module (:mod:`.maps_doc` and
:mod:`.maps_arm_doc`, the 1-DOF and the arms' stability maps,
:mod:`.sensitivity_doc`, :mod:`.tuning_doc`, which also writes ``studies/tuned_gains.yaml``,
:mod:`.zwidth_doc`, :mod:`.discrimination_doc`):
a function of the specs and their results that returns the Markdown and draws the figure.
"""
from __future__ import annotations

import functools
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from collections.abc import Callable, Sequence

from teleop_scenario.cli import ArgumentParser, BadInput, Exit, command

from teleop_analysis import provenance

from . import (cluster, discrimination_doc, maps_arm_doc, maps_doc, sensitivity_doc,
               tuning_doc, zwidth_doc)
from .engine import StudyResult, run_study
from .spec import StudySpec, load_spec

PROG = "teleop-study-docs"
ROOT = Path(__file__).resolve().parents[4]
STUDIES = ROOT / "studies"


@dataclass(frozen=True)
class Document:
    """A shipped document: its study specs (file names under ``studies/``) and its writer,
    ``write(specs, results, figure_path) -> Markdown``."""

    specs: tuple[str, ...]
    write: Callable[[Sequence[StudySpec], Sequence[StudyResult], Path], str]


DOCUMENTS = {
    "stability_maps": Document(tuple(f"stability_map_{s}.yaml" for s in maps_doc.SCHEMES)
                               + tuple(f"stability_map_arm_{s}.yaml" for s in maps_doc.SCHEMES),
                               maps_arm_doc.write),
    "sensitivity": Document(tuple(f"sensitivity_{s}.yaml" for s in sensitivity_doc.PARAMETERS),
                            sensitivity_doc.write),
    "tuning": Document(tuple(f"tuning_{s}.yaml" for s in maps_doc.SCHEMES),
                       functools.partial(tuning_doc.write,
                                         gains_path=STUDIES / "tuned_gains.yaml")),
    "z_width": Document(("z_width.yaml", "z_width_dt.yaml"), zwidth_doc.write),
    "stiffness_discrimination": Document(("stiffness_discrimination.yaml",),
                                         discrimination_doc.write),
}


def write_csv(table, path: Path) -> None:
    """The study's table as CSV, written whole (a temporary file renamed over)."""
    import pyarrow.csv as pcsv
    tmp = path.with_suffix(".csv.tmp")
    pcsv.write_csv(table, str(tmp))
    tmp.replace(path)


def generate(name: str, out: Path, cache: Path, executor_for: Callable[[], object],
             progress: bool = True) -> list[Path]:
    """Run document ``name``'s specs and write its files under ``out``; their paths."""
    doc = DOCUMENTS[name]
    files = [STUDIES / f for f in doc.specs]
    specs = [load_spec(f) for f in files]
    results = []
    for f, spec in zip(files, specs):
        print(f"{PROG}: {name}: {f.name}", file=sys.stderr)
        results.append(run_study(spec, cache=cache / f.stem, executor=executor_for(),
                                 progress=progress))
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for f, res in zip(files, results):
        write_csv(res.table, out / f"{f.stem}.csv")
        written.append(out / f"{f.stem}.csv")
    figure = out / f"{name}.png"
    text = doc.write(specs, results, figure)
    (out / f"{name}.md").write_text(text, encoding="utf-8")
    written += [out / f"{name}.md", figure]
    sources = sorted({s.scenario for s in specs}) + files
    cmd = f"python -m teleop_analysis.study.documents {name}"
    provenance.stamp(out, [p.name for p in written if p.suffix in (".md", ".csv")],
                     provenance.Provenance.now(sources, cmd))
    return written


def build_parser() -> ArgumentParser:
    p = ArgumentParser(prog=PROG, description="Run the shipped studies and write "
                                "their documents under docs/studies/.")
    p.add_argument("names", nargs="*", metavar="NAME",
                   help=f"the documents (default: all; known: {', '.join(DOCUMENTS)})")
    p.add_argument("--out", default=str(ROOT / "docs" / "studies"), metavar="DIR")
    p.add_argument("--cache", default=str(ROOT / "build" / "studies"), metavar="DIR")
    p.add_argument("--workers", type=int, metavar="N",
                   help="local cluster's worker processes (default: the usable cores)")
    p.add_argument("--serial", action="store_true", help="in this process, no Dask")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


@command(PROG)
def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    names = args.names or list(DOCUMENTS)
    for n in names:
        if n not in DOCUMENTS:
            raise BadInput(f"{n!r}: not a shipped document (known: {', '.join(DOCUMENTS)})")
    if args.workers is not None and args.workers < 1:
        raise BadInput(f"--workers {args.workers}: expected a number >= 1")
    t0 = time.perf_counter()
    if args.serial:
        for n in names:
            generate(n, Path(args.out), Path(args.cache), cluster.Serial, not args.quiet)
    else:
        made = None

        def address() -> str:                   # one cluster, started at the first point
            nonlocal made
            if made is None:
                made = cluster.local_cluster(args.workers)
            return made.scheduler_address
        try:
            for n in names:
                generate(n, Path(args.out), Path(args.cache),
                         lambda: cluster.DaskExecutor(address), not args.quiet)
        finally:
            if made is not None:
                made.close()
    print(f"{PROG}: wrote {', '.join(names)} in {time.perf_counter() - t0:.0f} s")
    return Exit.OK


if __name__ == "__main__":
    sys.exit(main())
