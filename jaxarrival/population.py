"""Population models: maps, observer lists and rasters -> observers (x, y, residents).

Three sources of observers (MODEL.md section 10):

* a *map*: a text grid, one character per cell, first row northernmost, each symbol standing for a
  number of residents per cell; observers stand at the cell centres. The paper's three maps
  (``baseline``, ``case1``, ``case2``) ship as package data in ``jaxarrival/data/``.
* a *CSV* list of observers with the header ``x_m,y_m,residents`` (any column order), one observer
  per row, any irregular layout.
* a *raster*: a census population raster in map coordinates (a projected coordinate system in
  metres: easting, northing) with the runway threshold's position and the runway heading; each
  cell with residents becomes one observer at the cell centre, turned into the runway frame
  (:func:`runway_frame` gives the transform). Two formats:

  - ESRI ASCII grid (``.asc``), read by :func:`read_ascii_grid` in pure numpy, always available:
    the format is five or six header lines and rows of numbers, and every GIS exports it
    (``gdal_translate -of AAIGrid in.tif out.asc``).
  - GeoTIFF, read by :func:`read_geotiff` through rasterio, an optional extra
    (``pip install 'jaxarrival[raster]'``). rasterio installs cleanly from a manylinux wheel with
    GDAL and PROJ bundled (checked: rasterio 1.4.4 on CPython 3.11, no compiler, no system
    library), but the wheel is about 36 MB and brings packages nothing else here uses, while a
    TIFF reader of our own would have to handle compression, tiling and GeoKeys: exactly GDAL's
    job. So it is imported only when a GeoTIFF is read, and its absence is a one-line error that
    says how to install it or convert the file.

Everything is in the runway frame, in metres. Every bad input raises :class:`InputError` with a
one-line message that names the file (and line / column) or the setting and what is wrong.

The map must cover the optimiser's search box with a margin to spare, or the optimiser's best
answer is to fly round the edge of the map where nobody lives (MODEL.md section 10):
:func:`coverage_shortfall` measures it and :func:`warn_if_box_uncovered` warns. A raster's extent
is the runway-frame bounding box of its outer corners; for a heading that is not a multiple of
90 deg the raster is a turned rectangle inside that box, so the check cannot see a box corner that
falls outside the raster: choose a raster that reaches well beyond the search box.
"""

from __future__ import annotations

import csv
import dataclasses
import importlib.resources
import math
import os
import warnings
from collections.abc import Mapping
from typing import Any, NamedTuple

import numpy as np

from jaxarrival.errors import InputError

__all__ = [
    "BUILTIN_MAPS",
    "CSV_COLUMNS",
    "CoverageWarning",
    "PAPER_MAP_GEOMETRY",
    "Population",
    "builtin_map",
    "coverage_shortfall",
    "load_population",
    "read_ascii_grid",
    "read_csv",
    "read_geotiff",
    "read_map_file",
    "read_map_text",
    "read_raster",
    "runway_frame",
    "warn_if_box_uncovered",
]

BUILTIN_MAPS: tuple[str, ...] = ("baseline", "case1", "case2")
"""Names of the maps shipped in ``jaxarrival/data/<name>.txt`` (paper figures 3-5, rebuilt)."""

PAPER_MAP_GEOMETRY: dict[str, Any] = {
    "x_min_m": -80000.0,
    "y_max_m": 30000.0,
    "cell_dx_m": 2500.0,
    "cell_dy_m": 1250.0,
    "symbols": {".": 3000.0, "#": 6000.0, "o": 0.0},
}
"""Geometry of the built-in maps: 36 x 2.5 km by 48 x 1.25 km, x in [-80, 10] km, y in [-30, 30] km."""

CSV_COLUMNS: tuple[str, ...] = ("x_m", "y_m", "residents")
"""The header a CSV of observers must have (any order, no other columns)."""

_KINDS: tuple[str, ...] = ("builtin", "csv", "map", "raster")
_GEOMETRY_KEYS: tuple[str, ...] = ("x_min_m", "y_max_m", "cell_dx_m", "cell_dy_m", "symbols")
_RUNWAY_KEYS: tuple[str, ...] = ("threshold_x_m", "threshold_y_m", "runway_heading_deg")
_CONFIG_KEYS: frozenset[str] = frozenset(
    {"kind", "name", "path", "margin_m", *_GEOMETRY_KEYS, *_RUNWAY_KEYS}
)
_BOX_KEYS: tuple[str, ...] = ("x_min_m", "x_max_m", "y_min_m", "y_max_m")
_SIDES: tuple[str, ...] = ("west", "east", "south", "north")
_MISSING = "???"  # omegaconf's mark for a mandatory value nobody set
_SHORTFALL_TOL_M = 1e-6  # below this a shortfall is round-off, not a gap in the map


class CoverageWarning(UserWarning):
    """The population does not cover the search box with the configured margin (MODEL.md §10)."""


