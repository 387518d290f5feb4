"""A full, limited or read-only disk (issue #28): one line, every file intact, resumable.

A run whose output directory fills up mid-run (a file-size limit, RLIMIT_FSIZE, which works for
any user; a tiny tmpfs where this process may mount one) stops with one line on stderr, exit
status 2 and no traceback; no temporary file is left, every file in the run directory parses,
and a resume once there is room ends bit-identical to an uninterrupted run. Hydra's own
``.hydra/`` files on a full disk: one line too, and no empty ``config.yaml``. A run directory made
read-only mid-run: one line naming it.
"""

from __future__ import annotations

import contextlib
import json
import os
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from helpers import write_small_grid
from test_reliability import SMALL, _comparable, _generation, _wait, check_run_dir

pytestmark = pytest.mark.slow  # whole runs

RESUME_HINT = "the files already there are intact: free space (or make it writable, or copy it " \
              "where there is room) and resume with resume="


def _optimize(args, cwd, limit_bytes=None, timeout=300, wait=True):
    def limit():  # in the child: writes past the limit fail with EFBIG instead of a signal
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, limit_bytes))

    cmd = [sys.executable, "-m", "jaxarrival.optimize", *args]
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    kw = dict(cwd=cwd, env=env, preexec_fn=limit if limit_bytes else None, text=True)
    if not wait:
        return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, **kw)
    return subprocess.run(cmd, capture_output=True, timeout=timeout, **kw)


def _stderr_line(res) -> str:
    lines = res.stderr.strip().splitlines()
    assert "Traceback" not in res.stderr + res.stdout and "Logging error" not in res.stderr, res.stderr
    assert len(lines) == 1, res.stderr
    return lines[0]


def _same_as(full: Path, out: Path) -> None:
    a = json.loads((full / "result.json").read_text())
    b = json.loads((out / "result.json").read_text())
    assert _comparable(a) == _comparable(b)
    for name in ("convergence.csv", "trajectory.csv", "observers.csv", "config.json"):
        assert (full / name).read_bytes() == (out / name).read_bytes(), name


def _checkpoint_matches_convergence(out: Path) -> int:
    """The checkpoint left loads, and convergence.csv holds exactly its rows (nothing torn)."""
    with np.load(out / "checkpoint.npz", allow_pickle=False) as d:
        rows = len(d["convergence"])
        gen = int(d["state.generation"])
    assert len((out / "convergence.csv").read_text().splitlines()) == rows + 1
    return gen


@pytest.fixture(scope="module")
def work(tmp_path_factory) -> Path:
    work = tmp_path_factory.mktemp("work")
    write_small_grid(work / "grid.csv")
    return work


@pytest.fixture(scope="module")
def uninterrupted(work, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("full") / "run"
    res = _optimize([*SMALL, f"hydra.run.dir={out}"], work)
    assert res.returncode == 0, res.stderr
    return out


@contextlib.contextmanager
def tmpfs(path: Path, size: str):
    """A tmpfs of ``size`` at ``path`` (root only: skipped where mounting is not allowed)."""
    path.mkdir(parents=True, exist_ok=True)
    res = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)],
                         capture_output=True, text=True)
    if res.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here ({res.stderr.strip()}); the file-size limit "
                    f"test covers a full disk")
    try:
        yield path
    finally:
        subprocess.run(["umount", "-l", str(path)], check=False)


def _remount(path: Path, options: str) -> None:
    subprocess.run(["mount", "-o", f"remount,{options}", str(path)], check=True)


def test_file_size_limit_mid_search_one_line_then_resume_bit_identical(work, uninterrupted, tmp_path):
    """RLIMIT_FSIZE 8000 bytes: config.json (6.7 kB) fits, the checkpoint outgrows it mid-search."""
    out = tmp_path / "limited"
    res = _optimize([*SMALL, f"hydra.run.dir={out}"], work, limit_bytes=8000)
    assert res.returncode == 2, res.stderr
    assert _stderr_line(res) == (f"error: {out}: file too large (a file-size limit) writing "
                                 f"checkpoint.npz; {RESUME_HINT}{out}")
    names = check_run_dir(out, allow_temporaries=False)  # every file parses, no temporary left
    assert "result.json" not in names
    assert 0 < _checkpoint_matches_convergence(out) < 60
    # no limit: the resume finishes as if nothing had happened
    res = _optimize([*SMALL, f"resume={out}", f"hydra.run.dir={tmp_path / 'resumer'}"], work)
    assert res.returncode == 0, res.stderr
    check_run_dir(out, allow_temporaries=False)
    _same_as(uninterrupted, out)


