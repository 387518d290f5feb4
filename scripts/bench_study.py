"""Measure a study's own overhead per job: the time outside the optimisations, and the memory.

Runs a tiny study (``--jobs`` seeds of ``optimizer=small optimizer.generations=2
optimizer.polish.enabled=false pbn.enabled=false figures=false parameterization.nodes=21``) on
the local engine with ``--workers`` workers in a temporary directory, then starts it again (all
done: the cost of a restart). Prints JSON lines: one per job (its wall time in its worker, the
optimisation's own wall time from result.json, the difference: the optimize command's start-up
and writes around it, and the worker's peak resident memory), then one for the study:

- ``plan_s_per_job``: composing and checking each job's configuration before any runs;
- ``bookkeeping_s_per_job``: job states, jobs.csv after each job, the engine's own time
  (starting the pool's processes), the progress;
- ``summary_s``: summary.csv, summary.md, summary.png;
- ``study_overhead_s_per_job``: all of the study's time outside run_job, per job;
- ``run_job_overhead_s_per_job``: inside run_job, outside the optimisation (Hydra's app);
- ``restart_s_per_job``: a second start that finds every job done;
- ``peak_rss_mb_max``: the largest peak resident memory of a job's process.

    .venv/bin/python scripts/bench_study.py [--jobs 4] [--workers 1]
"""

from __future__ import annotations

import argparse
import io
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import jaxarrival  # noqa: F401  (before jax)

TINY = ["optimizer=small", "optimizer.generations=2", "optimizer.polish.enabled=false",
        "pbn.enabled=false", "figures=false", "parameterization.nodes=21"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=4)
    ap.add_argument("--workers", type=int, default=1)
    args = ap.parse_args()

    from jaxarrival.study.run import run_study
    from jaxarrival.study.spec import load_spec

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        os.chdir(tmp)
        path = tmp / "bench.yaml"
        path.write_text(f"name: bench\noverrides: [{', '.join(TINY)}]\n"
                        f"axes:\n  optimizer.seed: {list(range(args.jobs))}\n")
        spec = load_spec(path, [f"study.workers={args.workers}"])
        t0 = time.perf_counter()
        report = run_study(spec, stream=io.StringIO())
        total = time.perf_counter() - t0
        inside = []
        for o in sorted(report.ran, key=lambda o: o.id):
            result = json.loads((spec.output / "jobs" / o.id / "result.json").read_text())
            inside.append(o.wall_s - result["wall_time_s"])
            print(json.dumps({"job": o.id, "status": o.status, "wall_s": round(o.wall_s, 3),
                              "optimisation_s": round(result["wall_time_s"], 3),
                              "run_job_overhead_s": round(inside[-1], 3),
                              "peak_rss_mb": o.peak_rss_mb and round(o.peak_rss_mb, 1)}))
        t1 = time.perf_counter()
        again = run_study(spec, stream=io.StringIO())
        restart = time.perf_counter() - t1
        n, tm = len(report.ran), report.timings_s
        # with several workers the jobs overlap: the study's time outside them is its wall time
        # less the jobs' time spread over the workers
        busy = sum(o.wall_s for o in report.ran) / min(args.workers, max(n, 1))
        print(json.dumps({
            "jobs": n, "workers": args.workers, "failed": len(report.failed), "wall_s": round(total, 3),
            "plan_s_per_job": round(tm["plan"] / n, 3),
            "bookkeeping_s_per_job": round((tm["run"] - busy + tm["states"]) / n, 3),
            "summary_s": round(tm["summary"], 3),
            "study_overhead_s_per_job": round((total - busy) / n, 3),
            "run_job_overhead_s_per_job": round(sum(inside) / n, 3),
            "overhead_s_per_job": round((total - busy) / n + sum(inside) / n, 3),
            "restart_s_per_job": round(restart / n, 3), "restart_ran": len(again.ran),
            "peak_rss_mb_max": round(max(o.peak_rss_mb or 0.0 for o in report.ran), 1),
            "cpu": _cpu()}))


def _cpu() -> str:
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return f"{line.split(':', 1)[1].strip()} ({len(os.sched_getaffinity(0))} cores)"
    except OSError:
        pass
    return "unknown"


if __name__ == "__main__":
    sys.exit(main())
