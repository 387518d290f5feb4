"""Atomic files: a reader (or a killed run) never sees half a file.

Every file of a run directory is written through a hidden temporary file in the same folder
(``.<name>.<random>.tmp``), flushed and fsynced, given the mode ``open()`` would give it under the
umask, and renamed over the target. A write that fails (a full disk, a file-size limit, a read-only or
unwritable folder) removes its temporary file, leaves the target as it was, and raises an
:class:`OSError` that names the target (``filename``), not the temporary file: see
:func:`write_error_words` for the one line a command prints about it.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import tempfile
from pathlib import Path
from typing import Iterable, Iterator

WRITE_ERRNOS = {
    errno.ENOSPC: "no space left on device",
    errno.EDQUOT: "disk quota exceeded",
    errno.EFBIG: "file too large (a file-size limit)",
    errno.EROFS: "read-only file system",
    errno.EACCES: "permission denied",
    errno.EPERM: "operation not permitted",
}
"""The errors of a disk that cannot take a file (not a bug of the program): their words."""


def is_write_error(err: BaseException) -> bool:
    """Whether ``err`` says the disk or folder cannot take a file (:data:`WRITE_ERRNOS`)."""
    return isinstance(err, OSError) and err.errno in WRITE_ERRNOS


def write_error_words(err: OSError) -> str:
    """``"<reason> writing <file>"``: what a failed write says in a command's one line."""
    reason = WRITE_ERRNOS.get(err.errno) or (err.strerror or str(err)).lower()
    return f"{reason} writing {err.filename}" if err.filename else reason


def default_file_mode() -> int:
    """The mode ``open()`` would give a new file under the current umask (mkstemp gives 0o600)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return 0o666 & ~mask


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Write a file through a temporary file in the same folder and a rename: never half-written."""
    atomic_write_bytes(path, text.encode())


def atomic_write_bytes(path: str | os.PathLike, data: bytes | Iterable[bytes]) -> None:
    """:func:`atomic_write_text` for bytes (hidden ``.<name>.<random>.tmp``, fsync, rename);
    ``data`` may be an iterable of chunks, written as they come."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as err:
        raise OSError(err.errno, err.strerror, str(path)) from None
    try:
        with os.fdopen(fd, "wb") as f:
            for chunk in (data,) if isinstance(data, (bytes, bytearray, memoryview)) else data:
                f.write(chunk)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, default_file_mode())
        os.replace(tmp, path)
    except BaseException as err:
        with contextlib.suppress(OSError):  # a read-only folder may refuse even this
            os.unlink(tmp)
        if isinstance(err, OSError):
            # the target is what a reader knows; the error is about it, not .<name>.*.tmp
            raise OSError(err.errno, err.strerror, str(path)) from None
        raise


def atomic_write_json(path, data) -> None:
    """JSON (non-finite floats as Infinity / -Infinity, which Python's json reads back).

    The text is ``json.dumps(data, indent=1)`` and a newline, written as it is encoded: the
    report of millions of observers is never one string in memory (nor a list of its pieces).
    """
    atomic_write_bytes(path, _batched(json.JSONEncoder(indent=1).iterencode(data)))


def _batched(chunks: Iterable[str], size: int = 1 << 16) -> Iterator[bytes]:
    """The JSON encoder's pieces (a few characters each) joined into blocks, then the last newline."""
    block: list[str] = []
    for chunk in chunks:
        block.append(chunk)
        if len(block) == size:
            yield "".join(block).encode()
            block.clear()
    block.append("\n")
    yield "".join(block).encode()