class Population(NamedTuple):
    """Observers in the runway frame and the residents each one stands for.

    Attributes:
        x_m: (N,) observer x in the runway frame, metres, float64.
        y_m: (N,) observer y in the runway frame, metres, float64.
        residents: (N,) residents per observer, >= 0, float64.
        extent_m: (x_min, x_max, y_min, y_max) of the area the population covers, metres: the
            outer cell edges for a map, the observers' bounding box for a CSV, the bounding box
            of the whole raster's outer corners in the runway frame for a raster.
        name: where it came from: the built-in map's name or the file path.
        grid_shape: (rows, cols) for a map, with the observers in row-major order, first row
            northernmost; None for a CSV and for a raster.
    """

    x_m: np.ndarray  # (N,) metres, float64
    y_m: np.ndarray  # (N,) metres, float64
    residents: np.ndarray  # (N,) >= 0, float64
    extent_m: tuple[float, float, float, float]  # (x_min, x_max, y_min, y_max), metres
    name: str
    grid_shape: tuple[int, int] | None  # (rows, cols) for maps, None for CSV and rasters


# --------------------------------------------------------------------------------------------
# Small validators


def _number(value: Any, setting: str) -> float:
    """``value`` as a finite float, or InputError naming ``setting``."""
    if isinstance(value, bool) or value is None:
        raise InputError(f"{setting}: expected a finite number, got {value!r}")
    try:
        result = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{setting}: expected a finite number, got {value!r}") from None
    if not math.isfinite(result):
        raise InputError(f"{setting}: expected a finite number, got {value!r}")
    return result


def _positive(value: Any, setting: str) -> float:
    result = _number(value, setting)
    if result <= 0.0:
        raise InputError(f"{setting}: cell size must be positive, got {value!r}")
    return result


def _symbol_table(symbols: Any) -> dict[str, float]:
    """Validated ``{character: residents per cell}``."""
    if not isinstance(symbols, Mapping) or len(symbols) == 0:
        raise InputError(
            f"symbols: expected a non-empty mapping of character -> residents per cell, got {symbols!r}"
        )
    table: dict[str, float] = {}
    for key, value in symbols.items():
        if not isinstance(key, str) or len(key) != 1 or key in "\r\n":
            raise InputError(f"symbols: key {key!r} must be a single character (not a line break)")
        residents = _number(value, f"symbols[{key!r}]")
        if residents < 0.0:
            raise InputError(f"symbols[{key!r}]: residents per cell must be >= 0, got {value!r}")
        table[key] = residents
    return table


def _check_total(residents: np.ndarray, where: str) -> None:
    if not float(np.sum(residents)) > 0.0:
        raise InputError(f"{where}: zero residents in total; the cost would be zero for every trajectory")


def _km(distance_m: float) -> str:
    """A distance for a message: '12.5 km', or metres when it would round to 0.0 km."""
    if abs(distance_m) >= 50.0 or distance_m == 0.0:
        return f"{distance_m / 1000.0:.1f} km"
    return f"{distance_m:.1f} m"


def _file_error(err: OSError, path: str | os.PathLike, what: str) -> InputError:
    """The one-line InputError for a file that cannot be opened."""
    shown = os.fspath(path)
    if isinstance(err, FileNotFoundError):
        return InputError(f"{what} file {shown!r} not found (looked for {os.path.abspath(shown)})")
    if isinstance(err, IsADirectoryError):
        return InputError(f"{what} file {shown!r} is a directory, not a file")
    return InputError(f"{what} file {shown!r} cannot be read ({err.strerror})")


def _read_text(path: str | os.PathLike, what: str) -> str:
    """The text of ``path`` (UTF-8, BOM allowed), or InputError naming the file."""
    shown = os.fspath(path)
    try:
        with open(path, encoding="utf-8-sig", newline="") as handle:
            return handle.read()
    except UnicodeDecodeError as err:
        raise InputError(f"{what} file {shown!r} is not UTF-8 text (byte {err.start})") from None
    except OSError as err:
        raise _file_error(err, path, what) from None


def _read_head(path: str | os.PathLike, what: str) -> bytes:
    """The first four bytes of ``path`` (to tell a TIFF by its signature), or InputError."""
    try:
        with open(path, "rb") as handle:
            return handle.read(4)
    except OSError as err:
        raise _file_error(err, path, what) from None


# --------------------------------------------------------------------------------------------
# Maps


