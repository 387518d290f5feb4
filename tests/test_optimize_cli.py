"""End to end through the Hydra entry point: a small optimisation, resume checks, bad input.

Killing runs at random moments and resuming them: tests/test_reliability.py.
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from helpers import write_small_grid

REPO = Path(__file__).resolve().parent.parent

SMALL = ["optimizer=small"]  # jaxarrival/conf/optimizer/small.yaml


pytestmark = pytest.mark.slow  # whole optimisation runs


@pytest.fixture(scope="module")
def small_population(tmp_path_factory) -> Path:
    """A 7 x 9 grid of observers covering the search box with margin."""
    path = tmp_path_factory.mktemp("pop") / "grid.csv"
    write_small_grid(path)
    return path


def run_optimize(args, cwd=REPO, wait=True, timeout=240):
    cmd = [sys.executable, "-m", "jaxarrival.optimize", *args]
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    if not wait:
        return subprocess.Popen(cmd, cwd=cwd, env=env, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True)
    return subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory, small_population):
    out = tmp_path_factory.mktemp("run") / "full"
    args = [*SMALL, "population=file", f"population.path={small_population}",
            f"hydra.run.dir={out}"]
    res = run_optimize(args)
    assert res.returncode == 0, res.stdout + res.stderr
    return out, args, res


def test_run_writes_every_file(uninterrupted):
    out, _, res = uninterrupted
    for name in ("result.json", "trajectory.csv", "convergence.csv", "observers.csv",
                 "checkpoint.npz", "config.json"):
        assert (out / name).is_file(), name
    for name in ("trajectory_3d.png", "ground_track.png", "profiles.png", "noise_maps.png",
                 "convergence.png"):
        assert (out / name).stat().st_size > 1000, name
    r = json.loads((out / "result.json").read_text())
    assert r["evaluations"] == 12 * 16 + 2 * 5  # 12 generations (the first evaluates the initial population) + polish
    assert len(r["restarts"]["awakenings"]) == 2
    assert set(r["constraint_report"]) == {"alpha", "thrust", "bank", "gamma", "time", "established"}
    assert r["constraint_report"]["established"] is None  # off for the paper's runway-frame scenario
    assert len(r["control_points_m"]["x_m"]) == 5
    assert r["control_points_m"]["x_m"][0] == -57869.0
    assert r["versions"]["jax"] and r["seed"] == 0
    # the reported numbers are the float64 re-evaluation of the best restart
    best = r["restarts"]["best_restart"]
    assert r["awakenings"] == r["restarts"]["awakenings"][best]
    with open(out / "convergence.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 12 * 2
    assert {int(r["generation"]) for r in rows} == set(range(1, 13))
    # progress lines through logging
    assert "generation 12/12" in res.stdout + res.stderr
    with open(out / "trajectory.csv") as f:
        traj = list(csv.DictReader(f))
    assert len(traj) == 21 and float(traj[0]["t_s"]) == 0.0
    # fuel (openap b744): float64 in the report, float32 as the search saw it, every restart
    assert r["fuel_kg"] > 0 and r["fuel_note"] is None
    assert r["search_fuel_kg_float32"] == pytest.approx(r["fuel_kg"], rel=1e-3)
    assert r["restarts"]["fuel_kg"][best] == r["fuel_kg"]
    assert all(float(row["fuel_flow_kg_s"]) > 0 for row in traj)
    assert r["aircraft"]["openap_type"] == "b744" and r["aircraft"]["npd_thrust"] == "plain"
    # no benchmark of this map is shipped: the run says that how good its route is was not measured
    assert r["evidence"]["measured"] is False and "not known" in r["evidence"]["note"]
    assert "evidence: no benchmark of this problem is shipped" in res.stdout + res.stderr


def test_the_run_files_state_only_the_settings_the_run_read(tmp_path, uninterrupted):
    """#28: a single-objective arrival in the paper's frame reads no pareto, night, traffic or
    geo_outputs; config.json and result.json leave them out, and a resume that changes one of
    them is not refused for it."""
    full, args, _ = uninterrupted
    saved = json.loads((full / "config.json").read_text())
    reported = json.loads((full / "result.json").read_text())["config"]
    for record in (saved, reported):
        assert not {"pareto", "night", "traffic", "geo_outputs"} & set(record)
        assert record["constraints"]["established"] == {"enabled": False}
        assert "pressure_exponent" not in record["atmosphere"]  # the paper's table, read plainly
    copy = tmp_path / "copy"
    shutil.copytree(full, copy)
    res = run_optimize([a for a in args if not a.startswith("hydra.run.dir=")]
                       + ["pareto.slots=8", f"resume={copy}", f"hydra.run.dir={copy}"])
    assert res.returncode == 0, res.stderr
    assert json.loads((copy / "config.json").read_text()) == saved


def test_resume_rejects_another_config(tmp_path, uninterrupted):
    full, args, _ = uninterrupted
    res = run_optimize([a for a in args if not a.startswith("hydra.run.dir=")]
                       + ["optimizer.seed=1", f"resume={full}", f"hydra.run.dir={tmp_path / 'x'}"])
    assert res.returncode == 2
    assert "another config" in res.stderr and "optimizer.seed" in res.stderr
    assert "Traceback" not in res.stderr + res.stdout


@pytest.mark.parametrize("override, words", [
    ("optimizer.population_size=3", "optimizer.population_size"),
    ("optimizer.generations=0", "optimizer.generations"),
    ("optimizer.restarts=0", "optimizer.restarts"),
    ("optimizer.crossover_prob=1.5", "optimizer.crossover_prob"),
    ("optimizer.mutation_prob=-0.1", "optimizer.mutation_prob"),
    ("optimizer.crossover_eta=-1", "optimizer.crossover_eta"),
    ("optimizer.mutation_eta=-2", "optimizer.mutation_eta"),
    ("optimizer.populaton_size=10", "populaton_size"),
    ("resume=/nonexistent/run", "resume"),
    ("hydra.run.dir=/proc/version/sub", "hydra.run.dir"),

])
def test_bad_optimizer_input_is_one_line_exit_2(tmp_path, override, words):
    args = [override]
    if not override.startswith("hydra.run.dir"):
        args.append(f"hydra.run.dir={tmp_path / 'out'}")
    res = run_optimize(args, timeout=120)
    assert res.returncode == 2, res.stdout + res.stderr
    err = res.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and words in err[0], res.stderr
    assert "Traceback" not in res.stderr + res.stdout


def test_resume_dir_without_run(tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    res = run_optimize([f"resume={empty}", f"hydra.run.dir={tmp_path / 'out'}"], timeout=120)
    assert res.returncode == 2
    assert "holds no run" in res.stderr
