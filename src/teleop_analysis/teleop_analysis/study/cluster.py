"""Where the points run: in process, on a local Dask cluster, on an existing scheduler, or on
Slurm jobs (dask-jobqueue).

Each executor is a context manager with ``map_unordered(fn, tasks, priorities)``, which
yields ``(position, result)`` as the tasks finish (higher priority handed out first),
``result`` being the exception for a task that could not finish (a worker that died, a
result that did not arrive), and ``cancel()``.

- :class:`Serial`: one after the other in this process (no Dask);
- :class:`DaskExecutor` on a ``LocalCluster`` (:func:`local_cluster`): one single-threaded
  worker process per usable core, scheduler and workers on 127.0.0.1, no dashboard, and
  the Dask settings of :data:`LOCAL_CONFIG`;
- on ``tcp://HOST:PORT``: an existing scheduler (one line and exit 2 if it cannot be
  reached within ``connect_timeout``);
- on a ``SLURMCluster`` (:func:`slurm_cluster`): ``jobs`` batch jobs of one worker each; its
  scheduler binds 127.0.0.1 unless the options name a ``scheduler_options.host`` or an
  ``interface`` that the compute nodes can reach.
"""
from __future__ import annotations

import logging
import os
import sys
from typing import Any
from collections.abc import Callable, Iterator, Mapping, Sequence

from teleop_scenario.cli import BadInput, one_line

LOOPBACK = "127.0.0.1"
# The local cluster's Dask settings (bench/bench_study.py measured each; docs/studies.md):
# a point is one task of 0.1 s to minutes with nothing to share, so
LOCAL_CONFIG: dict[str, Any] = {
    # no statistical profiler sampling the running point every 10 ms (CPU of the worker)
    "distributed.worker.profile.enabled": False,
    # event-loop health check every second, not every 20 ms; system monitor every 10 s, not
    # 0.5 s; the worker's and nanny's memory check every second, not every 100 ms (the
    # idle CPU of the scheduler's and each worker's process: one of them runs beside each
    # point)
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "10s",
    "distributed.worker.memory.monitor-interval": "1s",
    # the LocalCluster's own status poll (the driver's process)
    "distributed.deploy.cluster-repr-interval": "10s",
    # a worker holds one point at a time, the rest wait on the scheduler, longest first
    # (the default 1.1 gives each single-threaded worker two, which leaves one worker idle
    # while the other still has a queued point at the end of a study); with nothing queued
    # on a worker there is nothing to steal, and the scheduler's stealing pass goes
    "distributed.scheduler.worker-saturation": 1.0,
    "distributed.scheduler.work-stealing": False,
}
SLURM_DEFAULTS: dict[str, Any] = {"cores": 1, "processes": 1, "memory": "2GB",
                                  "walltime": "01:00:00", "jobs": 1}


# points per Dask task: at most this many, and few enough that each worker thread gets
# this many tasks (DaskExecutor.batch_size)
MAX_BATCH = 8
BATCHES_PER_THREAD = 4


def run_batch(fn: Callable, tasks: Sequence) -> list:
    """``fn`` of each task, in order (one Dask task for several points)."""
    return [fn(task) for task in tasks]


