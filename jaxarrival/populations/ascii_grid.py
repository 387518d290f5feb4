"""ESRI ASCII grids (``.asc``) of residents per cell, read in pure numpy."""

from __future__ import annotations

import math
import os

import numpy as np

from jaxarrival.errors import InputError
from jaxarrival.limits import Limits, check_file_size, check_raster_cells
from jaxarrival.parsing import parses_as_float
from jaxarrival.populations.base import ASC_KEYS, Population, read_text
from jaxarrival.populations.placement import raster_population, runway_settings

_NOT_KEYS = frozenset({"nan", "inf", "infinity"})  # words a row of cells may start with


def read_ascii_grid(
    path: str | os.PathLike,
    *,
    threshold_x_m: float,
    threshold_y_m: float,
    runway_heading_deg: float,
    name: str | None = None,
    limits: Limits = Limits(),
) -> Population:
    """Observers from a population raster in ESRI ASCII grid format (``.asc``), pure numpy.

    The header is one ``key value`` line per key, keys in any order and any letter case:
    ``ncols``, ``nrows`` (whole numbers >= 1); ``xllcorner`` or ``xllcenter`` and ``yllcorner``
    or ``yllcenter`` (the lower-left cell's outer corner or its centre, metres); ``cellsize``,
    or ``dx`` and ``dy`` for rectangular cells (metres, > 0); optionally ``NODATA_value``
    (``nan`` allowed). Then ``nrows`` lines of ``ncols`` numbers each, the first line the
    northernmost row, the first number of a line the westernmost cell; blank lines are skipped.
    Each value is the number of residents in the cell (a count, not a density: multiply a
    density by the cell area first). Coordinates must be a projected system in metres (the
    ``.prj`` beside the file is not read).

    Every cell with residents becomes one observer at its centre, turned into the runway frame by
    :func:`runway_frame`; NODATA and zero cells are dropped. Evaluation cost grows with the number
    of observers, so aggregate a fine census grid (100 m) to the resolution the noise needs first.

    Args:
        path: the ``.asc`` file (UTF-8 or ASCII text); a relative path is taken from the working
            directory.
        threshold_x_m: easting of the runway threshold in the raster's coordinates, metres.
        threshold_y_m: northing of the runway threshold, metres.
        runway_heading_deg: grid heading of the landing direction, degrees clockwise from grid
            north (see :func:`runway_frame`).
        name: ``Population.name``; defaults to ``path`` as given.
        limits: a file over ``limits.max_input_file_mb`` is refused before it is read, a header
            of more than ``limits.max_raster_cells`` cells before its cells are.

    Returns:
        Population with one observer per cell with residents > 0, in row-major order (first row
        northernmost); ``extent_m`` the bounding box, in the runway frame, of the whole raster's
        four outer corners (NODATA and empty cells included, as a map's extent includes its
        empty cells); ``grid_shape`` None, since the observers are not a full row-major grid of
        the runway frame. With a heading that is not a multiple of 90 deg that box is larger
        than the raster, so :func:`coverage_shortfall` can miss a search-box corner the raster
        does not reach.

    Raises:
        InputError: a threshold or heading that is not finite; missing or unreadable file;
            unknown, duplicate, missing or conflicting header key; a non-numeric, non-finite or
            out-of-range header value (``cellsize <= 0``, ``nrows < 1``); the wrong number of
            rows or of values in a row; a cell that is not a number, NaN (unless NODATA is NaN),
            infinite, or negative and not NODATA; no residents in any cell. The message names
            the file, and the line (and column) where there is one.
    """
    frame = runway_settings(threshold_x_m, threshold_y_m, runway_heading_deg)
    shown = os.fspath(path) if name is None else name
    values, nodata, affine = parse_ascii_grid(path, shown, limits)
    return raster_population(values, nodata, affine, frame, shown, limits=limits)


def _declared_cells(header: dict, shown: str, limits: Limits) -> None:
    """Refuse a header whose ncols x nrows is over ``limits.max_raster_cells`` (values that are
    not whole numbers are left to the header checks)."""
    try:
        n_cols, n_rows = (int(header[key][1]) for key in ("ncols", "nrows"))
    except (KeyError, ValueError):
        return
    check_raster_cells(n_rows, n_cols, shown, limits)