def read_map_text(
    text: str,
    *,
    x_min_m: float,
    y_max_m: float,
    cell_dx_m: float,
    cell_dy_m: float,
    symbols: Mapping[str, float],
    name: str = "map",
) -> Population:
    """Observers at the cell centres of a text map (MODEL.md section 10).

    One character per cell; the first row is the northernmost (largest y), the first column the
    westernmost (smallest x). Trailing blank lines are ignored; every other row must have the
    same length. Every cell becomes an observer, empty cells included, so that
    ``residents.reshape(grid_shape)`` gives the map back.

    Args:
        text: the map, rows separated by line breaks (``\\n`` or ``\\r\\n``).
        x_min_m: x of the map's west edge, metres.
        y_max_m: y of the map's north edge, metres.
        cell_dx_m: cell width along x, metres, > 0.
        cell_dy_m: cell height along y, metres, > 0.
        symbols: residents per cell for each character, e.g. ``{".": 3000, "#": 6000, "o": 0}``.
        name: what to call the map in messages and in ``Population.name``.

    Returns:
        Population with N = rows * cols observers in row-major order: observer (i, j) at
        x = x_min_m + (j + 1/2) cell_dx_m, y = y_max_m - (i + 1/2) cell_dy_m;
        extent (x_min_m, x_min_m + cols cell_dx_m, y_max_m - rows cell_dy_m, y_max_m);
        grid_shape (rows, cols).

    Raises:
        InputError: empty map, ragged rows, a symbol not in ``symbols``, a non-positive or
            non-finite cell size, a bad origin or symbol table, or zero residents in total.
    """
    x_min = _number(x_min_m, "x_min_m")
    y_max = _number(y_max_m, "y_max_m")
    dx = _positive(cell_dx_m, "cell_dx_m")
    dy = _positive(cell_dy_m, "cell_dy_m")
    table = _symbol_table(symbols)

    lines = [line.rstrip("\r") for line in text.split("\n")]
    while lines and lines[-1].strip() == "":
        lines.pop()
    if not lines:
        raise InputError(f"{name}: empty map (no rows)")
    n_cols = len(lines[0])
    for i, line in enumerate(lines):
        if len(line) != n_cols:
            raise InputError(
                f"{name}: row {i + 1} has {len(line)} characters, expected {n_cols} (the length of row 1)"
            )
    known = ", ".join(repr(key) for key in table)
    values = np.empty((len(lines), n_cols), dtype=np.float64)
    for i, line in enumerate(lines):
        for j, char in enumerate(line):
            if char not in table:
                raise InputError(
                    f"{name}: row {i + 1}, column {j + 1}: unknown symbol {char!r} (known: {known})"
                )
            values[i, j] = table[char]

    n_rows = len(lines)
    x_centres = x_min + (np.arange(n_cols, dtype=np.float64) + 0.5) * dx
    y_centres = y_max - (np.arange(n_rows, dtype=np.float64) + 0.5) * dy
    x_grid, y_grid = np.meshgrid(x_centres, y_centres)  # (rows, cols) each, row-major
    residents = values.reshape(-1)
    _check_total(residents, name)
    return Population(
        x_m=x_grid.reshape(-1),
        y_m=y_grid.reshape(-1),
        residents=residents,
        extent_m=(x_min, x_min + n_cols * dx, y_max - n_rows * dy, y_max),
        name=name,
        grid_shape=(n_rows, n_cols),
    )


def read_map_file(
    path: str | os.PathLike,
    *,
    x_min_m: float,
    y_max_m: float,
    cell_dx_m: float,
    cell_dy_m: float,
    symbols: Mapping[str, float],
    name: str | None = None,
) -> Population:
    """Observers from a map text file; see :func:`read_map_text` for the format and arguments.

    Args:
        path: the map file (UTF-8 text); a relative path is taken from the working directory.
        x_min_m, y_max_m, cell_dx_m, cell_dy_m, symbols: as in :func:`read_map_text`.
        name: ``Population.name``; defaults to ``path`` as given.

    Returns:
        Population as from :func:`read_map_text`.

    Raises:
        InputError: missing or unreadable file, or any error of :func:`read_map_text`
            (messages start with the file path).
    """
    text = _read_text(path, "population map")
    return read_map_text(
        text,
        x_min_m=x_min_m,
        y_max_m=y_max_m,
        cell_dx_m=cell_dx_m,
        cell_dy_m=cell_dy_m,
        symbols=symbols,
        name=os.fspath(path) if name is None else name,
    )


