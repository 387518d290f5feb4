"""Reliability through the Hydra entry point (issue #5): nothing lost, resumable, reproducible.

* A small run is SIGKILLed at seeded random moments (during the GA, during the float64
  re-evaluation, during the final writing); after each kill every file in the run directory must
  parse completely and no temporary file may look like a result; resuming after the last kill
  gives result.json and convergence.csv bit-identical to an uninterrupted run.
* A multirun sweep with one bad value fails that job alone (error.txt), the others finish and
  scripts/summarize_sweep.py lists the failed job with its error; an unexpected exception in a
  job is recorded the same way.
* The same config and seed give bit-identical files; another seed another population.
* population.path relative to the directory the command was started in, with hydra.job.chdir=true.

Every run here starts from a work directory holding the population CSV and names it relatively.
"""

from __future__ import annotations

import csv
import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from helpers import write_small_grid

REPO = Path(__file__).resolve().parent.parent
GENERATIONS = 60
SMALL = [
    "optimizer=small", f"optimizer.generations={GENERATIONS}", "optimizer.polish.enabled=false",
    "population=file", "population.path=grid.csv",
]
# fields that measure the machine, not the result
WALL_TIME_KEYS = ("wall_time_s", "search_time_s", "evals_per_s")
RESULT_FILES = {"result.json", "config.json", "checkpoint.npz", "convergence.csv",
                "trajectory.csv", "observers.csv", "error.txt"}
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
KILL_SEED = 20261213


# --------------------------------------------------------------------------------------------
# Helpers


pytestmark = pytest.mark.slow  # kills and resumes whole runs


def _command(args):
    return [sys.executable, "-m", "jaxarrival.optimize", *args]


def _env():
    return {**os.environ, "PYTHONUNBUFFERED": "1"}


def run_optimize(args, cwd, timeout=240):
    return subprocess.run(_command(args), cwd=cwd, env=_env(), capture_output=True, text=True,
                          timeout=timeout)


def start_optimize(args, cwd, log_path: Path):
    log = open(log_path, "w")
    proc = subprocess.Popen(_command(args), cwd=cwd, env=_env(), stdout=log, stderr=subprocess.STDOUT)
    log.close()
    return proc


def _generation(ckpt: Path) -> int:
    try:
        with np.load(ckpt, allow_pickle=False) as d:
            return int(d["state.generation"])
    except Exception:  # noqa: BLE001  (not there yet)
        return -1


def _newer(path: Path, t0: float) -> bool:
    try:
        return path.stat().st_mtime >= t0
    except FileNotFoundError:
        return False


def _wait(proc, condition, timeout=180.0) -> bool:
    """Poll until ``condition()``; False if the process ended first."""
    deadline = time.time() + timeout
    while time.time() < deadline:
        if condition():
            return True
        if proc.poll() is not None:
            return condition()
        time.sleep(0.004)
    raise AssertionError("timed out waiting for the run")


def _kill(proc) -> bool:
    """SIGKILL; True if the process was still running."""
    alive = proc.poll() is None
    if alive:
        os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    return alive


WAYPOINT_TEXT = ("name", "leg", "turn", "altitude_constraint", "speed_constraint")


def _check_csv(path: Path, text_columns=("configuration",), empty_ok: bool = False) -> int:
    text = path.read_text()
    assert text.endswith("\n"), f"{path.name}: no final line break (truncated)"
    rows = list(csv.reader(text.splitlines()))
    header, body = rows[0], rows[1:]
    assert header and all(header), f"{path.name}: empty header"
    for i, row in enumerate(body):
        assert len(row) == len(header), f"{path.name} row {i + 2}: {len(row)} fields, header {len(header)}"
        for name, field in zip(header, row):
            if name not in text_columns and not (empty_ok and field == ""):
                float(field)  # 'inf' and '-inf' included
    return len(body)


def _check_png(path: Path) -> None:
    from matplotlib.image import imread

    data = path.read_bytes()
    assert data[:8] == PNG_SIGNATURE, f"{path.name}: not a PNG"
    assert data[-8:-4] == b"IEND", f"{path.name}: no IEND chunk (truncated)"
    img = imread(path)  # decodes every row
    assert img.ndim == 3 and img.shape[0] > 10