def test_full_tmpfs_mid_search_one_line_then_resume_bit_identical(work, uninterrupted, tmp_path):
    """A 44 kB tmpfs fills mid-search (ENOSPC); made larger, the resume finishes bit-identically,
    and so does one from a copy of the run directory elsewhere."""
    with tmpfs(tmp_path / "disk", "44k") as disk:
        out = disk / "run"
        res = _optimize([*SMALL, f"hydra.run.dir={out}"], work)
        assert res.returncode == 2, res.stderr
        line = _stderr_line(res)
        assert line.startswith(f"error: {out}: no space left on device writing "), line
        assert line.endswith(f"; {RESUME_HINT}{out}"), line
        names = check_run_dir(out, allow_temporaries=False)
        assert "result.json" not in names
        assert 0 <= _checkpoint_matches_convergence(out) < 60
        before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
        # a resume on the still full disk: one line again, nothing already there changed
        res = _optimize([*SMALL, f"resume={out}", f"hydra.run.dir={tmp_path / 'resumer0'}"], work)
        assert res.returncode == 2 and "no space left on device" in _stderr_line(res)
        assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before
        copy = tmp_path / "copy"
        subprocess.run(["cp", "-a", str(out), str(copy)], check=True)
        _remount(disk, "size=8m")
        res = _optimize([*SMALL, f"resume={out}", f"hydra.run.dir={tmp_path / 'resumer1'}"], work)
        assert res.returncode == 0, res.stderr
        check_run_dir(out, allow_temporaries=False)
        _same_as(uninterrupted, out)
    res = _optimize([*SMALL, f"resume={copy}", f"hydra.run.dir={tmp_path / 'resumer2'}"], work)
    assert res.returncode == 0, res.stderr
    _same_as(uninterrupted, copy)


def test_hydra_files_on_a_full_disk_one_line_no_empty_config(work, tmp_path):
    """Full before Hydra writes .hydra/config.yaml: one line, no empty or cut YAML left."""
    with tmpfs(tmp_path / "disk", "16k") as disk:
        (disk / "run").mkdir()
        with contextlib.suppress(OSError):
            with open(disk / "fill", "wb") as f:
                f.write(b"\0" * 64 * 1024)
        res = _optimize([*SMALL, f"hydra.run.dir={disk / 'run'}"], work)
        assert res.returncode == 2, res.stderr
        assert _stderr_line(res) == (
            f"error: {disk / 'run'}: no space left on device writing {disk / 'run/.hydra/config.yaml'}; "
            f"free space (or make it writable) and run the command again")
        assert not (disk / "run" / ".hydra" / "config.yaml").exists()
        assert not list((disk / "run").rglob("*.tmp"))


def test_read_only_mid_search_one_line_then_resume_bit_identical(work, uninterrupted, tmp_path):
    """The run directory's filesystem remounted read-only mid-search (EROFS): one line naming it;
    read-write again, the resume ends bit-identically. (No log file: a file open for writing
    keeps a filesystem from being remounted read-only.)"""
    with tmpfs(tmp_path / "disk", "8m") as disk:
        out = disk / "run"
        args = [*SMALL, "hydra/job_logging=none", f"hydra.run.dir={out}"]
        proc = _optimize(args, work, wait=False)
        try:
            _wait(proc, lambda: _generation(out / "checkpoint.npz") >= 10)
            deadline = time.time() + 30
            while True:  # between two checkpoints no file of the run is open for writing
                if subprocess.run(["mount", "-o", "remount,ro", str(disk)],
                                  capture_output=True).returncode == 0 or time.time() > deadline:
                    break
                time.sleep(0.002)
            stderr = proc.communicate(timeout=300)[1]
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        if _generation(out / "checkpoint.npz") >= 60 and proc.returncode == 0:
            pytest.fail("the run finished before the filesystem could be made read-only")
        res = subprocess.CompletedProcess(args, proc.returncode, "", stderr)
        assert res.returncode == 2, stderr
        assert _stderr_line(res).startswith(f"error: {out}: read-only file system writing ")
        check_run_dir(out, allow_temporaries=False)
        _remount(disk, "rw")
        res = _optimize([*SMALL, f"resume={out}", f"hydra.run.dir={tmp_path / 'resumer'}"], work)
        assert res.returncode == 0, res.stderr
        _same_as(uninterrupted, out)


