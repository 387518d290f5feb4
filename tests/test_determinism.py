"""Same seed, same result (issue #28; docs/reliability-disk-determinism.md).

One small run (GA, polish, float64 report) is the reference; each of these gives the same
result.json (less its wall-clock keys and the device count it records), convergence.csv,
trajectory.csv, observers.csv, config.json and checkpoint arrays, byte for byte:

* another process with the same config and seed;
* the run as job 0 of a Hydra sweep (``-m``);
* the run as the one job of a study (``python -m jaxarrival.study``).

The same run on one CPU device instead of two (``JAXARRIVAL_CPU_DEVICES``) is not bit-identical:
XLA compiles the float32 search kernel for another number of rows per device and rounds some
sums differently; it agrees within the bound the docs state.

A resume after a kill or an interrupt is compared with an uninterrupted run in
tests/test_reliability.py, tests/test_resume.py and scripts/bench_kill_anywhere.py; a study job
on each engine with the plain run in tests/test_study_engines.py.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from helpers import write_small_grid

pytestmark = pytest.mark.slow  # whole runs

ARGS = ["optimizer=small", "optimizer.generations=20", "figures=false", "pbn.enabled=false",
        "population=file", "population.path=grid.csv"]
WALL_TIME_KEYS = ("wall_time_s", "search_time_s", "evals_per_s")
FILES = ("convergence.csv", "trajectory.csv", "observers.csv", "config.json")


def _run(cmd_args, cwd, devices=2, module="jaxarrival.optimize", timeout=300):
    env = {**os.environ, "JAXARRIVAL_CPU_DEVICES": str(devices), "PYTHONUNBUFFERED": "1"}
    env.pop("XLA_FLAGS", None)  # jaxarrival asks for the devices itself
    res = subprocess.run([sys.executable, "-m", module, *cmd_args], cwd=cwd, env=env,
                         capture_output=True, text=True, timeout=timeout)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr
    return res


def comparable(run_dir: Path) -> dict:
    r = json.loads((run_dir / "result.json").read_text())
    out = {k: v for k, v in r.items() if k not in WALL_TIME_KEYS}
    out["versions"] = {k: v for k, v in r["versions"].items() if k != "devices"}
    return out


def assert_same(a: Path, b: Path) -> None:
    ra, rb = comparable(a), comparable(b)
    assert ra.keys() == rb.keys()
    for key in ra:
        assert ra[key] == rb[key], key
    for name in FILES:
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    with np.load(a / "checkpoint.npz") as x, np.load(b / "checkpoint.npz") as y:
        assert x.files == y.files
        for key in x.files:
            assert x[key].tobytes() == y[key].tobytes(), key


@pytest.fixture(scope="module")
def work(tmp_path_factory) -> Path:
    work = tmp_path_factory.mktemp("work")
    write_small_grid(work / "grid.csv")
    return work


@pytest.fixture(scope="module")
def reference(work) -> Path:
    out = work / "reference"
    _run([*ARGS, f"hydra.run.dir={out}"], work)
    assert json.loads((out / "result.json").read_text())["versions"]["devices"] == 2
    return out


def test_another_process_same_seed_is_bit_identical(work, reference):
    out = work / "again"
    _run([*ARGS, f"hydra.run.dir={out}"], work)
    assert_same(reference, out)
    # not vacuous: another seed gives other numbers
    other = work / "seed1"
    _run([*ARGS, "optimizer.seed=1", f"hydra.run.dir={other}"], work)
    assert (other / "convergence.csv").read_bytes() != (reference / "convergence.csv").read_bytes()


def test_one_cpu_device_agrees_with_two_within_the_documented_bound(work, reference):
    """Not bit for bit: XLA compiles the float32 search kernel for 16 rows on one device and 8
    on each of two, and rounds some sums differently (measured: convergence.csv's best violation
    one float32 ulp apart from generation 2, the final float64 awakenings 2.8e-9 apart relative;
    docs/reliability-disk-determinism.md). The config, the route's shape and the verdict agree;
    the numbers within 1e-6 relative."""
    out = work / "one-device"
    _run([*ARGS, f"hydra.run.dir={out}"], work, devices=1)
    a, b = comparable(reference), comparable(out)
    assert json.loads((out / "result.json").read_text())["versions"]["devices"] == 1
    assert (reference / "config.json").read_bytes() == (out / "config.json").read_bytes()
    assert a["feasible"] == b["feasible"]
    assert a["restarts"]["best_restart"] == b["restarts"]["best_restart"]
    for key in ("awakenings", "flight_time_s", "fuel_kg"):
        assert b[key] == pytest.approx(a[key], rel=1e-6), key
    assert np.allclose(a["control_points_normalised"], b["control_points_normalised"], rtol=0, atol=1e-5)
    ca = np.loadtxt(reference / "convergence.csv", delimiter=",", skiprows=1)
    cb = np.loadtxt(out / "convergence.csv", delimiter=",", skiprows=1)
    assert ca.shape == cb.shape and np.array_equal(ca[:, :2], cb[:, :2])
    finite = np.isfinite(ca[:, 2:])
    assert np.array_equal(finite, np.isfinite(cb[:, 2:]))
    assert np.allclose(ca[:, 2:][finite], cb[:, 2:][finite], rtol=1e-5, atol=0)


def test_sweep_job_is_bit_identical_to_the_plain_run(work, reference):
    sweep = work / "sweep"
    _run(["-m", *ARGS, "optimizer.seed=0", f"hydra.sweep.dir={sweep}",
          "hydra.sweep.subdir=${hydra:job.num}"], work)
    assert_same(reference, sweep / "0")


def test_study_job_is_bit_identical_to_the_plain_run(work, reference):
    study = work / "det.yaml"
    study.write_text(f"name: det\noverrides: [{', '.join(ARGS)}]\naxes:\n  optimizer.seed: [0]\n"
                     f"output: {work / 'study'}\n")
    _run([str(study)], work, module="jaxarrival.study")
    (job,) = [p for p in (work / "study" / "jobs").iterdir() if p.is_dir()]
    assert_same(reference, job)
