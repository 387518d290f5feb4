"""``python -m jaxarrival.study STUDY.yaml [study.KEY=VALUE ...]``: run a study (thin).

Read and check the study file, compose and check every job, run the jobs that are not done on
the chosen engine, write the summary (:mod:`jaxarrival.study.run`). Exit status 0 when every
job is done; 2 for a bad study file or job (one line ``error: ...``, nothing written) and when
a job failed, and when the disk refuses a file of the study (full, a file-size limit,
read-only: one line naming the file, every file written atomically so those already there stay
intact); 130 / 143 when interrupted (start it again to continue).
"""

from __future__ import annotations

import sys

from jaxarrival.errors import InputError

USAGE = "usage: python -m jaxarrival.study STUDY.yaml [study.KEY=VALUE ...] (docs/howto/studies.md)"


def main(argv: list[str] | None = None) -> int:
    """Run the study named on the command line; returns the exit status."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(USAGE, file=sys.stderr if not argv else sys.stdout)
        return 2 if not argv else 0
    from jaxarrival.cli.common import one_line_warnings
    from jaxarrival.study.run import outcome_line, run_study
    from jaxarrival.study.spec import load_spec

    try:
        spec = load_spec(argv[0], argv[1:])
        with one_line_warnings():
            report = run_study(spec)
    except InputError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except OSError as err:  # a full disk, a file-size limit, a read-only study directory
        from jaxarrival.cli.common import write_error_line
        from jaxarrival.io.atomic import is_write_error

        if not is_write_error(err):
            raise
        print(f"error: study directory: {write_error_line(err)}; the files already there are "
              f"intact: free space (or make it writable) and start the study again", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("study interrupted between jobs: start it again to continue", file=sys.stderr)
        return 130
    if report.interrupted:
        print(f"study {spec.name} interrupted: start it again to continue "
              "(finished jobs are kept, the one cut short resumes from its checkpoint)", file=sys.stderr)
        return 130
    print(outcome_line(spec.name, report, spec.output), file=sys.stderr)
    for job_id, reason in report.failed.items():
        print(f"  failed: {job_id}: {reason}", file=sys.stderr)
    return 2 if report.failed else 0


def entry() -> None:
    """Console entry point (``jaxarrival-study``)."""
    sys.exit(main())