def check_run_dir(run_dir: Path, allow_temporaries: bool = True) -> set[str]:
    """Every file in a run directory parses completely; returns the names found.

    Temporary files must be hidden (``.<name>...tmp``), so that nobody takes them for a result;
    ``allow_temporaries=False`` (a finished run) allows none at all.
    """
    import yaml

    names = set()
    for path in sorted(run_dir.rglob("*")):
        if path.is_dir():
            continue
        name = path.name
        rel = path.relative_to(run_dir)
        if name.endswith(".tmp"):
            assert allow_temporaries, f"temporary file left after a finished run: {rel}"
            assert name.startswith("."), f"a temporary file a reader could take for a result: {rel}"
            continue
        names.add(str(rel))
        if path.parent.name == ".hydra":
            assert name.endswith(".yaml"), rel
            yaml.safe_load(path.read_text())
        elif name.endswith(".json"):
            assert isinstance(json.loads(path.read_text()), dict), rel
        elif name.endswith(".geojson"):
            assert json.loads(path.read_text())["type"] == "FeatureCollection", rel
        elif name.endswith(".kml"):
            import xml.etree.ElementTree as ET
            ET.parse(path)  # the whole document
        elif name == "map.html":
            assert path.read_text().rstrip().endswith("</html>"), rel
        elif name == "waypoints.csv":  # procedure/: fix names and kinds; a leg's empty fields
            _check_csv(path, WAYPOINT_TEXT, empty_ok=True)
        elif name.endswith(".csv"):
            _check_csv(path)
        elif name.endswith(".npz"):
            with np.load(path, allow_pickle=False) as d:
                for key in d.files:
                    np.asarray(d[key])
                assert "state.generation" in d.files and "convergence" in d.files and "key" in d.files
        elif name.endswith(".png"):
            _check_png(path)
        elif name == "optimize.log":
            path.read_text()  # the log, appended line by line: not a result
        elif name == "error.txt":
            assert path.read_text().strip()
        else:
            raise AssertionError(f"unexpected file {rel}")
    if "result.json" in names:
        # result.json is written after trajectory.csv and observers.csv: those are complete
        assert {"trajectory.csv", "observers.csv", "checkpoint.npz", "convergence.csv"} <= names
    return names


def _comparable(result: dict) -> dict:
    out = {k: v for k, v in result.items() if k not in WALL_TIME_KEYS}
    out["config"] = {k: v for k, v in result["config"].items() if k != "resume"}
    return out


def _args_for(run_dir: Path, *extra: str) -> list[str]:
    return [*SMALL, *extra, f"hydra.run.dir={run_dir}"]


# --------------------------------------------------------------------------------------------
# Fixtures


@pytest.fixture(scope="module")
def work(tmp_path_factory) -> Path:
    """The directory runs start from, holding grid.csv: a 7 x 9 grid round the search box."""
    work = tmp_path_factory.mktemp("work")
    write_small_grid(work / "grid.csv")
    return work


@pytest.fixture(scope="module")
def uninterrupted(work, tmp_path_factory):
    out = tmp_path_factory.mktemp("full") / "run"
    t0 = time.time()
    res = run_optimize(_args_for(out), cwd=work)
    assert res.returncode == 0, res.stdout + res.stderr
    mtime = {p.name: p.stat().st_mtime - t0 for p in out.iterdir() if p.is_file()}
    return out, mtime


@pytest.fixture(scope="module")
def sweep(work, tmp_path_factory):
    """-m optimizer.seed=0,1 optimizer.population_size=8,3 with hydra.job.chdir=true: jobs 1 and 3
    (population size 3) fail at run time, jobs 0 and 2 run."""
    sweep_dir = tmp_path_factory.mktemp("sweep") / "multi"
    args = ["-m", *(a for a in SMALL if not a.startswith("optimizer.population_size=")),
            "optimizer.seed=0,1", "optimizer.population_size=8,3", "hydra.job.chdir=true",
            f"hydra.sweep.dir={sweep_dir}", "hydra.sweep.subdir=${hydra:job.num}"]
    res = run_optimize(args, cwd=work, timeout=300)
    return sweep_dir, res


# --------------------------------------------------------------------------------------------
# Kill at random moments, resume