def usable_cores() -> int:
    """The cores this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:
        return max(1, os.cpu_count() or 1)


class Serial:
    """The tasks one after the other in this process."""

    def __enter__(self) -> Serial:
        return self

    def __exit__(self, *exc) -> None:
        pass

    def map_unordered(self, fn: Callable, tasks: Sequence,
                      priorities: Sequence[float] | None = None
                      ) -> Iterator[tuple[int, Any]]:
        for i, task in enumerate(tasks):
            yield i, fn(task)

    def cancel(self) -> None:
        pass


class DaskExecutor:
    """The tasks on a Dask cluster through a ``distributed.Client``.

    ``target``: a scheduler address (``tcp://HOST:PORT``), or a function called on entry
    that makes a cluster object (closed on exit) or returns an address: no cluster starts
    unless a point is to run."""

    def __init__(self, target: str | Callable[[], Any], connect_timeout: float = 10.0):
        self.target = target
        self.cluster = None
        self.connect_timeout = connect_timeout
        self.client = None
        self.futures: list = []

    def __enter__(self) -> DaskExecutor:
        from distributed import Client
        address = self.target
        if not isinstance(self.target, str):
            made = self.target()
            if isinstance(made, str):         # the address of a cluster someone else closes
                address = made
            else:
                self.cluster = address = made
        try:
            self.client = Client(address, timeout=f"{self.connect_timeout}s")
        except (OSError, TimeoutError) as err:
            self._close_cluster()
            raise BadInput(f"--scheduler {self.target}: cannot connect "
                           f"({one_line(err)})") from None
        return self

    def __exit__(self, *exc) -> None:
        self.cancel()
        if self.client is not None:
            self.client.close()
        self._close_cluster()

    def _close_cluster(self) -> None:
        if self.cluster is not None:
            self.cluster.close()
            self.cluster = None

    def batch_size(self, n: int) -> int:
        """Points per Dask task for ``n`` points: enough tasks for every worker thread to
        take :data:`BATCHES_PER_THREAD` of them (the balance at the end of a study), at
        most :data:`MAX_BATCH` points each (a killed study loses at most a batch a worker)."""
        threads = max(1, sum(self.client.nthreads().values()))
        return max(1, min(MAX_BATCH, n // (BATCHES_PER_THREAD * threads)))

    def map_unordered(self, fn: Callable, tasks: Sequence,
                      priorities: Sequence[float] | None = None
                      ) -> Iterator[tuple[int, Any]]:
        """``priorities``: higher first (the scheduler's queue order; default: as given).
        Consecutive tasks in that order go to a worker together (:meth:`batch_size`): the
        scheduler's and the client's cost per Dask task (a few ms of CPU) is paid once per
        batch; a batch's results arrive together."""
        from distributed import as_completed
        n = len(tasks)
        if priorities is None:
            priorities = [-i for i in range(n)]
        order = sorted(range(n), key=lambda i: -priorities[i])
        size = self.batch_size(n) if n else 1
        groups = [order[k:k + size] for k in range(0, n, size)]
        self.futures = [self.client.submit(run_batch, fn, [tasks[i] for i in g], pure=False,
                                           priority=max(priorities[i] for i in g))
                        for g in groups]
        position = {f.key: g for f, g in zip(self.futures, groups)}
        for fut in as_completed(self.futures):
            group = position[fut.key]
            try:
                results = fut.result()
            except Exception as err:       # a worker died, the result was lost, ...
                results = [err] * len(group)
            fut.release()
            yield from zip(group, results)

    def cancel(self) -> None:
        if self.client is not None and self.futures:
            self.client.cancel(self.futures)
            self.futures = []


def local_cluster(workers: int | None = None, config: Mapping[str, Any] | None = None):
    """A ``LocalCluster``: ``workers`` processes (default: the usable cores) of one thread
    each, everything on 127.0.0.1, no dashboard, :data:`LOCAL_CONFIG`."""
    import dask
    from distributed import LocalCluster
    # read by the scheduler and the nannies at start (``config``: instead of LOCAL_CONFIG)
    with dask.config.set(LOCAL_CONFIG if config is None else config):
        return LocalCluster(n_workers=workers or usable_cores(), threads_per_worker=1,
                            processes=True, host=LOOPBACK, dashboard_address=None,
                            silence_logs=logging.ERROR)


def slurm_options(spec_options: Mapping[str, Any], cli_options: Mapping[str, Any]
                  ) -> tuple[dict[str, Any], int]:
    """(SLURMCluster keyword arguments, number of jobs): the defaults, then the spec's
    ``slurm`` section, then the command line's."""
    opts = {**SLURM_DEFAULTS, **spec_options, **cli_options}
    jobs = opts.pop("jobs")
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise BadInput(f"slurm jobs = {jobs!r}: expected a whole number >= 1")
    sched = dict(opts.get("scheduler_options") or {})
    if "interface" not in opts:
        sched.setdefault("host", LOOPBACK)
    sched.setdefault("dashboard_address", None)
    opts["scheduler_options"] = sched
    opts.setdefault("python", sys.executable)
    return opts, jobs


def slurm_cluster(options: Mapping[str, Any], jobs: int = 0):
    """A ``SLURMCluster`` of ``options`` scaled to ``jobs`` (bad options: BadInput naming
    them)."""
    from dask_jobqueue import SLURMCluster
    try:
        made = SLURMCluster(**options)
    except (TypeError, ValueError) as err:
        raise BadInput(f"slurm options: {one_line(err)}") from None
    if jobs:
        made.scale(jobs=jobs)
    return made


def job_script(options: Mapping[str, Any]) -> str:
    """The Slurm batch script the cluster would submit for each job (nothing submitted)."""
    cluster = slurm_cluster(options)
    try:
        return cluster.job_script()
    finally:
        cluster.close()
