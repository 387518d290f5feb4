"""Number tests and the text reader shared by the readers, the config checks and the figures
(one copy each)."""

from __future__ import annotations

import hashlib
import math
import os
from pathlib import Path

from jaxarrival.errors import InputError


def parses_as_float(text: str) -> bool:
    """Whether ``float(text)`` succeeds ('inf', 'nan' included)."""
    try:
        float(text)
    except (TypeError, ValueError):
        return False
    return True


def is_finite_number(value) -> bool:
    """Whether ``value`` converts to a finite float (strings of numbers included, bools excluded)."""
    if isinstance(value, bool):
        return False
    try:
        return math.isfinite(float(value))
    except (TypeError, ValueError, OverflowError):  # OverflowError: an int beyond a float's range
        return False


def read_text(path: Path, what: str) -> str:
    """A text file's content (UTF-8, a byte-order mark allowed), or one InputError line.

    Raises:
        InputError: unreadable or not UTF-8, naming ``what`` and the file.
    """
    try:
        return Path(path).read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as err:
        raise InputError(f"{what} {path}: damaged, not UTF-8 text (byte {err.start})") from None
    except OSError as err:
        raise InputError(f"{what} {path}: cannot read ({err.strerror or err})") from None


def file_sha256(path: str | os.PathLike, setting: str) -> str:
    """SHA-256 (hex) of a file's bytes, read in blocks.

    Raises:
        InputError: the file cannot be read, naming the setting.
    """
    h = hashlib.sha256()
    try:
        with open(path, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
    except OSError as err:
        raise InputError(f"{setting}: cannot read {path} ({err.strerror or err})") from None
    return h.hexdigest()
