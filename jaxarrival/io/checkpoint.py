"""``checkpoint.npz``: the search state and the convergence rows, written after every chunk.

No pickle: the strategy state's fields as arrays (``state.<name>``), the carried key, the
convergence rows, the strategy's name, the format, a SHA-256 over every array and the digest of
the run config the checkpoint belongs to. A damaged, foreign or old checkpoint is refused in
one line naming the file. (Offered by :mod:`jaxarrival.io.rundir` beside the other run files.)
"""

from __future__ import annotations

import hashlib
import io
import json
import zipfile
from pathlib import Path

import numpy as np

from jaxarrival.errors import InputError
from jaxarrival.io.atomic import atomic_write_bytes
from jaxarrival.search.base import CONVERGENCE_COLUMNS


CHECKPOINT_FORMAT = 3
"""Version of the checkpoint layout (3: format 2 plus ``checksum``, a SHA-256 over every array's
name, dtype, shape and bytes, and ``config_sha256``, the digest of the run config it belongs to;
2: strategy state fields as ``state.<name>``, the carried key, the strategy's name; 1, before the
strategy interface, held the GA's fields bare). Other formats are refused in one line."""

def arrays_sha256(arrays: dict[str, np.ndarray]) -> str:
    """SHA-256 (hex) over each array's name, dtype, shape and bytes, in name order."""
    h = hashlib.sha256()
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(f"{name}|{a.dtype.str}|{a.shape}|".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def save_checkpoint(path: Path, strategy: str, state, key, conv: np.ndarray,
                    config_digest: str = "") -> None:
    """A search's carry (strategy state + key) and convergence rows as an .npz, atomically.

    No pickle: every entry is a plain array (the strategy's name, the digests unicode scalars).

    Args:
        config_digest: :func:`config_sha256` of the run config (config.json) the state belongs to.
    """
    arrays = {f"state.{name}": np.asarray(getattr(state, name)) for name in state._fields}
    arrays.update(key=np.asarray(key), convergence=np.asarray(conv, np.float64),
                  format=np.asarray(CHECKPOINT_FORMAT), strategy=np.asarray(strategy),
                  config_sha256=np.asarray(config_digest))
    arrays["checksum"] = np.asarray(arrays_sha256(arrays))
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    atomic_write_bytes(path, buf.getvalue())


def load_checkpoint(path: Path, strategy: str, state_type, config_digest: str | None = None):
    """Read and verify a checkpoint written by :func:`save_checkpoint` (``allow_pickle=False``).

    Args:
        path: the checkpoint.
        strategy: the strategy the config asks for.
        state_type: its state's NamedTuple.
        config_digest: :func:`config_sha256` of the run config; a checkpoint of another is refused.

    Returns:
        (state, key, convergence) as NumPy arrays (the driver places them on the devices).

    Raises:
        InputError: unreadable, cut short or damaged (checksum), of another format, strategy or
            run, or lacking a field: one line naming the file.
    """
    where = f"resume: {path}"
    try:
        with open(path, "rb") as fh:
            magic = fh.read(4)
    except FileNotFoundError:
        raise InputError(f"{where}: no such file") from None
    except OSError as err:
        raise InputError(f"{where}: cannot read ({err.strerror or err})") from None
    if magic != b"PK\x03\x04":
        raise InputError(f"{where}: damaged or not a checkpoint (not an .npz archive)")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {name: np.array(data[name]) for name in data.files}
    except FileNotFoundError:
        raise InputError(f"{where}: no such file") from None
    except Exception as err:  # noqa: BLE001  (zipfile, zlib, numpy format errors: all mean damage)
        message = " ".join(str(err).split()) or type(err).__name__
        raise InputError(f"{where}: damaged or not a checkpoint ({message})") from None
    try:
        fmt = int(arrays["format"]) if "format" in arrays else 1
    except (TypeError, ValueError):
        raise InputError(f"{where}: damaged or not a checkpoint (format {arrays['format']!r})") from None
    if fmt != CHECKPOINT_FORMAT:
        raise InputError(f"{where} is a checkpoint of format {fmt}, this version reads format "
                         f"{CHECKPOINT_FORMAT}: start the run afresh")
    names = ["checksum", "strategy", "key", "convergence", "config_sha256",
             *(f"state.{name}" for name in state_type._fields)]
    missing = [n for n in names if n not in arrays]
    if missing:
        raise InputError(f"{where}: damaged or not a checkpoint (no {missing[0]!r})")
    stored = arrays.pop("checksum")
    if stored.shape != () or stored.dtype.kind != "U" or str(stored) != arrays_sha256(arrays):
        raise InputError(f"{where}: damaged (its arrays do not match the checksum it was written with)")
    saved = str(arrays["strategy"])
    if saved != strategy:
        raise InputError(f"{where} holds a {saved} search, the config asks for {strategy}")
    if config_digest is not None and str(arrays["config_sha256"]) != config_digest:
        raise InputError(f"{where} belongs to another run (it was written for another config.json)")
    conv = arrays["convergence"]
    # a front run's rows (strategy "<name>+pareto") carry a 7th column, the hypervolume
    columns = len(CONVERGENCE_COLUMNS) + int(strategy.endswith("+pareto"))
    if conv.ndim != 2 or conv.shape[1] != columns or arrays["key"].shape != (2,):
        raise InputError(f"{where}: damaged or not a checkpoint (convergence {conv.shape}, key "
                         f"{arrays['key'].shape})")
    state = state_type(**{name: arrays[f"state.{name}"] for name in state_type._fields})
    return state, arrays["key"], conv
