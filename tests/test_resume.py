"""Resuming a run (issue #16), end to end in-process through the Hydra entry point on the finished
run of conftest.py (slow): SIGINT mid-search leaves a checkpoint and one line with the command
that resumes, and that command gives files bit-identical to an uninterrupted run; a
fault-injection test truncates or flips bytes of every file of a finished run at seeded random
places and checks that resume and the readers recover or refuse in one line, never a traceback,
never a changed file; resume repairs damaged output files.
"""

from __future__ import annotations

import os
import signal
import sys
from pathlib import Path

import numpy as np
import pytest
from helpers import READERS, RUN_FILES, SMALL, digests, one_line, run_main

from jaxarrival.errors import InputError
from jaxarrival.io import rundir

WALL_TIME_KEYS = ("wall_time_s", "search_time_s", "evals_per_s")
FAULT_SEED = 20261215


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

    from jaxarrival.cli import optimize as cli

    work, full = finished
    typed, config_dict = _typed_for(work)
    with np.load(full / "checkpoint.npz") as d:
        original = {k: d[k] for k in d.files}
    clean = digests(full)
    rng = np.random.default_rng(FAULT_SEED)
    outcomes = {}

    def accept(plan, *, carry=None, convergence=None, **kwargs):
        raise _Accepted(carry, convergence)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(cli, "run_plan", accept)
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
                    cli.optimize(typed, run, config_dict, resume_dir=run)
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
