"""Small builders and checks shared by test modules (imported as ``helpers``; tests/ is on the
path): models and observers for the GA and polish tests, and for the run directory's tests a tiny
checkpoint, the readers of a run's files, a process holding a run directory's lock and the
optimize entry point run in this process."""

from __future__ import annotations

import hashlib
import io
import subprocess
import sys
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pytest

from jaxarrival.config import load_config
from jaxarrival.errors import InputError
from jaxarrival.io import rundir
from jaxarrival.model import build_model


# An OurAirports runways.csv (the columns of its 2026-08-22 snapshot) and its EGLL 09R/27L row
RUNWAYS_HEADER = ("id,airport_ref,airport_ident,length_ft,width_ft,surface,lighted,closed,le_ident,le_latitude_deg,"
                  "le_longitude_deg,le_elevation_ft,le_heading_degT,le_displaced_threshold_ft,he_ident,he_latitude_deg,"
                  "he_longitude_deg,he_elevation_ft,he_heading_degT,he_displaced_threshold_ft\n")
RUNWAYS_EGLL_ROW = ('239398,2434,"EGLL",12001,164,"ASP",1,0,"09R",51.46478,-0.486808,75,90,1013,"27L",51.464957,'
                    '-0.434048,77,270,\n')


def small_model(order: int, nodes: int):
    """The default model at another order and number of nodes."""
    typed, _ = load_config("evaluate", [f"parameterization.order={order}",
                                        f"parameterization.nodes={nodes}"])
    return build_model(typed)


def small_observers(n: int = 30, seed: int = 0) -> np.ndarray:
    """(n, 3) random observers (x_m, y_m, residents) over the approach."""
    rng = np.random.default_rng(seed)
    return np.stack([rng.uniform(-70e3, 0.0, n), rng.uniform(-20e3, 20e3, n),
                     rng.choice([3000.0, 6000.0], n)], axis=1)


def write_small_grid(path) -> None:
    """A 7 x 9 grid of observers (CSV) covering the search box with margin, empty round the runway."""
    import csv

    xs = np.linspace(-80e3, 5e3, 9)
    ys = np.linspace(-30e3, 30e3, 7)
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["x_m", "y_m", "residents"])
        for y in ys:
            for x in xs:
                w.writerow([x, y, 0 if abs(x) < 10e3 and abs(y) < 5e3 else 4000])


# --------------------------------------------------------------------------------------------
# The run directory's files and the in-process entry point (test_checkpoints, test_run_files,
# test_locks_interrupts, test_resume; the finished run they share is in conftest.py)


class TinyState(NamedTuple):
    population: np.ndarray  # (R, P, D)
    generation: np.ndarray  # ()


STATE = TinyState(np.arange(24, dtype=np.float32).reshape(2, 3, 4) / 7, np.asarray(6, np.int32))
KEY = np.array([3, 9], np.uint32)
CONV = np.tile(np.arange(6, dtype=np.float64), (4, 1))


def save_tiny_checkpoint(path, digest="abc"):
    """STATE, KEY and CONV as a GA checkpoint at ``path`` for the config digest ``digest``."""
    rundir.save_checkpoint(path, "ga", STATE, KEY, CONV, digest)


def one_line(err: InputError) -> str:
    text = str(err)
    assert "\n" not in text and text.strip() == text and text
    return text


def digests(folder: Path) -> dict[str, str]:
    """SHA-256 of every file under a folder (hidden ones included), by relative path."""
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


READERS = {
    "trajectory.csv": rundir.read_trajectory_csv, "observers.csv": rundir.read_observers_csv,
    "convergence.csv": rundir.read_convergence_csv, "result.json": rundir.read_result,
}

HOLD_LOCK = ("import fcntl, os, sys, time\n"
             "fd = os.open(sys.argv[1], os.O_RDONLY)\n"
             "fcntl.flock(fd, fcntl.LOCK_EX)\n"
             "print('locked', flush=True)\n"
             "time.sleep(120)\n")


def hold_lock(folder: Path) -> subprocess.Popen:
    """Another process (plain Python, no JAX) that holds the lock on ``folder`` until killed."""
    proc = subprocess.Popen([sys.executable, "-c", HOLD_LOCK, str(folder)], stdout=subprocess.PIPE,
                            text=True)
    assert proc.stdout.readline().strip() == "locked"
    return proc


SMALL = ["optimizer=small", "optimizer.generations=8", "optimizer.polish.enabled=false",
         "figures=false", "population=file", "population.path=grid.csv", "pbn.enabled=false"]


RUN_FILES = ("checkpoint.npz", "config.json", "result.json", "convergence.csv", "trajectory.csv",
             "observers.csv")


# Hydra's default logging set-up (hydra/job_logging=default, hydra/hydra_logging=default) is
# logging.config.dictConfig in this process: it closes every handler made so far, pytest's own
# included, and leaves on the root logger a StreamHandler bound to sys.stdout as it is at that
# moment (this test's capture) and a FileHandler into the run directory, both outliving the
# test. "none" leaves logging alone ("disabled" would disable every logger that exists by then,
# jaxarrival's too, for the rest of the process).
NO_HYDRA_LOGGING = ("hydra/job_logging=none", "hydra/hydra_logging=none")


def run_main(argv, cwd: Path) -> tuple[int, str]:
    """``python -m jaxarrival.optimize *argv`` in this process, from ``cwd``: (status, stderr).

    Hydra's logging set-up is left out (``NO_HYDRA_LOGGING``), and what the entry point sets for
    the whole process (the warnings' format, the jax logger's level) is put back afterwards, so
    that the tests after this one find the process as it was.
    """
    import contextlib
    import logging
    import warnings

    from jaxarrival.cli import optimize as cli

    err = io.StringIO()
    jax_logger = logging.getLogger("jax")
    jax_level = jax_logger.level
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(cwd)
        mp.setattr(sys, "argv", ["jaxarrival-optimize", *argv, *NO_HYDRA_LOGGING])
        mp.setattr(warnings, "formatwarning", warnings.formatwarning)
        try:
            with contextlib.redirect_stderr(err):
                try:
                    cli.main()
                    code = 0
                except SystemExit as ex:
                    code = ex.code
        finally:
            jax_logger.setLevel(jax_level)
    return code, err.getvalue()
