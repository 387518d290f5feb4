"""Reliability, second round (issue #16): the files a run reads back, changed inputs, the run
directory's lock, SIGINT / SIGTERM, files written by other programs.

Fast tier: the checkpoint's format and checksum, the readers of every run file (damaged, foreign,
BOM, CRLF, integers for floats), input digests and the resume check, the lock held by another
process and freed when it is killed, the interrupt guard. End to end (slow, in-process through
the Hydra entry point, one finished run shared): a sweep whose job finds its directory locked
fails alone; SIGINT mid-search leaves a checkpoint and one line with the command that resumes,
and that command gives files bit-identical to an uninterrupted run; a fault-injection test
truncates or flips bytes of every file of a finished run at seeded random places and checks that
resume and the readers recover or refuse in one line, never a traceback, never a changed file.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pytest

from jaxarrival.errors import InputError
from jaxarrival.io import rundir


class _State(NamedTuple):
    population: np.ndarray  # (R, P, D)
    generation: np.ndarray  # ()


STATE = _State(np.arange(24, dtype=np.float32).reshape(2, 3, 4) / 7, np.asarray(6, np.int32))
KEY = np.array([3, 9], np.uint32)
CONV = np.tile(np.arange(6, dtype=np.float64), (4, 1))


def one_line(err: InputError) -> str:
    text = str(err)
    assert "\n" not in text and text.strip() == text and text
    return text


def digests(folder: Path) -> dict[str, str]:
    """SHA-256 of every file under a folder (hidden ones included), by relative path."""
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


# --------------------------------------------------------------------------------------------
# Checkpoints: format 3, checksum, the config they belong to


def _save(path, digest="abc"):
    rundir.save_checkpoint(path, "ga", STATE, KEY, CONV, digest)


def test_checkpoint_round_trip_and_fields(tmp_path):
    path = tmp_path / "checkpoint.npz"
    _save(path)
    state, key, conv = rundir.load_checkpoint(path, "ga", _State, "abc")
    assert np.array_equal(state.population, STATE.population) and state.population.dtype == np.float32
    assert int(state.generation) == 6 and np.array_equal(key, KEY) and np.array_equal(conv, CONV)
    with np.load(path, allow_pickle=False) as d:
        assert int(d["format"]) == rundir.CHECKPOINT_FORMAT == 3
        assert str(d["checksum"]) == rundir.arrays_sha256({k: d[k] for k in d.files if k != "checksum"})
        assert str(d["config_sha256"]) == "abc"


def _rewrite(path, **change):
    """Rewrite a checkpoint's arrays with some changed (or removed: None), keeping the checksum."""
    with np.load(path, allow_pickle=False) as d:
        arrays = {k: d[k] for k in d.files}
    for k, v in change.items():
        if v is None:
            arrays.pop(k)
        else:
            arrays[k] = v
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    path.write_bytes(buf.getvalue())


@pytest.mark.parametrize("change, words", [
    ({"state.population": np.zeros((2, 3, 4), np.float32)}, "do not match the checksum"),
    ({"key": np.array([3, 8], np.uint32)}, "do not match the checksum"),
    ({"format": np.asarray(2), "checksum": None}, "format 2, this version reads format 3"),
    ({"format": None}, "format 1"),
    ({"checksum": None}, "no 'checksum'"),
    ({"format": np.asarray("three")}, "damaged or not a checkpoint"),
])
def test_checkpoint_damaged_or_old_is_refused(tmp_path, change, words):
    path = tmp_path / "checkpoint.npz"
    _save(path)
    _rewrite(path, **change)
    with pytest.raises(InputError) as err:
        rundir.load_checkpoint(path, "ga", _State, "abc")
    assert words in one_line(err.value) and str(path) in str(err.value)


