"""Population models: maps and observer lists -> observers (x, y, residents).

Two sources of observers (MODEL.md section 10):

* a *map*: a text grid, one character per cell, first row northernmost, each symbol standing for a
  number of residents per cell; observers stand at the cell centres. The paper's three maps
  (``baseline``, ``case1``, ``case2``) ship as package data in ``jaxarrival/data/``.
* a *CSV* list of observers with the header ``x_m,y_m,residents`` (any column order), one observer
  per row, any irregular layout.

Everything is in the runway frame, in metres. Every bad input raises :class:`InputError` with a
one-line message that names the file (and line / column) or the setting and what is wrong.

The map must cover the optimiser's search box with a margin to spare, or the optimiser's best
answer is to fly round the edge of the map where nobody lives (MODEL.md section 10):
:func:`coverage_shortfall` measures it and :func:`warn_if_box_uncovered` warns.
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
    "read_csv",
    "read_map_file",
    "read_map_text",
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

_KINDS: tuple[str, ...] = ("builtin", "csv", "map")
_GEOMETRY_KEYS: tuple[str, ...] = ("x_min_m", "y_max_m", "cell_dx_m", "cell_dy_m", "symbols")
_CONFIG_KEYS: frozenset[str] = frozenset({"kind", "name", "path", "margin_m", *_GEOMETRY_KEYS})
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
            outer cell edges for a map, the observers' bounding box for a CSV.
        name: where it came from: the built-in map's name or the file path.
        grid_shape: (rows, cols) for a map, with the observers in row-major order, first row
            northernmost; None for a CSV.
    """

    x_m: np.ndarray  # (N,) metres, float64
    y_m: np.ndarray  # (N,) metres, float64
    residents: np.ndarray  # (N,) >= 0, float64
    extent_m: tuple[float, float, float, float]  # (x_min, x_max, y_min, y_max), metres
    name: str
    grid_shape: tuple[int, int] | None  # (rows, cols) for maps, None for CSV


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


def _read_text(path: str | os.PathLike, what: str) -> str:
    """The text of ``path`` (UTF-8, BOM allowed), or InputError naming the file."""
    shown = os.fspath(path)
    try:
        with open(path, encoding="utf-8-sig", newline="") as handle:
            return handle.read()
    except FileNotFoundError:
        raise InputError(f"{what} file {shown!r} not found (looked for {os.path.abspath(shown)})") from None
    except IsADirectoryError:
        raise InputError(f"{what} file {shown!r} is a directory, not a file") from None
    except UnicodeDecodeError as err:
        raise InputError(f"{what} file {shown!r} is not UTF-8 text (byte {err.start})") from None
    except OSError as err:
        raise InputError(f"{what} file {shown!r} cannot be read ({err.strerror})") from None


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

    Keys: ``kind`` (``builtin``, ``csv`` or ``map``); ``name`` (built-in map name); ``path`` (the
    file for ``csv`` and ``map``); ``x_min_m``, ``y_max_m``, ``cell_dx_m``, ``cell_dy_m``,
    ``symbols`` (map geometry: required for ``map``, the paper's by default for ``builtin``,
    ignored for ``csv``); ``margin_m`` (used by :func:`warn_if_box_uncovered`, ignored here).
    A relative path is taken from the current working directory; the caller handles Hydra's.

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
