"""A study's jobs: the product of its axes, each job's id and overrides, checked before any runs.

Every job's configuration is composed with Hydra's compose API and checked by the package's own
typed checks (:func:`jaxarrival.config.typed_config`, :func:`jaxarrival.config.check_config`,
the same as the optimize command's), so a typo stops the study at once. What each job will
record in its ``config.json`` is kept, so that a restart can tell a finished job of these
overrides from one of other overrides.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import os
import re
from dataclasses import dataclass
from pathlib import Path

from omegaconf import OmegaConf

from jaxarrival.errors import InputError
from jaxarrival.study.job import ERROR_TXT, RESULT_JSON, Job
from jaxarrival.study.spec import StudySpec, override_value

CONFIG_JSON = "config.json"
CHECKPOINT = "checkpoint.npz"
ID_MAX = 96
UNSAFE = re.compile(r"[^A-Za-z0-9._-]+")


@dataclass(frozen=True)
class PlannedJob:
    """A job of the study with what the study knows about it before it runs."""

    job: Job                     # what an engine runs
    values: tuple                # the job's value of each axis, in the axes' order
    expected_config: dict        # what its config.json must hold (less inputs and runway)


def _slug(text: str) -> str:
    return UNSAFE.sub("-", text).strip("-") or "none"


def job_ids(axes) -> list[str]:
    """The ids of the product of ``axes``: ``anp_id-737800_seed-0`` (each axis by the last part
    of its key, or the whole key where two axes share it), made filesystem-safe.

    An id names values, not a position: a value added to an axis leaves the other jobs' ids (and
    their finished run directories) as they were. Two jobs whose values read alike once made
    safe, or an id longer than ``ID_MAX``, get a short hash of their overrides instead.
    """
    keys = [k.lstrip("+~") for k, _ in axes]
    short = [k.rsplit(".", 1)[-1] for k in keys]
    names = [s if short.count(s) == 1 else k for s, k in zip(short, keys)]
    ids = []
    for values in itertools.product(*(v for _, v in axes)):
        ids.append("_".join(f"{_slug(n)}-{_slug(override_value(v))}" for n, v in zip(names, values)))
    seen: dict[str, int] = {}
    for i in ids:
        seen[i] = seen.get(i, 0) + 1
    out = []
    for i, values in zip(ids, itertools.product(*(v for _, v in axes))):
        if seen[i] > 1 or len(i) > ID_MAX:
            text = json.dumps([override_value(v) for v in values])
            i = f"{i[:ID_MAX - 9]}-{hashlib.sha256(text.encode()).hexdigest()[:8]}"
        out.append(i)
    return out


def job_overrides(spec: StudySpec, values) -> tuple[str, ...]:
    """The optimize overrides of one job: the study's, then one per axis."""
    return (*spec.overrides, *(f"{k}={override_value(v)}" for (k, _), v in zip(spec.axes, values)))


def plan_jobs(spec: StudySpec) -> list[tuple[str, tuple, tuple[str, ...]]]:
    """(id, axis values, overrides) of every job, in the product's order (the last axis fastest)."""
    combos = list(itertools.product(*(v for _, v in spec.axes)))
    return [(i, values, job_overrides(spec, values)) for i, values in zip(job_ids(spec.axes), combos)]


def expected_config(overrides) -> dict:
    """Compose and check one job's configuration as the optimize command would; return what its
    run directory's ``config.json`` records, less ``inputs`` and ``runway`` (the input files'
    digests and the runway read, which the run adds).

    Call inside :func:`composing` (one Hydra initialisation for all the jobs).

    Raises:
        InputError: the job's configuration is bad (one line, the optimize command's).
    """
    from jaxarrival.cli.optimize import checked_config
    from jaxarrival.config import compose_config
    from jaxarrival.io import rundir

    overrides = list(overrides)
    cfg, typed = checked_config(compose_config("config", overrides), overrides)
    for setting, path in rundir.input_paths(typed).items():
        if not path.is_file():
            raise InputError(f"{setting}: no such file: {path}")
    config_dict = OmegaConf.to_container(cfg, resolve=True)
    return rundir.run_config(config_dict, typed.population.path)