def test_checkpoint_of_another_run_or_strategy_or_not_a_checkpoint(tmp_path):
    path = tmp_path / "checkpoint.npz"
    _save(path, digest="another")
    with pytest.raises(InputError, match="belongs to another run"):
        rundir.load_checkpoint(path, "ga", _State, "abc")
    with pytest.raises(InputError, match="holds a ga search, the config asks for cmaes"):
        rundir.load_checkpoint(path, "cmaes", _State, "another")
    path.write_text("x_m,y_m\n1,2\n")
    with pytest.raises(InputError, match="damaged or not a checkpoint"):
        rundir.load_checkpoint(path, "ga", _State)
    np.savez(path, a=np.ones(3))
    with pytest.raises(InputError, match="damaged or not a checkpoint \\(format 1\\)|format 1"):
        rundir.load_checkpoint(path, "ga", _State)


@pytest.mark.parametrize("seed", range(12))
def test_checkpoint_truncated_or_flipped_is_refused_or_identical(tmp_path, seed):
    """A byte flipped anywhere, or the file cut short: refused in one line, or (a flip in zip
    metadata nobody reads) the very same arrays."""
    rng = np.random.default_rng(seed)
    path = tmp_path / "checkpoint.npz"
    _save(path)
    data = bytearray(path.read_bytes())
    if seed % 2:
        data = data[: rng.integers(0, len(data))]
    else:
        data[rng.integers(0, len(data))] ^= 1 << int(rng.integers(0, 8))
    path.write_bytes(bytes(data))
    try:
        state, key, conv = rundir.load_checkpoint(path, "ga", _State, "abc")
    except InputError as err:
        assert str(path) in one_line(err)
        return
    assert np.array_equal(state.population, STATE.population) and np.array_equal(key, KEY)
    assert np.array_equal(conv, CONV)


# --------------------------------------------------------------------------------------------
# Inputs pinned by content; config.json checked on reading


class _Pop(NamedTuple):
    kind: str
    path: str | None


class _Typed(NamedTuple):
    population: _Pop
    trajectory: str | None = None


def _run(tmp_path, text="x_m,y_m,residents\n0,0,1\n"):
    pop = tmp_path / "pop.csv"
    pop.write_text(text)
    typed = _Typed(_Pop("csv", str(pop)))
    cfg = rundir.run_config({"population": {"kind": "csv", "path": "pop.csv"}, "resume": None,
                             "optimizer": {"seed": 0}}, str(pop), rundir.input_digests(typed))
    run = tmp_path / "run"
    run.mkdir()
    rundir.write_config(run, cfg)
    _save(run / "checkpoint.npz", rundir.config_sha256(cfg))
    return pop, typed, cfg, run


def test_input_digests_name_every_input_file(tmp_path):
    pop, typed, cfg, run = _run(tmp_path)
    sha = hashlib.sha256(pop.read_bytes()).hexdigest()
    assert cfg["inputs"] == {"population.path": {"path": str(pop), "sha256": sha}}
    assert json.loads((run / "config.json").read_text())["inputs"]["population.path"]["sha256"] == sha
    traj = tmp_path / "t.json"
    traj.write_text("{}")
    both = rundir.input_paths(_Typed(_Pop("raster", "pop.csv"), str(traj)))
    assert list(both) == ["population.path", "trajectory"] and both["trajectory"] == traj
    assert rundir.input_paths(_Typed(_Pop("builtin", None))) == {}
    grid = tmp_path / "pop.asc"
    grid.write_text("")
    (tmp_path / "pop.prj").write_text("")  # an ESRI grid's CRS beside it is an input too
    runway = type("Scenario", (), {"runway": type("Runway", (), {"runways_csv": str(traj)})()})()
    typed_grid = type("Typed", (), {"population": _Pop("raster", str(grid)), "scenario": runway})()
    assert rundir.input_paths(typed_grid) == {
        "population.path": grid, "population.path (.prj)": tmp_path / "pop.prj",
        "scenario.runway.runways_csv": traj}
    with pytest.raises(InputError, match="^population.path: cannot read"):
        rundir.input_digests(_Typed(_Pop("csv", str(tmp_path / "gone.csv"))))


