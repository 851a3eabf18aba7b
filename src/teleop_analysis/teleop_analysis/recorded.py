"""The one lock-step launch behind every generated document, and the reuse of its bag.

REPORT.md, NJOINT.md and COMPARISON.md take their runs from the distributed system:
master, slave, channel and recorder as separate processes in lock-step, one MCAP bag per
run (:class:`teleop_bringup.launch.cli.Launcher`). :func:`record` makes such a run, writes
the launcher's console output to ``BAG.log`` and a record of the run to ``BAG.run.json``.

With ``reuse=True`` a bag is not launched again when its ``BAG.run.json`` names

- the same resolved scenario (:func:`scenario_key`: SHA-256 of every value of the run's
  scenario, its controller, case, delays and duration included), and
- the same recording code (:func:`recording_code_sha256`: the sources of every package
  that produces a bag, i.e. all but ``teleop_runs`` and ``teleop_analysis``, which only
  read bags),

and the run ended with a bag (it finished or diverged). A lock-step run is a pure function
of those two (test/test_bit_identity.py pins it against the reference simulator), so the
reused bag is the bag a new launch would write; test/test_recorded.py checks that.
"""
from __future__ import annotations

import contextlib
import hashlib
import io
import json
import time
from dataclasses import asdict, dataclass
from functools import lru_cache
from pathlib import Path
from collections.abc import Callable

from .study.cache import scenario_hash

RECORDING_PACKAGES = ("teleop_plants", "teleop_bag", "teleop_control", "teleop_scenario",
                     "teleop_channel", "teleop_master", "teleop_slave", "teleop_bringup")


def scenario_key(scenario) -> str:
    """SHA-256 (hex) of a resolved scenario's values
    (:func:`teleop_analysis.study.cache.scenario_hash`)."""
    return scenario_hash(scenario.values)


@lru_cache(maxsize=1)
def recording_code_sha256() -> str:
    """SHA-256 (hex) over the Python sources of :data:`RECORDING_PACKAGES`."""
    import importlib
    h = hashlib.sha256()
    for name in RECORDING_PACKAGES:
        root = Path(importlib.import_module(name).__file__).resolve().parent
        for f in sorted(root.rglob("*.py")):
            h.update(f"{name}/{f.relative_to(root).as_posix()}\n".encode())
            h.update(f.read_bytes())
    return h.hexdigest()


@dataclass
class Recorded:
    """How one recorded run ended.

    Attributes
    ----------
    status : int
        The launcher's exit status (:class:`teleop_scenario.cli.Exit`).
    wall_time : float
        Seconds the launch took (the original launch's, for a reused bag).
    diverged_at : float or None
        Simulated time of the divergence, s; None if the run did not diverge.
    run_id : str
        The run's id (its nodes' and bag's).
    note : str
        Why there is no readable bag, if the launcher said so ('' otherwise).
    reused : bool
        The bag was reused, not launched.
    """

    status: int
    wall_time: float
    diverged_at: float | None
    run_id: str
    note: str = ""
    reused: bool = False

    @property
    def diverged(self) -> bool:
        return self.diverged_at is not None

    def no_bag(self, err: BaseException) -> str:
        """The note of a run whose bag cannot be read (``err``), with the launcher's reason."""
        return (f"no readable bag ({' '.join(str(err).split())})"
                + (f"; {self.note}" if self.note else ""))


def _record_path(bag: Path) -> Path:
    return bag.with_suffix(".run.json")


def _reusable(scenario, bag: Path) -> Recorded | None:
    rec = _record_path(bag)
    if not (bag.exists() and rec.exists()):
        return None
    try:
        d = json.loads(rec.read_text())
    except (OSError, ValueError):
        return None
    if (d.get("scenario_sha256") != scenario_key(scenario)
            or d.get("recording_code_sha256") != recording_code_sha256()
            or not d.get("complete")):
        return None
    return Recorded(d["status"], d["wall_time"], d["diverged_at"], d["run_id"], reused=True)


def default_timeout(scenario) -> float:
    """A launch's time limit (s): generous, it only ends a hung run."""
    d = max(1, min(scenario.d1, scenario.d2))
    return 120.0 + scenario.duration * (10.0 + 10.0 / d)


def record(scenario, bag: Path, *, reuse: bool = False,
           on_start: Callable[[Callable[[], float]], None] | None = None) -> Recorded:
    """One lock-step run of ``scenario`` recorded into ``bag`` (module docstring).

    ``on_start`` is called with a function giving the run's progress (0..1) once the
    launch starts; it is not called for a reused bag. KeyboardInterrupt propagates.
    """
    from teleop_bringup.launch.cli import Launcher
    from teleop_scenario.cli import Exit

    bag = Path(bag)
    if reuse and (done := _reusable(scenario, bag)) is not None:
        return done
    for stale in (bag, bag.with_suffix(".log"), _record_path(bag)):
        stale.unlink(missing_ok=True)
    launcher = Launcher(scenario, "lockstep", bag, default_timeout(scenario), quiet=True)
    if on_start is not None:
        def fraction() -> float:
            m = launcher.children.get("master")
            return m.progress[0] / m.progress[1] if m is not None and m.progress else 0.0
        on_start(fraction)
    log = io.StringIO()
    start = time.monotonic()
    note = ""
    with contextlib.redirect_stdout(log), contextlib.redirect_stderr(log):
        try:
            status = launcher.run()
        except KeyboardInterrupt:
            raise
        except Exception as err:      # the launcher's own report failed (e.g. no telemetry)
            status = Exit.FAILED
            print(f"the launcher failed: {type(err).__name__}: {err}")
    wall = time.monotonic() - start
    bag.with_suffix(".log").write_text(log.getvalue())
    if status == Exit.INTERRUPTED:
        raise KeyboardInterrupt
    res = launcher.result
    if status != Exit.OK and launcher.diverged_at is None:
        tail = [ln for ln in log.getvalue().splitlines() if ln.strip()][-1:]
        note = f"status {status}" + (f": {tail[0].strip()}" if tail else "")
        if res is not None and res.error:
            note += f"; {res.error}"
    out = Recorded(status, wall, launcher.diverged_at, launcher.run_id, note)
    complete = bag.exists() and (status == Exit.OK or out.diverged)
    _record_path(bag).write_text(json.dumps(
        {**asdict(out), "complete": complete, "scenario_sha256": scenario_key(scenario),
         "recording_code_sha256": recording_code_sha256()}, indent=1) + "\n")
    return out
