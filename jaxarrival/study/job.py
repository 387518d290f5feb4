"""One job of a study: an ordinary ``python -m jaxarrival.optimize`` run in its own directory.

A job is its overrides and its run directory; running it is the optimize command's own entry
point, in this process (a study's worker keeps JAX imported between jobs) with
``hydra.run.dir`` set to the job's directory. A job's result is therefore the same run's,
bit for bit, whoever runs it: the plain command, the local pool, Ray or submitit. Every engine
calls :func:`run_job` with a :class:`Job` and gets back a :class:`JobOutcome` (both plain
picklable tuples).
"""

from __future__ import annotations

import contextlib
import io
import logging
import os
import resource
import sys
import time
import warnings
from pathlib import Path
from typing import NamedTuple, Optional

RESULT_JSON = "result.json"
ERROR_TXT = "error.txt"
NO_HYDRA_LOGGING = ("hydra/job_logging=none", "hydra/hydra_logging=none")


class Job(NamedTuple):
    """One optimisation of a study."""

    id: str                    # unique in the study, also the run directory's name
    overrides: tuple           # (str, ...) the optimize command's overrides (no hydra.run.dir)
    run_dir: str               # absolute path of the job's run directory


class JobOutcome(NamedTuple):
    """What running a job gave."""

    id: str
    status: str                # "done" or "failed"
    reason: Optional[str]      # the one-line reason of a failure (error.txt), else None
    wall_s: float              # the job's wall time in its worker, s
    peak_rss_mb: Optional[float]  # the worker process's peak resident memory so far, MiB


def finished(run_dir: str | os.PathLike) -> bool:
    """Whether a job's run directory holds a finished run (its result.json)."""
    return (Path(run_dir) / RESULT_JSON).is_file()


def _peak_rss_mb() -> Optional[float]:
    try:
        kib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # KiB on Linux
    except (OSError, ValueError):
        return None
    return kib / 1024.0 if sys.platform != "darwin" else kib / 2**20


def run_job(job: Job) -> JobOutcome:
    """Run one job in this process: ``python -m jaxarrival.optimize *overrides
    hydra.run.dir=RUN_DIR`` as the command line would, its stderr kept.

    A failure (bad input, an exception, an interrupt) leaves ``error.txt`` in the run directory
    with its one-line reason, and is returned, never raised; a finished job leaves result.json.
    The process's warnings format and the jax logger's level are put back afterwards.
    """
    from jaxarrival.cli import optimize as cli
    from jaxarrival.io.atomic import atomic_write_text

    run_dir = Path(job.run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / ERROR_TXT).unlink(missing_ok=True)
    argv = ["jaxarrival-optimize", *job.overrides, f"hydra.run.dir={run_dir}", *NO_HYDRA_LOGGING]
    err = io.StringIO()
    jax_logger = logging.getLogger("jax")
    saved = (sys.argv, warnings.formatwarning, warnings.showwarning, jax_logger.level)
    t0 = time.perf_counter()
    code: object = 0
    try:
        sys.argv = argv
        with contextlib.redirect_stderr(err):
            try:
                cli.main()
            except SystemExit as ex:
                code = ex.code
            except Exception as ex:  # noqa: BLE001 - a job's failure is reported, not raised
                code = " ".join(f"{type(ex).__name__}: {ex}".split())
    finally:
        sys.argv, warnings.formatwarning, warnings.showwarning = saved[:3]
        jax_logger.setLevel(saved[3])
    wall = time.perf_counter() - t0
    if code in (0, None) and finished(run_dir):
        return JobOutcome(job.id, "done", None, wall, _peak_rss_mb())
    lines = [ln.strip() for ln in err.getvalue().splitlines() if ln.strip()]
    errors = [ln for ln in lines if ln.startswith(("error:", "interrupted"))]
    reason = (errors[-1] if errors else (code if isinstance(code, str) else
                                         (lines[-1] if lines else f"exit status {code}")))
    reason = reason.removeprefix("error: ")
    atomic_write_text(run_dir / ERROR_TXT, reason + "\n")
    return JobOutcome(job.id, "failed", reason, wall, _peak_rss_mb())
