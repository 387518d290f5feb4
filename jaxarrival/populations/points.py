"""CSV observer lists: a header ``x_m,y_m,residents`` (any order), one observer per row."""

from __future__ import annotations

import csv
import os

import numpy as np

from jaxarrival.errors import InputError
from jaxarrival.populations.base import Population, check_total, finite_fields, read_text
from jaxarrival.populations.registry import (
    PopulationRequest,
    register_reader,
    reject_crs,
    reject_runway,
    require_path,
)

CSV_COLUMNS: tuple[str, ...] = ("x_m", "y_m", "residents")
"""The header a CSV of observers must have (any order, no other columns)."""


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
    text = read_text(path, "population CSV")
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
        values = finite_fields(fields, columns, CSV_COLUMNS, shown, line)
        if values[2] < 0.0:
            raise InputError(f"{shown} line {line}, column residents: {values[2]!r} is negative")
        rows.append((values[0], values[1], values[2]))
    if not rows:
        raise InputError(f"{shown}: no observers (only a header)")
    data = np.asarray(rows, dtype=np.float64)  # (N, 3): x_m, y_m, residents
    x_m, y_m, residents = data[:, 0].copy(), data[:, 1].copy(), data[:, 2].copy()
    check_total(residents, shown)
    return Population(
        x_m=x_m,
        y_m=y_m,
        residents=residents,
        extent_m=(float(x_m.min()), float(x_m.max()), float(y_m.min()), float(y_m.max())),
        name=shown,
        grid_shape=None,
    )


def _read_config(req: PopulationRequest) -> Population:
    """``kind: csv``: the runway-frame observer CSV at ``path``."""
    reject_runway(req)
    path = require_path(req)
    reject_crs(req)
    return read_csv(path)


register_reader("csv", _read_config, ("path",))