def builtin_map(
    name: str,
    *,
    x_min_m: float = PAPER_MAP_GEOMETRY["x_min_m"],
    y_max_m: float = PAPER_MAP_GEOMETRY["y_max_m"],
    cell_dx_m: float = PAPER_MAP_GEOMETRY["cell_dx_m"],
    cell_dy_m: float = PAPER_MAP_GEOMETRY["cell_dy_m"],
    symbols: Mapping[str, float] | None = None,
) -> Population:
    """One of the paper's population maps, rebuilt (MODEL.md section 10, paper figures 3-5).

    Each holds 5 136 000 residents on 36 x 48 cells; ``baseline`` is uniform (3 000 a cell) apart
    from 16 empty cells round the runway, ``case1`` and ``case2`` cut an empty route through it.

    Args:
        name: one of :data:`BUILTIN_MAPS` (``baseline``, ``case1``, ``case2``).
        x_min_m, y_max_m, cell_dx_m, cell_dy_m, symbols: as in :func:`read_map_text`; the
            defaults (:data:`PAPER_MAP_GEOMETRY`) are the paper's.

    Returns:
        Population of 1 728 observers, grid_shape (48, 36), extent (-80, 10, -30, 30) km with
        the defaults; ``name`` is the map's name.

    Raises:
        InputError: unknown name, or a bad geometry / symbol table.
    """
    if name not in BUILTIN_MAPS:
        raise InputError(f"population.name: unknown population {name!r} (known: {', '.join(BUILTIN_MAPS)})")
    resource = importlib.resources.files("jaxarrival") / "data" / f"{name}.txt"
    text = resource.read_text(encoding="utf-8")
    return read_map_text(
        text,
        x_min_m=x_min_m,
        y_max_m=y_max_m,
        cell_dx_m=cell_dx_m,
        cell_dy_m=cell_dy_m,
        symbols=PAPER_MAP_GEOMETRY["symbols"] if symbols is None else symbols,
        name=name,
    )


# --------------------------------------------------------------------------------------------
# CSV


def read_csv(path: str | os.PathLike) -> Population:
    """Observers from a CSV file with the header ``x_m,y_m,residents``.

    The header must name exactly these three columns, each once, in any order. Each following
    row is one observer: x and y in the runway frame (metres) and its residents (>= 0, need not
    be whole). Blank lines are skipped; fields may have surrounding spaces; a UTF-8 BOM is fine.

    Args:
        path: the CSV file; a relative path is taken from the working directory.

    Returns:
        Population with one observer per row in file order; ``extent_m`` the observers'
        bounding box; ``name`` the path as given; ``grid_shape`` None.

    Raises:
        InputError: missing, unreadable or empty file; missing, duplicate or unknown header
            column; a row with the wrong number of fields; a non-numeric or non-finite field;
            negative residents; no observers; zero residents in total. The message names the
            file, and the line and column where there is one.
    """
    shown = os.fspath(path)
    text = _read_text(path, "population CSV")
    if text.strip() == "":
        raise InputError(f"{shown}: empty file (expected a header {','.join(CSV_COLUMNS)})")
    reader = csv.reader(text.splitlines())
    header: list[str] | None = None
    columns: dict[str, int] = {}
    rows: list[tuple[float, float, float]] = []
    for fields in reader:
        line = reader.line_num
        if not fields or all(field.strip() == "" for field in fields):
            continue
        if header is None:
            header = [field.strip() for field in fields]
            for index, column in enumerate(header):
                if column in columns:
                    raise InputError(f"{shown} line {line}: duplicate column {column!r} in the header")
                if column not in CSV_COLUMNS:
                    raise InputError(
                        f"{shown} line {line}: unknown column {column!r} in the header "
                        f"(expected exactly {', '.join(CSV_COLUMNS)})"
                    )
                columns[column] = index
            for column in CSV_COLUMNS:
                if column not in columns:
                    raise InputError(
                        f"{shown} line {line}: missing column {column!r} in the header "
                        f"(expected exactly {', '.join(CSV_COLUMNS)})"
                    )
            continue
        if len(fields) != len(header):
            raise InputError(
                f"{shown} line {line}: expected {len(header)} fields ({','.join(header)}), got {len(fields)}"
            )
        values = []
        for column in CSV_COLUMNS:
            field = fields[columns[column]].strip()
            try:
                value = float(field)
            except ValueError:
                raise InputError(f"{shown} line {line}, column {column}: {field!r} is not a number") from None
            if not math.isfinite(value):
                raise InputError(f"{shown} line {line}, column {column}: {field!r} is not finite")
            values.append(value)
        if values[2] < 0.0:
            raise InputError(f"{shown} line {line}, column residents: {values[2]!r} is negative")
        rows.append((values[0], values[1], values[2]))
    if not rows:
        raise InputError(f"{shown}: no observers (only a header)")
    data = np.asarray(rows, dtype=np.float64)  # (N, 3): x_m, y_m, residents
    x_m, y_m, residents = data[:, 0].copy(), data[:, 1].copy(), data[:, 2].copy()
    _check_total(residents, shown)
    return Population(
        x_m=x_m,
        y_m=y_m,
        residents=residents,
        extent_m=(float(x_m.min()), float(x_m.max()), float(y_m.min()), float(y_m.max())),
        name=shown,
        grid_shape=None,
    )


# --------------------------------------------------------------------------------------------
# Rasters

_ASC_KEYS: tuple[str, ...] = (
    "ncols", "nrows", "xllcorner", "xllcenter", "yllcorner", "yllcenter", "cellsize", "dx", "dy",
    "nodata_value",
)
_NOT_KEYS = frozenset({"nan", "inf", "infinity"})  # words a row of cells may start with
_TIFF_MAGIC: tuple[bytes, ...] = (b"II*\x00", b"MM\x00*", b"II+\x00", b"MM\x00+")  # TIFF, BigTIFF
_RUNWAY_HELP: dict[str, str] = {
    "threshold_x_m": "the threshold's easting in the raster's coordinates, metres",
    "threshold_y_m": "the threshold's northing in the raster's coordinates, metres",
    "runway_heading_deg": "the landing direction, degrees clockwise from grid north",
}


