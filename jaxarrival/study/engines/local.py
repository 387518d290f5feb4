"""``study.engine=local``: the jobs on this machine, ``study.workers`` at once.

One worker: the jobs one after the other in this process (the study adds nothing around
:func:`jaxarrival.study.job.run_job`). More: a ``ProcessPoolExecutor`` of that many processes
started with 'spawn' (no fork of a process whose JAX has threads), each keeping JAX imported and
its compiled functions between its jobs. On Linux a worker dies with the study, so that a study
killed with SIGKILL leaves no job running that a restart would find locked.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import signal
import sys
from typing import Callable, Iterator

from jaxarrival.study.engines import register
from jaxarrival.study.job import Job, JobOutcome


def _die_with_parent() -> None:
    """Ask Linux to SIGKILL this worker when the study's process dies (prctl PR_SET_PDEATHSIG)."""
    if not sys.platform.startswith("linux"):
        return
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)  # 1: PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def _start_worker() -> None:
    _die_with_parent()
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the study's: it stops the pool
    import jaxarrival.cli.optimize  # noqa: F401  (JAX and the optimiser, once per worker)


class LocalEngine:
    """The jobs on this machine: in this process (``workers=1``) or in a pool of processes."""

    def __init__(self, settings) -> None:
        self.workers = int(settings.workers)
        self._pool: cf.ProcessPoolExecutor | None = None

    def run(self, jobs: list[Job], fn: Callable[[Job], JobOutcome]) -> Iterator[JobOutcome]:
        if self.workers == 1:
            for job in jobs:
                yield fn(job)
            return
        if self._pool is None:
            self._pool = cf.ProcessPoolExecutor(max_workers=self.workers,
                                                mp_context=multiprocessing.get_context("spawn"),
                                                initializer=_start_worker)
        futures = {self._pool.submit(fn, job): job for job in jobs}
        for future in cf.as_completed(futures):
            job = futures[future]
            try:
                yield future.result()
            except Exception as err:  # noqa: BLE001 - a worker that died: the job failed
                yield JobOutcome(job.id, "failed", " ".join(f"{type(err).__name__}: {err}".split()),
                                 0.0, None)

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


register("local", LocalEngine)