def test_resume_refuses_a_changed_input_file(tmp_path):
    pop, typed, cfg, run = _run(tmp_path)
    rundir.check_resume(run, cfg)  # unchanged: accepted
    before = digests(run)
    pop.write_text("x_m,y_m,residents\n0,0,2\n")  # same path, other residents
    now = rundir.run_config({"population": {"kind": "csv", "path": "pop.csv"}, "resume": None,
                             "optimizer": {"seed": 0}}, str(pop), rundir.input_digests(typed))
    with pytest.raises(InputError) as err:
        rundir.check_resume(run, now)
    assert f"population.path {pop} has changed since the run started" in one_line(err.value)
    assert digests(run) == before


@pytest.mark.parametrize("text, words", [
    ('{"population": {"kind": "cs', "not valid JSON, cut short or damaged"),
    ("[1, 2]", "expected a JSON object, got list"),
    ("\udcff", "not UTF-8"),
    ("[" * 100000 + "]" * 100000, "not valid JSON"),
    ('{"optimizer": {"seed": 0}}', "records no input digests"),
])
def test_resume_refuses_a_damaged_or_foreign_config_json(tmp_path, text, words):
    _, _, cfg, run = _run(tmp_path)
    (run / "config.json").write_bytes(text.encode("utf-8", "surrogateescape"))
    before = digests(run)
    with pytest.raises(InputError) as err:
        rundir.check_resume(run, cfg)
    assert words in one_line(err.value)
    assert digests(run) == before


def test_config_json_with_a_bom_and_integers_for_floats(tmp_path):
    """config.json saved again by another program: BOM, 5000 for 5000.0: the same config."""
    _, _, cfg, run = _run(tmp_path)
    cfg["population"]["margin_m"] = 5000.0
    saved = json.loads(json.dumps(cfg))
    saved["population"]["margin_m"] = 5000
    (run / "config.json").write_bytes(b"\xef\xbb\xbf" + json.dumps(saved).encode())
    rundir.check_resume(run, cfg)


# --------------------------------------------------------------------------------------------
# The readers of a run's files: damaged, foreign, written by other programs


def _run_files(tmp_path) -> Path:
    run = tmp_path / "files"
    run.mkdir()
    (run / "trajectory.csv").write_text(
        "t_s,x_m,y_m,h_m,configuration,configuration_index\n0.0,1.0,2.0,3.0,clean,0\n"
        "1.5,4.0,5.0,6.0,flaps 1,1\n")
    (run / "observers.csv").write_text("x_m,y_m,residents,sel_db\n1.0,2.0,3.0,inf\n4,5,6,70.5\n")
    (run / "convergence.csv").write_text(
        "generation,restart,best_feasible,median_feasible,feasible_share,best_violation\n"
        "1,0,inf,inf,0.0,0.5\n1,1,12.5,13.0,0.25,0.0\n")
    (run / "result.json").write_text(json.dumps(
        {"awakenings": 12.5, "feasible": True, "control_points_m": {"x_m": [1.0, 2.0]}}))
    return run


READERS = {
    "trajectory.csv": rundir.read_trajectory_csv, "observers.csv": rundir.read_observers_csv,
    "convergence.csv": rundir.read_convergence_csv, "result.json": rundir.read_result,
}


def _same(a, b):
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        for k in a:
            _same(a[k], b[k])
    else:
        assert np.array_equal(np.asarray(a), np.asarray(b)) and np.asarray(a).dtype == np.asarray(b).dtype


@pytest.mark.parametrize("name", sorted(READERS))
def test_readers_take_bom_and_crlf_as_plain(tmp_path, name):
    run = _run_files(tmp_path)
    plain = READERS[name](run / name)
    text = (run / name).read_text()
    (run / name).write_bytes(b"\xef\xbb\xbf" + text.replace("\n", "\r\n").encode())
    _same(READERS[name](run / name), plain)


def test_result_json_with_integers_where_floats_are_expected(tmp_path):
    run = _run_files(tmp_path)
    (run / "result.json").write_text('{"awakenings": 12, "feasible": true, "control_points_m": {}}')
    r = rundir.read_result(run)
    assert r["awakenings"] == 12.0