def _sin_cos_deg(angle_deg: float) -> tuple[float, float]:
    """sin and cos of an angle in degrees, exact at whole multiples of 90 deg.

    Exact there so that an axis-aligned raster lands exactly on the cell centres that a map file
    of the same cells gives (``math.cos(math.radians(90))`` is 6e-17, not 0).
    """
    quarters = angle_deg / 90.0
    if quarters == round(quarters):
        return ((0.0, 1.0), (1.0, 0.0), (0.0, -1.0), (-1.0, 0.0))[int(round(quarters)) % 4]
    radians = math.radians(angle_deg)
    return math.sin(radians), math.cos(radians)


def runway_frame(
    easting_m: Any,
    northing_m: Any,
    *,
    threshold_x_m: float,
    threshold_y_m: float,
    runway_heading_deg: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Map coordinates (easting, northing) -> the runway frame of MODEL.md section 1.

    The runway frame has its origin at the threshold, x along the runway in the landing
    direction (an arriving aircraft flies from x < 0 toward x = 0) and y to the left of it.
    With psi the landing heading and e = E - threshold_x_m, n = N - threshold_y_m::

        x =  e sin(psi) + n cos(psi)
        y = -e cos(psi) + n sin(psi)

    so the landing direction (sin psi, cos psi) in (east, north) goes to +x and its left,
    (-cos psi, sin psi), to +y. Landing east (psi = 90 deg) is a pure translation, x = e, y = n;
    landing north (0 deg) gives x = n, y = -e; landing west (270 deg) x = -e, y = -n.

    psi is measured from *grid* north, the raster's +northing axis. A true heading differs from it
    by the projection's meridian convergence (in UTM up to about 3 deg at a zone's edge), and the
    magnetic heading in a runway's name by the magnetic variation as well: 1 deg off turns a point
    50 km out by 870 m.

    Args:
        easting_m: (...) easting in a projected coordinate system, metres.
        northing_m: (...) northing in the same system, metres; broadcast against ``easting_m``.
        threshold_x_m: easting of the runway threshold, metres, same coordinate system.
        threshold_y_m: northing of the runway threshold, metres.
        runway_heading_deg: the runway's grid heading in the landing direction, degrees clockwise
            from grid north; any finite value (taken modulo 360).

    Returns:
        (x_m, y_m): (...) float64 arrays in the runway frame, metres.

    Raises:
        InputError: a threshold coordinate or the heading is not a finite number.
    """
    east0 = _number(threshold_x_m, "population.threshold_x_m")
    north0 = _number(threshold_y_m, "population.threshold_y_m")
    sin_psi, cos_psi = _sin_cos_deg(_number(runway_heading_deg, "population.runway_heading_deg"))
    e = np.asarray(easting_m, dtype=np.float64) - east0
    n = np.asarray(northing_m, dtype=np.float64) - north0
    return e * sin_psi + n * cos_psi, -e * cos_psi + n * sin_psi


def _raster_population(
    values: np.ndarray,
    nodata: np.ndarray,
    affine: tuple[float, float, float, float, float, float],
    frame: Mapping[str, float],
    name: str,
) -> Population:
    """Observers at the centres of the cells with residents, in the runway frame.

    Args:
        values: (rows, cols) residents per cell, float64, finite and >= 0 where not ``nodata``.
        nodata: (rows, cols) True for NODATA cells.
        affine: GDAL's geotransform in rasterio's order (a, b, c, d, e, f): the cell corner
            (col, row) lies at E = c + a col + b row, N = f + d col + e row, metres.
        frame: threshold_x_m, threshold_y_m, runway_heading_deg for :func:`runway_frame`.
        name: ``Population.name`` and the start of messages.
    """
    a, b, c, d, e, f = affine
    rows, cols = values.shape
    keep = ~nodata & (values > 0.0)
    if not keep.any():
        raise InputError(
            f"{name}: no residents in any cell (every cell is 0 or NODATA); "
            "the cost would be zero for every trajectory"
        )
    row, col = np.nonzero(keep)  # row-major, first row first
    centre_col, centre_row = col + 0.5, row + 0.5
    x_m, y_m = runway_frame(c + a * centre_col + b * centre_row, f + d * centre_col + e * centre_row, **frame)
    corner_col = np.array([0.0, cols, 0.0, cols])
    corner_row = np.array([0.0, 0.0, rows, rows])
    corner_x, corner_y = runway_frame(
        c + a * corner_col + b * corner_row, f + d * corner_col + e * corner_row, **frame
    )
    residents = values[keep]
    return Population(
        x_m=x_m,
        y_m=y_m,
        residents=residents,
        extent_m=(
            float(corner_x.min()), float(corner_x.max()), float(corner_y.min()), float(corner_y.max())
        ),
        name=name,
        grid_shape=None,
    )


def _runway_settings(threshold_x_m: Any, threshold_y_m: Any, runway_heading_deg: Any) -> dict[str, float]:
    """The three runway settings as finite floats (checked before any file is read)."""
    return {
        key: _number(value, f"population.{key}")
        for key, value in zip(_RUNWAY_KEYS, (threshold_x_m, threshold_y_m, runway_heading_deg))
    }


def read_ascii_grid(
    path: str | os.PathLike,
    *,
    threshold_x_m: float,
    threshold_y_m: float,
    runway_heading_deg: float,
    name: str | None = None,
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
    frame = _runway_settings(threshold_x_m, threshold_y_m, runway_heading_deg)
    shown = os.fspath(path) if name is None else name
    text = _read_text(path, "population raster")

    header: dict[str, tuple[str, str, int]] = {}  # lower-case key -> (key as written, value, line)
    rows: list[tuple[int, list[str]]] = []  # (line number, values) per row of cells
    for number, line in enumerate(text.splitlines(), start=1):
        fields = line.split()
        if not fields:
            continue
        word = fields[0]
        if not rows and word[0].isalpha() and word.lower() not in _NOT_KEYS:
            key = word.lower()
            if key not in _ASC_KEYS:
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
        rows.append((number, fields))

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
    values = np.empty((n_rows, n_cols), dtype=np.float64)
    for i, (number, fields) in enumerate(rows):
        if len(fields) != n_cols:
            raise InputError(f"{shown} line {number}: {len(fields)} values, but ncols is {n_cols}")
        try:
            values[i] = np.asarray(fields, dtype=np.float64)
        except ValueError:
            j = next(j for j, field in enumerate(fields) if not _is_number(field))
            raise InputError(
                f"{shown} line {number}, column {j + 1}: {fields[j]!r} is not a number"
            ) from None

    def first(mask: np.ndarray) -> tuple[str, str]:
        i, j = (int(k) for k in np.argwhere(mask)[0])
        return f"{shown} line {rows[i][0]}, column {j + 1}", rows[i][1][j]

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
    return _raster_population(values, nodata, affine, frame, shown)


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def read_geotiff(
    path: str | os.PathLike,
    *,
    threshold_x_m: float,
    threshold_y_m: float,
    runway_heading_deg: float,
    band: int = 1,
    name: str | None = None,
) -> Population:
    """Observers from a population raster in GeoTIFF format, through rasterio (optional extra).

    Needs ``pip install 'jaxarrival[raster]'`` (rasterio, imported here only). The band holds
    residents per cell (a count, not a density); the geotransform places the cells (a rotated
    or sheared geotransform is followed too); the band's nodata value, if any, marks cells
    without data. A coordinate system in degrees or in units other than metres is refused; a
    file without one is taken to be in metres. Cells become observers exactly as in
    :func:`read_ascii_grid`.

    Args:
        path: the GeoTIFF; a relative path is taken from the working directory.
        threshold_x_m, threshold_y_m, runway_heading_deg: as in :func:`read_ascii_grid`.
        band: which band holds the residents, from 1.
        name: ``Population.name``; defaults to ``path`` as given.

    Returns:
        Population as from :func:`read_ascii_grid` (cells in row-major order of the file).

    Raises:
        InputError: a threshold or heading that is not finite; missing file; rasterio not
            installed; a file rasterio cannot read; no such band; a coordinate system not in
            metres; a cell that is NaN (unless nodata is NaN), infinite or negative and not
            nodata; no residents in any cell.
    """
    frame = _runway_settings(threshold_x_m, threshold_y_m, runway_heading_deg)
    shown = os.fspath(path) if name is None else name
    _read_head(path, "population raster")
    if isinstance(band, bool) or not isinstance(band, int) or band < 1:
        raise InputError(f"{shown}: band must be a whole number >= 1, got {band!r}")
    try:
        import rasterio
        import rasterio.errors
    except ImportError:
        raise InputError(
            f"{shown}: reading a GeoTIFF needs rasterio, which is not installed "
            "(pip install 'jaxarrival[raster]'), or convert it: gdal_translate -of AAIGrid IN.tif OUT.asc"
        ) from None
    try:
        with rasterio.open(path) as dataset:
            if band > dataset.count:
                raise InputError(f"{shown}: band {band} asked for, but the file has {dataset.count}")
            native = dataset.read(band)  # (rows, cols), the band's own dtype
            nodata_value = dataset.nodatavals[band - 1]
            affine = tuple(float(v) for v in tuple(dataset.transform)[:6])
            crs = dataset.crs
    except rasterio.errors.RasterioError as err:
        message = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise InputError(f"{shown}: not a raster rasterio can read ({message})") from None
    if crs is not None:
        if crs.is_geographic:
            raise InputError(
                f"{shown}: coordinates are in degrees ({crs.to_string()}); "
                "reproject the raster to a projected coordinate system in metres (e.g. the local UTM zone)"
            )
        try:
            unit, factor = crs.linear_units_factor
        except rasterio.errors.CRSError:
            unit, factor = "unknown units", None
        if factor is None or abs(float(factor) - 1.0) > 1e-12:
            raise InputError(
                f"{shown}: coordinates are in {unit} ({crs.to_string()}), not metres; reproject the raster"
            )
    values = native.astype(np.float64)
    if nodata_value is None:
        nodata = np.zeros(values.shape, dtype=bool)
    elif math.isnan(nodata_value):
        nodata = np.isnan(values)
    else:  # compared in the band's dtype: a float32 nodata is not the float64 of its text
        nodata = native == np.asarray(nodata_value).astype(native.dtype)

    def first(mask: np.ndarray) -> str:
        i, j = (int(k) for k in np.argwhere(mask)[0])
        return f"{shown} band {band}, row {i + 1}, column {j + 1}: {float(values[i, j])!r}"

    if np.isnan(values).any() and not (nodata_value is not None and math.isnan(nodata_value)):
        raise InputError(f"{first(np.isnan(values))} is NaN (mark cells without data with the band's nodata)")
    if np.isinf(values).any():
        raise InputError(f"{first(np.isinf(values))} is not finite")
    negative = (values < 0.0) & ~nodata
    if negative.any():
        raise InputError(f"{first(negative)} residents are negative (nodata is {nodata_value!r})")
    return _raster_population(values, nodata, affine, frame, shown)


def read_raster(
    path: str | os.PathLike,
    *,
    threshold_x_m: float,
    threshold_y_m: float,
    runway_heading_deg: float,
    name: str | None = None,
) -> Population:
    """Observers from a population raster: a GeoTIFF or an ESRI ASCII grid, told by content.

    A file that starts with a TIFF signature (``II*\\0``, ``MM\\0*`` or BigTIFF's) goes to
    :func:`read_geotiff`, any other to :func:`read_ascii_grid`; the file name does not matter.

    Args:
        path, threshold_x_m, threshold_y_m, runway_heading_deg, name: as in
            :func:`read_ascii_grid`.

    Returns:
        Population as from the reader.

    Raises:
        InputError: as the reader.
    """
    frame = _runway_settings(threshold_x_m, threshold_y_m, runway_heading_deg)
    reader = read_geotiff if _read_head(path, "population raster") in _TIFF_MAGIC else read_ascii_grid
    return reader(path, **frame, name=name)


# --------------------------------------------------------------------------------------------
# Configuration


def _as_plain_mapping(cfg: Any) -> dict[str, Any]:
    """A plain dict of the config, omegaconf nodes and dataclasses included (``???`` kept)."""
    if type(cfg).__module__.startswith("omegaconf"):
        from omegaconf import OmegaConf  # only when handed an omegaconf node

        cfg = OmegaConf.to_container(cfg, resolve=True, throw_on_missing=False)
    elif dataclasses.is_dataclass(cfg) and not isinstance(cfg, type):
        cfg = dataclasses.asdict(cfg)
    if not isinstance(cfg, Mapping):
        raise InputError(f"population: expected a mapping of settings, got {type(cfg).__name__}")
    return dict(cfg)


def _unset(value: Any) -> bool:
    return value is None or value == _MISSING


def load_population(cfg: Any) -> Population:
    """The population a ``conf/population/*.yaml`` config asks for.

    Keys: ``kind`` (``builtin``, ``csv``, ``map`` or ``raster``); ``name`` (built-in map name);
    ``path`` (the file for ``csv``, ``map`` and ``raster``); ``x_min_m``, ``y_max_m``,
    ``cell_dx_m``, ``cell_dy_m``, ``symbols`` (map geometry: required for ``map``, the paper's by
    default for ``builtin``, ignored for ``csv`` and ``raster``); ``threshold_x_m``,
    ``threshold_y_m``, ``runway_heading_deg`` (required for ``raster``, see :func:`read_raster`;
    an error for any other kind); ``margin_m`` (used by :func:`warn_if_box_uncovered`, ignored
    here). A relative path is taken from the current working directory; the caller handles
    Hydra's.

    Args:
        cfg: a mapping, an omegaconf DictConfig or a dataclass instance with those keys.

    Returns:
        The Population.

    Raises:
        InputError: an unknown key or kind, a missing setting, a path given for a built-in map,
            or any error of the reader.
    """
    settings = _as_plain_mapping(cfg)
    unknown = sorted(str(key) for key in settings if key not in _CONFIG_KEYS)
    if unknown:
        raise InputError(
            f"population.{unknown[0]}: unknown setting (known: {', '.join(sorted(_CONFIG_KEYS))})"
        )
    kind = settings.get("kind")
    if kind not in _KINDS:
        raise InputError(f"population.kind: unknown kind {kind!r} (known: {', '.join(_KINDS)})")
    path = settings.get("path")
    geometry = {key: settings[key] for key in _GEOMETRY_KEYS if not _unset(settings.get(key))}
    runway = {key: settings[key] for key in _RUNWAY_KEYS if not _unset(settings.get(key))}
    if kind != "raster" and runway:
        key = next(iter(runway))
        raise InputError(
            f"population.{key}: {runway[key]!r} is set but population.kind is {kind!r}; "
            "only kind 'raster' uses it"
        )

    if kind == "builtin":
        if not _unset(path):
            raise InputError(
                f"population.path: {path!r} is set but population.kind is 'builtin'; "
                "use population=file (a CSV) or population=map (a map text file)"
            )
        name = settings.get("name")
        if _unset(name):
            raise InputError(
                f"population.name: required for kind 'builtin' (known: {', '.join(BUILTIN_MAPS)})"
            )
        return builtin_map(str(name), **geometry)

    if _unset(path):
        raise InputError(f"population.path: required for kind {kind!r} (set population.path=FILE)")
    if kind == "csv":
        return read_csv(str(path))
    if kind == "raster":
        missing = [key for key in _RUNWAY_KEYS if key not in runway]
        if missing:
            raise InputError(
                f"population.{missing[0]}: required for kind 'raster' ({_RUNWAY_HELP[missing[0]]})"
            )
        return read_raster(str(path), **runway)
    missing = [key for key in _GEOMETRY_KEYS if key not in geometry]
    if missing:
        raise InputError(f"population.{missing[0]}: required for kind 'map'")
    return read_map_file(str(path), **geometry)


# --------------------------------------------------------------------------------------------
# Coverage of the search box


def coverage_shortfall(pop: Population, box: Mapping[str, float], margin_m: float) -> dict[str, float]:
    """How far the search box reaches beyond the population's extent shrunk by a margin.

    MODEL.md section 10: on a map that does not cover the box with room to spare, the
    optimiser flies round the edge of the map, where nobody lives.

    Args:
        pop: the population; its ``extent_m`` is used.
        box: the search box in metres, keys ``x_min_m``, ``x_max_m``, ``y_min_m``, ``y_max_m``
            (other keys, e.g. ``h_min_m``, are ignored).
        margin_m: room to spare on every side, metres, >= 0.

    Returns:
        ``{side: metres}`` for each side (``west``, ``east``, ``south``, ``north``, in that
        order) where the box reaches beyond ``extent`` shrunk by ``margin_m``; sides with no
        shortfall (or one below 1e-6 m, round-off) are left out, so ``{}`` means covered.

    Raises:
        InputError: a missing or non-finite box bound, min above max, or a negative margin.
    """
    margin = _number(margin_m, "population.margin_m")
    if margin < 0.0:
        raise InputError(f"population.margin_m: must be >= 0, got {margin_m!r}")
    if not isinstance(box, Mapping):
        raise InputError(f"box: expected a mapping with {', '.join(_BOX_KEYS)}, got {type(box).__name__}")
    bounds = {}
    for key in _BOX_KEYS:
        if key not in box:
            raise InputError(f"box.{key}: missing (need {', '.join(_BOX_KEYS)})")
        bounds[key] = _number(box[key], f"box.{key}")
    for axis in ("x", "y"):
        if bounds[f"{axis}_min_m"] > bounds[f"{axis}_max_m"]:
            raise InputError(
                f"box.{axis}_min_m: {bounds[f'{axis}_min_m']!r} is above "
                f"box.{axis}_max_m {bounds[f'{axis}_max_m']!r}"
            )
    x_min, x_max, y_min, y_max = pop.extent_m
    reach = {
        "west": (x_min + margin) - bounds["x_min_m"],
        "east": bounds["x_max_m"] - (x_max - margin),
        "south": (y_min + margin) - bounds["y_min_m"],
        "north": bounds["y_max_m"] - (y_max - margin),
    }
    return {side: float(reach[side]) for side in _SIDES if reach[side] > _SHORTFALL_TOL_M}


def warn_if_box_uncovered(pop: Population, box: Mapping[str, float], margin_m: float) -> None:
    """Warn (:class:`CoverageWarning`), one warning per side, where the box is not covered.

    Args:
        pop: the population.
        box: the search box, as in :func:`coverage_shortfall`.
        margin_m: room to spare on every side, metres.

    Raises:
        InputError: as :func:`coverage_shortfall`.
    """
    for side, distance_m in coverage_shortfall(pop, box, margin_m).items():
        warnings.warn(
            f"population {pop.name!r} does not cover the search box "
            f"with the {_km(float(margin_m))} margin: "
            f"the box reaches {_km(distance_m)} beyond it on the {side} side; "
            "the optimiser may route round the edge of the map (MODEL.md section 10)",
            CoverageWarning,
            stacklevel=2,
        )