def test_study_summary_on_a_limited_disk_one_line_files_intact(tmp_path):
    """A study started again where its summary.png no longer fits (RLIMIT_FSIZE): one line,
    exit status 2, the summary files of the first start unchanged, no temporary file."""
    from test_study import TINY, write_study

    path = write_study(tmp_path, {"optimizer.seed": [0]}, output=str(tmp_path / "out"))
    cmd = [sys.executable, "-m", "jaxarrival.study", str(path)]
    res = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    out = tmp_path / "out"
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    assert TINY and (out / "summary.png").stat().st_size > 4000

    def limit():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (4000, 4000))

    res = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=300,
                         preexec_fn=limit)
    assert res.returncode == 2, res.stderr
    assert _stderr_line(res) == (
        f"error: study directory: file too large (a file-size limit) writing {out / 'summary.png'}; "
        f"the files already there are intact: free space (or make it writable) and start the "
        f"study again")
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before
    assert not list(out.rglob("*.tmp"))


def test_sweep_on_a_full_disk_ends_in_one_error_line(work, tmp_path):
    """A -m sweep on a 44 kB tmpfs: the job that fills it fails alone with its line in error.txt
    where the disk still takes that, else the sweep stops there; either way the last line says
    what the disk refused, exit status 2, no traceback."""
    with tmpfs(tmp_path / "disk", "44k") as disk:
        args = ["-m", *SMALL, "optimizer.seed=0,1", f"hydra.sweep.dir={disk / 'multi'}",
                "hydra.sweep.subdir=${hydra:job.num}"]
        res = _optimize(args, work)
        assert res.returncode == 2, res.stderr
        assert "Traceback" not in res.stderr + res.stdout, res.stderr
        last = res.stderr.strip().splitlines()[-1]
        assert last.startswith("error: ") and "no space left on device writing" in last, last
        for job in (disk / "multi").iterdir():
            if job.is_dir():
                check_run_dir(job, allow_temporaries=False)


def test_evaluate_output_under_a_file_size_limit_one_line(work, tmp_path):
    """python -m jaxarrival.evaluate whose output= no longer fits: one line, status 2, no
    traceback, the output as it was before (here: none) and no temporary file."""
    def limit():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (200, 200))

    out = tmp_path / "out.json"
    # the suite's JAX compilation cache (conftest.py), or the commands' own, would meet the limit too
    env = {k: v for k, v in os.environ.items() if not k.startswith("JAX_COMPILATION_CACHE")}
    env["JAXARRIVAL_COMPILATION_CACHE"] = "off"
    res = subprocess.run([sys.executable, "-m", "jaxarrival.evaluate", "population=file",
                          "population.path=grid.csv", f"output={out}"], cwd=work, capture_output=True,
                         text=True, timeout=300, preexec_fn=limit, env=env)
    assert res.returncode == 2, res.stderr
    assert _stderr_line(res) == f"error: file too large (a file-size limit) writing {out}"
    assert not out.exists() and not list(tmp_path.glob(".*.tmp"))


def test_stale_temporaries_of_hydra_files_are_removed(tmp_path):
    """A run killed while Hydra's .hydra/*.yaml were being written (now atomically) leaves a
    hidden temporary there; the next start into the directory removes it with its own."""
    from jaxarrival.io.rundir import remove_stale_temporaries

    (tmp_path / ".hydra").mkdir()
    stale = [tmp_path / ".hydra" / ".config.yaml.k3j9.tmp", tmp_path / ".result.json.x1.tmp"]
    for p in stale:
        p.write_text("cut")
    (tmp_path / ".hydra" / "config.yaml").write_text("a: 1\n")
    remove_stale_temporaries(tmp_path)
    assert not any(p.exists() for p in stale)
    assert (tmp_path / ".hydra" / "config.yaml").read_text() == "a: 1\n"


def test_only_errors_about_the_run_s_own_files_count_as_a_full_disk(tmp_path):
    """EACCES reading an input file elsewhere is not the disk's one line ("writing ...")."""
    import errno

    from jaxarrival.cli.optimize import writes_into

    run = tmp_path / "run"
    assert writes_into(OSError(errno.ENOSPC, "full", str(run / "checkpoint.npz")), run)
    assert writes_into(OSError(errno.EROFS, "ro", str(tmp_path / "hydra" / ".hydra" / "config.yaml")),
                       run, tmp_path / "hydra")
    assert writes_into(OSError(errno.ENOSPC, "full"), run)  # no file named: a write of the run
    assert not writes_into(OSError(errno.EACCES, "denied", str(tmp_path / "grid.csv")), run)
    assert not writes_into(OSError(errno.EACCES, "denied", str(tmp_path / "run-other" / "x")), run)