@pytest.mark.parametrize("name, data, words", [
    ("trajectory.csv", b"t_s,x_m,y_m,h_m\n0.0,1.0,2.0,3.0\n1.5,4.0,5.0,6.", "cut short"),
    ("observers.csv", b"x_m,y_m,residents\n1.0,2\xff.0,3.0\n", "not UTF-8"),
    ("observers.csv", b"", "empty file"),
    ("convergence.csv", b"generation,restart,best_feasible\n1,0,inf\n1,1\n", "row 2 has 2 values"),
    ("convergence.csv", b"generation,restart,best_feasible\n1.5,0,inf\n", "must hold integers"),
    ("trajectory.csv", b"x_m,y_m\n1,2\n", "missing column(s) ['h_m']"),
    ("result.json", b'{"awakenings": 12.5, "feas', "not valid JSON, cut short"),
    ("result.json", b'{"x_m": [1, 2]}', "not a jaxarrival result (no 'awakenings')"),
    ("result.json", b"[1, 2]", "expected a JSON object, got list"),
])
def test_readers_refuse_damaged_or_foreign_files_in_one_line(tmp_path, name, data, words):
    run = _run_files(tmp_path)
    (run / name).write_bytes(data)
    with pytest.raises(InputError) as err:
        READERS[name](run)
    assert words in one_line(err.value) and str(run / name) in str(err.value)


# population files and the trajectory file, written by other programs

def test_population_csv_map_and_raster_with_bom_and_crlf(tmp_path):
    from jaxarrival.populations import read_ascii_grid, read_csv, read_map_file

    def both(name, text, read):
        plain, other = tmp_path / f"plain_{name}", tmp_path / f"bom_crlf_{name}"
        plain.write_text(text)
        other.write_bytes(b"\xef\xbb\xbf" + text.replace("\n", "\r\n").encode())
        a, b = read(plain), read(other)
        for field in ("x_m", "y_m", "residents", "extent_m"):
            assert np.array_equal(getattr(a, field), getattr(b, field)), (name, field)
        assert a.grid_shape == b.grid_shape
        return a

    pop = both("p.csv", "x_m,y_m,residents\n0,0,1\n10,5,2.5\n", read_csv)
    assert pop.residents.tolist() == [1.0, 2.5]
    m = both("m.map", "o.\n.o\n", lambda p: read_map_file(
        p, x_min_m=0, y_max_m=0, cell_dx_m=100, cell_dy_m=100, symbols={"o": 10, ".": 0}))
    assert m.grid_shape == (2, 2)
    asc = ("ncols 2\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 100\nNODATA_value -9999\n"
           "5 0\n-9999 7\n")
    r = both("g.asc", asc, lambda p: read_ascii_grid(p, threshold_x_m=0, threshold_y_m=0,
                                                   runway_heading_deg=90))
    assert sorted(r.residents.tolist()) == [5.0, 7.0]


@pytest.mark.parametrize("text, words", [
    ('{"x_m": ["1", "2", "3"], "y_m": [0, 0, 0], "h_m": [1, 1, 1]}', "x_m[0] is not a number: '1'"),
    ('{"x_m": "1, 2, 3", "y_m": [0, 0, 0], "h_m": [1, 1, 1]}', "x_m must be a list of numbers, got str"),
    ('[[1, 2, 3], [0, 0, 0], [1, 1, 1]]', "expected an object with keys x_m, y_m, h_m, got list"),
    ('{"x_m": [1, 2, true], "y_m": [0, 0, 0], "h_m": [1, 1, 1]}', "x_m[2] is not a number: True"),
    ("[" * 100000, "not valid JSON"),
])
def test_trajectory_file_with_strings_or_a_list_is_refused(tmp_path, text, words):
    from jaxarrival.cli.evaluate import read_trajectory

    path = tmp_path / "t.json"
    path.write_text(text)
    with pytest.raises(InputError) as err:
        read_trajectory(str(path))
    assert one_line(err.value).startswith(f"trajectory file {path}: ") and words in str(err.value)


