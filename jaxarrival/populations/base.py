"""The population type and the small validators and file helpers every reader shares."""

from __future__ import annotations

import csv
import math
import os
import re
from typing import Any, NamedTuple

import numpy as np

from jaxarrival.errors import InputError

MISSING = "???"  # omegaconf's mark for a mandatory value nobody set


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
        footprint_m: (M, 2) closed ring (first point repeated last) of x, y in the runway frame,
            metres: where the data ends (a raster's outline, densified where it was reprojected;
            a latitude/longitude CSV's bounding box in degrees); None: the ``extent_m`` rectangle.
    """

    x_m: np.ndarray  # (N,) metres, float64
    y_m: np.ndarray  # (N,) metres, float64
    residents: np.ndarray  # (N,) >= 0, float64
    extent_m: tuple[float, float, float, float]  # (x_min, x_max, y_min, y_max), metres
    name: str
    grid_shape: tuple[int, int] | None  # (rows, cols) for maps, None for CSV and rasters
    footprint_m: np.ndarray | None = None  # (M, 2) closed ring, metres; None: extent_m


# --------------------------------------------------------------------------------------------
# Small validators


def finite_number(value: Any, setting: str) -> float:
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


def positive(value: Any, setting: str) -> float:
    result = finite_number(value, setting)
    if result <= 0.0:
        raise InputError(f"{setting}: cell size must be positive, got {value!r}")
    return result


def check_total(residents: np.ndarray, where: str) -> None:
    with np.errstate(over="ignore"):
        total = float(np.sum(residents))
    if not total > 0.0:
        raise InputError(f"{where}: zero residents in total; the cost would be zero for every trajectory")
    if not math.isfinite(total):  # each count finite, their sum beyond a float: the cost would be inf
        raise InputError(f"{where}: the residents add up to more than a float holds "
                         f"(largest {float(np.max(residents))!r})")


def finite_fields(fields: list[str], index: dict[str, int], names, where: str, line: int) -> list[float]:
    """The named fields of one CSV row as finite floats, in the order of ``names``.

    Raises:
        InputError: '<where> line <line>, column <name>: ... is not a number / not finite'.
    """
    values = []
    for name in names:
        field = fields[index[name]].strip()
        try:
            value = float(field)
        except ValueError:
            raise InputError(f"{where} line {line}, column {name}: {field!r} is not a number") from None
        if not math.isfinite(value):
            raise InputError(f"{where} line {line}, column {name}: {field!r} is not finite")
        values.append(value)
    return values


def population_label(name_or_path) -> str:
    """A population's short name for titles and tables: a file's base name, else the name itself.

    ``"/data/census/worldpop_ams_1km.tif"`` -> ``"worldpop_ams_1km.tif"``; a built-in map's name
    (``"case1"``) is returned as it is; None -> ``""``. Both separators count, so a Windows path
    read on Linux is shortened too.

    Args:
        name_or_path: result.json's ``population.name`` (a built-in map's name or a file path),
            or a path object.
    """
    if name_or_path is None:
        return ""
    text = os.fspath(name_or_path) if isinstance(name_or_path, os.PathLike) else str(name_or_path)
    base = re.split(r"[\\/]", text.rstrip("/\\"))[-1]
    return base or text


def km(distance_m: float) -> str:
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


def read_text(path: str | os.PathLike, what: str) -> str:
    """The text of ``path`` (UTF-8, BOM allowed), or InputError naming the file."""
    shown = os.fspath(path)
    try:
        with open(path, encoding="utf-8-sig", newline="") as handle:
            return handle.read()
    except UnicodeDecodeError as err:
        raise InputError(f"{what} file {shown!r} is not UTF-8 text (byte {err.start})") from None
    except OSError as err:
        raise _file_error(err, path, what) from None


_LINE = re.compile("([^\n\r\x0b\x0c\x1c\x1d\x1e\x85\u2028\u2029]*)"
                   "(?:\r\n|[\n\r\x0b\x0c\x1c\x1d\x1e\x85\u2028\u2029])?")


def iter_lines(text: str):
    """``text.splitlines()`` one line at a time: the same lines, without a list of them all.

    A CSV of millions of rows is parsed from its text alone, not from the text and a list of
    millions of line strings besides.
    """
    pos, end = 0, len(text)
    while pos < end:
        match = _LINE.match(text, pos)
        yield match.group(1)
        pos = match.end()


def count_rows(text: str) -> int:
    """The rows of a CSV text that are not blank, a header's included (nothing is kept)."""
    return sum(1 for fields in csv.reader(iter_lines(text)) if fields and any(f.strip() for f in fields))


def newlines_over(path: str | os.PathLike, limit: int, what: str) -> bool:
    """Whether ``path`` holds more than ``limit`` line feeds, read in 1 MiB blocks (nothing kept)."""
    count = 0
    try:
        with open(path, "rb") as handle:
            for block in iter(lambda: handle.read(2**20), b""):
                count += block.count(b"\n")
                if count > limit:
                    return True
    except OSError as err:
        raise _file_error(err, path, what) from None
    return False


def count_file_rows(path: str | os.PathLike, what: str) -> int:
    """The rows of a CSV file that are not blank, a header's included, read a line at a time
    (nothing kept): at most :func:`count_rows` of its text, which also splits at the rarer
    line ends (form feed, U+2028, ...), so a count over a limit here is over it there too."""
    shown = os.fspath(path)
    try:
        with open(path, encoding="utf-8-sig", newline="") as handle:
            return sum(1 for fields in csv.reader(handle) if fields and any(f.strip() for f in fields))
    except UnicodeDecodeError as err:
        raise InputError(f"{what} file {shown!r} is not UTF-8 text (byte {err.start})") from None
    except csv.Error as err:
        raise InputError(f"{what} file {shown!r}: {err}") from None
    except OSError as err:
        raise _file_error(err, path, what) from None


def read_head(path: str | os.PathLike, what: str) -> bytes:
    """The first four bytes of ``path`` (to tell a TIFF by its signature), or InputError."""
    try:
        with open(path, "rb") as handle:
            return handle.read(4)
    except OSError as err:
        raise _file_error(err, path, what) from None


# --------------------------------------------------------------------------------------------
# Rasters

ASC_KEYS: tuple[str, ...] = (
    "ncols", "nrows", "xllcorner", "xllcenter", "yllcorner", "yllcenter", "cellsize", "dx", "dy",
    "nodata_value",
)
TIFF_MAGIC: tuple[bytes, ...] = (b"II*\x00", b"MM\x00*", b"II+\x00", b"MM\x00+")  # TIFF, BigTIFF
RUNWAY_HELP: dict[str, str] = {
    "threshold_x_m": "the threshold's easting in the raster's coordinates, metres",
    "threshold_y_m": "the threshold's northing in the raster's coordinates, metres",
    "runway_heading_deg": "the landing direction, degrees clockwise from grid north",
}
