"""Size limits on the input files: a file too big is refused in one line before it is read.

The limits are the ``limits`` settings of ``conf/config.yaml`` and ``conf/evaluate.yaml``
(:class:`jaxarrival.config.schemas.LimitsCfg`); library code takes them as one frozen
:class:`Limits`, passed to each reader that uses them. The defaults let every shipped example
and paper case through with orders of magnitude to spare (a paper map has 1 728 cells) and keep
the largest accepted input within a few gigabytes of memory.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

from jaxarrival.errors import InputError

MAX_INPUT_FILE_MB = 1024
"""Default of ``limits.max_input_file_mb``: the largest text input read whole, MiB."""
MAX_OBSERVERS = 10_000_000
"""Default of ``limits.max_observers``: the most observers a population may have."""
MAX_RASTER_CELLS = 50_000_000
"""Default of ``limits.max_raster_cells``: the most cells (rows x columns) of a raster."""

MIB = 2 ** 20


@dataclass(frozen=True)
class Limits:
    """The size limits of the inputs (``limits`` in the config; defaults documented there).

    Attributes:
        max_input_file_mb: the largest population CSV, latitude/longitude CSV, ESRI ASCII grid,
            character map or trajectory file, MiB (each is read whole). A GeoTIFF is not read
            whole (its header is checked against ``max_raster_cells``), nor a runways.csv
            (streamed a line at a time).
        max_observers: the most observers a population read from a file may have (a CSV's
            rows, a character map's cells, a raster's cells with residents).
        max_raster_cells: the most cells (rows x columns) a raster's header may declare.
    """

    max_input_file_mb: float = MAX_INPUT_FILE_MB
    max_observers: int = MAX_OBSERVERS
    max_raster_cells: int = MAX_RASTER_CELLS

    @classmethod
    def from_config(cls, cfg) -> "Limits":
        """The limits of a ``limits`` config section (any object with the three attributes)."""
        return cls(max_input_file_mb=float(cfg.max_input_file_mb), max_observers=int(cfg.max_observers),
                   max_raster_cells=int(cfg.max_raster_cells))


_SETTABLE = 2**63 - 1  # the largest limit a setting can hold (a 64-bit integer)


def _count(n: float) -> str:
    """A count for a message: '3000000' below 10^7, else '1e+10' (an integer too large for a
    float: its number of digits)."""
    if n < 1e7:
        return f"{int(n)}"
    try:
        return f"{float(n):.3g}"
    except OverflowError:
        return f"a {len(str(int(n)))}-digit number"


def raise_hint(setting: str, found: float) -> str:
    """The ``(raise it: limits.X=...)`` tail of a refusal, with a value that would let it through
    (none can, past a 64-bit integer: then the size is no real file's)."""
    if found > _SETTABLE:
        return "(no limit can be set that high: the file's header is wrong)"
    return f"(raise it: limits.{setting}={int(found)})"


def check_file_size(path: str | os.PathLike, what: str, limits: Limits) -> None:
    """Refuse a file bigger than ``limits.max_input_file_mb`` before anything reads it.

    A file that cannot be stat'ed (missing, no permission) is left to the reader, which says
    what is wrong with it in its own words.

    Raises:
        InputError: ``<what> <path>: 1500.0 MiB, more than limits.max_input_file_mb = 1024 MiB
            (raise it: limits.max_input_file_mb=1501)``.
    """
    try:
        size = os.stat(path).st_size
    except (OSError, ValueError):
        return
    if size > limits.max_input_file_mb * MIB:
        need = -(-size // MIB)
        found = f"{size / MIB:.1f} MiB" if size >= MIB else f"{size} bytes"
        raise InputError(f"{what} {os.fspath(path)}: {found}, more than limits.max_input_file_mb "
                         f"= {limits.max_input_file_mb:g} MiB {raise_hint('max_input_file_mb', need)}")


def check_observers(count: int, where: str, limits: Limits) -> None:
    """Refuse a population of more than ``limits.max_observers`` observers.

    Args:
        count: the observers found.
        where: the file, as messages name it.

    Raises:
        InputError: ``<where>: 10000001 observers, more than limits.max_observers = 10000000
            (raise it: limits.max_observers=...)``.
    """
    if count > limits.max_observers:
        raise InputError(f"{where}: {count} observers, more than limits.max_observers = "
                         f"{limits.max_observers} {raise_hint('max_observers', count)}")


def check_raster_cells(rows: int, cols: int, where: str, limits: Limits) -> None:
    """Refuse a raster of more than ``limits.max_raster_cells`` cells, from its header alone.

    Raises:
        InputError: ``<where>: 100000 x 100000 = 1e+10 cells, more than limits.max_raster_cells
            = 5e+07 (raise it: limits.max_raster_cells=10000000000)``.
    """
    cells = int(rows) * int(cols)
    if cells > limits.max_raster_cells:
        raise InputError(f"{where}: {_count(rows)} x {_count(cols)} = {_count(cells)} cells, more than "
                         f"limits.max_raster_cells = {_count(limits.max_raster_cells)} "
                         f"{raise_hint('max_raster_cells', cells)}")