def test_trajectory_file_with_integers_and_a_bom(tmp_path):
    from jaxarrival.cli.evaluate import read_trajectory

    path = tmp_path / "t.json"
    path.write_bytes(b"\xef\xbb\xbf" + b'{"x_m": [-57869, -30000, -11341],\r\n "y_m": [12000, 0, 0],'
                     b' "h_m": [3048, 1500.5, 609.6]}')
    cp = read_trajectory(str(path))
    assert cp.dtype == np.float64 and cp.tolist() == [[-57869.0, -30000.0, -11341.0],
                                                      [12000.0, 0.0, 0.0], [3048.0, 1500.5, 609.6]]


# --------------------------------------------------------------------------------------------
# The run directory's lock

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


def test_lock_refuses_a_second_run_and_a_killed_holder_leaves_none(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    with rundir.lock_run_dir(run):
        with pytest.raises(InputError) as err:  # a second open file: another run, same process
            with rundir.lock_run_dir(run):
                pass
        assert one_line(err.value) == (f"run directory {run}: another run is writing into it "
                                       "(locked); wait for it to end or choose another hydra.run.dir")
    assert os.listdir(run) == []  # the lock is on the directory: no file left behind
    proc = hold_lock(run)
    try:
        with pytest.raises(InputError, match="another run is writing into it"):
            with rundir.lock_run_dir(run):
                pass
    finally:
        proc.kill()  # SIGKILL: the kernel drops the lock with the process
        proc.wait()
    with rundir.lock_run_dir(run):
        pass
    assert os.listdir(run) == []


# --------------------------------------------------------------------------------------------
# SIGINT / SIGTERM


def test_interrupt_guard_defers_inside_a_chunk_and_raises_outside():
    from jaxarrival.cli.interrupt import Interrupted, InterruptGuard

    seen = []
    previous = signal.getsignal(signal.SIGTERM)
    with InterruptGuard(seen.append) as guard:
        assert InterruptGuard.installed() is guard
        with guard.defer():
            os.kill(os.getpid(), signal.SIGTERM)  # the chunk goes on
            time.sleep(0.01)
            assert guard.pending == signal.SIGTERM and seen == ["SIGTERM"]
        with pytest.raises(Interrupted) as err:
            guard.check()
        assert err.value.exit_status == 143 and err.value.name == "SIGTERM"
        guard.pending = None
        with pytest.raises(Interrupted) as err:  # outside a chunk: at once
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)
        assert err.value.exit_status == 130
        guard.pending = None
        with pytest.raises(Interrupted):  # a second signal while deferring: at once
            with guard.defer():
                os.kill(os.getpid(), signal.SIGINT)
                time.sleep(0.01)
                os.kill(os.getpid(), signal.SIGINT)
                time.sleep(0.05)
    assert signal.getsignal(signal.SIGTERM) is previous and InterruptGuard.installed() is None


def test_interrupt_inside_a_callback_prints_nothing_and_stays_pending(capsys):
    """A signal landing in a callback Python cannot raise from (here a finaliser, as in JAX's
    garbage-collector callback) prints no traceback; the next check() stops the run."""
    import weakref

    from jaxarrival.cli.interrupt import Interrupted, InterruptGuard

    class Thing:
        pass

    reported = []
    hook, sys.unraisablehook = sys.unraisablehook, reported.append
    with InterruptGuard() as guard:
        thing = Thing()
        weakref.finalize(thing, lambda: guard._handle(signal.SIGTERM, None))
        del thing  # the last reference: the finaliser runs now (no gc.collect(), which would also
        # finalise other tests' garbage here)
        assert guard.pending == signal.SIGTERM
        with pytest.raises(Interrupted):
            guard.check()
    assert sys.unraisablehook == reported.append
    sys.unraisablehook = hook
    assert reported == [] and "Traceback" not in capsys.readouterr().err


def test_run_cli_sigterm_is_one_line_and_143(capsys):
    from jaxarrival.cli.common import run_cli

    def main(argv):
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(0.05)
        return 0

    with pytest.raises(SystemExit) as ex:
        run_cli(main, [])
    assert ex.value.code == 143
    assert capsys.readouterr().err == "interrupted by SIGTERM\n"


