"""Run a study: plan and check every job, skip the finished ones, run the rest on an engine,
keep ``jobs.csv`` up to date, write the summary.

The study directory::

    STUDY_DIR/study.yaml      the study file as read (a record)
    STUDY_DIR/jobs.csv        id, each axis value, status, reason, wall_s, peak_rss_mb
    STUDY_DIR/jobs/<id>/      each job's ordinary run directory (result.json, config.json, ...)
    STUDY_DIR/summary.csv, summary.md, summary.png

A restart skips every job whose run directory holds result.json (and a config.json of the
job's overrides: one of other overrides stops the study, naming the job), lists the failed ones
with their reason without running them again (``study.retry_failed=true`` does), and continues
a job cut short (killed, interrupted) from its checkpoint with the optimize command's
``resume=`` (``study.resume_killed=false``: from scratch).
"""

from __future__ import annotations

import dataclasses

import csv
import io
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, TextIO

from jaxarrival.errors import InputError
from jaxarrival.io.atomic import atomic_write_text
from jaxarrival.study.engines import get_engine
from jaxarrival.study.job import run_job
from jaxarrival.study.plan import PlannedJob, job_state, plan, with_resume
from jaxarrival.study.progress import Progress
from jaxarrival.study.spec import StudySpec, override_value
from jaxarrival.study.summary import read_jobs_csv, summary_rows, write_summary

JOBS_CSV = "jobs.csv"
STUDY_YAML = "study.yaml"


@dataclass
class StudyReport:
    """What a start of a study did."""

    jobs: int = 0                 # the study's jobs
    done: int = 0                 # of which done (result.json), now
    ran: list = field(default_factory=list)        # JobOutcome of each job run in this start
    skipped: list = field(default_factory=list)    # ids of the jobs found done
    failed: dict = field(default_factory=dict)     # {id: reason} of every failed job, old or new
    interrupted: bool = False     # the study stopped on SIGINT / SIGTERM
    timings_s: dict = field(default_factory=dict)  # plan, states, run, summary, total (s)


def axis_keys(spec: StudySpec) -> list[str]:
    return [k for k, _ in spec.axes]


def write_jobs_csv(path: Path, spec: StudySpec, planned: list[PlannedJob], rows: dict[str, dict]) -> None:
    """jobs.csv: the mapping of each job's id to its axis values, with its status so far."""
    header = ["id", *axis_keys(spec), "status", "reason", "wall_s", "peak_rss_mb"]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for p in planned:
        row = rows[p.job.id]
        w.writerow([p.job.id, *(override_value(v) for v in p.values),
                    *("" if row.get(k) is None else row[k] for k in header[-4:])])
    atomic_write_text(path, buf.getvalue())


def _fmt_s(x) -> str | None:
    return None if x is None else f"{x:.3f}"


