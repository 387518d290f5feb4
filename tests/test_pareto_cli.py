"""A front run end to end through the Hydra entry point: pareto.csv, result.json's front, the
figures, the hypervolume column, resume from its checkpoint to identical files."""

from __future__ import annotations

import csv
import json
import shutil

import numpy as np
import pytest

from helpers import write_small_grid
from test_optimize_cli import SMALL, run_optimize

pytestmark = pytest.mark.slow  # a whole (tiny) optimisation run


@pytest.fixture(scope="module")
def front_run(tmp_path_factory):
    base = tmp_path_factory.mktemp("front")
    grid = base / "grid.csv"
    write_small_grid(grid)
    out = base / "run"
    args = [*SMALL, "population=file", f"population.path={grid}", "objectives=[awakenings,fuel_kg]",
            "pareto.slots=4", "pareto.anchor_slots.awakenings=2", "pareto.anchor_slots.fuel_kg=1",
            "pareto.population_size=null", "pareto.archive=12", "pareto.chosen_points=3",
            "optimizer.generations=40",
            "optimizer.checkpoint_every=10",
            "optimizer.polish.enabled=false", f"hydra.run.dir={out}"]
    res = run_optimize(args)
    assert res.returncode == 0, res.stdout + res.stderr
    return out, args, res


def _rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def test_front_run_writes_the_front(front_run):
    out, _, res = front_run
    r = json.loads((out / "result.json").read_text())
    pr = r["pareto"]
    pts = pr["points"]
    rows = _rows(out / "pareto.csv")
    assert len(rows) == len(pts) >= 1 and pr["objectives"] == ["awakenings", "fuel_kg"]
    f = np.array([[p["awakenings"], p["fuel_kg"]] for p in pts])
    # float64 numbers, every point feasible, sorted by awakenings, none dominated
    assert all(p["feasible"] and p["max_violation"] <= 1e-9 for p in pts)
    assert np.all(np.diff(f[:, 0]) >= 0) and np.all(np.diff(f[:, 1]) <= 0)
    for row, p in zip(rows, pts):
        assert float(row["awakenings"]) == p["awakenings"] and float(row["fuel_kg"]) == p["fuel_kg"]
        assert row["feasible"] == "true"
        assert [float(row[f"p{i}"]) for i in range(9)] == p["control_points_normalised"]
    assert sum(row["knee"] == "true" for row in rows) == 1
    knee = pts[pr["knee"]]
    assert r["awakenings"] == knee["awakenings"] and r["fuel_kg"] == knee["fuel_kg"]
    assert "restarts" not in r and r["strategy"] == "ga+pareto"
    assert len(pr["chosen"]) == min(3, len(pts))
    for i in pr["chosen"]:
        assert len(_rows(out / "pareto" / f"point_{i}_trajectory.csv")) == 21
    conv = _rows(out / "convergence.csv")
    hv = [float(c["hypervolume"]) for c in conv if c["hypervolume"] != "nan"]
    assert len(hv) == 4 * 4  # 4 chunks: on each chunk's last generation, one row per slot
    assert hv[-1] == pytest.approx(pr["hypervolume"], rel=1e-3)  # float32 search, float64 report
    for name in ("pareto.png", "pareto_tracks.png", "pareto_profiles.png", "ground_track.png"):
        assert (out / name).stat().st_size > 1000, name
    assert not (out / "convergence.png").exists()  # per-slot scalar objectives, not awakenings
    assert "front of" in res.stdout + res.stderr


def test_front_run_resumes_to_identical_files(front_run, tmp_path):
    out, args, _ = front_run
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    res = run_optimize([a for a in args if not a.startswith("hydra.run.dir=")]
                       + [f"resume={copy}", f"hydra.run.dir={tmp_path / 'x'}"])
    assert res.returncode == 0, res.stdout + res.stderr
    assert (copy / "pareto.csv").read_text() == (out / "pareto.csv").read_text()
    a = json.loads((copy / "result.json").read_text())["pareto"]
    b = json.loads((out / "result.json").read_text())["pareto"]
    assert a == b


def test_bad_front_setting_is_one_line_exit_2(tmp_path):
    res = run_optimize(["objectives=[awakenings,fuel_kg]", "pareto.slots=1",
                        f"hydra.run.dir={tmp_path / 'out'}"], timeout=120)
    assert res.returncode == 2 and "pareto.slots" in res.stderr
    assert "Traceback" not in res.stderr + res.stdout


def test_bench_pareto_prints_curves_for_both_methods(tmp_path):
    pytest.importorskip("pymoo")
    import subprocess
    import sys

    from conftest import SCRIPTS_DIR

    res = subprocess.run([sys.executable, str(SCRIPTS_DIR / "bench_pareto.py"), "--seeds", "0",
                          "--budget", "64", "--nsga2-pop", "16", "--checkpoints", "2", "--set",
                          "parameterization.order=4", "parameterization.nodes=21",
                          "optimizer.population_size=8", "pareto.slots=4", "pareto.population_size=8",
                          "pareto.anchor_slots.awakenings=1", "pareto.anchor_slots.fuel_kg=1",
                          "optimizer.checkpoint_every=1", "--out", str(tmp_path / "b.jsonl")],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout + res.stderr
    rows = [json.loads(x) for x in res.stdout.splitlines() if x.startswith("{")]
    curves = [r["curve"] for r in rows if "curve" in r]
    assert {c["method"] for c in curves} == {"ours", "nsga2"}
    assert {c["evaluations"] for c in curves if c["method"] == "ours"} == {32, 64}
    summary = {r["summary"]["method"]: r["summary"] for r in rows if "summary" in r}
    assert set(summary) == {"ours", "nsga2"} and len(summary["ours"]["reference"]) == 2
    assert (tmp_path / "b.jsonl").read_text().count("\n") == len(rows)


def test_bench_pareto_optimum_runs_one_objective_alone(tmp_path):
    import subprocess
    import sys

    from conftest import SCRIPTS_DIR
    from jaxarrival.config import load_config
    from jaxarrival.model import build_model
    from jaxarrival.populations import load_population
    from jaxarrival.search.finalise import reevaluate_float64

    sets = ["parameterization.order=4", "parameterization.nodes=21", "optimizer.population_size=8",
            "optimizer.checkpoint_every=1"]
    res = subprocess.run([sys.executable, str(SCRIPTS_DIR / "bench_pareto.py"), "--optimum",
                          "fuel_kg", "--seeds", "0", "--budget", "64", "--set", *sets],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout + res.stderr
    rows = [json.loads(x)["optimum"] for x in res.stdout.splitlines() if x.startswith("{")]
    assert len(rows) == 1 and rows[0]["objective"] == "fuel_kg" and rows[0]["evaluations"] == 64
    restarts = rows[0]["restarts"]
    assert len(restarts) == 4  # conf/optimizer/cmaes.yaml's restarts, side by side
    ok = [r["fuel_kg"] for r in restarts if r["feasible"]]
    assert rows[0]["best"] == (min(ok) if ok else None)
    # each restart's numbers are the float64 report of its point
    typed, _ = load_config("config", ["population=case1", *sets])
    model = build_model(typed)
    pop = load_population(typed.population, model.frame)
    rep = reevaluate_float64(np.asarray([restarts[0]["control_points_normalised"]], np.float64),
                             4, 21, pop, model)[0]["report"]
    assert restarts[0]["fuel_kg"] == pytest.approx(rep.fuel_kg, rel=1e-12)
    assert restarts[0]["awakenings"] == pytest.approx(rep.awakenings, rel=1e-12)