# --------------------------------------------------------------------------------------------
# End to end, in-process through the Hydra entry point: one finished run shared by every test

SMALL = ["optimizer=small", "optimizer.generations=8", "optimizer.polish.enabled=false",
         "figures=false", "population=file", "population.path=grid.csv"]
RUN_FILES = ("checkpoint.npz", "config.json", "result.json", "convergence.csv", "trajectory.csv",
             "observers.csv")
WALL_TIME_KEYS = ("wall_time_s", "search_time_s", "evals_per_s")
FAULT_SEED = 20261215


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


@pytest.fixture(scope="module")
def sweep_with_locked_job(tmp_path_factory):
    """-m optimizer.seed=0,1 with job 0's directory locked by another process: job 0 fails, job 1
    finishes (the finished run of the tests below)."""
    from helpers import write_small_grid

    work = tmp_path_factory.mktemp("work")
    write_small_grid(work / "grid.csv")
    sweep = work / "multi"
    (sweep / "0").mkdir(parents=True)
    holder = hold_lock(sweep / "0")
    try:
        code, err = run_main(["-m", *SMALL, "optimizer.seed=0,1", f"hydra.sweep.dir={sweep}",
                              "hydra.sweep.subdir=${hydra:job.num}"], work)
    finally:
        holder.kill()
        holder.wait()
    return work, sweep, code, err


@pytest.fixture(scope="module")
def finished(sweep_with_locked_job):
    work, sweep, _, _ = sweep_with_locked_job
    assert (sweep / "1" / "result.json").is_file()
    return work, sweep / "1"


def _comparable(result: dict) -> dict:
    out = {k: v for k, v in result.items() if k not in WALL_TIME_KEYS}
    out["config"] = {k: v for k, v in result["config"].items() if k != "resume"}
    return out


