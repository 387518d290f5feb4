"""Character maps: one symbol per cell, first row northernmost (docs/model.md section 10); the paper's
three maps ship in ``jaxarrival/data/``."""

from __future__ import annotations

import importlib.resources
import os
from collections.abc import Mapping
from typing import Any

import numpy as np

from jaxarrival.errors import InputError
from jaxarrival.limits import Limits, check_file_size, check_observers
from jaxarrival.populations.base import (
    Population,
    check_total,
    finite_number,
    positive,
    read_text,
)
from jaxarrival.populations.registry import (
    GEOMETRY_KEYS,
    PopulationRequest,
    register_reader,
    reject_crs,
    reject_runway,
    require_path,
    unset,
)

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
        residents = finite_number(value, f"symbols[{key!r}]")
        if residents < 0.0:
            raise InputError(f"symbols[{key!r}]: residents per cell must be >= 0, got {value!r}")
        table[key] = residents
    return table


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
    limits: Limits = Limits(),
) -> Population:
    """Observers at the cell centres of a text map (docs/model.md section 10).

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
            non-finite cell size, a bad origin or symbol table, zero residents in total, or
            more cells (each an observer) than ``limits.max_observers``, before any is stored.
    """
    x_min = finite_number(x_min_m, "x_min_m")
    y_max = finite_number(y_max_m, "y_max_m")
    dx = positive(cell_dx_m, "cell_dx_m")
    dy = positive(cell_dy_m, "cell_dy_m")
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
    check_observers(len(lines) * n_cols, name, limits)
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
    check_total(residents, name)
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
    limits: Limits = Limits(),
) -> Population:
    """Observers from a map text file; see :func:`read_map_text` for the format and arguments.

    Args:
        path: the map file (UTF-8 text); a relative path is taken from the working directory.
        x_min_m, y_max_m, cell_dx_m, cell_dy_m, symbols: as in :func:`read_map_text`.
        limits: a file over ``limits.max_input_file_mb`` is refused before it is read; the
            cells as in :func:`read_map_text`.
        name: ``Population.name``; defaults to ``path`` as given.

    Returns:
        Population as from :func:`read_map_text`.

    Raises:
        InputError: missing or unreadable file, or any error of :func:`read_map_text`
            (messages start with the file path).
    """
    check_file_size(path, "population map", limits)  # read whole, one observer per character
    text = read_text(path, "population map")
    return read_map_text(
        text,
        x_min_m=x_min_m,
        y_max_m=y_max_m,
        cell_dx_m=cell_dx_m,
        cell_dy_m=cell_dy_m,
        symbols=symbols,
        name=os.fspath(path) if name is None else name,
        limits=limits,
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
    """One of the paper's population maps, rebuilt (docs/model.md section 10, paper figures 3-5).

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
# The kinds of population config this module reads


def _read_builtin(req: PopulationRequest) -> Population:
    """``kind: builtin``: a map shipped with the package, by ``name`` (geometry: the paper's)."""
    reject_runway(req)
    if req.path is not None:
        raise InputError(
            f"population.path: {req.path!r} is set but population.kind is 'builtin'; "
            "use population=file (a CSV) or population=map (a map text file)"
        )
    name = req.settings.get("name")
    if unset(name):
        raise InputError(
            f"population.name: required for kind 'builtin' (known: {', '.join(BUILTIN_MAPS)})"
        )
    return builtin_map(str(name), **req.geometry)


def _read_map(req: PopulationRequest) -> Population:
    """``kind: map``: a map text file at ``path`` with its geometry settings."""
    reject_runway(req)
    path = require_path(req)
    reject_crs(req)
    missing = [key for key in GEOMETRY_KEYS if key not in req.geometry]
    if missing:
        raise InputError(f"population.{missing[0]}: required for kind 'map'")
    return read_map_file(path, **req.geometry, limits=req.limits)


register_reader("builtin", _read_builtin, ("name", *GEOMETRY_KEYS))
register_reader("map", _read_map, ("path", *GEOMETRY_KEYS))