def test_killed_at_random_moments_every_file_parses_and_resume_is_bit_identical(
        tmp_path, work, uninterrupted):
    """Three SIGKILLs at seeded random moments, one run directory, resumed after each."""
    full, mtime = uninterrupted
    rng = random.Random(KILL_SEED)
    # the phases of the uninterrupted run, seconds: GA end -> trajectory.csv -> the last figure
    reeval_s = mtime["trajectory.csv"] - mtime["checkpoint.npz"]
    writing_s = max(v for k, v in mtime.items() if k.endswith(".png")) - mtime["trajectory.csv"]
    assert reeval_s > 0 and writing_s > 0
    out = tmp_path / "killed"
    ckpt = out / "checkpoint.npz"
    resume = _args_for(tmp_path / "resumer", f"resume={out}")

    # 1. during the GA: at a random checkpointed generation
    g1 = rng.randrange(4, GENERATIONS // 2, 2)
    proc = start_optimize(_args_for(out), work, tmp_path / "log1.txt")
    _wait(proc, lambda: _generation(ckpt) >= g1)
    assert _kill(proc)
    gen1 = _generation(ckpt)
    assert g1 <= gen1 < GENERATIONS
    names = check_run_dir(out)
    assert "result.json" not in names and {"config.json", "checkpoint.npz"} <= names

    # 2. resumed, killed at a random moment after the GA's last chunk (float64 re-evaluation)
    proc = start_optimize(resume, work, tmp_path / "log2.txt")
    _wait(proc, lambda: _generation(ckpt) >= GENERATIONS)
    time.sleep(rng.uniform(0.0, 0.8 * reeval_s))
    _kill(proc)
    check_run_dir(out)

    # 3. resumed, killed at a random moment of the final writing (CSVs, result.json, figures)
    t3 = time.time()
    proc = start_optimize(resume, work, tmp_path / "log3.txt")
    _wait(proc, lambda: _newer(out / "trajectory.csv", t3))
    time.sleep(rng.uniform(0.0, 0.8 * writing_s))
    _kill(proc)
    check_run_dir(out)

    # 4. resumed to the end
    res = run_optimize(resume, cwd=work)
    assert res.returncode == 0, res.stdout + res.stderr
    names = check_run_dir(out, allow_temporaries=False)
    assert names >= {"result.json", "trajectory.csv", "observers.csv", "convergence.png"}
    a = json.loads((full / "result.json").read_text())
    b = json.loads((out / "result.json").read_text())
    assert _comparable(a) == _comparable(b)
    assert b["config"]["resume"] == str(out)
    for name in ("convergence.csv", "trajectory.csv", "observers.csv", "config.json"):
        assert (full / name).read_bytes() == (out / name).read_bytes(), name


def test_uninterrupted_run_files_parse_and_are_readable(uninterrupted):
    full, _ = uninterrupted
    names = check_run_dir(full, allow_temporaries=False)
    assert {"result.json", "checkpoint.npz", "convergence.csv", "trajectory_3d.png"} <= names
    assert _check_csv(full / "convergence.csv") == GENERATIONS * 2
    # written through temporary files, yet with the mode an ordinary open() gives (not 0600)
    from jaxarrival.io.atomic import default_file_mode

    for name in ("result.json", "convergence.csv", "profiles.png"):
        assert (full / name).stat().st_mode & 0o777 == default_file_mode(), name


# --------------------------------------------------------------------------------------------
# What result.json records; its verdict is the float64 one


def test_result_records_versions_backend_seed_and_absolute_path(work, uninterrupted):
    import jax

    import jaxarrival

    r = json.loads((uninterrupted[0] / "result.json").read_text())
    assert r["versions"]["jaxarrival"] == jaxarrival.__version__
    assert r["versions"]["jax"] == jax.__version__
    assert r["versions"]["backend"] == "cpu" and r["versions"]["devices"] >= 1
    assert r["seed"] == 0 and r["config"]["optimizer"]["seed"] == 0
    # the config as given, the file it meant
    assert r["config"]["population"]["path"] == "grid.csv"
    assert r["population"]["path"] == str(work / "grid.csv")


def test_result_feasibility_and_awakenings_are_the_float64_values(work, uninterrupted):
    """Re-evaluate result.json's control points in float64, independently of the run."""
    import jax.numpy as jnp

    from jaxarrival.config import config_from_record
    from jaxarrival.evaluate import evaluate_trajectory
    from jaxarrival.model import build_model
    from jaxarrival.populations import read_csv

    r = json.loads((uninterrupted[0] / "result.json").read_text())
    typed = config_from_record(r["config"])  # what the run used; the rest (unread) defaults
    model = build_model(typed)
    cp = np.array([r["control_points_m"][k] for k in ("x_m", "y_m", "h_m")])
    rep = evaluate_trajectory(cp, read_csv(work / "grid.csv"), model,
                              nodes=typed.parameterization.nodes, dtype=jnp.float64)
    assert rep.feasible == r["feasible"]
    assert rep.feasible == (r["max_violation"] <= typed.constraints.feasibility_tolerance)
    assert rep.awakenings == pytest.approx(r["awakenings"], rel=1e-12)
    assert rep.max_violation == pytest.approx(r["max_violation"], rel=1e-9, abs=1e-12)
    assert rep.flight_time_s == pytest.approx(r["flight_time_s"], rel=1e-12)
    best = r["restarts"]["best_restart"]
    assert r["restarts"]["feasible"][best] == r["feasible"]


# --------------------------------------------------------------------------------------------
# Multirun: one bad job fails alone; reproducibility; relative paths with hydra.job.chdir


def test_multirun_bad_job_fails_alone(sweep):
    sweep_dir, res = sweep
    # every job ran; then one line names the failed ones, and the sweep's status is 2
    assert res.returncode == 2, res.stdout + res.stderr
    assert "Traceback" not in res.stdout + res.stderr
    assert res.stderr.strip().splitlines()[-1] == (
        "error: 2 job(s) of the sweep failed (1, 3); 1: optimizer.population_size: must be at "
        "least 4, got 3")
    for job in ("0", "2"):
        names = check_run_dir(sweep_dir / job, allow_temporaries=False)
        assert "result.json" in names and "error.txt" not in names, job
    for job in ("1", "3"):
        assert not (sweep_dir / job / "result.json").exists()
        err = (sweep_dir / job / "error.txt").read_text()
        assert err == "optimizer.population_size: must be at least 4, got 3\n", job


def test_summarize_sweep_lists_the_failed_jobs(sweep):
    sys.path.insert(0, str(REPO / "scripts"))
    try:
        import summarize_sweep
    finally:
        sys.path.remove(str(REPO / "scripts"))
    sweep_dir, _ = sweep
    assert summarize_sweep.main([str(sweep_dir)]) == 0
    md = (sweep_dir / "summary.md").read_text()
    assert "Failed jobs:" in md
    for job in ("1", "3"):
        assert f"- {job}: optimizer.population_size: must be at least 4, got 3" in md
    with open(sweep_dir / "summary.csv") as f:
        rows = {r["job"]: r for r in csv.DictReader(f)}
    assert {j: r["status"] for j, r in rows.items()} == {"0": "done", "1": "failed", "2": "done",
                                                         "3": "failed"}
    assert rows["1"]["error"].startswith("optimizer.population_size")
    assert float(rows["0"]["awakenings"]) > 0
    _check_png(sweep_dir / "summary.png")
    assert not list(sweep_dir.glob(".*.tmp"))


def test_same_config_and_seed_bit_identical_other_seed_differs(sweep, uninterrupted):
    """Job 0 of the sweep is the uninterrupted run's config again (another process, chdir'ed)."""
    sweep_dir, _ = sweep
    full, _ = uninterrupted
    a = json.loads((full / "result.json").read_text())
    b = json.loads((sweep_dir / "0" / "result.json").read_text())
    assert _comparable(a) == _comparable(b)
    for name in ("convergence.csv", "trajectory.csv", "observers.csv", "config.json"):
        assert (full / name).read_bytes() == (sweep_dir / "0" / name).read_bytes(), name
    with np.load(full / "checkpoint.npz") as x, np.load(sweep_dir / "0" / "checkpoint.npz") as y:
        assert x.files == y.files
        for key in x.files:
            assert np.array_equal(x[key], y[key]), key
    # seed 1: another population, other numbers
    c = json.loads((sweep_dir / "2" / "result.json").read_text())
    assert c["seed"] == 1
    assert c["control_points_normalised"] != a["control_points_normalised"]
    with np.load(full / "checkpoint.npz") as x, np.load(sweep_dir / "2" / "checkpoint.npz") as y:
        assert not np.array_equal(x["state.population"], y["state.population"])
    assert (full / "convergence.csv").read_bytes() != (sweep_dir / "2" / "convergence.csv").read_bytes()


def test_relative_population_path_with_hydra_job_chdir(sweep, work):
    """The jobs ran inside their own directories (hydra.job.chdir=true) and still found grid.csv."""
    import yaml

    sweep_dir, _ = sweep
    hydra_cfg = yaml.safe_load((sweep_dir / "0" / ".hydra" / "hydra.yaml").read_text())
    assert hydra_cfg["hydra"]["job"]["chdir"] is True
    assert not (sweep_dir / "0" / "grid.csv").exists()
    r = json.loads((sweep_dir / "0" / "result.json").read_text())
    assert r["population"]["path"] == str(work / "grid.csv")
    assert r["population"]["observers"] == 63 and r["config"]["population"]["path"] == "grid.csv"


def test_multirun_unexpected_exception_recorded_in_error_txt(tmp_path, work):
    """A job that raises something other than bad input: error.txt too, the other jobs still run."""
    code = (
        "import json, sys\n"
        "import jaxarrival.cli.optimize as o\n"
        "def fake(typed, out_dir, config_dict, resume_dir=None):\n"
        "    if typed.optimizer.seed == 1:\n"
        "        raise RuntimeError('boom in job\\nsecond line')\n"
        "    r = {'awakenings': 1.0, 'flight_time_s': 2.0, 'feasible': True, 'wall_time_s': 0.0}\n"
        "    (out_dir / 'result.json').write_text(json.dumps(r))\n"
        "    return r\n"
        "o.optimize = fake\n"
        "o.main()\n"
    )
    sweep_dir = tmp_path / "multi"
    args = ["-m", "optimizer.seed=0,1,2", "population=file", "population.path=grid.csv",
            f"hydra.sweep.dir={sweep_dir}", "hydra.sweep.subdir=${hydra:job.num}"]
    res = subprocess.run([sys.executable, "-c", code, *args], cwd=work, env=_env(),
                         capture_output=True, text=True, timeout=120)

    assert res.returncode == 2  # Hydra reports the exception after the whole sweep (its 1 -> 2)
    assert (sweep_dir / "0" / "result.json").is_file() and (sweep_dir / "2" / "result.json").is_file()
    assert (sweep_dir / "1" / "error.txt").read_text() == "RuntimeError: boom in job second line\n"
    sys.path.insert(0, str(REPO / "scripts"))
    try:
        import summarize_sweep
    finally:
        sys.path.remove(str(REPO / "scripts"))
    rows = {r["job"]: r for r in summarize_sweep.collect(sweep_dir)}
    assert rows["1"]["status"] == "failed" and rows["1"]["error"].startswith("RuntimeError: boom")
    assert rows["0"]["status"] == rows["2"]["status"] == "done"


def _generations_done(ckpt: Path) -> int:
    """Generations in a checkpoint's convergence rows (any strategy), -1 if not readable yet."""
    try:
        with np.load(ckpt, allow_pickle=False) as d:
            conv = d["convergence"]
            return int(conv[-1, 0]) if len(conv) else 0
    except Exception:  # noqa: BLE001  (not there yet)
        return -1


@pytest.mark.parametrize("strategy", [
    ["optimizer=cmaes"],
    # the multilevel default, orders 4 and 6: the kill lands in either level
    ["optimizer=refine", "optimizer.max_order=6", "optimizer.order_step=2"],
    # a departure: its ground roll shared by every candidate, its limits by height
    ["optimizer=cmaes", "operation=departure", "aircraft=anp", "aircraft.anp_id=737800"],
], ids=["cmaes", "refine", "departure"])
def test_cmaes_killed_mid_search_resumes_bit_identically(tmp_path, work, strategy):
    """CMA-ES, fixed order and multilevel: SIGKILL at a random checkpointed generation, resume,
    same files."""
    args = [*strategy, "parameterization.order=4", "parameterization.nodes=21",
            "optimizer.restarts=2", "optimizer.population_size=8", "optimizer.max_evaluations=960",
            "optimizer.checkpoint_every=2", "figures=false", "population=file",
            "population.path=grid.csv"]
    full, out = tmp_path / "full", tmp_path / "killed"
    res = run_optimize([*args, f"hydra.run.dir={full}"], cwd=work)
    assert res.returncode == 0, res.stdout + res.stderr
    g = random.Random(KILL_SEED + 1).randrange(6, 40, 2)
    proc = start_optimize([*args, f"hydra.run.dir={out}"], work, tmp_path / "log.txt")
    _wait(proc, lambda: _generations_done(out / "checkpoint.npz") >= g)
    assert _kill(proc)
    assert g <= _generations_done(out / "checkpoint.npz") < 60
    assert "result.json" not in check_run_dir(out)
    res = run_optimize([*args, f"resume={out}", f"hydra.run.dir={tmp_path / 'resumer'}"], cwd=work)
    assert res.returncode == 0, res.stdout + res.stderr
    a = json.loads((full / "result.json").read_text())
    b = json.loads((out / "result.json").read_text())
    assert _comparable(a) == _comparable(b) and a["strategy"] == strategy[0].split("=")[1]
    for name in ("trajectory.csv", "observers.csv", "convergence.csv"):
        assert (full / name).read_bytes() == (out / name).read_bytes(), name
