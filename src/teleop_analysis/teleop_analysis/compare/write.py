"""COMPARISON.md's files from a finished :class:`~.markdown.Study`: the figures first, into
a staging folder beside the output (drawn while the spot check's launches run), then, once
the spot check has passed, the figures moved into ``OUT/comparison/`` with the csv files and
COMPARISON.md (:meth:`Staged.commit`). A failed spot check leaves the output as it was.
"""
from __future__ import annotations

import os
import shutil
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from . import document, figures
from .markdown import Study, write_markdown


@dataclass
class Staged:
    """The figures drawn into ``folder``, named by their path under ``OUT``."""

    out: Path
    folder: Path
    names: list[str]

    def commit(self, st: Study, t0: float) -> None:
        """Move the figures into place and write the csv files and COMPARISON.md (the
        total wall time since ``t0``, time.monotonic(), goes into its text)."""
        sub = self.out / "comparison"
        sub.mkdir(parents=True, exist_ok=True)
        for name in self.names:
            os.replace(self.folder / Path(name).name, self.out / name)
        results = (list(st.sweep.values()) + list(st.cases.values())
                   + list(st.impaired.values()) + list(st.defaults.values()))
        document.write_runs_csv(sub / "runs.csv", results)
        document.write_maxdelay_csv(sub / "max_delay.csv", st.maxd, st.theory)
        document.write_bode_csv(sub / "bode.csv", st.bodes)
        st.timings["total"] = time.monotonic() - t0
        write_markdown(self.out / "COMPARISON.md", st)
        shutil.rmtree(self.folder, ignore_errors=True)


def _bode_groups(st: Study):
    return [(f"round trip {d:g} ms", [b for b in st.bodes
                                      if abs(b.round_trip * 1e3 - max(d, 2 * st.base.dt * 1e3))
                                      < 1e-6])
            for d in st.bode_delays]


def draw_figures(out: str | os.PathLike, st: Study) -> Staged:
    """Every figure of ``st`` into a staging folder under ``out`` (``st.figures``: their
    names in the document)."""
    start = time.monotonic()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=".comparison-", dir=out))
    staged = Staged(out, stage, [])

    def add(key: str, name: str) -> Path:
        st.figures[key] = f"comparison/{name}"
        staged.names.append(f"comparison/{name}")
        return stage / name
    x_w = st.base.wall.x_w
    for d in st.delays:
        res = [st.sweep[(c, d)] for c in st.controllers if (c, d) in st.sweep]
        figures.overlay(res, add(f"overlay_{d:g}", f"overlay_rt{d:g}ms.png"),
                        f"paper scenario, {st.reference} case, round trip "
                        f"{figures.rt_label(d)}{st.gains_label()}", x_w)
    if st.impaired:
        figures.overlay(list(st.impaired.values()), add("overlay_impaired",
                                                        "overlay_impaired.png"),
                        f"round trip {st.impaired_rt:g} ms with jitter and loss"
                        f"{st.gains_label()}", x_w)
    if len(st.delays) > 1:
        figures.metrics_vs_delay(st.sweep, st.controllers, st.delays,
                                 add("metrics", "metrics.png"))
    panels = [(f"{st.reference}, round trip {figures.rt_label(d)}",
               [st.sweep[(c, d)] for c in st.controllers if (c, d) in st.sweep])
              for d in dict.fromkeys((st.case_rt, max(st.delays)))
              if any((c, d) in st.sweep for c in st.controllers)]
    if st.impaired:
        panels.append((f"{st.impaired_rt:g} ms with jitter and loss",
                       list(st.impaired.values())))
    figures.energy(panels, add("energy", "energy.png"))
    if st.bodes:
        figures.bode(_bode_groups(st), add("bode", "bode.png"))
    st.timings["figures"] = time.monotonic() - start
    return staged
