"""The ``ray`` engine: every job of a study as one Ray task, on one machine or a cluster.

``study.engine=ray`` submits each :class:`~jaxarrival.study.job.Job` with Ray's own API
(``ray.remote`` with ``num_cpus``, ``ray.wait``) and yields each job's
:class:`~jaxarrival.study.job.JobOutcome` as it finishes. Ray's own API rather than Hydra's Ray
launcher: hydra-ray-launcher pinned ``ray==1.12.0`` until 2023, its last release (1.2.2) still
lists Python 3.11 as its newest and has an open ``setup() got an unexpected keyword argument
'hydra_context'`` report, whereas ``ray.remote``/``ray.wait`` are Ray's core, stable API.

A Ray worker process runs jobs one after another with JAX imported once (a worker is reused by
the tasks of one runtime environment). Each worker is started with
``JAXARRIVAL_CPU_DEVICES=<num_cpus_per_job>`` so that its jobs shard over the CPUs Ray reserved
for them, not over every core of the node (Ray reserves CPUs, it does not pin them). The workers
must import jaxarrival: a node started from the environment jaxarrival is installed in (the
``ray`` command of that environment) has it.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from typing import Any, Callable, Optional

from jaxarrival.errors import InputError, require as require_value
from jaxarrival.study.engines._common import import_or_hint, one_line, setting
from jaxarrival.study.engines import register
from jaxarrival.study.job import Job, JobOutcome

INSTALL_HINT = "study.engine=ray needs ray, which is not installed (pip install 'jaxarrival[ray]')"


def require():
    """The ``ray`` module, or the one-line :class:`InputError` naming the extra to install."""
    return import_or_hint("ray", INSTALL_HINT)


class RayEngine:
    """Run a study's jobs as Ray tasks.

    Args:
        settings: a mapping or an object with
            ``address`` (None: start a local Ray on this machine, or attach to the one this
            process already started; ``"auto"``: the cluster this node belongs to;
            ``"HOST:PORT"``: the head node's GCS address; ``"ray://HOST:10001"``: Ray Client),
            ``num_cpus_per_job`` (the CPUs Ray reserves for each job, default 1.0; also the
            number of JAX CPU devices of its worker, at least 1),
            ``max_retries`` (how often Ray reruns a job whose worker died, default 0: a study
            reruns its unfinished jobs itself).
    """

    def __init__(self, settings: Any = None):
        self.ray = require()
        self.address: Optional[str] = setting(settings, "address")
        self.num_cpus_per_job = float(setting(settings, "num_cpus_per_job", 1.0))
        self.max_retries = int(setting(settings, "max_retries", 0))
        require_value(self.num_cpus_per_job > 0, "study.num_cpus_per_job", self.num_cpus_per_job,
                      "must be positive")
        require_value(self.max_retries >= 0, "study.max_retries", self.max_retries,
                      "must be 0 or more")
        self._started = False
        self.init_s = 0.0  # seconds ray.init took (starting or attaching to Ray)
        self.workers = 1   # jobs at once: the cluster's CPUs over num_cpus_per_job, once connected

    def _init(self) -> None:
        ray = self.ray
        if ray.is_initialized():
            return
        t0 = time.perf_counter()
        kwargs = dict(log_to_driver=False)  # a job's messages are in its run directory
        if self.address is None:
            kwargs["include_dashboard"] = False  # only when Ray starts here, not to attach
        try:
            ray.init(address=self.address, **kwargs)
        except (ConnectionError, RuntimeError, ValueError) as err:
            raise InputError(f"study.address: cannot connect to Ray at {self.address!r} "
                             f"({one_line(err)})") from None
        self.init_s = time.perf_counter() - t0
        self._started = True
        cpus = float(ray.cluster_resources().get("CPU", 1.0))
        self.workers = max(1, int(cpus // self.num_cpus_per_job))

    def run(self, jobs: list[Job], fn: Callable[[Job], JobOutcome]) -> Iterator[JobOutcome]:
        """Submit every job as a Ray task running ``fn(job)``; yield the outcomes as they finish.

        A task that Ray could not finish (its worker died, the node was lost) is a ``failed``
        outcome with Ray's error as its reason and the time until then as its wall time.
        Leaving the loop early (an exception, ``close()`` of the generator) cancels the jobs
        not yet finished.
        """
        if not jobs:
            return
        self._init()
        ray = self.ray
        devices = max(1, int(self.num_cpus_per_job))
        task = ray.remote(num_cpus=self.num_cpus_per_job, max_retries=self.max_retries,
                          runtime_env={"env_vars": {"JAXARRIVAL_CPU_DEVICES": str(devices)}})(fn)
        t0 = time.perf_counter()
        pending = {task.remote(job): job for job in jobs}
        try:
            while pending:
                done, _ = ray.wait(list(pending), num_returns=1)
                for ref in done:
                    job = pending.pop(ref)
                    try:
                        outcome = ray.get(ref)
                    except ray.exceptions.RayError as err:
                        outcome = JobOutcome(job.id, "failed", one_line(err),
                                             time.perf_counter() - t0, None)
                    yield outcome
        finally:
            for ref in pending:
                ray.cancel(ref, force=True)

    def close(self) -> None:
        """Shut down the Ray this engine started or attached to (a cluster itself runs on)."""
        if self._started and self.ray.is_initialized():
            self.ray.shutdown()
        self._started = False


register("ray", RayEngine)
