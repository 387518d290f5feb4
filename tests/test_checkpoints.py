"""Checkpoints (issue #16): format 3, the checksum over every array, the config digest and the
strategy they belong to; damaged, old, foreign, truncated or bit-flipped ones are refused in one
line.
"""

from __future__ import annotations

import io

import numpy as np
import pytest
from helpers import CONV, KEY, STATE, TinyState, one_line, save_tiny_checkpoint

from jaxarrival.errors import InputError
from jaxarrival.io import rundir


def test_checkpoint_round_trip_and_fields(tmp_path):
    path = tmp_path / "checkpoint.npz"
    save_tiny_checkpoint(path)
    state, key, conv = rundir.load_checkpoint(path, "ga", TinyState, "abc")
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
    save_tiny_checkpoint(path)
    _rewrite(path, **change)
    with pytest.raises(InputError) as err:
        rundir.load_checkpoint(path, "ga", TinyState, "abc")
    assert words in one_line(err.value) and str(path) in str(err.value)


def test_checkpoint_of_another_run_or_strategy_or_not_a_checkpoint(tmp_path):
    path = tmp_path / "checkpoint.npz"
    save_tiny_checkpoint(path, digest="another")
    with pytest.raises(InputError, match="belongs to another run"):
        rundir.load_checkpoint(path, "ga", TinyState, "abc")
    with pytest.raises(InputError, match="holds a ga search, the config asks for cmaes"):
        rundir.load_checkpoint(path, "cmaes", TinyState, "another")
    path.write_text("x_m,y_m\n1,2\n")
    with pytest.raises(InputError, match="damaged or not a checkpoint"):
        rundir.load_checkpoint(path, "ga", TinyState)
    np.savez(path, a=np.ones(3))
    with pytest.raises(InputError, match="damaged or not a checkpoint \\(format 1\\)|format 1"):
        rundir.load_checkpoint(path, "ga", TinyState)


@pytest.mark.parametrize("seed", range(12))
def test_checkpoint_truncated_or_flipped_is_refused_or_identical(tmp_path, seed):
    """A byte flipped anywhere, or the file cut short: refused in one line, or (a flip in zip
    metadata nobody reads) the very same arrays."""
    rng = np.random.default_rng(seed)
    path = tmp_path / "checkpoint.npz"
    save_tiny_checkpoint(path)
    data = bytearray(path.read_bytes())
    if seed % 2:
        data = data[: rng.integers(0, len(data))]
    else:
        data[rng.integers(0, len(data))] ^= 1 << int(rng.integers(0, 8))
    path.write_bytes(bytes(data))
    try:
        state, key, conv = rundir.load_checkpoint(path, "ga", TinyState, "abc")
    except InputError as err:
        assert str(path) in one_line(err)
        return
    assert np.array_equal(state.population, STATE.population) and np.array_equal(key, KEY)
    assert np.array_equal(conv, CONV)
