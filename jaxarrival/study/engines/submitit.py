"""The ``submitit`` engine: every job of a study as a submitit job, on SLURM or on this machine.

``study.engine=submitit`` hands each :class:`~jaxarrival.study.job.Job` to
``submitit.AutoExecutor(folder, cluster=...)``: ``cluster=slurm`` submits one SLURM job array
(``executor.map_array``, at most ``array_parallelism`` jobs running at once, the scheduler's
throttle); ``cluster=local`` is submitit's LocalExecutor, the same pickling, job folders and
result files without a scheduler: one process per job on this machine, at most
``array_parallelism`` at once (submitted as others finish); ``cluster=debug`` runs the jobs
one after another in this process (pdb-friendly). The outcomes are yielded as jobs finish
(polled every ``poll_s`` seconds).

Every job's process is started with ``export JAXARRIVAL_CPU_DEVICES=<cpus_per_task>`` (the
executor's ``setup`` lines), so that its JAX shards over the CPUs it was given.
"""

from __future__ import annotations

import os
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any, Callable

from jaxarrival.errors import InputError, require as require_value
from jaxarrival.study.engines._common import import_or_hint, one_line, setting
from jaxarrival.study.engines import register
from jaxarrival.study.job import Job, JobOutcome

INSTALL_HINT = ("study.engine=submitit needs submitit, which is not installed "
                "(pip install 'jaxarrival[slurm]')")
CLUSTERS = ("local", "slurm", "debug")
SLURM_DEFAULTS = {
    "partition": None,       # None: the cluster's default partition
    "timeout_min": 60,       # per job
    "cpus_per_task": 1,      # also the job's JAX CPU devices
    "mem_gb": 4,             # a small job peaks near 0.6 GiB (docs/howto/studies-cluster.md)
    "array_parallelism": None,  # None: 64 on SLURM; on this machine, cores // cpus_per_task
}


def require():
    """The ``submitit`` module, or the one-line :class:`InputError` naming the extra."""
    return import_or_hint("submitit", INSTALL_HINT)


class SubmititEngine:
    """Run a study's jobs through submitit.

    Args:
        settings: a mapping or an object with
            ``cluster`` (``"local"``, the default, ``"slurm"`` or ``"debug"``),
            ``folder`` (submitit's folder of pickles and logs; default ``STUDY_DIR/submitit``
            with ``study_dir`` given, one of the two is needed),
            ``slurm`` (a mapping: ``partition``, ``timeout_min``, ``cpus_per_task``,
            ``mem_gb``, ``array_parallelism``, see :data:`SLURM_DEFAULTS`; any other key is
            passed on to submitit as ``slurm_<key>``, e.g. ``account``, ``qos``,
            ``additional_parameters``; ``timeout_min``, ``cpus_per_task`` and
            ``array_parallelism`` apply to ``cluster=local`` too),
            ``poll_s`` (seconds between looks at the jobs' states, default 1.0).
    """

    def __init__(self, settings: Any = None):
        self.submitit = require()
        self.cluster = str(setting(settings, "cluster", "local"))
        require_value(self.cluster in CLUSTERS, "study.cluster", self.cluster,
                      f"must be one of {', '.join(CLUSTERS)}")
        folder = setting(settings, "folder")
        study_dir = setting(settings, "study_dir")
        if folder is None and study_dir is None:
            raise InputError("study.folder: the submitit folder is needed (or the study's "
                             "directory, for STUDY_DIR/submitit), got None")
        self.folder = Path(folder if folder is not None else Path(study_dir) / "submitit")
        slurm = dict(setting(settings, "slurm", None) or {})
        self.slurm = {**SLURM_DEFAULTS, **slurm}
        self.cpus_per_task = int(self.slurm["cpus_per_task"])
        require_value(self.cpus_per_task >= 1, "study.slurm.cpus_per_task", self.cpus_per_task,
                      "must be at least 1")
        parallel = self.slurm["array_parallelism"]
        if parallel is None:
            cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 1
            parallel = 64 if self.cluster == "slurm" else max(1, cores // self.cpus_per_task)
        self.array_parallelism = int(parallel)
        require_value(self.array_parallelism >= 1, "study.slurm.array_parallelism",
                      self.array_parallelism, "must be at least 1")
        self.poll_s = float(setting(settings, "poll_s", 1.0))
        self.workers = self.array_parallelism  # jobs at once (the study's progress and time left)
        self._running: list = []

    def executor(self):
        """The AutoExecutor with this engine's parameters."""
        ex = self.submitit.AutoExecutor(folder=str(self.folder), cluster=self.cluster)
        setup = [f"export JAXARRIVAL_CPU_DEVICES={self.cpus_per_task}"]
        params: dict[str, Any] = dict(timeout_min=int(self.slurm["timeout_min"]),
                                      name="jaxarrival-study")
        if self.cluster == "slurm":
            params.update(cpus_per_task=self.cpus_per_task, slurm_setup=setup,
                          slurm_array_parallelism=self.array_parallelism)
            if self.slurm["mem_gb"] is not None:
                params["mem_gb"] = float(self.slurm["mem_gb"])
            if self.slurm["partition"] is not None:
                params["slurm_partition"] = str(self.slurm["partition"])
            for key, value in self.slurm.items():
                if key not in SLURM_DEFAULTS:
                    params[f"slurm_{key}"] = value
        elif self.cluster == "local":
            params.update(local_setup=setup)
        ex.update_parameters(**params)
        return ex

    def _outcome(self, sjob, job: Job, t0: float) -> JobOutcome:
        try:
            return sjob.result()
        except Exception as err:  # noqa: BLE001 - a job submitit could not finish is reported
            return JobOutcome(job.id, "failed", one_line(err), time.perf_counter() - t0, None)

    def run(self, jobs: list[Job], fn: Callable[[Job], JobOutcome]) -> Iterator[JobOutcome]:
        """Submit every job as a submitit job running ``fn(job)``; yield outcomes as they finish.

        A job that submitit could not finish (killed, timed out, its node lost) is a ``failed``
        outcome with submitit's error as its reason. Leaving the loop early cancels the jobs not
        yet finished.
        """
        if not jobs:
            return
        self.folder.mkdir(parents=True, exist_ok=True)
        ex = self.executor()
        t0 = time.perf_counter()
        if self.cluster == "debug":
            for job in jobs:  # the debug executor runs a job when its result is asked for
                yield self._outcome(ex.submit(fn, job), job, t0)
            return
        waiting = list(jobs)
        if self.cluster == "slurm":  # one array; SLURM throttles it to array_parallelism
            self._running = list(zip(ex.map_array(fn, waiting), waiting))
            waiting = []
        try:
            while self._running or waiting:
                while waiting and len(self._running) < self.array_parallelism:
                    job = waiting.pop(0)
                    self._running.append((ex.submit(fn, job), job))
                finished = [(s, j) for s, j in self._running if s.done()]
                if not finished:
                    time.sleep(self.poll_s)
                    continue
                for pair in finished:
                    self._running.remove(pair)
                    yield self._outcome(*pair, t0)
        finally:
            self._cancel()

    def _cancel(self) -> None:
        for sjob, _ in self._running:
            try:
                sjob.cancel(check=False)
            except Exception:  # noqa: BLE001 - best effort: the job may have just ended
                pass
        self._running = []

    def close(self) -> None:
        """Cancel the jobs still running (none after a complete ``run``)."""
        self._cancel()


register("submitit", SubmititEngine)