def run_study(spec: StudySpec, fn: Callable = run_job, stream: TextIO | None = None) -> StudyReport:
    """Start (or restart) a study: see the module's docstring.

    Args:
        spec: the study file, read (:func:`jaxarrival.study.spec.load_spec`).
        fn: what runs one job (:func:`jaxarrival.study.job.run_job`; a test may count calls).
        stream: where the progress goes (default stderr).

    Raises:
        InputError: an unknown engine, a bad job (``<file>: jobs/<id>: ...``), a job directory
            holding a run of other overrides: before any job runs and before anything is written.
    """
    stream = stream or sys.stderr
    report = StudyReport()
    t0 = time.perf_counter()
    settings = spec.settings
    try:
        factory = get_engine(settings.engine)
    except InputError as err:  # an unknown name is the file's; a missing package is one line alone
        raise (InputError(f"{spec.path}: {err}") if str(err).startswith("study.engine:") else err) from None
    planned = plan(spec)
    report.jobs = len(planned)
    t_plan = time.perf_counter()
    states = {}
    for p in planned:
        try:
            states[p.job.id] = job_state(p)
        except InputError as err:
            raise InputError(f"{spec.path}: {err}") from None
    t_states = time.perf_counter()
    jobs_csv = spec.output / JOBS_CSV
    before = read_jobs_csv(jobs_csv)
    rows, to_run = {}, []
    for p in planned:
        state, reason = states[p.job.id]
        old = before.get(p.job.id, {})
        keep = {"wall_s": old.get("wall_s") or None, "peak_rss_mb": old.get("peak_rss_mb") or None}
        if state == "done":
            rows[p.job.id] = {"status": "done", "reason": None, **keep}
            report.skipped.append(p.job.id)
        elif state == "failed" and not settings.retry_failed:
            rows[p.job.id] = {"status": "failed", "reason": reason, **keep}
            report.failed[p.job.id] = reason
        else:
            rows[p.job.id] = {"status": "pending", "reason": None, "wall_s": None, "peak_rss_mb": None}
            if not settings.summary_only:
                to_run.append(with_resume(p) if state == "killed" and settings.resume_killed else p.job)
    spec.output.mkdir(parents=True, exist_ok=True)
    if not settings.summary_only:
        atomic_write_text(spec.output / STUDY_YAML, spec.path.read_text(encoding="utf-8"))
        write_jobs_csv(jobs_csv, spec, planned, rows)
    t_run = time.perf_counter()
    if to_run:
        engine = factory(settings if settings.folder is not None else
                         dataclasses.replace(settings, folder=str(spec.output / "submitit")))
        progress = Progress(spec.name, len(planned), done=len(report.skipped),
                            failed=len(report.failed), workers=getattr(engine, "workers", 1),
                            stream=stream)
        if report.skipped or report.failed:
            progress.note(f"study {spec.name}: {len(report.skipped)} jobs done before, "
                          f"{len(report.failed)} failed before (not run again"
                          f"{'' if not report.failed else '; study.retry_failed=true runs them'}), "
                          f"{len(to_run)} to run")
        progress.start()
        try:
            for outcome in engine.run(to_run, fn):
                report.ran.append(outcome)
                interrupted = outcome.status == "failed" and str(outcome.reason).startswith("interrupted")
                rows[outcome.id] = {"status": "pending" if interrupted else outcome.status,
                                    "reason": outcome.reason, "wall_s": _fmt_s(outcome.wall_s),
                                    "peak_rss_mb": _fmt_s(outcome.peak_rss_mb)}
                write_jobs_csv(jobs_csv, spec, planned, rows)
                if interrupted:
                    report.interrupted = True
                    progress.note(f"study {spec.name}: job {outcome.id} {outcome.reason}")
                    break
                if outcome.status == "failed":
                    report.failed[outcome.id] = outcome.reason
                    progress.note(f"study {spec.name}: job {outcome.id} failed: {outcome.reason}")
                progress.finished(outcome.status, outcome.wall_s)
        finally:
            engine.close()
            progress.stop()
    report.done = sum(r["status"] == "done" for r in rows.values())
    t_summary = time.perf_counter()
    job_rows = [{"id": p.job.id, **dict(zip(axis_keys(spec), (override_value(v) for v in p.values))),
                 **rows[p.job.id]} for p in planned]
    write_summary(spec.output, spec.name, summary_rows(job_rows, axis_keys(spec), spec.output / "jobs"),
                  axis_keys(spec))
    t_end = time.perf_counter()
    report.timings_s = {"plan": t_plan - t0, "states": t_states - t_plan, "run": t_summary - t_run,
                        "summary": t_end - t_summary, "total": t_end - t0,
                        "bookkeeping": (t_run - t_states) + (t_summary - t_run
                                                              - sum(o.wall_s for o in report.ran))}
    return report


def outcome_line(name: str, report: StudyReport, study_dir: Path) -> str:
    """The study's last line: what this start did, where the summary is."""
    return (f"study {name}: {report.done}/{report.jobs} done, {len(report.failed)} failed "
            f"({len(report.ran)} run now, {len(report.skipped)} done before); "
            f"summary in {study_dir / 'summary.md'}")
