"""Observers as latitude/longitude points: a CSV ``lat,lon,pop`` (WorldPop-style exports)."""

from __future__ import annotations

import array
import csv
import os

import numpy as np

from jaxarrival.errors import InputError
from jaxarrival.limits import Limits, check_file_size, check_observers
from jaxarrival.populations.base import (
    Population,
    check_total,
    count_file_rows,
    count_rows,
    finite_fields,
    iter_lines,
    newlines_over,
    read_text,
)
from jaxarrival.populations.registry import (
    PopulationRequest,
    register_reader,
    reject_crs,
    reject_runway,
    require_path,
)

LONLAT_COLUMNS: dict[str, tuple[str, ...]] = {
    "lat": ("lat", "latitude"),
    "lon": ("lon", "longitude"),
    "pop": ("pop", "population", "residents"),
}
"""The columns of a latitude/longitude CSV and the header names each may go by (any case)."""


def read_lonlat_csv(path: str | os.PathLike, frame, *, name: str | None = None,
                    limits: Limits = Limits()) -> Population:
    """Observers from a CSV of points in WGS 84 latitude and longitude, placed in the runway frame.

    The header names three columns, in any order, any letter case: ``lat`` (or ``latitude``),
    ``lon`` (``longitude``) and ``pop`` (``population``, ``residents``); other columns are
    refused (a typo must not pass unseen). Each row is one observer: degrees north, degrees east,
    residents (>= 0, need not be whole). Each point is projected into the runway frame of
    ``frame`` with pyproj; residents are kept as they are.

    Args:
        path: the CSV file; a relative path is taken from the working directory.
        frame: the :class:`jaxarrival.geo.RunwayFrame` of the scenario.
        name: ``Population.name``; defaults to ``path`` as given.
        limits: a file over ``limits.max_input_file_mb`` is refused before it is read, one of
            more than ``limits.max_observers`` rows before its numbers are.

    Returns:
        Population, one observer per row in file order; ``extent_m`` the observers' bounding box.

    Raises:
        InputError: unreadable or empty file; a missing, repeated or unknown column; a row with
            the wrong number of fields; a value that is not a finite number; a latitude outside
            [-90, 90] or a longitude outside [-180, 360]; negative residents; zero in total.
    """
    shown = os.fspath(path) if name is None else name
    check_file_size(path, "population CSV", limits)
    if newlines_over(path, limits.max_observers, "population CSV"):  # before the text is read
        check_observers(count_file_rows(path, "population CSV") - 1, shown, limits)
    text = read_text(path, "population CSV")
    # the rows one at a time, numbered by line (a list of them all was 250 bytes a row)
    numbered = ((i, r) for i, r in enumerate(csv.reader(iter_lines(text)), start=1)
                if r and any(f.strip() for f in r))
    first = next(numbered, None)
    if first is None:
        raise InputError(f"{shown}: empty file (expected a header lat,lon,pop)")
    line, header = first
    index: dict[str, int] = {}
    for j, field in enumerate(header):
        word = field.strip().lower()
        key = next((k for k, names in LONLAT_COLUMNS.items() if word in names), None)
        if key is None:
            raise InputError(f"{shown} line {line}: unknown column {field.strip()!r} in the header (expected lat, lon, pop)")
        if key in index:
            raise InputError(f"{shown} line {line}: column {key} given twice in the header")
        index[key] = j
    for key in LONLAT_COLUMNS:
        if key not in index:
            raise InputError(f"{shown} line {line}: missing column {key!r} in the header (expected lat, lon, pop)")
    if text.count("\n") > limits.max_observers:  # perhaps too many rows: count them, parse none
        check_observers(count_rows(text) - 1, shown, limits)
    values = tuple(array.array("d") for _ in range(3))  # lon, lat, pop: 8 bytes a number
    for line, fields in numbered:
        if len(values[0]) == limits.max_observers:  # one row too many (lines not ended by \n)
            check_observers(count_rows(text) - 1, shown, limits)
        if len(fields) != len(header):
            raise InputError(f"{shown} line {line}: expected {len(header)} fields, got {len(fields)}")
        row = finite_fields(fields, index, ("lon", "lat", "pop"), shown, line)
        lon, lat, pop = row
        if not -90.0 <= lat <= 90.0:
            raise InputError(f"{shown} line {line}, column lat: {lat!r} is outside [-90, 90]")
        if not -180.0 <= lon <= 360.0:
            raise InputError(f"{shown} line {line}, column lon: {lon!r} is outside [-180, 360]")
        if pop < 0.0:
            raise InputError(f"{shown} line {line}, column pop: {pop!r} is negative")
        for column, value in zip(values, row):
            column.append(value)
    if not values[0]:
        raise InputError(f"{shown}: no observers (only a header)")
    data = np.column_stack([np.array(column, dtype=np.float64) for column in values])  # (N, 3)
    del values
    residents = data[:, 2].copy()
    check_total(residents, shown)
    x_m, y_m = frame.from_lonlat(data[:, 0], data[:, 1])
    x_m, y_m = np.asarray(x_m, np.float64), np.asarray(y_m, np.float64)
    if not (np.all(np.isfinite(x_m)) and np.all(np.isfinite(y_m))):
        raise InputError(f"{shown}: a point cannot be placed in the runway frame")
    # where the data ends: the points' longitude/latitude bounding box, its edges densified
    lo, hi = data[:, :2].min(axis=0), data[:, :2].max(axis=0)
    t = np.linspace(0.0, 1.0, 33)
    lon_ring = np.concatenate([lo[0] + (hi[0] - lo[0]) * t, np.full(32, hi[0]), hi[0] - (hi[0] - lo[0]) * t[1:],
                               np.full(32, lo[0])])
    lat_ring = np.concatenate([np.full(33, hi[1]), hi[1] - (hi[1] - lo[1]) * t[1:], np.full(32, lo[1]),
                               lo[1] + (hi[1] - lo[1]) * t[1:]])
    ring = np.column_stack(frame.from_lonlat(lon_ring, lat_ring))
    return Population(x_m=x_m, y_m=y_m, residents=residents,
                      extent_m=(float(x_m.min()), float(x_m.max()), float(y_m.min()), float(y_m.max())),
                      name=shown, grid_shape=None,
                      footprint_m=ring if np.all(np.isfinite(ring)) else None)


def _read_config(req: PopulationRequest) -> Population:
    """``kind: points``: the latitude/longitude CSV at ``path``, placed in the runway scenario's frame."""
    reject_runway(req)
    path = require_path(req)
    reject_crs(req)
    if req.frame is None:
        raise InputError("population.kind: 'points' (latitude/longitude) needs a runway scenario "
                         "(scenario=runway or scenario=ourairports) to place them")
    return read_lonlat_csv(path, req.frame, limits=req.limits)


register_reader("points", _read_config, ("path",))