def _same_run(a: Path, b: Path) -> None:
    """Two run directories hold the same run: CSVs and config.json byte for byte, result.json
    less wall times, the checkpoint's arrays."""
    for name in ("convergence.csv", "trajectory.csv", "observers.csv", "config.json"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    assert _comparable(rundir.read_result(a)) == _comparable(rundir.read_result(b))
    with np.load(a / "checkpoint.npz") as x, np.load(b / "checkpoint.npz") as y:
        assert x.files == y.files
        for key in x.files:
            assert np.array_equal(x[key], y[key]), key


@pytest.mark.slow
@pytest.mark.xdist_group("finished_run")
def test_sweep_job_in_a_locked_directory_fails_alone(sweep_with_locked_job):
    work, sweep, code, err = sweep_with_locked_job
    locked = (f"run directory {sweep / '0'}: another run is writing into it (locked); wait for it "
              "to end or choose another hydra.run.dir")
    assert code == 2 and "Traceback" not in err
    assert err.strip().splitlines()[-1] == f"error: 1 job(s) of the sweep failed (0); 0: {locked}"
    assert (sweep / "0" / "error.txt").read_text() == locked + "\n"
    assert not {"config.json", "checkpoint.npz", "result.json"} & set(os.listdir(sweep / "0"))
    assert set(RUN_FILES) <= set(os.listdir(sweep / "1"))
    r = rundir.read_result(sweep / "1")
    sha = hashlib.sha256((work / "grid.csv").read_bytes()).hexdigest()
    assert r["inputs"] == {"population.path": {"path": str(work / "grid.csv"), "sha256": sha}}
    assert json.loads((sweep / "1" / "config.json").read_text())["inputs"] == r["inputs"]


@pytest.mark.slow
@pytest.mark.xdist_group("finished_run")
def test_sigint_mid_search_then_the_printed_command_resumes_bit_identically(finished, tmp_path):
    """SIGINT while a chunk is being checkpointed: the checkpoint is finished, one line with the
    command, status 130; that command, run as printed, gives the uninterrupted run's files."""
    import shlex

    work, full = finished
    out = tmp_path / "interrupted"
    save = rundir.save_checkpoint

    def save_and_interrupt(path, strategy, state, key, conv, digest=""):
        if len(conv) and conv[-1, 0] == 4:
            os.kill(os.getpid(), signal.SIGINT)  # Ctrl-C, with the chunk's checkpoint to write
        save(path, strategy, state, key, conv, digest)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(rundir, "save_checkpoint", save_and_interrupt)
        code, err = run_main([*SMALL, "optimizer.seed=1", f"hydra.run.dir={out}"], work)
    assert code == 130, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err
    head, command = lines[0].split("; resume with: ")
    assert head == f"interrupted by SIGINT; {out} holds a checkpoint after generation 4"
    assert rundir.read_convergence_csv(out)["generation"].max() == 4
    assert not (out / "result.json").exists() and not list(out.glob(".*.tmp"))
    cd, run = command.split(" && ")
    assert cd == f"cd {shlex.quote(str(work))}"
    exe, m, module, *args = shlex.split(run)
    assert (exe, m, module) == (sys.executable, "-m", "jaxarrival.optimize")
    assert args[-1] == f"resume={out}"
    code, err = run_main(args, Path(shlex.split(cd)[1]))
    assert code == 0, err
    _same_run(full, out)


def _damage(path: Path, rng: np.random.Generator) -> str:
    """Cut a file short or flip one bit of it, at a random place; says which."""
    data = bytearray(path.read_bytes())
    if rng.random() < 0.5:
        n = int(rng.integers(0, len(data)))
        path.write_bytes(bytes(data[:n]))
        return f"cut to {n} of {len(data)} bytes"
    i, bit = int(rng.integers(0, len(data))), int(rng.integers(0, 8))
    data[i] ^= 1 << bit
    path.write_bytes(bytes(data))
    return f"bit {bit} of byte {i} flipped"


class _Accepted(Exception):
    """Raised in place of the search: resume accepted the run directory."""

    def __init__(self, carry, convergence):
        super().__init__("accepted")
        self.carry, self.convergence = carry, convergence


def _typed_for(work: Path):
    import dataclasses

    from jaxarrival.config import load_config

    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(work)
        typed, config_dict = load_config("config", [*SMALL, "optimizer.seed=1"])
    typed.population = dataclasses.replace(typed.population, path=str(work / "grid.csv"))
    return typed, config_dict


def _readers(run: Path):
    from jaxarrival.search.ga import STATE_TYPE

    return {
        "checkpoint.npz": lambda p: rundir.load_checkpoint(p, "ga", STATE_TYPE),
        "config.json": lambda p: rundir.read_json_object(p, "config"),
        **READERS,
    }


@pytest.mark.slow
@pytest.mark.xdist_group("finished_run")
def test_fault_injection_every_file_of_a_finished_run(finished, tmp_path):
    """Each file of a finished run cut short or bit-flipped at seeded random places (4 per file):
    its reader returns or refuses in one line naming it; resume refuses in one line with the
    directory unchanged, or accepts it with the checkpoint's state exactly the run's."""
    import shutil

    from jaxarrival.cli.optimize import optimize
    from jaxarrival.search import driver

    work, full = finished
    typed, config_dict = _typed_for(work)
    with np.load(full / "checkpoint.npz") as d:
        original = {k: d[k] for k in d.files}
    clean = digests(full)
    rng = np.random.default_rng(FAULT_SEED)
    outcomes = {}

    def accept(typed, pop, model, *, carry=None, convergence=None, **kwargs):
        raise _Accepted(carry, convergence)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(driver, "run_search", accept)
        for name in RUN_FILES:
            for case in range(4):
                run = tmp_path / f"{name}-{case}"
                shutil.copytree(full, run)
                what = _damage(run / name, rng)
                before = digests(run)
                try:
                    _readers(run)[name](run / name)
                except InputError as err:
                    assert str(run / name) in one_line(err), (name, what)
                try:
                    optimize(typed, run, config_dict, resume_dir=run)
                except InputError as err:
                    assert str(run) in one_line(err), (name, what)
                    assert digests(run) == before, (name, what, "a refused resume changed a file")
                    outcomes[name, case] = "refused"
                except _Accepted as ok:
                    state = ok.carry.state
                    for field in state._fields:
                        assert np.array_equal(getattr(state, field), original[f"state.{field}"])
                    assert np.array_equal(ok.convergence, original["convergence"])
                    after = digests(run)
                    for f, h in after.items():  # unchanged, or repaired from the checkpoint
                        assert h in (before[f], clean[f]), (name, what, f)
                    outcomes[name, case] = "accepted"
                shutil.rmtree(run)
    # damage to the state files is refused (or, checked above, harmless: a flip in zip metadata
    # nobody reads, '1e-05' become '1E-05'); resume reads no output file, it rewrites them
    assert "refused" in {outcomes["checkpoint.npz", c] for c in range(4)}
    assert "refused" in {outcomes["config.json", c] for c in range(4)}
    assert {outcomes[n, c] for n in RUN_FILES[2:] for c in range(4)} == {"accepted"}


@pytest.mark.slow
@pytest.mark.xdist_group("finished_run")
def test_resume_repairs_damaged_output_files(finished, tmp_path):
    """result.json cut short, a bit of trajectory.csv flipped, observers.csv lost, convergence.csv
    emptied: resume rewrites them all, the same as the finished run's."""
    import shutil

    from jaxarrival.cli.optimize import optimize

    work, full = finished
    typed, config_dict = _typed_for(work)
    run = tmp_path / "damaged"
    shutil.copytree(full, run)
    text = (run / "result.json").read_bytes()
    (run / "result.json").write_bytes(text[: len(text) // 2])
    data = bytearray((run / "trajectory.csv").read_bytes())
    data[len(data) // 2] ^= 0x04
    (run / "trajectory.csv").write_bytes(bytes(data))
    (run / "observers.csv").unlink()
    (run / "convergence.csv").write_bytes(b"")
    with pytest.raises(InputError, match="cut short"):
        rundir.read_result(run)
    optimize(typed, run, config_dict, resume_dir=run)
    _same_run(full, run)


def test_a_run_into_a_locked_directory_refuses_before_hydra_writes_there(tmp_path):
    """Not a file of the running run is touched: not even Hydra's .hydra/ and log."""
    run = tmp_path / "run"
    (run / ".hydra").mkdir(parents=True)
    (run / ".hydra" / "config.yaml").write_text("seed: 0\n")
    (run / "optimize.log").write_text("generation 2/12\n")
    before = digests(run)
    holder = hold_lock(run)
    try:
        code, err = run_main(["optimizer=small", f"hydra.run.dir={run}"], tmp_path)
    finally:
        holder.kill()
        holder.wait()
    assert code == 2
    assert err == (f"error: run directory {run}: another run is writing into it (locked); wait for "
                   "it to end or choose another hydra.run.dir\n")
    assert digests(run) == before


def test_summarize_sweep_refuses_a_damaged_result_in_one_line(tmp_path):
    from conftest import SCRIPTS_DIR

    sys.path.insert(0, str(SCRIPTS_DIR))
    try:
        import summarize_sweep
    finally:
        sys.path.remove(str(SCRIPTS_DIR))
    (tmp_path / "0").mkdir()
    (tmp_path / "0" / "result.json").write_text('{"awakenings": 12.5, "feasible": tr')
    (tmp_path / "1" / ".hydra").mkdir(parents=True)
    (tmp_path / "1" / ".hydra" / "config.yaml").write_text("population: [name\n")
    before = digests(tmp_path)
    with pytest.raises(InputError) as err:
        summarize_sweep.main([str(tmp_path)])
    assert one_line(err.value).startswith(f"result {tmp_path / '0' / 'result.json'}: not valid JSON")
    (tmp_path / "0" / "result.json").unlink()
    with pytest.raises(InputError) as err:
        summarize_sweep.main([str(tmp_path)])
    assert one_line(err.value).startswith(f"{tmp_path / '1' / '.hydra' / 'config.yaml'}: damaged, not YAML")
    del before["0/result.json"]
    assert digests(tmp_path) == before
