"""A sweep through the joblib launcher: two jobs in parallel processes, each in its own directory."""

from __future__ import annotations

import pytest

import json
import math
import re
from datetime import datetime
from pathlib import Path

from test_optimize_cli import SMALL, run_optimize, small_population  # noqa: F401  (fixture)

STAMP = re.compile(r"^\[(\d{4}-\d\d-\d\d \d\d:\d\d:\d\d,\d{3})\]")


pytestmark = pytest.mark.slow  # a two-job sweep


def _log_span(log: Path) -> tuple[datetime, datetime]:
    """First and last time stamp of a Hydra job log."""
    stamps = [datetime.strptime(m.group(1), "%Y-%m-%d %H:%M:%S,%f")
              for m in map(STAMP.match, log.read_text().splitlines()) if m]
    assert stamps, f"no time stamps in {log}"
    return stamps[0], stamps[-1]


def test_joblib_launcher_runs_two_jobs_at_once(tmp_path, small_population):  # noqa: F811
    sweep = tmp_path / "sweep"
    res = run_optimize(["-m", "hydra/launcher=parallel", "optimizer.seed=0,1", *SMALL,
                        "optimizer.generations=16", "figures=false", "population=file",
                        f"population.path={small_population}", f"hydra.sweep.dir={sweep}"],
                       timeout=400)
    assert res.returncode == 0, res.stdout + res.stderr
    jobs = sorted(p for p in sweep.iterdir() if p.is_dir())
    assert [p.name.split("_")[0] for p in jobs] == ["0", "1"]
    # every job writes only inside its own directory
    assert {p.name for p in sweep.iterdir() if not p.is_dir()} <= {"multirun.yaml"}
    seeds, spans = [], []
    for job in jobs:
        result = json.loads((job / "result.json").read_text())
        assert isinstance(result["feasible"], bool) and math.isfinite(result["awakenings"])
        seeds.append(result["seed"])
        for name in ("trajectory.csv", "convergence.csv", "checkpoint.npz"):
            assert (job / name).is_file(), f"{job.name} lacks {name}"
        spans.append(_log_span(next(job.glob("*.log"))))
    assert seeds == [0, 1]
    # the launcher changes nothing in a job's result: job 1 equals a plain run with seed 1
    plain = tmp_path / "plain"
    res = run_optimize(["optimizer.seed=1", *SMALL, "optimizer.generations=16", "figures=false",
                        "population=file", f"population.path={small_population}",
                        f"hydra.run.dir={plain}"], timeout=400)

    assert res.returncode == 0, res.stdout + res.stderr
    a = json.loads((jobs[1] / "result.json").read_text())
    b = json.loads((plain / "result.json").read_text())
    for r in (a, b):
        for key in ("wall_time_s", "search_time_s", "evals_per_s", "config"):
            r.pop(key)
    assert a == b
    # the two jobs ran at the same time (joblib's worker processes), not one after the other
    (a0, a1), (b0, b1) = spans
    assert a0 < b1 and b0 < a1, f"jobs did not overlap: {spans}"