class composing:
    """One Hydra initialisation for composing many jobs (:func:`expected_config`)."""

    def __enter__(self):
        from hydra import initialize_config_module
        from hydra.core.global_hydra import GlobalHydra

        from jaxarrival.config import CONF_MODULE

        self._outer = GlobalHydra.instance().is_initialized()
        self._ctx = None if self._outer else initialize_config_module(config_module=CONF_MODULE,
                                                                      version_base="1.3")
        if self._ctx is not None:
            self._ctx.__enter__()
        return self

    def __exit__(self, *exc):
        if self._ctx is not None:
            self._ctx.__exit__(*exc)
        return False


def plan(spec: StudySpec) -> list[PlannedJob]:
    """Every job of the study, composed and checked.

    Raises:
        InputError: ``<file>: jobs/<id>: <what is wrong>`` for the first job that is bad.
    """
    jobs_dir = spec.output / "jobs"
    jobs = plan_jobs(spec)
    configs: dict[str, dict] = {}
    with composing():
        # first the jobs that together hold every value of every axis (the others at their first
        # value), so that a typo in any value stops the study within seconds; then the rest
        for job_id, _, overrides in sorted(jobs, key=lambda j: -covering(spec, j[1])):
            try:
                configs[job_id] = expected_config(overrides)
            except InputError as err:
                raise InputError(f"{spec.path}: jobs/{job_id}: {err}") from None
    return [PlannedJob(Job(job_id, overrides, str(jobs_dir / job_id)), values, configs[job_id])
            for job_id, values, overrides in jobs]


def covering(spec: StudySpec, values) -> bool:
    """Whether a job has every axis but at most one at its first value."""
    return sum(v != axis[0] for (_, axis), v in zip(spec.axes, values)) <= 1


# --------------------------------------------------------------------------------------------
# A job's run directory on disk


def saved_config(run_dir: Path) -> dict | None:
    """A run directory's config.json less ``inputs`` and ``runway`` (None: none, or unreadable)."""
    try:
        saved = json.loads((run_dir / CONFIG_JSON).read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(saved, dict):
        return None
    return {k: v for k, v in saved.items() if k not in ("inputs", "runway")}


def config_difference(planned: PlannedJob) -> str | None:
    """The first setting in which the job's config.json differs from its overrides' (None: the
    same, or no config.json yet)."""
    from jaxarrival.io.rundir import first_difference

    saved = saved_config(Path(planned.job.run_dir))
    if saved is None:
        return None
    return first_difference(json.loads(json.dumps(planned.expected_config)), saved)


def job_state(planned: PlannedJob) -> tuple[str, str | None]:
    """(state, reason) of a job's run directory: ``done`` (result.json), ``failed`` (error.txt,
    its reason), ``killed`` (a config.json and a checkpoint, no result: a run cut short) or
    ``new``. An interrupted job (SIGINT / SIGTERM) counts as killed, not failed.

    Raises:
        InputError: the run directory holds a run of other overrides.
    """
    run_dir = Path(planned.job.run_dir)
    if not run_dir.is_dir():
        return "new", None
    diff = config_difference(planned)
    if diff is not None:
        raise InputError(f"jobs/{planned.job.id}: {run_dir} holds a run of other overrides: {diff}; "
                         "move it away or restore the study file")
    if (run_dir / RESULT_JSON).is_file():
        return "done", None
    try:
        reason = (run_dir / ERROR_TXT).read_text().strip() or "failed"
    except OSError:
        reason = None
    if reason is not None and not reason.startswith("interrupted"):
        return "failed", reason
    if (run_dir / CHECKPOINT).is_file() and (run_dir / CONFIG_JSON).is_file():
        return "killed", reason
    return "new", reason


def with_resume(planned: PlannedJob) -> Job:
    """The job continuing its run from its own checkpoint (the optimize command's ``resume=``)."""
    job = planned.job
    return job._replace(overrides=(*job.overrides, f"resume={os.fspath(job.run_dir)}"))