def parse_ascii_grid(path: str | os.PathLike, shown: str, limits: Limits = Limits()):
    """The cells of an ESRI ASCII grid (format and errors as :func:`read_ascii_grid`).

    Returns:
        (values (rows, cols) float64, nodata (rows, cols) bool, affine (a, b, c, d, e, f) in
        rasterio's order).
    """
    check_file_size(path, "population raster", limits)
    text = read_text(path, "population raster")

    header: dict[str, tuple[str, str, int]] = {}  # lower-case key -> (key as written, value, line)
    # (line number, line) per row of cells: the line, not its values (a str each, 60 bytes a cell)
    rows: list[tuple[int, str]] = []
    for number, line in enumerate(text.splitlines(), start=1):
        fields = line.split()
        if not fields:
            continue
        word = fields[0]
        if not rows and word[0].isalpha() and word.lower() not in _NOT_KEYS:
            key = word.lower()
            if key not in ASC_KEYS:
                raise InputError(
                    f"{shown} line {number}: unknown header key {word!r} "
                    "(known: ncols, nrows, xllcorner|xllcenter, yllcorner|yllcenter, cellsize|dx+dy, "
                    "NODATA_value)"
                )
            if len(fields) != 2:
                raise InputError(f"{shown} line {number}: header line {line.strip()!r} must be 'key value'")
            if key in header:
                raise InputError(
                    f"{shown} line {number}: duplicate header key {word!r} (already on line {header[key][2]})"
                )
            header[key] = (word, fields[1], number)
            continue
        if not rows:  # the header is complete: its size, before any cell is kept
            _declared_cells(header, shown, limits)
        rows.append((number, line))

    def given(key: str) -> bool:
        return key in header

    def whole(key: str) -> int:
        if not given(key):
            raise InputError(f"{shown}: missing header key {key!r}")
        word, value, number = header[key]
        try:
            result = int(value)
        except ValueError:
            raise InputError(f"{shown} line {number}: {word} {value!r} is not a whole number") from None
        if result < 1:
            raise InputError(f"{shown} line {number}: {word} must be at least 1, got {value!r}")
        return result

    def real(key: str, *, positive: bool = False, nan_ok: bool = False) -> float:
        word, value, number = header[key]
        try:
            result = float(value)
        except ValueError:
            raise InputError(f"{shown} line {number}: {word} {value!r} is not a number") from None
        if not (math.isfinite(result) or (nan_ok and math.isnan(result))):
            raise InputError(f"{shown} line {number}: {word} {value!r} is not finite")
        if positive and not result > 0.0:
            raise InputError(f"{shown} line {number}: {word} must be positive, got {value!r}")
        return result

    def one_of(corner: str, centre: str) -> str:
        if given(corner) and given(centre):
            raise InputError(
                f"{shown} line {header[centre][2]}: both {header[corner][0]} (line {header[corner][2]}) "
                f"and {header[centre][0]} given; keep one"
            )
        if not (given(corner) or given(centre)):
            raise InputError(f"{shown}: missing header key {corner!r} (or {centre!r})")
        return corner if given(corner) else centre

    n_cols, n_rows = whole("ncols"), whole("nrows")
    check_raster_cells(n_rows, n_cols, shown, limits)  # a header without cells
    x_key, y_key = one_of("xllcorner", "xllcenter"), one_of("yllcorner", "yllcenter")
    if given("cellsize"):
        for key in ("dx", "dy"):
            if given(key):
                raise InputError(
                    f"{shown} line {header[key][2]}: both {header['cellsize'][0]} "
                    f"(line {header['cellsize'][2]}) and {header[key][0]} given; keep one"
                )
        dx = dy = real("cellsize", positive=True)
    else:
        if not (given("dx") or given("dy")):
            raise InputError(f"{shown}: missing header key 'cellsize' (or 'dx' and 'dy')")
        for key in ("dx", "dy"):
            if not given(key):
                raise InputError(f"{shown}: missing header key {key!r} (dx and dy go together)")
        dx, dy = real("dx", positive=True), real("dy", positive=True)
    x_west = real(x_key) - (0.5 * dx if x_key == "xllcenter" else 0.0)
    y_south = real(y_key) - (0.5 * dy if y_key == "yllcenter" else 0.0)
    nodata_value = real("nodata_value", nan_ok=True) if given("nodata_value") else None

    if len(rows) > n_rows:
        raise InputError(f"{shown} line {rows[n_rows][0]}: row {n_rows + 1} of cells, but nrows is {n_rows}")
    if len(rows) < n_rows:
        raise InputError(f"{shown}: only {len(rows)} rows of cells, but nrows is {n_rows}")
    for number, line in rows:  # before the array is made: its size is the header's claim
        fields = line.split()
        if len(fields) != n_cols:
            raise InputError(f"{shown} line {number}: {len(fields)} values, but ncols is {n_cols}")
    values = np.empty((n_rows, n_cols), dtype=np.float64)
    for i, (number, line) in enumerate(rows):
        fields = line.split()
        try:
            values[i] = np.asarray(fields, dtype=np.float64)
        except ValueError:
            j = next(j for j, field in enumerate(fields) if not parses_as_float(field))
            raise InputError(
                f"{shown} line {number}, column {j + 1}: {fields[j]!r} is not a number"
            ) from None

    def first(mask: np.ndarray) -> tuple[str, str]:
        i, j = (int(k) for k in np.argwhere(mask)[0])
        return f"{shown} line {rows[i][0]}, column {j + 1}", rows[i][1].split()[j]

    nan_is_nodata = nodata_value is not None and math.isnan(nodata_value)
    if nan_is_nodata:
        nodata = np.isnan(values)
    elif nodata_value is not None:
        nodata = values == nodata_value
    else:
        nodata = np.zeros(values.shape, dtype=bool)
    if np.isnan(values).any() and not nan_is_nodata:
        where, field = first(np.isnan(values))
        raise InputError(f"{where}: {field!r} is NaN (mark cells without data with NODATA_value)")
    if np.isinf(values).any():
        where, field = first(np.isinf(values))
        raise InputError(f"{where}: {field!r} is not finite")
    negative = (values < 0.0) & ~nodata
    if negative.any():
        where, field = first(negative)
        marker = (
            f"NODATA_value is {header['nodata_value'][1]}" if given("nodata_value") else "no NODATA_value"
        )
        raise InputError(f"{where}: residents {field!r} is negative ({marker})")
    affine = (dx, 0.0, x_west, 0.0, -dy, y_south + n_rows * dy)
    return values, nodata, affine
