"""The run directory's lock and SIGINT / SIGTERM (issue #16): a second run into a locked directory
is refused, also before Hydra writes there, and a killed holder leaves no lock; a sweep whose job
finds its directory locked fails alone (slow: in-process through the Hydra entry point, on the
finished run of conftest.py); the interrupt guard defers a signal inside a chunk and raises
outside, prints nothing from a callback, and run_cli reports SIGTERM in one line with status 143.
"""

from __future__ import annotations

import hashlib
import json
import os
import signal
import sys
import time

import pytest
from helpers import RUN_FILES, digests, hold_lock, one_line, run_main

from jaxarrival.errors import InputError
from jaxarrival.io import rundir

# --------------------------------------------------------------------------------------------
# The run directory's lock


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
